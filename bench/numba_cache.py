"""numba's on-disk cache of bench's compiled kernels, kept true to the sources across files.

Why: numba keys a cached function (``@njit(cache=True)``) on its own source file only; a
change "in symbols defined in another file" is not detected (numba's caching notes, "Cache
invalidation"). A compiled caller carries its callees' machine code, so after an edit of
`run_levels` (``cascade_kernels.py``) the cached `control_step` (``controller.py``) would go on
running the old levels — silently, and only on the compiled path.

How: `refresh` finds the modules of a package that cache compiled functions, and what each
imports of the others (transitively, read from its source text: its module-level imports). For each, a digest of
those imported sources is kept beside its cache files (``<module>.deps.sha256``); where it no
longer matches, the module's cache files (``<module>.*.nbi``, ``.nbc``) are deleted, and numba
compiles them afresh on their next call. A module's own edits numba sees itself. Run before any
cached function of the package is first called (`bench.controller` does, on import).

The cache lives where numba puts it: ``NUMBA_CACHE_DIR`` when set (numba's own sub-folder for
the source's directory), else ``__pycache__`` beside the source (not numba's user-wide folder,
its fallback where neither is writable). Kernels of a plugin outside the package that call
bench's are not followed.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

# Read from the source text, not parsed (a full parse of the kernels would be paid on every
# import; docs/performance.md): a decorator line with cache=True, and the module-level imports,
# parenthesized ones included.
CACHED = re.compile(r"^@[\w.]+\(.*\bcache\s*=\s*True", re.MULTILINE)
FROM_IMPORT = re.compile(r"^from\s+([\w.]+)\s+import\s+(\([^)]*\)|[^\n]*)", re.MULTILINE)
IMPORT = re.compile(r"^import\s+([^\n]*)", re.MULTILINE)
STAMP_SUFFIX = ".deps.sha256"


def kernel_modules(root: Path, package: str) -> dict[str, Path]:
    """The modules under `root` (the folder of `package`) with a function whose decorator asks
    numba to cache it (``@njit(cache=True)``, ``@numba.jit(..., cache=True)``): dotted name ->
    file."""
    found = {}
    for path in sorted(root.rglob("*.py")):
        if CACHED.search(path.read_text(encoding="utf-8")):
            parts = path.relative_to(root).with_suffix("").parts
            found[".".join((package, *parts))] = path
    return found


def imported(path: Path, candidates: dict[str, Path]) -> set[str]:
    """The candidate modules `path`'s module-level imports name (``import a.b``, ``from a.b
    import c``, ``from a import b``)."""
    text = path.read_text(encoding="utf-8")
    names: set[str] = set()
    for module, what in FROM_IMPORT.findall(text):
        names.add(module)
        names.update(f"{module}.{item.split()[0]}" for item in what.strip("()").replace("\\", " ").split(",")
                     if item.split())
    for what in IMPORT.findall(text):
        names.update(item.split()[0] for item in what.split(",") if item.split())
    return names & candidates.keys()


def dependencies(modules: dict[str, Path]) -> dict[str, set[str]]:
    """Each module's kernel modules reached through its imports, itself excluded."""
    direct = {name: imported(path, modules) - {name} for name, path in modules.items()}
    closed = {}
    for name in modules:
        seen: set[str] = set()
        todo = list(direct[name])
        while todo:
            dep = todo.pop()
            if dep not in seen and dep != name:
                seen.add(dep)
                todo.extend(direct[dep])
        closed[name] = seen
    return closed


def digest(names: set[str], modules: dict[str, Path]) -> str:
    """sha256 over the named modules' sources, in name order."""
    h = hashlib.sha256()
    for name in sorted(names):
        h.update(name.encode() + b"\0" + modules[name].read_bytes() + b"\0")
    return h.hexdigest()


def cache_dirs(source: Path) -> list[Path]:
    """Where numba caches `source`'s functions: ``NUMBA_CACHE_DIR``'s folder for it (numba's
    own naming) when set, and ``__pycache__`` beside it."""
    dirs = [source.parent / "__pycache__"]
    if os.environ.get("NUMBA_CACHE_DIR"):
        from numba.core.caching import _CacheLocator

        sub = _CacheLocator.get_suitable_cache_subpath(str(source))
        dirs.insert(0, Path(os.environ["NUMBA_CACHE_DIR"]) / sub)
    return dirs


def refresh(root: Path, package: str) -> list[Path]:
    """Delete the cache files of every kernel module of `package` (folder `root`) whose
    imported kernel sources changed since its cache was written; returns the files deleted.
    Safe to run from several processes at once (numba tolerates missing cache files)."""
    modules = kernel_modules(root, package)
    deleted: list[Path] = []
    for name, deps in dependencies(modules).items():
        if not deps:
            continue
        source, expected = modules[name], digest(deps, modules)
        for folder in cache_dirs(source):
            stamp = folder / f"{source.stem}{STAMP_SUFFIX}"
            try:
                if stamp.is_file() and stamp.read_text().strip() == expected:
                    continue
                for pattern in (f"{source.stem}.*.nbi", f"{source.stem}.*.nbc"):
                    for cached in folder.glob(pattern):
                        cached.unlink(missing_ok=True)
                        deleted.append(cached)
                folder.mkdir(parents=True, exist_ok=True)  # as numba would: the stamp predates the first cache
                tmp = folder / f".{stamp.name}.{os.getpid()}"
                tmp.write_text(expected + "\n")
                tmp.replace(stamp)
            except OSError:  # a read-only or vanished folder: numba will not write there either
                continue
    return deleted
