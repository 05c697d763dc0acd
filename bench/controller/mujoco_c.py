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
import numpy as np
from llvmlite import binding as llvm
from numba import config, njit, types


def _library() -> Path | None:
    """The ``libmujoco`` shared library inside the installed `mujoco` package, if there is one."""
    found = sorted(Path(mujoco.__file__).parent.glob("libmujoco.so*"))
    return found[0] if found else None


def _functions() -> tuple[Any, Any, Any, Any] | None:
    """``mj_integratePos``, ``mj_kinematics``, ``mj_comPos``, ``mj_jacSite`` as external symbols
    of numba's JIT linker (pointers passed as integers, as x86-64 and AArch64 pass both alike),
    or through ctypes under ``NUMBA_DISABLE_JIT=1``; None without the library."""
    library = _library()
    if library is None:
        return None
    if config.DISABLE_JIT:  # type: ignore[attr-defined]
        lib = ctypes.CDLL(str(library))
        integrate_pos, kinematics, com_pos, jac_site = (lib.mj_integratePos, lib.mj_kinematics, lib.mj_comPos,
                                                        lib.mj_jacSite)
        integrate_pos.argtypes = (ctypes.c_size_t, ctypes.c_size_t, ctypes.c_size_t, ctypes.c_double)
        kinematics.argtypes = com_pos.argtypes = (ctypes.c_size_t, ctypes.c_size_t)
        jac_site.argtypes = (ctypes.c_size_t, ctypes.c_size_t, ctypes.c_size_t, ctypes.c_size_t, ctypes.c_int)
        for function in (integrate_pos, kinematics, com_pos, jac_site):
            function.restype = None
        return integrate_pos, kinematics, com_pos, jac_site
    llvm.load_library_permanently(str(library))
    pair = types.void(types.uintp, types.uintp)
    return (types.ExternalFunction("mj_integratePos", types.void(types.uintp, types.uintp, types.uintp,
                                                                 types.float64)),
            types.ExternalFunction("mj_kinematics", pair), types.ExternalFunction("mj_comPos", pair),
            types.ExternalFunction("mj_jacSite", types.void(types.uintp, types.uintp, types.uintp, types.uintp,
                                                            types.intc)))


_FUNCTIONS = _functions()
if _FUNCTIONS is not None:
    _INTEGRATE_POS, _KINEMATICS, _COM_POS, _JAC_SITE = _FUNCTIONS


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


@njit(cache=True)
def hold_contacts(model, data, qpos, sites, site_xpos, site_xmat, pos0, rot0, jac, err, delta, tol, max_iter):
    """Put the contact sites back on their poses: Gauss-Newton steps on the configuration until
    every site's position (m) and rotation (rad) error is at most `tol`, at most `max_iter`
    steps; returns the steps taken.

    Why: the controller integrates a velocity whose contact rows are zero, J dq = 0, but the
    contact's pose is nonlinear in q, so each control step leaves a second-order error,
    ~ |dq|² times the legs' curvature (about 1e-5 m at the velocity limit), which the next
    step's contact rows only trade for their own. A held contact is an equality on the
    configuration, f(q) = f(q0): this projects onto it. Each step is the minimum-norm
    correction δ = −Jᵀ (J Jᵀ)⁻¹ e over the sites' stacked 6-row Jacobians (``mj_jacSite``,
    world frame), so it moves only the dofs the contacts depend on (floating base and legs),
    and converges quadratically: one step leaves ~1e-10 m.

    Args: `model`, `data`, `qpos` as for `integrate`, its kinematics up to date; `sites` (c,)
    site ids; ``site_xpos`` (nsite, 3) and ``site_xmat`` (nsite, 9) the data's own arrays;
    `pos0` (c, 3) and `rot0` (c, 3, 3) the poses to hold (world frame); `jac` (6c, nv), `err`
    (6c,) and `delta` (nv,) work arrays.
    """
    for step in range(max_iter + 1):
        worst = 0.0
        for c in range(sites.size):
            s = sites[c]
            for a in range(3):
                err[6 * c + a] = site_xpos[s, a] - pos0[c, a]
            # rotation error as the vee of the skew part of R R0ᵀ (sin θ times the axis, world frame)
            m = site_xmat[s].reshape(3, 3) @ rot0[c].T
            err[6 * c + 3] = 0.5 * (m[2, 1] - m[1, 2])
            err[6 * c + 4] = 0.5 * (m[0, 2] - m[2, 0])
            err[6 * c + 5] = 0.5 * (m[1, 0] - m[0, 1])
            for a in range(6):
                worst = max(worst, abs(err[6 * c + a]))
        if worst <= tol or step == max_iter:
            return step
        for c in range(sites.size):
            _JAC_SITE(model, data, jac[6 * c:6 * c + 3].ctypes.data, jac[6 * c + 3:6 * c + 6].ctypes.data, sites[c])
        y = np.linalg.solve(jac @ jac.T, err)
        delta[:] = -(jac.T @ y)
        _INTEGRATE_POS(model, qpos.ctypes.data, delta.ctypes.data, 1.0)
        _KINEMATICS(model, data)
        _COM_POS(model, data)
    return max_iter
