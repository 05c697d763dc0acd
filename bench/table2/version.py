"""The code version a run is keyed by: a hash of the files that can change its result.

Not git: a hash of the working tree's files catches uncommitted edits too. The files are those
under ``store.code_roots`` with a suffix in ``store.code_suffixes`` (sources, configs, package
data such as the embedded demonstrations), minus ``store.code_exclude`` (post-processing code
that never changes a run), plus the versions of the installed packages in ``store.packages``.
"""

from __future__ import annotations

import hashlib
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Iterable

from omegaconf import DictConfig

AUTO = "auto"
SKIP_DIRS = {"__pycache__", ".pytest_cache"}


def source_files(root: Path, roots: Iterable[str], suffixes: Iterable[str], exclude: Iterable[str]) -> list[Path]:
    """The files that make the code version, sorted by their path relative to `root`."""
    wanted = {s.lower() for s in suffixes}
    skipped = {(root / e).resolve() for e in exclude}
    found = []
    for top in roots:
        for path in (root / top).rglob("*"):
            if not path.is_file() or path.suffix.lower() not in wanted:
                continue
            if SKIP_DIRS & set(path.relative_to(root).parts) or path.resolve() in skipped:
                continue
            found.append(path)
    return sorted(found, key=lambda p: p.relative_to(root).as_posix())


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
    for path in source_files(root, store.code_roots, store.code_suffixes, store.code_exclude):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(b"\0")
        digest.update(hashlib.sha256(path.read_bytes()).digest())
    for name, version in sorted(package_versions(store.packages).items()):
        digest.update(f"{name}=={version}\n".encode())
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
