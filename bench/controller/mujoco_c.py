"""MuJoCo's kinematics update, callable from compiled code (numba): the calls mink's
``Configuration.integrate_inplace`` makes.

Why: the controller's kinematic copy moves by dq every control step — mink divides dq by dt,
then calls ``mj_integratePos``, ``mj_kinematics`` and ``mj_comPos`` through the Python
bindings. The C work is a few µs; from Python the three calls and the division cost about as
much again (docs/performance.md). With this, a control step's rows, levels and update run in
one compiled call (`bench.controller.controller.control_step`).

How: ``libmujoco`` (shipped inside the `mujoco` wheel, and loaded by its bindings) exports
MuJoCo's C API; its symbols are resolved through numba's JIT linker, as
`bench.controller.daqp_c` does for DAQP, so the callers stay cacheable. The structs are
MuJoCo's own: the bindings give their addresses as ``MjModel._address`` and
``MjData._address`` (the attribute MuJoCo's maintainers point users to for C interop), and the
model and data are never copied, so the Python objects and the compiled calls see one state.
The same C functions on the same structs with the same arguments: the same result, bit for
bit (tested against mink's ``integrate_inplace`` along a roll-out).

Where anything is missing (no ``libmujoco`` file, no ``_address``, or a model with equality
constraints, for which mink also calls ``mj_makeConstraint``), `available` is False and the
controller keeps the Python calls.

numba's cache of the compiled callers (`run_levels`, `control_step`) follows edits here
(`bench.numba_cache`, run as `bench.controller` is imported).
"""

from __future__ import annotations

import ctypes
from pathlib import Path
from typing import Any

import mujoco
from llvmlite import binding as llvm
from numba import config, njit, types


def _library() -> Path | None:
    """The ``libmujoco`` shared library inside the installed `mujoco` package, if there is one."""
    found = sorted(Path(mujoco.__file__).parent.glob("libmujoco.so*"))
    return found[0] if found else None


def _functions() -> tuple[Any, Any, Any] | None:
    """``mj_integratePos``, ``mj_kinematics``, ``mj_comPos`` as external symbols of numba's JIT
    linker (pointers passed as integers, as x86-64 and AArch64 pass both alike), or through
    ctypes under ``NUMBA_DISABLE_JIT=1``; None without the library."""
    library = _library()
    if library is None:
        return None
    if config.DISABLE_JIT:  # type: ignore[attr-defined]
        lib = ctypes.CDLL(str(library))
        integrate_pos, kinematics, com_pos = lib.mj_integratePos, lib.mj_kinematics, lib.mj_comPos
        integrate_pos.argtypes = (ctypes.c_size_t, ctypes.c_size_t, ctypes.c_size_t, ctypes.c_double)
        kinematics.argtypes = com_pos.argtypes = (ctypes.c_size_t, ctypes.c_size_t)
        for function in (integrate_pos, kinematics, com_pos):
            function.restype = None
        return integrate_pos, kinematics, com_pos
    llvm.load_library_permanently(str(library))
    pair = types.void(types.uintp, types.uintp)
    return (types.ExternalFunction("mj_integratePos", types.void(types.uintp, types.uintp, types.uintp,
                                                                 types.float64)),
            types.ExternalFunction("mj_kinematics", pair), types.ExternalFunction("mj_comPos", pair))


_FUNCTIONS = _functions()
if _FUNCTIONS is not None:
    _INTEGRATE_POS, _KINEMATICS, _COM_POS = _FUNCTIONS


def available(model: mujoco.MjModel, data: mujoco.MjData) -> bool:
    """Whether `integrate` can make mink's calls on this model and data: the library is there,
    the bindings give the structs' addresses, and the model has no equality constraints
    (``neq > 0``: mink's update also calls ``mj_makeConstraint``)."""
    return _FUNCTIONS is not None and model.neq == 0 and hasattr(model, "_address") and hasattr(data, "_address")


@njit(cache=True)
def integrate(model, data, qpos, dq, dt, velocity):
    """mink's ``Configuration.integrate_inplace(dq / dt, dt)`` on the structs at addresses
    `model` and `data` (``MjModel._address``, ``MjData._address``, read by the caller at each
    call: never stale): velocity = dq / dt (m/s and rad/s; written into ``velocity``, shape
    (nv,)), ``qpos`` (the data's own array) moved by ``mj_integratePos``, then ``mj_kinematics``
    and ``mj_comPos`` (the frames, centres of mass and motion dofs the rows read)."""
    for i in range(dq.size):
        velocity[i] = dq[i] / dt
    _INTEGRATE_POS(model, qpos.ctypes.data, velocity.ctypes.data, dt)
    _KINEMATICS(model, data)
    _COM_POS(model, data)
