"""The tasks of a stack: what each one is, declared; the rows come from one evaluator.

A built-in task declares its kind (a frame's pose, a point's position, the centre of mass,
joint angles), the site it is about, which of its rows it holds and its targets; the compiled
evaluator `bench.controller.rows.task_rows` fills the rows of every such task of a stack in one
call. A task follows one life cycle: `bind(model, sites)` resolves names, `reset(configuration)`
holds whatever it does not track at its initial value, `track(references, k)` sets the target
from the reference trajectories at control step k. mink's residual convention applies: a task
contributes rows `cost * J dq = -gain * cost * e`, dq the configuration displacement over one
control period (dq / dt is the velocity sent to the robot).

Every task is also a `mink.Task` (its `compute_jacobian`/`compute_error` run the same
evaluator on that task alone), so mink's `build_ik` can weigh them all in one QP (the
`weighted` backend).

Why not mink's own FrameTask, ComTask and PostureTask: the paper's tasks are components in the
world frame (waist Z, CoM X, hand X and Z) with the others held, while mink's FrameTask weighs
errors per axis of the moving frame (a body twist) and its ComTask tracks all three CoM axes;
and the strict cascade evaluates every task at every 10 ms step of ~10^5 roll-outs, where
mink's general SE(3) machinery costs far more per task than these rows (docs/performance.md).

A task of your own: subclass `PythonTask` and write its `fill` (the adapter: the controller
runs it beside the compiled rows of the built-in tasks). A task that is a new combination of
the built-in kinds (e.g. a frame's orientation alone) needs no `fill` at all: declare it.

Orientation errors are the rotation vector of R R*^T in the world frame, with the world angular
Jacobian: exact to first order in the error, which for the held frames here (feet, root) stays
below 1e-6 rad, where mink's exact right-Jacobian correction differs by less than that.

Units: metres and radians, world frame (X forward, Y left, Z up).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import mink
import mujoco
import numpy as np

from bench.controller.rows import (
    COM,
    FRAME,
    POSITION,
    POSTURE,
    PYTHON,
    KinematicArrays,
    Kinematics,
    TaskTable,
    task_rows,
)
from bench.errors import BenchError

_AXES = {"x": 0, "y": 1, "z": 2}

References = Mapping[str, np.ndarray]  # name -> values at each control instant (metres)


def _axes(axes: Sequence[str], key: str) -> np.ndarray:
    bad = [a for a in axes if a not in _AXES]
    if bad or not axes:
        raise BenchError(f"{key}: expected a subset of x, y, z, got {list(axes)}")
    return np.array([_AXES[a] for a in axes])


class RowTask(mink.Task):
    """A task as the stack sees it: `n_source` source rows (Jacobian (n_source, nv) and error
    (n_source,), world frame, metres and radians), of which those in `row_map` are its task
    rows: task row r is ``cost[r] * jac[row_map[r]]`` with right-hand side
    ``-gain * cost[r] * err[row_map[r]]`` (mink's residual convention).

    Subclasses declare `kind` (`bench.controller.rows`), and in `bind` call `_declare`;
    `holds` says which parts of a frame are held (position, orientation) and `site_id` which
    site a task is about. Targets live where the evaluator reads them (`share_targets`).
    """

    kind: int = PYTHON
    holds: tuple[int, int] = (0, 0)
    site_id: int = 0
    frame: str  # the site role of a task about a frame (`_bind_site`); set by such subclasses

    if TYPE_CHECKING:  # the life cycle (module docstring) every concrete task implements

        def bind(self, model: mujoco.MjModel, sites: Mapping[str, str]) -> None: ...

        def reset(self, configuration: mink.Configuration) -> None: ...

    def __init__(self, name: str, cost: np.ndarray, gain: float):
        self.name = name
        super().__init__(cost=np.asarray(cost, dtype=float), gain=gain)

    def _declare(self, model: mujoco.MjModel, n_source: int, row_map: np.ndarray) -> None:
        """The task's source rows: how many, and which of them are task rows."""
        self.row_map = np.asarray(row_map, dtype=np.int64)
        self._src_jac = np.zeros((n_source, model.nv))
        self._src_err = np.zeros(n_source)
        self._alone: tuple[mujoco.MjData, KinematicArrays] | None = None  # this task's own table, for mink's interface

    @property
    def n_source(self) -> int:
        """Rows this task fills in the source buffers (≥ its task rows)."""
        return self._src_err.size

    def _bind_site(self, model: mujoco.MjModel, sites: Mapping[str, str]) -> int:
        """The id of the site `self.frame` (a site role) names."""
        if self.frame not in sites:
            raise BenchError(f"task {self.name}.frame: unknown frame '{self.frame}' (known: {sorted(sites)})")
        return model.site(sites[self.frame]).id

    def share_targets(self, position: np.ndarray, orientation: np.ndarray, joints: np.ndarray) -> None:
        """Keep the targets in these arrays from now on (views into a `TaskTable`): a
        position (3,) in metres, the target orientation's conjugate quaternion (4,), joint
        angles (rad). Each task uses what it has; the current values move over."""

    def targets(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The live target arrays: a position (3,), m; the target orientation's conjugate
        quaternion (4,); joint angles, rad (zeros where the task has none)."""
        return np.zeros(3), np.zeros(4), np.zeros(0)

    def fill(self, configuration: mink.Configuration, jac: np.ndarray, err: np.ndarray) -> None:
        """This task's source rows at `configuration`, into `jac` and `err`: the evaluator,
        run on this task alone (a `PythonTask` writes its own)."""
        data = configuration.data
        if self._alone is None or self._alone[0] is not data:
            self._alone = (data, Kinematics(configuration.model, data).arrays)
        task_rows(*TaskTable.alone(self, jac), *self._alone[1], jac, err)

    # mink's interface (used by the weighted backend and by user code)
    def compute_error(self, configuration: mink.Configuration) -> np.ndarray:
        self.fill(configuration, self._src_jac, self._src_err)
        return self._src_err[self.row_map]

    def compute_jacobian(self, configuration: mink.Configuration) -> np.ndarray:
        self.fill(configuration, self._src_jac, self._src_err)
        return self._src_jac[self.row_map]

    def track(self, references: References, k: int) -> None:
        pass


class PythonTask(RowTask):
    """The adapter for a task of your own, whose rows no built-in kind describes.

    Implement `bind(model, sites)` (resolve names, then ``self._declare(model, n_source,
    row_map)``), `reset(configuration)` and `fill(configuration, jac, err)`: the Jacobian rows
    (n_source, nv) and the errors (n_source,) at the controller's kinematic `configuration`,
    world frame, metres and radians, written into the given buffers. The controller calls
    `fill` each control step, after the compiled evaluator has filled the built-in tasks' rows
    (theirs stay compiled), then weights and stacks every task's rows alike. MuJoCo's Python
    functions (``mujoco.mj_jacSite(configuration.model, configuration.data, ...)``) and the
    configuration's data (``site_xpos``, ``subtree_com``, ...) are what `fill` usually needs."""

    kind = PYTHON

    def fill(self, configuration: mink.Configuration, jac: np.ndarray, err: np.ndarray) -> None:
        raise NotImplementedError(f"{type(self).__name__}.fill: a PythonTask writes its own rows")


class _Tracking:
    """Mixin: world-axis components, each held at its initial value or following a reference."""

    name: str  # the task's (RowTask)

    def _setup_tracking(self, axes: Sequence[str], follow: Mapping[str, str] | None) -> None:
        self.axes = _axes(axes, f"task {self.name}.axes")
        self.follow = dict(follow or {})
        for axis in self.follow:
            if axis not in axes:
                raise BenchError(f"task {self.name}.follow: axis '{axis}' is not among the task's axes {list(axes)}")
        self._follow_idx = [(_AXES[a], r) for a, r in self.follow.items()]
        self.target = np.zeros(3)

    def share_targets(self, position: np.ndarray, orientation: np.ndarray, joints: np.ndarray) -> None:
        position[:] = self.target
        self.target = position

    def targets(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.target, np.zeros(4), np.zeros(0)

    def track(self, references: References, k: int) -> None:
        for axis, ref in self._follow_idx:
            try:
                self.target[axis] = references[ref][k]
            except KeyError:
                raise BenchError(
                    f"task {self.name}.follow: unknown reference '{ref}' (known: {sorted(references)})"
                ) from None


class PositionTask(_Tracking, RowTask):
    """World-frame position of a frame (a robot site role such as ``r_hand``) along some axes."""

    kind = POSITION

    def __init__(self, name: str, frame: str, cost: float = 1.0, axes: Sequence[str] = ("x", "y", "z"),
                 follow: Mapping[str, str] | None = None, gain: float = 1.0):
        self.name = name
        self.frame = frame
        self._setup_tracking(axes, follow)
        RowTask.__init__(self, name, np.full(len(self.axes), float(cost)), gain)

    def bind(self, model: mujoco.MjModel, sites: Mapping[str, str]) -> None:
        self.site_id = self._bind_site(model, sites)
        self._declare(model, 3, self.axes)  # x, y, z filled; the axes are the task's rows

    def reset(self, configuration: mink.Configuration) -> None:
        self.target[:] = configuration.data.site_xpos[self.site_id]


class ComTask(_Tracking, RowTask):
    """World-frame centre of mass of the whole robot along some axes."""

    kind = COM

    def __init__(self, name: str, cost: float = 1.0, axes: Sequence[str] = ("x", "y"),
                 follow: Mapping[str, str] | None = None, gain: float = 1.0):
        self.name = name
        self._setup_tracking(axes, follow)
        RowTask.__init__(self, name, np.full(len(self.axes), float(cost)), gain)

    def bind(self, model: mujoco.MjModel, sites: Mapping[str, str]) -> None:
        self._declare(model, 3, self.axes)

    def reset(self, configuration: mink.Configuration) -> None:
        self.target[:] = configuration.data.subtree_com[1]


class FrameTask(RowTask):
    """A frame's pose held at its initial value: position (3 rows, world axes) and orientation
    (3 rows, the world rotation vector of R R*^T). ``cost`` sets both; ``position_cost`` or
    ``orientation_cost`` override one (0 drops those rows: the waist holds only its
    orientation)."""

    kind = FRAME

    def __init__(self, name: str, frame: str, cost: float = 1.0, position_cost: float | None = None,
                 orientation_cost: float | None = None, gain: float = 1.0):
        self.frame = frame
        pos = cost if position_cost is None else position_cost
        ori = cost if orientation_cost is None else orientation_cost
        self.holds = (int(pos > 0), int(ori > 0))
        if not any(self.holds):
            raise BenchError(f"task {name}: position_cost and orientation_cost are both 0")
        costs = [np.full(3, float(c)) for c in (pos, ori) if c > 0]
        super().__init__(name, np.concatenate(costs), gain)

    def bind(self, model: mujoco.MjModel, sites: Mapping[str, str]) -> None:
        self.site_id = self._bind_site(model, sites)
        n = 3 * sum(self.holds)
        self._declare(model, n, np.arange(n))
        self.target_pos = np.zeros(3)
        self._target_inv = np.zeros(4)

    def reset(self, configuration: mink.Configuration) -> None:
        self.target_pos[:] = configuration.data.site_xpos[self.site_id]
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, configuration.data.site_xmat[self.site_id])
        mujoco.mju_negQuat(self._target_inv, quat)

    def share_targets(self, position: np.ndarray, orientation: np.ndarray, joints: np.ndarray) -> None:
        position[:] = self.target_pos
        orientation[:] = self._target_inv
        self.target_pos, self._target_inv = position, orientation

    def targets(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.target_pos, self._target_inv, np.zeros(0)


class PostureTask(RowTask):
    """Joint angles held at their initial values: all hinge joints, or only those named (the
    head task of S1 holds the neck; the postural level holds everything)."""

    kind = POSTURE

    def __init__(self, name: str, cost: float = 1.0, joints: Sequence[str] | None = None, gain: float = 1.0):
        self.name = name
        self.joints = None if joints is None else list(joints)
        self._cost_value = float(cost)
        self._gain = gain

    def bind(self, model: mujoco.MjModel, sites: Mapping[str, str]) -> None:
        names = [model.joint(j).name for j in range(model.njnt)]
        if self.joints is not None:
            unknown = sorted(set(self.joints) - set(names))
            if unknown:
                raise BenchError(f"task {self.name}.joints: unknown joints {unknown}")
        ids = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
               and (self.joints is None or names[j] in self.joints)]
        self._qadr = model.jnt_qposadr[ids]
        RowTask.__init__(self, self.name, np.full(len(ids), self._cost_value), self._gain)
        self._declare(model, len(ids), np.arange(len(ids)))
        self.selection = np.zeros((len(ids), model.nv))  # the constant Jacobian rows
        self.selection[np.arange(len(ids)), model.jnt_dofadr[ids]] = 1.0
        self.target_q = np.zeros(len(ids))

    @property
    def joint_qpos(self) -> np.ndarray:
        """qpos addresses of the held joints."""
        return self._qadr

    def reset(self, configuration: mink.Configuration) -> None:
        self.target_q[:] = configuration.data.qpos[self._qadr]

    def share_targets(self, position: np.ndarray, orientation: np.ndarray, joints: np.ndarray) -> None:
        joints[:] = self.target_q
        self.target_q = joints

    def targets(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return np.zeros(3), np.zeros(4), self.target_q
