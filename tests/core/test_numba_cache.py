"""numba's cache of a compiled caller follows the kernels it calls from other files
(bench/numba_cache.py), with real numba in fresh processes."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from bench import numba_cache

PROJECT = Path(__file__).resolve().parents[2]

CALLEE = """\
from numba import njit


@njit(cache=True)
def f():
    return {value}
"""

CALLER = """\
from numba import njit

from pkg.a import f


@njit(cache=True)
def g():
    return f() * 10
"""

DRIVER = textwrap.dedent("""\
    import sys
    from pathlib import Path

    sys.path.insert(0, sys.argv[1])
    from bench import numba_cache

    deleted = numba_cache.refresh(Path(sys.argv[1]) / "pkg", "pkg") if sys.argv[2] == "refresh" else []
    import pkg.b

    print(pkg.b.g(), len(deleted))
""")


def _run(tmp_path: Path, mode: str, env: dict) -> tuple[int, int]:
    out = subprocess.run([sys.executable, str(tmp_path / "driver.py"), str(tmp_path), mode], env=env,
                         capture_output=True, text=True, cwd=PROJECT, check=True).stdout.split()
    return int(out[0]), int(out[1])


@pytest.mark.parametrize("cache_dir", [False, True], ids=["pycache", "NUMBA_CACHE_DIR"])
@pytest.mark.integration
def test_a_caller_is_recompiled_when_a_kernel_it_calls_changes(tmp_path, cache_dir):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text(CALLEE.format(value=1))
    (pkg / "b.py").write_text(CALLER)
    (tmp_path / "driver.py").write_text(DRIVER)
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    if cache_dir:
        env["NUMBA_CACHE_DIR"] = str(tmp_path / "cache")
    assert _run(tmp_path, "refresh", env) == (10, 0)  # compiled and cached
    (pkg / "a.py").write_text(CALLEE.format(value=2))
    assert _run(tmp_path, "plain", env)[0] == 10  # numba alone: b's cache still runs the old f
    value, deleted = _run(tmp_path, "refresh", env)
    assert value == 20 and deleted >= 2  # b's index and object code dropped, g compiled afresh
    assert _run(tmp_path, "refresh", env) == (20, 0)  # nothing changed since: the cache is kept


@pytest.mark.unit
def test_bench_kernels_dependencies_are_read_from_their_imports():
    modules = numba_cache.kernel_modules(PROJECT / "bench", "bench")
    deps = numba_cache.dependencies(modules)
    assert deps["bench.controller.controller"] == {
        "bench.controller.cascade_kernels", "bench.controller.daqp_c", "bench.controller.mujoco_c",
        "bench.controller.rows"}
    assert deps["bench.controller.cascade_kernels"] == {"bench.controller.daqp_c"}
    assert deps["bench.perf.profile"] == {"bench.controller.cascade_kernels", "bench.controller.daqp_c"}
    assert deps["bench.controller.daqp_c"] == set() and "bench.numba_cache" not in modules
