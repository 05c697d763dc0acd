"""The stack's task rows in one compiled call per control step (see `bench.controller.tasks`).

Each built-in task (`FrameTask`, `PositionTask`, `ComTask`, `PostureTask`) declares a `kind`
and shares its targets with a `TaskTable`; `task_rows` then fills every task's Jacobian and
error rows exactly as the tasks' own `fill` methods do (the same MuJoCo C functions, through
`bench.controller.mujoco_c`, and the same subtractions), and selects and weights them into
the levels' (A, b) (`gather_rows`). Why: in Python each `fill` costs 1–3.5 µs, mostly call
overhead, for ~10 tasks per 10 ms step; compiled, the whole stack's rows cost ~6 µs (~35 µs
before). A stack with any other task (a user's `RowTask`) keeps the Python path.

Units and frames as in `bench.controller.tasks`: metres and radians, world frame.
"""

from __future__ import annotations

from typing import Sequence

import mujoco
import numpy as np
from numba import njit

from bench.controller import mujoco_c

FRAME, POSITION, COM, POSTURE = 0, 1, 2, 3  # RowTask.kind of the built-in tasks


class TaskTable:
    """What `task_rows` needs of a stack, built once at bind: per task its kind, site, first
    source row and which parts it holds, and the targets, which the tasks write in place
    (`RowTask.share_targets`). ``source_rows[i]`` is task i's first row in the source buffers
    (the controller's layout)."""

    def __init__(self, tasks: Sequence, source_rows: Sequence[int], model: mujoco.MjModel, data: mujoco.MjData,
                 src_jac: np.ndarray):
        n = len(tasks)
        self.kinds = np.array([t.kind for t in tasks], dtype=np.int64)
        self.rows = np.asarray(source_rows, dtype=np.int64)
        self.sites = np.zeros(n, dtype=np.int64)
        self.has_position = np.zeros(n, dtype=np.int64)
        self.has_orientation = np.zeros(n, dtype=np.int64)
        self.position_targets = np.zeros((n, 3))  # m, world frame
        self.inverse_orientations = np.zeros((n, 4))  # the targets' conjugate quaternions
        joints = [t.joint_qpos for t in tasks if t.kind == POSTURE]
        self.joint_qpos = np.concatenate(joints).astype(np.int64) if joints else np.zeros(0, dtype=np.int64)
        self.joint_targets = np.zeros(self.joint_qpos.size)  # rad
        self.joint_start = np.zeros(n, dtype=np.int64)
        self.joint_count = np.zeros(n, dtype=np.int64)
        start = 0
        for i, task in enumerate(tasks):
            self.sites[i], self.has_position[i], self.has_orientation[i] = task.compiled_spec()
            k = task.joint_qpos.size if task.kind == POSTURE else 0
            if k:  # the posture's Jacobian rows are constant: written once here
                src_jac[source_rows[i]:source_rows[i] + k] = task.selection
            self.joint_start[i], self.joint_count[i] = start, k
            task.share_targets(self.position_targets[i], self.inverse_orientations[i],
                               self.joint_targets[start:start + k])
            start += k
        self.addresses = (model._address, data._address)
        # Views of the kinematic data (live: MjData's buffers never move).
        self.site_xpos, self.site_xmat, self.subtree_com, self.qpos = (
            data.site_xpos, data.site_xmat, data.subtree_com, data.qpos)
        self.quat = np.zeros(4)
        self.quat_err = np.zeros(4)

    def arguments(self) -> tuple:
        """`task_rows`' arguments before the buffers, in its order."""
        return (*self.addresses, self.kinds, self.sites, self.rows, self.has_position, self.has_orientation,
                self.site_xpos, self.site_xmat, self.subtree_com, self.qpos, self.position_targets,
                self.inverse_orientations, self.joint_qpos, self.joint_targets, self.joint_start, self.joint_count,
                self.quat, self.quat_err)


def supported(tasks: Sequence) -> bool:
    """Whether `task_rows` can fill this stack: every task built in, and MuJoCo's C library
    usable (found, and numba's JIT on: ``NUMBA_DISABLE_JIT=1`` means the Python path)."""
    return mujoco_c.available and all(getattr(t, "kind", None) is not None for t in tasks)


_jac_site, _jac_com = mujoco_c.mj_jacSite, mujoco_c.mj_jacSubtreeCom
_mat2quat, _mul_quat, _quat2vel = mujoco_c.mju_mat2Quat, mujoco_c.mju_mulQuat, mujoco_c.mju_quat2Vel


@njit(cache=True)
def task_rows(m, d, kinds, sites, rows, has_position, has_orientation, site_xpos, site_xmat, subtree_com,
              qpos, position_targets, inverse_orientations, joint_qpos, joint_targets, joint_start,
              joint_count, quat, quat_err, src_jac, src_err, gather, scale, rhs, A, b):
    """Every task's source rows (as its `fill`), then the levels' rows (`gather_rows`).
    m, d: the kinematic model's and data's addresses; the rest as `TaskTable.arguments`
    and `bench.controller.controller.HQPController` lay them out."""
    nv = src_jac.shape[1]
    jac, err = src_jac.ctypes.data, src_err.ctypes.data
    for t in range(kinds.size):
        r, kind, s = rows[t], kinds[t], sites[t]
        if kind == FRAME:  # position rows (if held), then orientation rows (if held)
            r_ori = r + 3 * has_position[t]
            _jac_site(m, d, jac + 8 * nv * r if has_position[t] else 0,
                      jac + 8 * nv * r_ori if has_orientation[t] else 0, s)
            if has_position[t]:
                for i in range(3):
                    src_err[r + i] = site_xpos[s, i] - position_targets[t, i]
            if has_orientation[t]:  # the world rotation vector of R R*^T
                _mat2quat(quat.ctypes.data, site_xmat.ctypes.data + 72 * s)
                _mul_quat(quat_err.ctypes.data, quat.ctypes.data, inverse_orientations.ctypes.data + 32 * t)
                _quat2vel(err + 8 * r_ori, quat_err.ctypes.data, 1.0)
        elif kind == POSITION:
            _jac_site(m, d, jac + 8 * nv * r, 0, s)
            for i in range(3):
                src_err[r + i] = site_xpos[s, i] - position_targets[t, i]
        elif kind == COM:  # the whole robot's: the subtree of body 1
            _jac_com(m, d, jac + 8 * nv * r, 1)
            for i in range(3):
                src_err[r + i] = subtree_com[1, i] - position_targets[t, i]
        else:  # POSTURE: constant Jacobian rows (TaskTable wrote them)
            j0 = joint_start[t]
            for i in range(joint_count[t]):
                src_err[r + i] = qpos[joint_qpos[j0 + i]] - joint_targets[j0 + i]
    gather_rows(src_jac, src_err, gather, scale, rhs, A, b)


@njit(cache=True)
def gather_rows(src_jac, src_err, rows, scale, rhs, A, b):
    """A[i] = scale[i] · src_jac[rows[i]] and b[i] = rhs[i] · src_err[rows[i]] for every row i.
    Compiled: in NumPy, selecting and weighting each task's rows cost ~4 µs per task and
    control step, in small calls."""
    for i in range(rows.size):
        r = rows[i]
        for j in range(A.shape[1]):
            A[i, j] = src_jac[r, j] * scale[i]
        b[i] = src_err[r] * rhs[i]
