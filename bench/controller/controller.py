"""The velocity-based QP controller (Eqs. 1–3) over a stack of tasks (Eq. 4).

It runs on a kinematic copy of the robot (a `mink.Configuration`, floating base included):
at each control step the tasks' targets move to the references of the next instant, the QP
gives a configuration velocity, and the copy integrates it. The copy's joint angles are the
references the physics servos track — the open-loop reference integration of a position-
controlled robot, which keeps a roll-out deterministic. The copy's model never learns about
the grasped box, as OpenSoT's model would not.

Two priority schemes share the tasks and the limits (so they can be compared on one roll-out):

- `HQPController`: strict levels as a cascade of QPs (`bench.controller.cascade.Cascade`).
- `WeightedController`: one QP, every task weighted (levels scaled by `level_weights`);
  built with mink's own `build_ik`, i.e. exactly what `mink.solve_ik` solves.

Limits: joint positions kept `position_margin` rad inside the model's joint ranges, plus, with
`sag_margin`, each joint's static servo sag under the load it can carry (`Robot.static_sag`: a
position servo holding a load sits that far beyond its reference, so a fixed margin lets a
loaded joint sag onto its stop while the QP obeys its limit), and joint speeds below
`velocity_limit` rad/s. They are the
same inequalities as mink's `ConfigurationLimit` and `VelocityLimit` (which the weighted backend
uses as they are), but the cascade receives them as box bounds on the joint displacements: mink
writes them as 4 x 32 general rows G dq <= h, while for hinge joints they are simple bounds,
which keep the QPs small and make the cascade's closed-form check a vector comparison.
"""

from __future__ import annotations

import re
import time
from typing import Any, Mapping, Sequence

import mink
import mujoco
import numpy as np
from hydra.utils import instantiate
from numba import njit
from omegaconf import DictConfig, OmegaConf

from bench.controller import mujoco_c, task_kernels
from bench.controller.cascade import Cascade, Rows
from bench.controller.stack import parse_stack
from bench.controller.task_kernels import TaskTable, gather_rows
from bench.controller.tasks import RowTask
from bench.errors import BenchError


class StackController:
    """Common part of both backends: tasks, stack, limits and the kinematic copy.

    Args:
        stack: the stack in the paper's notation, e.g. ``(l_foot + r_foot) / com``.
        tasks: task name -> a task config (or a list of them, for a task made of several
            parts, such as the waist's orientation and height), each with `_target_`.
        dt: control period (s).
        velocity_limit: joint speed bound (rad/s).
        velocity_limits: per-joint exceptions, joint-name regex -> rad/s (first match wins);
            0 holds a joint at its initial angle (the controller never moves it).
        position_margin: distance (rad) kept from the model's joint ranges.
        sag_margin: keep each joint a further `joint_margins` (see `bind`) from its range.
        limit_gain: mink ConfigurationLimit gain in (0, 1].
        damping: Tikhonov regularization of every QP (units of dq squared).
        solver: a QP solver object with `solve(P, q, G, h, A, b, lb, ub, initvals)`.
        fallback: a second QP solver (an object, or its config with `_target_`) for the QPs
            `solver` fails (see `bench.controller.cascade`); None: none.
    """

    def __init__(self, stack: str, tasks: Mapping[str, Any], dt: float, velocity_limit: float,
                 position_margin: float, limit_gain: float, damping: float, solver: Any,
                 fallback: Any = None, sag_margin: bool = False,
                 velocity_limits: Mapping[str, float] | None = None):
        self.stack = parse_stack(stack, known=list(tasks))
        self.dt = dt
        self.velocity_limit = velocity_limit
        self.velocity_limits = dict(velocity_limits or {})
        for pattern, limit in self.velocity_limits.items():
            if not float(limit) >= 0:
                raise BenchError(f"controller.velocity_limits.{pattern}: expected a speed >= 0 rad/s, got {limit}")
        self.position_margin = position_margin
        self.sag_margin = bool(sag_margin)
        self.limit_gain = limit_gain
        self.damping = damping
        self.solver = solver
        if isinstance(fallback, (Mapping, DictConfig)):
            fallback = instantiate(fallback, _convert_="all")
        self.fallback = fallback
        self._fallbacks = 0  # QPs the solver failed and the fallback solved (see qp_fallbacks)
        # Task configs stay plain data until `bind` (the controller is built with Hydra's
        # `_recursive_=False`): a task needs its name and the robot before it can exist.
        self.task_configs = OmegaConf.to_container(tasks) if isinstance(tasks, DictConfig) else dict(tasks)

    def bind(self, model: mujoco.MjModel, sites: Mapping[str, str], joints: Sequence[str],
             joint_margins: Mapping[str, float] | None = None) -> None:
        """Attach to a robot model (the controller keeps its own copy of it). With
        `sag_margin`, `joint_margins` (joint -> rad, the robot's static servo sags) narrow the
        copy's joint ranges, so that every limit below keeps that much further from the stops."""
        self.model = _kinematic_copy(model)
        if self.sag_margin:
            for joint, margin in (joint_margins or {}).items():
                lo, hi = self.model.jnt_range[self.model.joint(joint).id]
                self.model.jnt_range[self.model.joint(joint).id] = (lo + margin, hi - margin)
        self.levels: list[list[mink.Task]] = []
        for level in self.stack.levels:
            parts: list[mink.Task] = []
            for name in level:
                config = self.task_configs[name]
                for c in config if isinstance(config, (list, tuple)) else [config]:
                    task = instantiate(c, name=name, _convert_="all")
                    task.bind(self.model, sites)
                    parts.append(task)
            self.levels.append(parts)
        self.tasks = [t for level in self.levels for t in level]
        self.configuration = mink.Configuration(self.model)
        self._qpos = self.configuration.data.qpos  # a live view (Configuration.q copies)
        # integrate_inplace compiled (same C calls) where mink would add nothing else to it
        self._compiled_integrate = mujoco_c.available and self.model.neq == 0
        self._addresses = (self.model._address, self.configuration.data._address)
        self.limits = [
            mink.ConfigurationLimit(self.model, gain=self.limit_gain, min_distance_from_limits=self.position_margin),
            mink.VelocityLimit(self.model, dict(zip(joints, self.joint_speeds(joints)))),
        ]
        ids = [self.model.joint(j).id for j in joints]
        self.joint_qpos = self.model.jnt_qposadr[ids]
        self.joint_dof = self.model.jnt_dofadr[ids]
        ranges = self.model.jnt_range[ids]
        self._q_low = ranges[:, 0] + self.position_margin
        self._q_high = ranges[:, 1] - self.position_margin
        self._dq_max = self.joint_speeds(joints) * self.dt
        self._held = self.joint_dof[self._dq_max == 0].astype(np.int64)  # dofs the controller never moves
        self._lb = np.full(self.model.nv, -np.inf)  # floating base: unbounded
        self._ub = np.full(self.model.nv, np.inf)
        self._dq_lo, self._dq_hi = np.zeros(len(ids)), np.zeros(len(ids))  # see `joint_bounds`
        self.timings: dict[str, float] | None = None  # stage -> seconds, when profiling

    def joint_speeds(self, joints: Sequence[str]) -> np.ndarray:
        """Each joint's speed bound (rad/s): `velocity_limits`' first matching pattern, else
        `velocity_limit`."""
        return np.array([next((float(v) for p, v in self.velocity_limits.items() if re.fullmatch(p, j)),
                              float(self.velocity_limit)) for j in joints])

    def reset(self, qpos: np.ndarray) -> np.ndarray:
        """Start from configuration `qpos`; every task holds its initial value. Returns the
        joint references (rad)."""
        self.configuration.update(qpos)
        for task in self.tasks:
            task.reset(self.configuration)
        return self._qpos[self.joint_qpos]

    def step(self, references: Mapping[str, np.ndarray], k: int) -> np.ndarray:
        """One control period: track the references at instant k (the end of this period),
        solve, integrate. Returns the joint references (rad)."""
        for task in self.tasks:
            task.track(references, k)
        dq = self.solve()
        t0 = time.perf_counter() if self.timings is not None else 0.0
        if self._compiled_integrate:
            mujoco_c.integrate_and_update(*self._addresses, self._qpos, dq / self.dt, self.dt)
        else:
            self.configuration.integrate_inplace(dq / self.dt, self.dt)
        if self.timings is not None:
            self.timings["kinematics"] = self.timings.get("kinematics", 0.0) + time.perf_counter() - t0
        return self._qpos[self.joint_qpos]  # a copy (fancy indexing)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Box bounds on dq (rad per control period): joint ranges less the margin, approached
        at `limit_gain` of the remaining distance per step (mink's ConfigurationLimit rule), and
        the velocity limit. A joint already outside its margin is pushed back, never trapped."""
        self._refill_joint_bounds()
        self._ub[self.joint_dof] = self._dq_hi
        self._lb[self.joint_dof] = self._dq_lo
        return self._lb, self._ub

    def _refill_joint_bounds(self) -> None:
        """The joints' lb and ub of `bounds` into ``self._dq_lo`` and ``self._dq_hi``, in place."""
        joint_bounds(self._qpos, self.joint_qpos, self._q_low, self._q_high, self.limit_gain,
                     self._dq_max, self._dq_lo, self._dq_hi)

    def inequalities(self) -> tuple[np.ndarray, np.ndarray]:
        G, h = [], []
        for limit in self.limits:
            ineq = limit.compute_qp_inequalities(self.configuration, self.dt)
            if not ineq.inactive:
                G.append(ineq.G)
                h.append(ineq.h)
        return np.vstack(G), np.concatenate(h)

    def solve(self) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def qp_fallbacks(self) -> int:
        """QPs so far (cascade levels, or weighted QPs) that the backend failed and the
        fallback solver solved."""
        return self._fallbacks


class HQPController(StackController):
    """Strict priorities: level k never degrades the optimum of levels 1..k-1."""

    def bind(self, model: mujoco.MjModel, sites: Mapping[str, str], joints: Sequence[str],
             joint_margins: Mapping[str, float] | None = None) -> None:
        super().bind(model, sites, joints, joint_margins)
        # A QP solver runs the levels one by one in `Cascade`; a solver that solves whole
        # hierarchies itself (DAQP's native mode) builds its own.
        self._limit_rows = None
        if hasattr(self.solver, "hierarchy"):
            self.cascade = self.solver.hierarchy(self.model.nv, self.damping)
        else:
            self.cascade = Cascade(self.model.nv, self.solver, regularization=self.damping, fallback=self.fallback)
            # The limits as the cascade's box rows, built once: lb_j ≤ x_j ≤ ub_j for the joints
            # (in the robot's joint order: by dof on iCub, as `Cascade.solve` orders them),
            # the bounds refilled in place every step. The floating base stays unbounded.
            nv = self.model.nv
            self._limit_rows = Rows(np.zeros((0, nv)), np.zeros(0), np.zeros(0), self.joint_dof.astype(np.int64),
                                    self._dq_lo, self._dq_hi)
        # Every level's (A, b) is a row block of one preallocated stack. Each task fills its
        # Jacobian and error rows into one source buffer, and one compiled call selects and
        # weights them all (`gather_rows`). Costs and gains are read here, once.
        for task in self.tasks:
            if not isinstance(task, RowTask):
                raise BenchError(f"task {getattr(task, 'name', task)!r}: the strict-priority controller needs a "
                                 f"bench.controller.tasks.RowTask, got {type(task).__name__}")
        nv = self.model.nv
        n_rows = sum(len(t.cost) for t in self.tasks)
        n_src = sum(t.n_source for t in self.tasks)
        self._A, self._b = np.zeros((n_rows, nv)), np.zeros(n_rows)
        self._src_jac, self._src_err = np.zeros((n_src, nv)), np.zeros(n_src)
        self._fills, rows, starts = [], [], []
        src = 0
        for task in self.tasks:
            self._fills.append((task.fill, self._src_jac[src:src + task.n_source], self._src_err[src:src + task.n_source]))
            rows.append(src + task.row_map)
            starts.append(src)
            src += task.n_source
        self._rows = np.concatenate(rows)
        self._scale = np.concatenate([t.cost for t in self.tasks])
        self._rhs = np.concatenate([-t.gain * t.cost for t in self.tasks])
        edges = np.cumsum([0] + [sum(len(t.cost) for t in level) for level in self.levels])
        self._edges = edges.astype(np.int64)
        self._level_views = [(self._A[i:j], self._b[i:j]) for i, j in zip(edges[:-1], edges[1:])]
        # The built-in tasks' rows in one compiled call (bench.controller.task_kernels), the
        # same numbers as their fill methods; a stack with any other task keeps those.
        self._task_rows = None
        if task_kernels.supported(self.tasks):
            table = TaskTable(self.tasks, starts, self.model, self.configuration.data, self._src_jac)
            self._task_rows = table.arguments() + (self._src_jac, self._src_err, self._rows, self._scale, self._rhs,
                                                   self._A, self._b)

    @property
    def qp_fallbacks(self) -> int:
        return getattr(self.cascade, "fallbacks", 0)  # a native hierarchy solver has none

    def level_rows(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Every level's (A, b) at the current configuration and targets (the arrays are
        reused from step to step: copy them to keep them). The columns of held joints (speed
        bound 0) are zero: no task can ask for what the bounds forbid, so a level's damped
        least-squares optimum stays the constrained one (no QP for a bound it would break)."""
        if self._task_rows is not None:
            task_kernels.task_rows(*self._task_rows)
        else:
            for fill, jac, err in self._fills:
                fill(self.configuration, jac, err)
            gather_rows(self._src_jac, self._src_err, self._rows, self._scale, self._rhs, self._A, self._b)
        if self._held.size:
            self._A[:, self._held] = 0.0
        return self._level_views

    def solve(self) -> np.ndarray:
        timing = self.timings is not None
        t0 = time.perf_counter() if timing else 0.0
        levels = self.level_rows()
        if self._limit_rows is None:  # a native hierarchy solver: the bounds as vectors
            lb, ub = self.bounds()
        else:  # the cascade's box rows: their bounds refilled in place
            self._refill_joint_bounds()
        if timing:
            t1 = time.perf_counter()
            self.timings["tasks"] = self.timings.get("tasks", 0.0) + t1 - t0
        if self._limit_rows is None:
            dq = self.cascade.solve(levels, lb=lb, ub=ub)
        else:
            dq = self.cascade.solve_stacked(self._A, self._b, self._edges, self._limit_rows)  # `levels`, stacked
        if timing:
            self.timings["qp"] = self.timings.get("qp", 0.0) + time.perf_counter() - t1
        return dq


class WeightedController(StackController):
    """Soft priorities only: one QP whose tasks are weighted, level i scaled by
    `level_weights[i]` (multiplying the residual, as mink's task costs do)."""

    def __init__(self, level_weights: Sequence[float], **kwargs: Any):
        super().__init__(**kwargs)
        if len(level_weights) != len(self.stack.levels):
            raise BenchError(
                f"controller.level_weights: {len(level_weights)} weights for {len(self.stack.levels)} levels"
            )
        self.level_weights = [float(w) for w in level_weights]

    def bind(self, model: mujoco.MjModel, sites: Mapping[str, str], joints: Sequence[str],
             joint_margins: Mapping[str, float] | None = None) -> None:
        super().bind(model, sites, joints, joint_margins)
        for weight, level in zip(self.level_weights, self.levels):
            for task in level:
                task.cost = task.cost * weight

    def solve(self) -> np.ndarray:
        problem = mink.build_ik(self.configuration, self.tasks, self.dt, self.damping, self.limits)
        dq = self.solver.solve(problem.P, problem.q, problem.G, problem.h, None, None, None, None)
        if dq is None and self.fallback is not None:
            dq = self.fallback.solve(problem.P, problem.q, problem.G, problem.h, None, None, None, None)
            self._fallbacks += dq is not None
        if dq is None:
            raise BenchError(f"controller: the weighted QP has no solution ({self.solver})")
        return dq


@njit(cache=True)
def joint_bounds(q, joint_qpos, q_low, q_high, gain, dq_max, lo_out, hi_out):
    """The joints' dq bounds (rad per control period, see `StackController.bounds`), lb into
    ``lo_out`` and ub into ``hi_out``, for the joints at qpos addresses `joint_qpos`.
    Compiled: in NumPy these are ~8 small calls (~9 µs) per control step."""
    for i in range(joint_qpos.size):
        qi = q[joint_qpos[i]]
        hi = min(gain * (q_high[i] - qi), dq_max[i])
        hi_out[i] = hi
        lo_out[i] = min(max(gain * (q_low[i] - qi), -dq_max[i]), hi)


def _kinematic_copy(model: mujoco.MjModel) -> mujoco.MjModel:
    """A copy of the model for the controller's own kinematics (payload masses stay as
    compiled, i.e. zero, whatever the physics does to its model)."""
    import copy

    return copy.deepcopy(model)
