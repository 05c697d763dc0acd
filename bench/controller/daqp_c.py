"""DAQP's C entry point, `daqp_quadprog`, callable from compiled code (numba).

Why: a cascade level that needs a QP used to leave the compiled levels (`run_levels`) for
Python, call `daqp.solve` (its Cython wrapper parses ~25 keyword arguments, wraps six arrays as
memoryviews, builds a result dict) and enter the compiled levels again: more time around the QP
than a small QP takes inside DAQP (docs/performance.md). `daqp.solve` itself is a thin layer
over the C function ``daqp_quadprog(DAQPResult*, DAQPProblem*, DAQPSettings*)``, which the
extension module exports; here the same call is made from numba, with the same problem, the
same settings and the same result buffers, hence the same iterates and the same x, bit for bit
(tested against `daqp.solve` on a roll-out's QPs).

The structs below mirror daqp 0.11.0's C headers (csrc/include/types.h: `DAQPProblem`,
`DAQPSettings`; csrc/include/api.h: `DAQPResult`) field by field, with C alignment. A layout is
only valid for the version it was read from: with any other installed daqp, `entry()` returns
None and callers keep the Python path (`daqp.solve`).

numba's cache of the compiled callers (`run_levels`, `control_step`) follows edits here
(`bench.numba_cache`, run as `bench.controller` is imported).
"""

from __future__ import annotations

import ctypes
import inspect
from importlib.metadata import version
from typing import Any, NamedTuple

import daqp
import numpy as np
from llvmlite import binding as llvm
from numba import config, njit, types

LAYOUT_VERSIONS = frozenset({"0.11.0"})  # daqp releases whose headers these structs were read from

PROBLEM = np.dtype([("n", np.int32), ("m", np.int32), ("ms", np.int32), ("H", np.uintp), ("f", np.uintp),
                    ("A", np.uintp), ("bupper", np.uintp), ("blower", np.uintp), ("sense", np.uintp),
                    ("break_points", np.uintp), ("nh", np.int32), ("problem_type", np.int32)], align=True)
# The settings in the order of the struct (and of daqp.solve's keyword arguments of the same names).
SETTING_FIELDS = (("primal_tol", np.float64), ("dual_tol", np.float64), ("zero_tol", np.float64),
                  ("pivot_tol", np.float64), ("progress_tol", np.float64), ("cycle_tol", np.int32),
                  ("iter_limit", np.int32), ("fval_bound", np.float64), ("eps_prox", np.float64),
                  ("eta_prox", np.float64), ("rho_soft", np.float64), ("rel_subopt", np.float64),
                  ("abs_subopt", np.float64), ("sing_tol", np.float64), ("refactor_tol", np.float64),
                  ("time_limit", np.float64), ("w_soft", np.float64), ("eq_reduction", np.int32),
                  ("presolve", np.int32))
SETTINGS = np.dtype(list(SETTING_FIELDS), align=True)
RESULT = np.dtype([("x", np.uintp), ("lam", np.uintp), ("fval", np.float64), ("soft_slack", np.float64),
                   ("exitflag", np.int32), ("iter", np.int32), ("nodes", np.int32), ("solve_time", np.float64),
                   ("setup_time", np.float64)], align=True)


def _quadprog() -> Any:
    """``daqp_quadprog`` of the daqp extension, as an external symbol of numba's JIT linker:
    resolved by name when compiled code is loaded, so the functions calling it can be cached
    (a ctypes function pointer would be a process's address, which numba refuses to cache).
    Its three struct pointers are passed as integers (x86-64 and AArch64 pass both alike)."""
    if config.DISABLE_JIT:  # type: ignore[attr-defined]
        # plain Python (NUMBA_DISABLE_JIT=1): the same C function, through ctypes
        function = ctypes.CDLL(daqp.__file__).daqp_quadprog
        function.argtypes, function.restype = (ctypes.c_size_t,) * 3, None
        return function
    llvm.load_library_permanently(daqp.__file__)
    return types.ExternalFunction("daqp_quadprog", types.void(types.uintp, types.uintp, types.uintp))


class Entry(NamedTuple):
    """What a compiled caller hands `solve_ranged`: the struct buffers (one record each, reused
    call after call: DAQP keeps no pointer to them past the call) and the settings filled in."""

    problem: np.ndarray
    settings: np.ndarray
    result: np.ndarray


_QUADPROG = _quadprog() if version("daqp") in LAYOUT_VERSIONS else None


def entry(options: dict[str, Any]) -> Entry | None:
    """Buffers for `solve_ranged` with DAQP's settings as `daqp.solve(**options)` would set them
    (its own defaults, then `options`), or None when the installed daqp's struct layout is not
    one this module knows (`LAYOUT_VERSIONS`) or an option is not a DAQP setting here."""
    if _QUADPROG is None:
        return None
    defaults = {name: p.default for name, p in inspect.signature(daqp.solve).parameters.items()}
    names = {name for name, _ in SETTING_FIELDS}
    if not set(options) <= names:
        return None  # e.g. primal_start: not a setting; the Python path handles it
    settings = np.zeros(1, SETTINGS)
    for name, _ in SETTING_FIELDS:
        settings[0][name] = options.get(name, defaults[name])
    return Entry(np.zeros(1, PROBLEM), settings, np.zeros(1, RESULT))


@njit(cache=True)
def solve_ranged(H, f, C, lo, hi, x, lam, sense, problem, settings, result):
    """min ½xᵀHx + fᵀx s.t. lo ≤ Cx ≤ hi by ``daqp_quadprog``, the call `daqp.solve(H, f, C, hi,
    lo, sense, ...)` makes: x (n,) and lam (m,) are written, DAQP's exitflag returned (> 0:
    solved). All arrays C-contiguous float64 (sense int32 zeros: every row an inequality)."""
    some = hi.size > 0
    p = problem[0]  # a view: written in place (by numba, and as NumPy's structured scalar)
    p["n"], p["m"], p["ms"] = f.size, hi.size, 0
    p["H"], p["f"] = H.ctypes.data, f.ctypes.data
    p["A"] = C.ctypes.data if C.shape[0] > 0 else 0
    p["bupper"] = hi.ctypes.data if some else 0
    p["blower"] = lo.ctypes.data if some else 0
    p["sense"] = sense.ctypes.data if some else 0
    p["break_points"], p["nh"], p["problem_type"] = 0, 0, 0
    r = result[0]
    r["x"], r["lam"] = x.ctypes.data, lam.ctypes.data if some else 0
    r["fval"], r["soft_slack"], r["solve_time"], r["setup_time"] = 0.0, 0.0, 0.0, 0.0
    r["exitflag"], r["iter"], r["nodes"] = 0, 0, 0
    _QUADPROG(result.ctypes.data, problem.ctypes.data, settings.ctypes.data)
    return result[0]["exitflag"]
