"""The CPU kernels' pin (bench.numerics): set before NumPy loads, kept where the user set it,
skipped with a warning when NumPy came first; and NumPy computes F with what it pins."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from bench import numerics

pytestmark = pytest.mark.integration

PROBE = """
import json, sys
first = sys.argv[1]
if first == "numpy":
    import numpy
import warnings
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    import bench
from bench import numerics
out = {"state": numerics.state(), "warned": [str(w.message) for w in caught]}
if len(sys.argv) > 2:
    from bench.config import load_config
    from bench.pipeline import build
    problem, _ = build(load_config(["init=r1"]))
    out["F"] = problem.simulate(problem.x0).evaluation.f
print(json.dumps(out))
"""

needs_avx2 = pytest.mark.skipif(str(numerics.state().get("why") or "").startswith("no AVX2"),
                                reason="the pin applies to x86-64 CPUs with AVX2")


def probe(first: str, *extra: str, **env: str) -> dict:
    clean = {k: v for k, v in os.environ.items() if k not in (*numerics.PINS, numerics.OPT_OUT)}
    out = subprocess.run([sys.executable, "-c", PROBE, first, *extra], env={**clean, **env}, capture_output=True,
                         text=True, timeout=600, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


@needs_avx2
def test_bench_pins_the_kernels_before_numpy_loads():
    got = probe("bench")
    assert got["state"]["pinned"] is True and got["warned"] == []
    assert got["state"]["kernels"] == numerics.PINS


@needs_avx2
def test_a_value_the_user_set_is_kept_and_native_opts_out():
    kept = probe("bench", OPENBLAS_CORETYPE="SkylakeX")["state"]["kernels"]
    assert kept["OPENBLAS_CORETYPE"] == "SkylakeX"
    assert kept["NPY_DISABLE_CPU_FEATURES"] == numerics.PINS["NPY_DISABLE_CPU_FEATURES"]
    native = probe("bench", BENCH_KERNELS="native")["state"]
    assert native["pinned"] is False and native["kernels"] == {k: None for k in numerics.PINS}


@needs_avx2
def test_numpy_first_is_unpinned_and_says_so():
    got = probe("numpy")
    assert got["state"]["pinned"] is False and "numpy was imported before bench" in got["state"]["why"]
    assert any("docs/reproducibility.md" in w for w in got["warned"])


@needs_avx2
def test_f_is_what_the_pinned_environment_computes():
    """bench's own pin and the same variables set by hand before NumPy give one F (r1's start)."""
    pinned = probe("bench", "F")
    by_hand = probe("numpy", "F", **numerics.PINS)
    assert by_hand["state"]["pinned"] is True and by_hand["warned"] == []
    assert pinned["F"] == by_hand["F"]
