"""MuJoCo's C functions for compiled (numba) code: the few the controller's task rows need.

Why: numba cannot call MuJoCo's Python bindings, and calling them from Python costs ~1 µs of
interpreter and argument conversion per call, several times the work of a Jacobian of iCub's
38 dofs; at ~10 calls per 10 ms control step, the task rows cost 5x their arithmetic. The
bindings are a thin layer over the C library shipped in the `mujoco` wheel (libmujoco), so
compiled code calls the same C functions, with the same results bit for bit. MjModel and
MjData give their C pointers (`_address`); arrays are passed as addresses (`a.ctypes.data`).

The functions are numba external functions, linked by name against the library already
loaded by `mujoco` (`load_library_permanently` makes its symbols visible to numba's JIT):
unlike ctypes objects, they let the compiled code be cached on disk. `available` is False if
the library cannot be found; the controller then keeps its Python path.
"""

from __future__ import annotations

from pathlib import Path

import llvmlite.binding as llvm
import mujoco
import numba
from numba import njit, types


def _load() -> bool:
    folder = Path(mujoco.__file__).parent
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco*.dll"):
        for path in sorted(folder.glob(pattern)):
            try:
                llvm.load_library_permanently(str(path))
                return True
            except RuntimeError:
                continue
    return False


# MuJoCo's C library is linked, and numba's JIT is on (without it nothing here runs).
available = not numba.config.DISABLE_JIT and _load()

_addr, _int, _void = types.int64, types.intc, types.void
# mj_jacSite(m, d, jacp (3, nv) or NULL, jacr (3, nv) or NULL, site id)
mj_jacSite = types.ExternalFunction("mj_jacSite", _void(_addr, _addr, _addr, _addr, _int))
# mj_jacSubtreeCom(m, d, jacp (3, nv), body id)
mj_jacSubtreeCom = types.ExternalFunction("mj_jacSubtreeCom", _void(_addr, _addr, _addr, _int))
# mju_mat2Quat(quat (4), mat (9)); mju_mulQuat(res (4), a (4), b (4)); mju_quat2Vel(res (3), quat (4), dt)
mju_mat2Quat = types.ExternalFunction("mju_mat2Quat", _void(_addr, _addr))
mju_mulQuat = types.ExternalFunction("mju_mulQuat", _void(_addr, _addr, _addr))
mju_quat2Vel = types.ExternalFunction("mju_quat2Vel", _void(_addr, _addr, types.float64))
# mj_integratePos(m, qpos, qvel, dt); mj_kinematics(m, d); mj_comPos(m, d)
mj_integratePos = types.ExternalFunction("mj_integratePos", _void(_addr, _addr, _addr, types.float64))
mj_kinematics = types.ExternalFunction("mj_kinematics", _void(_addr, _addr))
mj_comPos = types.ExternalFunction("mj_comPos", _void(_addr, _addr))


@njit(cache=True)
def integrate_and_update(m, d, qpos, velocity, dt):
    """`mink.Configuration.integrate_inplace` in one compiled call, for a model without
    equality constraints: qpos ← qpos ⊕ velocity · dt (velocity in the tangent space, dt in
    s), then the kinematics and the subtree centres of mass (all the Jacobians need)."""
    mj_integratePos(m, qpos.ctypes.data, velocity.ctypes.data, dt)
    mj_kinematics(m, d)
    mj_comPos(m, d)
