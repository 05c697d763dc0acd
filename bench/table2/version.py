"""The code version a run is keyed by: a hash of what a run executes and reads, found by rule.

Not git: a hash of the working tree's files catches uncommitted edits too. No hand-kept list of
files: the files are, under the project root,

1. the run executor ``store.code_entry`` (`bench.table2.worker`) and every project module it
   imports, transitively, found statically (every ``import`` statement of each module, at its
   top or inside a function, relative imports resolved; a package's ``__init__.py`` with each
   of its modules);
2. the same closure from every module a config's ``_target_`` names (``conf/**/*.yaml``: a
   run instantiates them by name) and from every module under ``plugins/`` (any may be a
   target);
3. every file under ``store.code_roots`` (``plugins``, ``bench/data``: the data the runs read;
   hidden files, ``__pycache__`` and compiled files skipped);
4. the configs a run composes (``conf/``, shipped in the package as ``bench/conf``): its
   primary ``conf/config.yaml``, every config group (the sub-folders) and any top-level config
   its defaults list names, i.e. every config but the other programs' own (the grid's
   ``conf/table2.yaml``, a renderer's);

plus the versions of the installed packages in ``store.packages`` and the CPU kernels' pins
(`bench.numerics`). Post-processing modules
(aggregate, figures, report, runner, the grid's ``__main__``, perf, render, initial_sets) drop
out because no run imports them; a new module enters the version as soon as the run path
imports it. The files are hashed in the order of their paths (relative to the root, configs as
``conf/...``), so the version is the same for the same files in any checkout or install.
"""

from __future__ import annotations

import ast
import hashlib
import re
import subprocess
from collections.abc import Iterable
from importlib import metadata
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from bench import numerics
from bench.config import find_conf_dir

AUTO = "auto"
DEFAULT_ENTRY = "bench.table2.worker"
PACKAGE = "bench"  # the package whose conf/ holds the configs
RUN_CONFIG = "config"  # a run's primary config, conf/config.yaml
SKIP_DIRS = {"__pycache__", ".pytest_cache", ".mypy_cache", ".ruff_cache"}
SKIP_SUFFIXES = {".pyc", ".pyo"}
_TARGET = re.compile(r"""_target_['"]?\s*:\s*['"]?([A-Za-z_][\w.]*)""")


def module_file(root: Path, name: str) -> Path | None:
    """The file of module `name` under `root` (``a/b.py`` or ``a/b/__init__.py``), if any."""
    base = root.joinpath(*name.split("."))
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def _package_of(name: str, path: Path) -> str:
    return name if path.name == "__init__.py" else name.rpartition(".")[0]


def imported_modules(root: Path, name: str, path: Path) -> set[str]:
    """The project modules (under `root`) that module `name` (file `path`) imports anywhere."""
    tree = ast.parse(path.read_bytes(), filename=str(path))
    package = _package_of(name, path)
    found: set[str] = set()

    def add(candidate: str) -> bool:
        if candidate and module_file(root, candidate) is not None:
            found.add(candidate)
            return True
        return False

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                for i in range(len(parts), 0, -1):  # `import a.b.c` imports a, a.b and a.b.c
                    add(".".join(parts[:i]))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base_parts = package.split(".") if package else []
                base_parts = base_parts[: len(base_parts) - (node.level - 1)] if node.level > 1 else base_parts
                base = ".".join([*base_parts, *([node.module] if node.module else [])])
            else:
                base = node.module or ""
            add(base)
            for alias in node.names:  # `from a import b`: b may be a module of a
                if alias.name != "*":
                    add(f"{base}.{alias.name}" if base else alias.name)
    parts = name.split(".")
    for i in range(1, len(parts)):  # importing a.b.c runs a/__init__.py and a/b/__init__.py first
        add(".".join(parts[:i]))
    return found


def import_closure(root: Path, entries: Iterable[str]) -> dict[str, Path]:
    """Module name -> file, for `entries` and every project module they import, transitively."""
    todo = [e for e in entries if module_file(root, e) is not None]
    seen: dict[str, Path] = {}
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        path = module_file(root, name)
        assert path is not None
        seen[name] = path
        todo.extend(m for m in imported_modules(root, name, path) if m not in seen)
    return seen


def config_targets(root: Path, conf_files: Iterable[Path]) -> set[str]:
    """The project modules named by the configs' ``_target_`` (the longest dotted prefix of a
    target that is a module under `root`)."""
    out = set()
    for path in conf_files:
        if path.suffix.lower() not in (".yaml", ".yml"):
            continue
        for target in _TARGET.findall(path.read_text(errors="replace")):
            parts = target.split(".")
            for i in range(len(parts), 0, -1):
                if module_file(root, ".".join(parts[:i])) is not None:
                    out.add(".".join(parts[:i]))
                    break
    return out


def _files_under(top: Path) -> list[Path]:
    if top.is_file():
        return [top]
    return [p for p in top.rglob("*") if p.is_file() and not SKIP_DIRS & set(p.relative_to(top).parts)
            and not any(part.startswith(".") for part in p.relative_to(top).parts)
            and p.suffix.lower() not in SKIP_SUFFIXES]


def _label(root: Path, path: Path) -> str:
    try:
        return path.relative_to(root).as_posix()
    except ValueError:  # a folder outside the project (store.code_roots=[..., /abs/dir])
        return path.resolve().as_posix()


def run_configs(conf_dir: Path, primary: str = RUN_CONFIG) -> dict[str, Path]:
    """The configs a run composes: its primary config (``conf/config.yaml``), every file of the
    config groups (the sub-folders of ``conf/``) and any top-level config its defaults list
    names; label (``conf/...``) -> path. Other top-level configs are other programs' (the
    grid's ``table2.yaml``, a renderer's): a run never reads them."""
    if not conf_dir.is_dir():
        return {}
    files = {p for p in _files_under(conf_dir) if p.parent != conf_dir}
    todo, seen = [primary], set()
    while todo:
        name = todo.pop()
        path = conf_dir / f"{name}.yaml"
        if name in seen or not path.is_file():
            continue
        seen.add(name)
        files.add(path)
        loaded = OmegaConf.load(path)
        defaults = (loaded.get("defaults") if isinstance(loaded, DictConfig) else None) or []
        todo.extend(str(item) for item in defaults if isinstance(item, str) and "/" not in item and item != "_self_")
    return {f"conf/{p.relative_to(conf_dir).as_posix()}": p for p in files}


def source_files(root: Path, entry: str = DEFAULT_ENTRY, roots: Iterable[str] = ("plugins", "bench/data"),
                 ) -> dict[str, Path]:
    """The files that make the code version (see the module doc): label -> path, sorted by label."""
    configs = run_configs(find_conf_dir(root / PACKAGE))
    extra: dict[str, Path] = {}
    for top in roots:
        where = root / top
        if where.exists():
            extra.update({_label(root, p): p for p in _files_under(where)})
    entries = {entry, *config_targets(root, configs.values())}
    for path in extra.values():  # every module under the roots (plugins/) may be a target
        if path.suffix != ".py":
            continue
        try:
            rel = path.relative_to(root).with_suffix("")
        except ValueError:
            continue
        entries.add(".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts))
    modules = {_label(root, p): p for p in import_closure(root, sorted(entries)).values()}
    return dict(sorted({**modules, **extra, **configs}.items()))


def package_versions(names: Iterable[str]) -> dict[str, str]:
    """name -> installed version ("absent" when not installed)."""
    out = {}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "absent"
    return out


def code_version(root: Path, store: DictConfig) -> str:
    """The code version: ``store.code_version`` if pinned, else a hash of the files and packages."""
    pinned = str(store.code_version)
    if pinned != AUTO:
        return pinned
    digest = hashlib.sha256()
    files = source_files(root, str(store.get("code_entry", DEFAULT_ENTRY)), [str(r) for r in store.code_roots])
    for label, path in files.items():
        digest.update(label.encode())
        digest.update(b"\0")
        digest.update(hashlib.sha256(path.read_bytes()).digest())
    for name, version in sorted(package_versions(store.packages).items()):
        digest.update(f"{name}=={version}\n".encode())
    for name, value in sorted(numerics.kernels().items()):
        digest.update(f"{name}={value}\n".encode())  # the CPU kernels' pins round F too
    return digest.hexdigest()[:16]


def git_state(root: Path) -> dict[str, object]:
    """The git commit of the working tree at `root` and whether it has uncommitted changes
    (``{"commit": "unknown"}`` outside a git checkout or without git): what to check out to
    get the code a code version was computed from."""
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                                text=True, timeout=10, check=True).stdout.strip()
        status = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                                capture_output=True, text=True, timeout=10, check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return {"commit": "unknown"}
    return {"commit": commit, "dirty": bool(status.strip())}
