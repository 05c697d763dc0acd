"""The one row evaluator: every built-in task's Jacobian and error rows, and the stack's levels.

A built-in task (`bench.controller.tasks`) only declares what it is — a kind (a frame's pose,
a point's position, the centre of mass, joint angles), the site it is about, which of its rows
it holds, its targets. `TaskTable` gathers those declarations once per stack; `task_rows` then
fills every task's source rows in one compiled call per control step, and `gather_rows` selects
and weights them into the levels' (A, b). The same source is the plain-Python reference: with
``NUMBA_DISABLE_JIT=1`` it runs as Python, unchanged (the tests compare the two bit for bit,
and both against MuJoCo's own functions).

Why the Jacobians are written here: numba cannot call MuJoCo's Python bindings, and MuJoCo's C
functions need pointers to its structs, which the bindings do not expose publicly. So the few
MuJoCo functions the rows need are ported to numba over MjData's public arrays, operation for
operation (`jac_point` is MuJoCo's ``mj_jac``, `jac_subtree_com` its ``mj_jacSubtreeCom``,
`frame_error` its ``mju_mat2Quat``/``mju_mulQuat``/``mju_quat2Vel``, from
``src/engine/engine_core_util.c`` and ``engine_util_spatial.c``): IEEE arithmetic in the same
order as the `mujoco` wheel computes them (its 4-term sums go in pairs: checked against
MuJoCo's own functions on random and on the robot's frames), so the results are MuJoCo's bit
for bit (tested along a roll-out; a MuJoCo release that reorders them fails that test). Why compiled at all:
in Python a task's rows cost mostly call overhead, more than their arithmetic, for ~10 tasks every
10 ms control step (docs/performance.md).

Units and frames: metres and radians, world frame (X forward, Y left, Z up); errors are
"current − target", an orientation error the world rotation vector of R R*ᵀ.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np
from numba import njit

FRAME, POSITION, COM, POSTURE, PYTHON = 0, 1, 2, 3, 4  # RowTask.kind: what a task's rows are
_MINVAL = 1e-15  # MuJoCo's mjMINVAL, its smallest denominator

# `task_rows`' arguments in two parts, each counted (mypy checks a call's number of arguments
# through numba's signature): the table's 11 (`TaskTable.arguments`), the kinematics' 15.
TableArguments = tuple[
    np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
    np.ndarray, np.ndarray,
]
KinematicArrays = tuple[
    np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
    np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
]


class Kinematics:
    """The public arrays of a kinematic model and its data that the rows read (views: MjData's
    buffers never move, so they stay live as the data changes)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.arrays: KinematicArrays = (
            model.body_weldid, model.body_dofnum, model.body_dofadr, model.body_rootid, model.body_parentid,
            model.body_mass, model.body_subtreemass, model.dof_parentid, model.site_bodyid,
            data.cdof, data.subtree_com, data.xipos, data.site_xpos, data.site_xmat, data.qpos,
        )


class TaskTable:
    """A stack's task declarations as the evaluator reads them, built once at bind.

    Per task: its kind, site, first source row, which parts it holds (a frame's position and
    orientation), its joints (a posture), and its targets, which the tasks write in place from
    then on (`RowTask.share_targets`). ``source_rows[i]`` is task i's first row in the source
    buffers (n_source, nv) and (n_source,)."""

    def __init__(self, tasks: Sequence, source_rows: Sequence[int], src_jac: np.ndarray) -> None:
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
            self.sites[i] = getattr(task, "site_id", 0)
            self.has_position[i], self.has_orientation[i] = task.holds
            k = task.joint_qpos.size if task.kind == POSTURE else 0
            if k:  # a posture's Jacobian rows are constant: written once here
                src_jac[source_rows[i]:source_rows[i] + k] = task.selection
            self.joint_start[i], self.joint_count[i] = start, k
            task.share_targets(self.position_targets[i], self.inverse_orientations[i],
                               self.joint_targets[start:start + k])
            start += k

    @staticmethod
    def alone(task, src_jac: np.ndarray) -> TableArguments:
        """`task_rows`' table arguments for one task on its own, reading its live targets
        (nothing is shared: the task's targets stay where its stack keeps them)."""
        position, orientation, joints = task.targets()
        posture = task.kind == POSTURE
        if posture:
            src_jac[:] = task.selection
        qpos = task.joint_qpos.astype(np.int64) if posture else np.zeros(0, dtype=np.int64)
        return (np.array([task.kind], dtype=np.int64), np.array([task.site_id], dtype=np.int64),
                np.zeros(1, dtype=np.int64), np.array([task.holds[0]], dtype=np.int64),
                np.array([task.holds[1]], dtype=np.int64), position[None], orientation[None], qpos, joints,
                np.zeros(1, dtype=np.int64), np.array([qpos.size], dtype=np.int64))

    def arguments(self) -> TableArguments:
        """`task_rows`' table arguments, in its order."""
        return (self.kinds, self.sites, self.rows, self.has_position, self.has_orientation, self.position_targets,
                self.inverse_orientations, self.joint_qpos, self.joint_targets, self.joint_start, self.joint_count)


@njit(cache=True)
def task_rows(kinds, sites, rows, has_position, has_orientation, position_targets, inverse_orientations,
              joint_qpos, joint_targets, joint_start, joint_count,
              body_weldid, body_dofnum, body_dofadr, body_rootid, body_parentid, body_mass, body_subtreemass,
              dof_parentid, site_bodyid, cdof, subtree_com, xipos, site_xpos, site_xmat, qpos,
              src_jac, src_err):
    """Every built-in task's source rows: Jacobian rows into ``src_jac`` (n_source, nv), errors
    into ``src_err``. The table arguments as `TaskTable.arguments`, then `Kinematics.arrays`.
    Tasks of kind PYTHON are left to their own `fill` (see `bench.controller.tasks.PythonTask`)."""
    for t in range(kinds.size):
        r, kind, s = rows[t], kinds[t], sites[t]
        if kind == FRAME:  # position rows (if held), then orientation rows (if held)
            r_ori = r + 3 * has_position[t]
            body = site_bodyid[s]
            jac_point(src_jac[r:r + 3], src_jac[r_ori:r_ori + 3], has_position[t] == 1, has_orientation[t] == 1,
                      site_xpos[s], body, body_weldid, body_dofnum, body_dofadr, body_rootid, dof_parentid, cdof,
                      subtree_com)
            if has_position[t]:
                for i in range(3):
                    src_err[r + i] = site_xpos[s, i] - position_targets[t, i]
            if has_orientation[t]:
                frame_error(site_xmat[s], inverse_orientations[t], src_err[r_ori:r_ori + 3])
        elif kind == POSITION:
            jac_point(src_jac[r:r + 3], src_jac[r:r + 3], True, False, site_xpos[s], site_bodyid[s], body_weldid,
                      body_dofnum, body_dofadr, body_rootid, dof_parentid, cdof, subtree_com)
            for i in range(3):
                src_err[r + i] = site_xpos[s, i] - position_targets[t, i]
        elif kind == COM:  # the whole robot's: the subtree of body 1
            jac_subtree_com(src_jac[r:r + 3], 1, body_weldid, body_dofnum, body_dofadr, body_rootid, body_parentid,
                            body_mass, body_subtreemass, dof_parentid, cdof, subtree_com, xipos)
            for i in range(3):
                src_err[r + i] = subtree_com[1, i] - position_targets[t, i]
        elif kind == POSTURE:  # constant Jacobian rows (TaskTable wrote them)
            j0 = joint_start[t]
            for i in range(joint_count[t]):
                src_err[r + i] = qpos[joint_qpos[j0 + i]] - joint_targets[j0 + i]


@njit(cache=True)
def gather_rows(src_jac, src_err, rows, scale, rhs, held, A, b):
    """A[i] = scale[i] · src_jac[rows[i]] and b[i] = rhs[i] · src_err[rows[i]] for every row i:
    each level's rows selected from its tasks' source rows and weighted (cost, −gain · cost);
    the columns `held` (joints the controller never moves) zero."""
    for i in range(rows.size):
        r = rows[i]
        for j in range(A.shape[1]):
            A[i, j] = src_jac[r, j] * scale[i]
        for j in held:
            A[i, j] = 0.0
        b[i] = src_err[r] * rhs[i]


# -- MuJoCo's functions, ported (see the module docstring) ------------------------------------


@njit(cache=True)
def jac_point(jacp, jacr, want_p, want_r, point, body, body_weldid, body_dofnum, body_dofadr, body_rootid,
              dof_parentid, cdof, subtree_com):
    """MuJoCo's ``mj_jac``: the (3, nv) translation Jacobian ``jacp`` of a world point fixed to
    `body` and the rotation Jacobian ``jacr`` (each written only if wanted)."""
    nv = cdof.shape[0]
    if want_p:
        for j in range(3):
            for i in range(nv):
                jacp[j, i] = 0.0
    if want_r:
        for j in range(3):
            for i in range(nv):
                jacr[j, i] = 0.0
    root = body_rootid[body]
    o0, o1, o2 = point[0] - subtree_com[root, 0], point[1] - subtree_com[root, 1], point[2] - subtree_com[root, 2]
    body = body_weldid[body]  # skip fixed bodies
    if body_dofnum[body] == 0:
        return
    i = body_dofadr[body] + body_dofnum[body] - 1  # the last dof that moves the body
    while i >= 0:  # back along the dof ancestor chain
        c = cdof[i]
        if want_r:
            jacr[0, i] = c[0]
            jacr[1, i] = c[1]
            jacr[2, i] = c[2]
        if want_p:  # the translation, corrected for the rotation: lin + ang × offset
            jacp[0, i] = c[3] + (c[1] * o2 - c[2] * o1)
            jacp[1, i] = c[4] + (c[2] * o0 - c[0] * o2)
            jacp[2, i] = c[5] + (c[0] * o1 - c[1] * o0)
        i = dof_parentid[i]


@njit(cache=True)
def jac_subtree_com(jacp, body, body_weldid, body_dofnum, body_dofadr, body_rootid, body_parentid, body_mass,
                    body_subtreemass, dof_parentid, cdof, subtree_com, xipos):
    """MuJoCo's ``mj_jacSubtreeCom``: the (3, nv) Jacobian of `body`'s subtree centre of mass,
    the mass-weighted sum of its bodies' centre-of-mass Jacobians over the subtree's mass.
    MuJoCo adds each body's whole (3, nv) Jacobian; only the columns of the body's dof chain are
    nonzero, and adding 0 changes nothing, so only those are added here: the same numbers."""
    nv = cdof.shape[0]
    for j in range(3):
        for i in range(nv):
            jacp[j, i] = 0.0
    for b in range(body, body_parentid.size):
        if b > body and body_parentid[b] < body:  # the end of the subtree
            break
        m = body_mass[b]
        root = body_rootid[b]
        o0, o1, o2 = (xipos[b, 0] - subtree_com[root, 0], xipos[b, 1] - subtree_com[root, 1],
                      xipos[b, 2] - subtree_com[root, 2])
        welded = body_weldid[b]
        if body_dofnum[welded] == 0:
            continue
        i = body_dofadr[welded] + body_dofnum[welded] - 1
        while i >= 0:  # jac_point's columns of body b, weighted by its mass
            c = cdof[i]
            jacp[0, i] += (c[3] + (c[1] * o2 - c[2] * o1)) * m
            jacp[1, i] += (c[4] + (c[2] * o0 - c[0] * o2)) * m
            jacp[2, i] += (c[5] + (c[0] * o1 - c[1] * o0)) * m
            i = dof_parentid[i]
    scale = 1 / body_subtreemass[body]
    for j in range(3):
        for i in range(nv):
            jacp[j, i] = jacp[j, i] * scale


@njit(cache=True)
def frame_error(mat, inverse_target, out):
    """The world rotation vector of R R*ᵀ (rad) for a frame's rotation matrix `mat` (9,) and its
    target's conjugate quaternion: MuJoCo's ``mju_mat2Quat``, ``mju_mulQuat``, ``mju_quat2Vel``
    (dt = 1)."""
    q = np.empty(4)
    if mat[0] + mat[4] + mat[8] > 0:  # mju_mat2Quat: the largest component first
        q[0] = 0.5 * math.sqrt(1 + mat[0] + mat[4] + mat[8])
        q[1] = 0.25 * (mat[7] - mat[5]) / q[0]
        q[2] = 0.25 * (mat[2] - mat[6]) / q[0]
        q[3] = 0.25 * (mat[3] - mat[1]) / q[0]
    elif mat[0] > mat[4] and mat[0] > mat[8]:
        q[1] = 0.5 * math.sqrt(1 + mat[0] - mat[4] - mat[8])
        q[0] = 0.25 * (mat[7] - mat[5]) / q[1]
        q[2] = 0.25 * (mat[1] + mat[3]) / q[1]
        q[3] = 0.25 * (mat[2] + mat[6]) / q[1]
    elif mat[4] > mat[8]:
        q[2] = 0.5 * math.sqrt(1 - mat[0] + mat[4] - mat[8])
        q[0] = 0.25 * (mat[2] - mat[6]) / q[2]
        q[1] = 0.25 * (mat[1] + mat[3]) / q[2]
        q[3] = 0.25 * (mat[5] + mat[7]) / q[2]
    else:
        q[3] = 0.5 * math.sqrt(1 - mat[0] - mat[4] + mat[8])
        q[0] = 0.25 * (mat[3] - mat[1]) / q[3]
        q[1] = 0.25 * (mat[2] + mat[6]) / q[3]
        q[2] = 0.25 * (mat[5] + mat[7]) / q[3]
    norm = math.sqrt((q[0] * q[0] + q[1] * q[1]) + (q[2] * q[2] + q[3] * q[3]))  # mju_normalize4, summed in pairs
    if norm < _MINVAL:
        q[0], q[1], q[2], q[3] = 1.0, 0.0, 0.0, 0.0
    elif abs(norm - 1) > _MINVAL:
        inv = 1 / norm
        for i in range(4):
            q[i] *= inv
    a, b = q, inverse_target  # mju_mulQuat(a, b), its products summed in pairs as MuJoCo's build does
    e0 = (a[0] * b[0] - a[1] * b[1]) - (a[2] * b[2] + a[3] * b[3])
    e1 = (a[0] * b[1] + a[1] * b[0]) + (a[2] * b[3] - a[3] * b[2])
    e2 = (a[0] * b[2] - a[1] * b[3]) + (a[2] * b[0] + a[3] * b[1])
    e3 = (a[0] * b[3] + a[1] * b[2]) + (a[3] * b[0] - a[2] * b[1])
    sin_half = math.sqrt(e1 * e1 + e2 * e2 + e3 * e3)  # mju_quat2Vel: mju_normalize3 of the axis
    if sin_half < _MINVAL:
        x, y, z = 1.0, 0.0, 0.0
    else:
        inv = 1 / sin_half
        x, y, z = e1 * inv, e2 * inv, e3 * inv
    speed = 2 * math.atan2(sin_half, e0)
    if speed > math.pi:  # beyond pi the rotation is the opposite one
        speed -= 2 * math.pi
    out[0] = x * speed
    out[1] = y * speed
    out[2] = z * speed
