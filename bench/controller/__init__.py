"""Velocity QP controller: stack-of-tasks notation, strict-priority cascade, QP-solver seam."""

from pathlib import Path

from bench import numba_cache

# Before any compiled kernel is first called: numba's cache of a caller is dropped when a kernel
# it calls from another file changed (numba sees only its own file's edits; bench/numba_cache.py).
numba_cache.refresh(Path(__file__).resolve().parents[1], "bench")
