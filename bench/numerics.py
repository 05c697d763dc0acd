"""One arithmetic on every x86-64 machine: the CPU-dispatched kernels pinned before NumPy loads.

A roll-out amplifies a change in the last bit of any sum (contact), and an optimizer follows F,
so two machines that round differently give other optimizer paths (docs/reproducibility.md).
Two parts of the stack choose their machine code by the CPU they find at start:

- NumPy's OpenBLAS picks its kernels by CPU family (``OPENBLAS_CORETYPE`` overrides it): an
  Intel CPU with AVX-512 gets ``SkylakeX``'s, an AVX2 CPU (Intel, or any AMD Zen) ``Haswell``'s;
- NumPy dispatches its own loops (exp, sin, reductions, ...) to the widest SIMD extension found
  (``NPY_DISABLE_CPU_FEATURES`` turns extensions off): AVX-512 (``X86_V4`` and beyond) or AVX2
  (``X86_V3``).

`pin` sets both to the AVX2 level, which every x86-64 CPU since 2013 (Intel) and 2017 (AMD)
has: such machines then compute the same F to the last bit. numba's kernels need no pin (no
``fastmath``: LLVM keeps IEEE's order of operations on any target), nor do MuJoCo's and the QP
solvers' (compiled once for x86-64). It runs when `bench` is imported, before NumPy: a process
that imported NumPy first keeps its own kernels (`state` says so, and a warning does). A value
already in the environment is kept (``OPENBLAS_CORETYPE=SkylakeX`` reproduces results computed
on such a CPU unpinned); ``BENCH_KERNELS=native`` leaves both unset.
"""

from __future__ import annotations

import os
import platform
import sys
import warnings

# The AVX2 level: OpenBLAS's Haswell kernels, NumPy's loops up to X86_V3 (the AVX-512 groups
# that NumPy 2.4 dispatches to, turned off; naming one the CPU lacks is harmless).
PINS = {"OPENBLAS_CORETYPE": "Haswell", "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR"}
OPT_OUT = "BENCH_KERNELS"

_state: dict[str, object] = {}
_kernels: dict[str, str | None] = {}


def _cpu() -> tuple[str, set[str]]:
    """The CPU's model name and feature flags (Linux's /proc/cpuinfo; empty elsewhere)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            text = f.read()
    except OSError:
        return platform.processor() or "unknown", set()
    model, flags = "unknown", set[str]()
    for line in text.splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "model name" and model == "unknown":
            model = value.strip()
        elif key.strip() == "flags" and not flags:
            flags = set(value.split())
    return model, flags


def pin() -> dict[str, object]:
    """Pin the kernels (see the module doc) unless NumPy is loaded, the CPU lacks AVX2 and FMA
    (x86-64 Linux only), or ``BENCH_KERNELS=native``; returns `state`."""
    model, flags = _cpu()
    if os.environ.get(OPT_OUT) == "native":
        why = f"{OPT_OUT}=native"
    elif "numpy" in sys.modules:  # pinned only if the environment held the pins when it loaded
        why = "" if all(os.environ.get(k) == v for k, v in PINS.items()) else "numpy was imported before bench"
        if why:
            warnings.warn("bench: numpy was imported before bench, so its CPU kernels are this machine's own: "
                          "F may differ in its last bits from other machines' (docs/reproducibility.md)",
                          stacklevel=3)
    elif platform.machine() not in ("x86_64", "AMD64") or not {"avx2", "fma"} <= flags:
        why = f"no AVX2 on this CPU ({platform.machine()})"
    else:
        why = ""
        for key, value in PINS.items():
            os.environ.setdefault(key, value)
    _kernels.update({k: os.environ.get(k) for k in PINS})
    _state.update(cpu=model, pinned=not why, why=why or None, kernels=dict(_kernels))
    return state()


def kernels() -> dict[str, str | None]:
    """The two variables as NumPy saw them (None where unset)."""
    return dict(_kernels) if _kernels else {k: os.environ.get(k) for k in PINS}


def state() -> dict[str, object]:
    """What `pin` did: ``cpu`` (model name), ``pinned``, ``why`` not, and ``kernels`` (the two
    variables as NumPy saw them: None where unset)."""
    return dict(_state)
