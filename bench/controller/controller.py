"""The velocity-based QP controller (Eqs. 1–3) over a stack of tasks (Eq. 4).

It runs on a kinematic copy of the robot (a `mink.Configuration`, floating base included):
at each control step the tasks' targets move to the references of the next instant, the QP
gives a configuration velocity, and the copy integrates it. The copy's joint angles are the
references the physics servos track — the open-loop reference integration of a position-
controlled robot, which keeps a roll-out deterministic. The copy's model never learns about
the grasped box, as OpenSoT's model would not.

Two priority schemes share the tasks and the limits (so they can be compared on one roll-out):

- `HQPController`: strict levels, solved by a hierarchy solver (`controller.hierarchy`:
  ``cascade``, the damped cascade of QPs, or ``daqp``, DAQP's native hierarchy; see
  `bench.controller.hierarchy`).
- `WeightedController`: one QP, every task weighted (levels scaled by `level_weights`);
  built with mink's own `build_ik`, i.e. exactly what `mink.solve_ik` solves.

Limits: joint positions kept `position_margin` rad inside the model's joint ranges, plus, with
`sag_margin`, each joint's static servo sag under the load it can carry (`Robot.static_sag`: a
position servo holding a load sits that far beyond its reference, so a fixed margin lets a
loaded joint sag onto its stop while the QP obeys its limit), and joint speeds below
`velocity_limit` rad/s (`velocity_limits`: per-joint exceptions; 0 holds a joint). They are
the same inequalities as mink's `ConfigurationLimit` and `VelocityLimit` (which the weighted
backend uses as they are), but the strict levels receive them as box rows on the joint
displacements: mink writes them as 4 x 32 general rows G dq <= h, while for hinge joints they
are simple bounds, which keep the QPs small and make the cascade's closed-form check a vector
comparison.

A control step is four calls — `level_rows`, `joint_bounds`, the hierarchy's `solve`,
`integrate` — which `bench.perf` wraps to time them; nothing here measures itself. With the
cascade, built-in tasks and MuJoCo's C functions at hand, `HQPController.plan` makes the same
calls for a block of steps in one compiled call (`control_steps`), leaving it only for a level
its QP backend failed (`compiled_step`; off, each step runs in its four parts).
"""

from __future__ import annotations

import copy
import re
from collections.abc import Mapping, Sequence
from typing import Any, cast

import mink
import mujoco
import numpy as np
from hydra.utils import instantiate
from numba import njit
from omegaconf import DictConfig, ListConfig, OmegaConf

from bench.controller import mujoco_c
from bench.controller.cascade import Cascade
from bench.controller.cascade_kernels import DONE, run_levels
from bench.controller.daqp_hierarchy import DaqpHierarchy
from bench.controller.hierarchy import Levels, Rows
from bench.controller.rows import PYTHON, Kinematics, TaskTable, gather_rows, task_rows
from bench.controller.stack import parse_stack
from bench.controller.tasks import RowTask
from bench.errors import BenchError


def fallback_solvers(spec: Any) -> tuple[Any, ...]:
    """`controller.fallback` as a tuple of QP solver objects, in the order they are tried: None
    (none), one solver or a list, each an object or its config with `_target_`."""
    if spec is None:
        return ()
    if isinstance(spec, (Mapping, DictConfig)) or not isinstance(spec, Sequence | ListConfig):
        spec = [spec]
    return tuple(instantiate(s, _convert_="all") if isinstance(s, (Mapping, DictConfig)) else s for s in spec)


class StackController:
    """Common part of both backends: tasks, stack, limits and the kinematic copy.

    Args:
        stack: the stack in the paper's notation, e.g. ``(l_foot + r_foot) / com``.
        tasks: task name -> a task config (or a list of them, for a task made of several
            parts, such as the waist's orientation and height), each with `_target_`.
        dt: control period (s).
        velocity_limit: joint speed bound (rad/s).
        position_margin: distance (rad) kept from the model's joint ranges.
        limit_gain: mink ConfigurationLimit gain in (0, 1].
        damping: Tikhonov regularization of every QP (units of dq squared).
        solver: a QP solver object with `solve(P, q, G, h, A, b, lb, ub, initvals)`.
        fallback: QP solvers for the QPs `solver` fails, tried in order (see
            `bench.controller.cascade`): one solver or a list, each an object or its config
            with `_target_`; None: none.
        sag_margin: keep each joint a further `joint_margins` (see `bind`) from its range.
        velocity_limits: per-joint exceptions, joint-name regex -> rad/s (first match wins);
            0 holds a joint at its initial angle (the controller never moves it).
        contacts: site roles (e.g. ``l_sole``) whose pose the kinematic copy holds exactly:
            after each step's integration the configuration is projected back onto them
            (`bench.controller.mujoco_c.hold_contacts`), within `contact_tol` (m and rad).
            None or empty: none.
    """

    def __init__(self, stack: str, tasks: Mapping[str, Any], dt: float, velocity_limit: float,
                 position_margin: float, limit_gain: float, damping: float, solver: Any,
                 fallback: Any = None, sag_margin: bool = False,
                 velocity_limits: Mapping[str, float] | None = None,
                 contacts: Sequence[str] | None = None, contact_tol: float = 1e-10):
        self.stack = parse_stack(stack, known=list(tasks))
        self.dt = dt
        self.velocity_limit = velocity_limit
        self.velocity_limits = dict(velocity_limits or {})
        for pattern, limit in self.velocity_limits.items():
            if not float(limit) >= 0:
                raise BenchError(f"controller.velocity_limits.{pattern}: expected a speed >= 0 rad/s, got {limit}")
        self.position_margin = position_margin
        self.contact_roles = list(contacts or [])
        if not float(contact_tol) > 0:
            raise BenchError(f"controller.contact_tol: expected a tolerance > 0 (m and rad), got {contact_tol}")
        self.contact_tol = float(contact_tol)
        self.sag_margin = bool(sag_margin)
        self.limit_gain = limit_gain
        self.damping = damping
        self.solver = solver
        self.fallback = fallback_solvers(fallback)
        self._fallbacks = 0  # QPs the solver failed and the fallback solved (see qp_fallbacks)
        # Task configs stay plain data until `bind` (the controller is built with Hydra's
        # `_recursive_=False`): a task needs its name and the robot before it can exist.
        self.task_configs: dict[str, Any] = (
            cast(dict[str, Any], OmegaConf.to_container(tasks)) if isinstance(tasks, DictConfig) else dict(tasks)
        )

    def bind(self, model: mujoco.MjModel, sites: Mapping[str, str], joints: Sequence[str],
             joint_margins: Mapping[str, float] | None = None) -> None:
        """Attach to a robot model (the controller keeps its own copy of it). With
        `sag_margin`, `joint_margins` (joint -> rad, the robot's static servo sags) narrow the
        copy's joint ranges, so that every limit below keeps that much further from the stops."""
        self.model = copy.deepcopy(model)  # its own: payload masses stay as compiled (zero)
        if self.sag_margin:
            for joint, margin in (joint_margins or {}).items():
                lo, hi = self.model.jnt_range[self.model.joint(joint).id]
                self.model.jnt_range[self.model.joint(joint).id] = (lo + margin, hi - margin)
        self.levels: list[list[RowTask]] = []
        for level in self.stack.levels:
            parts: list[RowTask] = []
            for name in level:
                config = self.task_configs[name]
                for c in config if isinstance(config, (list, tuple)) else [config]:
                    task = instantiate(c, name=name, _convert_="all")
                    if not isinstance(task, RowTask):
                        raise BenchError(f"task {name!r}: expected a bench.controller.tasks.RowTask (a built-in "
                                         f"task or a PythonTask), got {type(task).__name__}")
                    task.bind(self.model, sites)
                    parts.append(task)
            self.levels.append(parts)
        self.tasks = [t for level in self.levels for t in level]
        self.configuration = mink.Configuration(self.model)
        self._qpos = self.configuration.data.qpos  # a live view (Configuration.q copies)
        self.limits = [
            mink.ConfigurationLimit(self.model, gain=self.limit_gain, min_distance_from_limits=self.position_margin),
            mink.VelocityLimit(self.model, dict(zip(joints, self.joint_speeds(joints), strict=True))),
        ]
        ids = [self.model.joint(j).id for j in joints]
        self.joint_qpos = self.model.jnt_qposadr[ids].astype(np.intp)  # MuJoCo's int32: NumPy indexes faster by intp
        self.joint_dof = self.model.jnt_dofadr[ids]
        ranges = self.model.jnt_range[ids]
        self._q_low = ranges[:, 0] + self.position_margin
        self._q_high = ranges[:, 1] - self.position_margin
        self._dq_max = self.joint_speeds(joints) * self.dt
        self._held = self.joint_dof[self._dq_max == 0].astype(np.int64)  # dofs the controller never moves
        self._dq_lo, self._dq_hi = np.zeros(len(ids)), np.zeros(len(ids))  # see `joint_bounds`
        self._bind_contacts(sites)

    def _bind_contacts(self, sites: Mapping[str, str]) -> None:
        """The arguments of `mujoco_c.hold_contacts` after the model and data (`contact_arguments`);
        the poses to hold are set by `reset`."""
        unknown = [r for r in self.contact_roles if r not in sites]
        if unknown:
            raise BenchError(f"controller.contacts: unknown site roles {unknown} (known: {sorted(sites)})")
        data = self.configuration.data
        if self.contact_roles and not mujoco_c.available(self.model, data):
            raise BenchError("controller.contacts: holding contacts needs MuJoCo's C library (libmujoco in the "
                             "mujoco package) and a model without equality constraints; set controller.contacts=null")
        ids = np.array([self.model.site(sites[r]).id for r in self.contact_roles], dtype=np.int64)
        c, nv = ids.size, self.model.nv
        self._contact_pos0, self._contact_rot0 = np.zeros((c, 3)), np.zeros((c, 3, 3))
        self.contact_arguments = (ids, data.site_xpos, data.site_xmat, self._contact_pos0, self._contact_rot0,
                                  np.zeros((6 * c, nv)), np.zeros(6 * c), np.zeros(nv), self.contact_tol, 3)

    def joint_speeds(self, joints: Sequence[str]) -> np.ndarray:
        """Each joint's speed bound (rad/s): `velocity_limits`' first matching pattern, else
        `velocity_limit`."""
        return np.array([next((float(v) for p, v in self.velocity_limits.items() if re.fullmatch(p, j)),
                              float(self.velocity_limit)) for j in joints])

    def reset(self, qpos: np.ndarray) -> np.ndarray:
        """Start from configuration `qpos`; every task holds its initial value. Returns the
        joint references (rad)."""
        self.configuration.update(qpos)
        ids, xpos, xmat = self.contact_arguments[:3]
        self._contact_pos0[:] = xpos[ids]
        self._contact_rot0[:] = xmat[ids].reshape(-1, 3, 3)
        for task in self.tasks:
            task.reset(self.configuration)
        return self._qpos[self.joint_qpos]

    def step(self, references: Mapping[str, np.ndarray], k: int) -> np.ndarray:
        """One control period: track the references at instant k (the end of this period),
        solve, integrate. Returns the joint references (rad)."""
        for task in self.tasks:
            task.track(references, k)
        self.integrate(self.solve())
        return self._qpos[self.joint_qpos]  # a copy (fancy indexing)

    def plan(self, references: Mapping[str, np.ndarray], start: int, stop: int, out: np.ndarray,
             fallbacks: np.ndarray) -> tuple[int, BenchError | None]:
        """Control periods start..stop-1, each a `step` toward the references at instant j + 1:
        the kinematic copy's whole configuration after it (qpos, nq: the floating base's
        position in metres and quaternion, then the joint angles in radians; the joint
        references are its columns at `joint_qpos`) into ``out[j - start]``, `qp_fallbacks`
        after it into ``fallbacks[j - start]``. Returns the first period not planned and the
        error that stopped there (None: all were; a failed step's count is written too)."""
        for j in range(start, stop):
            try:
                self.step(references, j + 1)
                out[j - start] = self._qpos
            except BenchError as err:
                fallbacks[j - start] = self.qp_fallbacks
                return j, err
            fallbacks[j - start] = self.qp_fallbacks
        return stop, None

    def integrate(self, dq: np.ndarray) -> None:
        """Move the kinematic copy by dq (the configuration displacement over one period) and
        update its kinematics (mink's `integrate_inplace`: MuJoCo's mj_integratePos, then the
        frames and centres of mass the tasks read), then the contacts put back on their poses
        (`contacts`)."""
        self.configuration.integrate_inplace(dq / self.dt, self.dt)
        if self.contact_roles:
            mujoco_c.hold_contacts(self.model._address, self.configuration.data._address, self._qpos,
                                   *self.contact_arguments)

    def joint_bounds(self) -> None:
        """The joints' dq bounds (rad per control period) into ``self._dq_lo`` and
        ``self._dq_hi``, in place: joint ranges less the margins, approached at `limit_gain` of
        the remaining distance per step (mink's ConfigurationLimit rule), and the speed limits.
        A joint already outside its margin is pushed back, never trapped."""
        joint_bounds(self._qpos, self.joint_qpos, self._q_low, self._q_high, self.limit_gain,
                     self._dq_max, self._dq_lo, self._dq_hi)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """`joint_bounds` as dense box bounds on dq (nv,), the floating base unbounded."""
        self.joint_bounds()
        lb, ub = np.full(self.model.nv, -np.inf), np.full(self.model.nv, np.inf)
        lb[self.joint_dof], ub[self.joint_dof] = self._dq_lo, self._dq_hi
        return lb, ub

    def inequalities(self) -> tuple[np.ndarray, np.ndarray]:
        """The limits as mink writes them, G dq <= h."""
        G, h = [], []
        for limit in self.limits:
            ineq = limit.compute_qp_inequalities(self.configuration, self.dt)
            if not ineq.inactive:
                assert ineq.G is not None and ineq.h is not None  # mink's active limits set both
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


HIERARCHIES = {"cascade": "the damped cascade of QPs (bench.controller.cascade)",
               "daqp": "DAQP's native hierarchical solver (bench.controller.daqp_hierarchy)"}


class HQPController(StackController):
    """Strict priorities: level k never degrades the optimum of levels 1..k-1.

    Args:
        hierarchy: the hierarchy solver: ``cascade`` (default; each level's QP through
            `solver`, failures to `fallback`) or ``daqp`` (DAQP's native hierarchy), or a
            config with `_target_` building any `bench.controller.hierarchy.Hierarchy`
            (called with ``n`` and ``regularization``).
        hierarchy_options: keyword arguments for the chosen solver (e.g. DAQP's
            ``primal_tol``).
        compiled_step: run each control step as one compiled call where it can (see
            `compiled_step`); False (``+controller.compiled_step=false``): in its four parts.
        The rest as `StackController`.
    """

    def __init__(self, hierarchy: str | Mapping[str, Any] = "cascade",
                 hierarchy_options: Mapping[str, Any] | None = None, compiled_step: bool = True, **kwargs: Any):
        super().__init__(**kwargs)
        self._wants_compiled_step = bool(compiled_step)
        if isinstance(hierarchy, str) and hierarchy not in HIERARCHIES:
            raise BenchError(f"controller.hierarchy: expected one of {', '.join(HIERARCHIES)} "
                             f"or a config with _target_, got {hierarchy!r}")
        self.hierarchy_choice = hierarchy
        self.hierarchy_options = dict(hierarchy_options or {})

    def bind(self, model: mujoco.MjModel, sites: Mapping[str, str], joints: Sequence[str],
             joint_margins: Mapping[str, float] | None = None) -> None:
        super().bind(model, sites, joints, joint_margins)
        nv = self.model.nv
        self.hierarchy = self._make_hierarchy(nv)
        # The limits as box rows, built once: lb_j ≤ x_j ≤ ub_j for the joints (in the robot's
        # joint order), the bounds refilled in place every step; the floating base unbounded.
        self._limit_rows = Rows(np.zeros((0, nv)), np.zeros(0), np.zeros(0), self.joint_dof.astype(np.int64),
                                self._dq_lo, self._dq_hi)
        # Every level's (A, b) is a row block of one preallocated stack: each task's Jacobian
        # and error rows go into one source buffer (the built-in tasks' by one compiled call,
        # `task_rows`; a PythonTask's by its own `fill`), then one compiled call selects and
        # weights them all (`gather_rows`). Costs and gains are read here, once.
        n_rows = sum(len(t.cost) for t in self.tasks)
        n_src = sum(t.n_source for t in self.tasks)
        self._A, self._b = np.zeros((n_rows, nv)), np.zeros(n_rows)
        self._src_jac, self._src_err = np.zeros((n_src, nv)), np.zeros(n_src)
        rows, starts, src = [], [], 0
        for task in self.tasks:
            rows.append(src + task.row_map)
            starts.append(src)
            src += task.n_source
        self._gather = (self._src_jac, self._src_err, np.concatenate(rows),
                        np.concatenate([t.cost for t in self.tasks]),
                        np.concatenate([-t.gain * t.cost for t in self.tasks]), self._held, self._A, self._b)
        edges = np.cumsum([0] + [sum(len(t.cost) for t in level) for level in self.levels]).astype(np.int64)
        self._levels = Levels(self._A, self._b, edges)
        table = TaskTable(self.tasks, starts, self._src_jac)
        self._rows = table.arguments() + Kinematics(self.model, self.configuration.data).arrays + (
            self._src_jac, self._src_err)
        self._python_tasks = [(t.fill, self._src_jac[s:s + t.n_source], self._src_err[s:s + t.n_source])
                              for t, s in zip(self.tasks, starts, strict=True) if t.kind == PYTHON]
        # A control step's rows in one compiled call (`control_rows`: the targets from the
        # references, `task_rows`, `gather_rows`, `joint_bounds`), where no task is a PythonTask;
        # the same calls as `level_rows` and `joint_bounds` make one by one.
        self._follows = np.array([(i, axis, 0) for i, t in enumerate(self.tasks)
                                  for axis, _ in getattr(t, "_follow_idx", ())], dtype=np.int64).reshape(-1, 3)
        self._follow_names = [name for t in self.tasks for _, name in getattr(t, "_follow_idx", ())]
        self._fused = None if self._python_tasks else (
            table.position_targets, self._rows, self._gather,
            (self._qpos, self.joint_qpos, self._q_low, self._q_high, self.limit_gain, self._dq_max,
             self._dq_lo, self._dq_hi))
        self._references: Mapping[str, np.ndarray] | None = None
        self._reference_rows = np.zeros((0, 0))
        # The whole step compiled (`control_step`): the fused rows above, the cascade's levels,
        # and MuJoCo's update of the kinematic copy through its C functions.
        self._velocity = np.zeros(nv)  # dq / dt, as mink's integrate_inplace takes it
        self._can_compile_step = (self._fused is not None and isinstance(self.hierarchy, Cascade)
                                  and mujoco_c.available(self.model, self.configuration.data))
        self._one_step = np.zeros((1, self.model.nq))  # `step`'s period, planned alone
        self._one_count = np.zeros(1, dtype=np.int64)

    @property
    def compiled_step(self) -> bool:
        """Whether `step` and `plan` run as one compiled call: where they can (a cascade,
        built-in tasks, MuJoCo's C functions at hand), unless switched off; may be switched
        between steps (`bench.perf` times the step's parts)."""
        return self._wants_compiled_step and self._can_compile_step

    @compiled_step.setter
    def compiled_step(self, on: bool) -> None:
        self._wants_compiled_step = bool(on)

    def _make_hierarchy(self, nv: int) -> Any:
        choice, options = self.hierarchy_choice, self.hierarchy_options
        if choice == "cascade":
            return Cascade(nv, self.solver, regularization=self.damping, fallback=self.fallback, **options)
        if choice == "daqp":
            return DaqpHierarchy(nv, regularization=self.damping, **options)
        return instantiate(choice, n=nv, regularization=self.damping, **options)

    @property
    def qp_fallbacks(self) -> int:
        return self.hierarchy.fallbacks

    @property
    def limit_rows(self) -> Rows:
        """The limits as the hierarchy takes them (box rows on the joints; their bounds are
        refilled in place by `joint_bounds`)."""
        return self._limit_rows

    @property
    def levels_view(self) -> Levels:
        """The stacked levels the last `level_rows` filled (arrays reused every step)."""
        return self._levels

    def level_rows(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Every level's (A, b) at the current configuration and targets (the arrays are
        reused from step to step: copy them to keep them). The columns of held joints (speed
        bound 0) are zero: no task can ask for what the bounds forbid, so a level's damped
        least-squares optimum stays the constrained one (no QP for a bound it would break)."""
        task_rows(*self._rows)
        for fill, jac, err in self._python_tasks:
            fill(self.configuration, jac, err)
        gather_rows(*self._gather)
        return [self._levels.level(k) for k in range(self._levels.n_levels)]

    def solve(self) -> np.ndarray:
        self.level_rows()
        self.joint_bounds()
        return self.hierarchy.solve(self._levels, self._limit_rows)

    def step(self, references: Mapping[str, np.ndarray], k: int) -> np.ndarray:
        """One control period (see `StackController.step`): the rows and bounds prepared by
        `prepare`, the hierarchy solved, the copy integrated — with `compiled_step`, all in one
        compiled call, the cascade resumed in Python only for a level its backend failed."""
        if not self.compiled_step:
            self.prepare(references, k)
            self.integrate(self.hierarchy.solve(self._levels, self._limit_rows))
            return self._qpos[self.joint_qpos]  # a copy (fancy indexing)
        _, err = self.plan(references, k - 1, k, self._one_step, self._one_count)
        if err is not None:
            raise err
        return self._one_step[0, self.joint_qpos]  # a copy (fancy indexing)

    def plan(self, references: Mapping[str, np.ndarray], start: int, stop: int, out: np.ndarray,
             fallbacks: np.ndarray) -> tuple[int, BenchError | None]:
        """`StackController.plan`; with `compiled_step`, the periods' steps run in one compiled
        call (`control_steps`) as far as their levels go there, the cascade resumed in Python
        for a step one of its levels' backend failed, and on."""
        if not self.compiled_step or self._fused is None:
            return super().plan(references, start, stop, out, fallbacks)
        self._follow(references)
        targets, rows, gather, bounds = self._fused
        args = self.hierarchy.kernel_arguments(self._levels, self._limit_rows)
        j = start
        while j < stop:
            done = j
            j, state = control_steps(j, stop, out[j - start:], self._reference_rows, self._follows,
                                     targets, rows, gather, bounds, args, self.model._address,
                                     self.configuration.data._address, self._qpos, self.dt, self._velocity,
                                     self.contact_arguments)
            fallbacks[done - start:j - start] = self.qp_fallbacks  # no fallback inside the compiled call
            try:
                x = self.hierarchy.resume(self._levels, args, state)  # its paths, or the levels left
            except BenchError as err:
                fallbacks[j - start] = self.qp_fallbacks
                return j, err
            if j == stop:
                break
            self.integrate(x)  # period j's levels went back to Python: its step ends here
            out[j - start] = self._qpos
            fallbacks[j - start] = self.qp_fallbacks
            j += 1
        return stop, None

    def prepare(self, references: Mapping[str, np.ndarray], k: int) -> None:
        """Track the references at instant k and fill the levels' rows and the limits' bounds:
        in one compiled call for a stack of built-in tasks, else task by task."""
        if self._fused is None:
            for task in self.tasks:
                task.track(references, k)
            self.level_rows()
            self.joint_bounds()
            return
        self._follow(references)
        targets, rows, gather, bounds = self._fused
        control_rows(k, self._reference_rows, self._follows, targets, rows, gather, bounds)

    def _follow(self, references: Mapping[str, np.ndarray]) -> None:
        """The followed references as one array (task rows of ``_follows``), once per roll-out."""
        if references is self._references:
            return
        try:
            self._reference_rows = np.array([references[name] for name in self._follow_names], dtype=float)
        except KeyError as err:
            raise BenchError(f"controller: unknown reference {err.args[0]!r} (known: {sorted(references)})") from None
        self._follows[:, 2] = np.arange(len(self._follow_names))
        self._references = references


class WeightedController(StackController):
    """Soft priorities only: one QP whose tasks are weighted, level i scaled by
    `level_weights[i]` (multiplying the residual, as mink's task costs do)."""

    def __init__(self, level_weights: Sequence[float], hierarchy: str | None = None,
                 hierarchy_options: Mapping[str, Any] | None = None, **kwargs: Any):
        if hierarchy not in (None, "cascade"):  # inherited from hqp.yaml: only its default means nothing here
            raise BenchError(f"controller.hierarchy={hierarchy}: the weighted controller solves one QP, "
                             "there is no hierarchy to choose (controller=hqp has one)")
        super().__init__(**kwargs)
        if len(level_weights) != len(self.stack.levels):
            raise BenchError(
                f"controller.level_weights: {len(level_weights)} weights for {len(self.stack.levels)} levels"
            )
        self.level_weights = [float(w) for w in level_weights]

    def bind(self, model: mujoco.MjModel, sites: Mapping[str, str], joints: Sequence[str],
             joint_margins: Mapping[str, float] | None = None) -> None:
        super().bind(model, sites, joints, joint_margins)
        for weight, level in zip(self.level_weights, self.levels, strict=True):
            for task in level:
                task.cost = task.cost * weight

    def solve(self) -> np.ndarray:
        problem = mink.build_ik(self.configuration, self.tasks, self.dt, self.damping, self.limits)
        dq = self.solver.solve(problem.P, problem.q, problem.G, problem.h, None, None, None, None)
        for fallback in self.fallback if dq is None else ():
            dq = fallback.solve(problem.P, problem.q, problem.G, problem.h, None, None, None, None)
            if dq is not None:
                self._fallbacks += 1
                break
        if dq is None:
            raise BenchError(f"controller: the weighted QP has no solution ({self.solver})")
        return dq


@njit(cache=True)
def control_rows(k, references, follows, targets, rows, gather, bounds):
    """A control step's rows and bounds in one compiled call: each followed target component
    set from its reference at instant k (``follows`` rows: task, axis, reference row), then
    `task_rows`, `gather_rows` and `joint_bounds` on their argument tuples, unchanged."""
    for i in range(follows.shape[0]):
        targets[follows[i, 0], follows[i, 1]] = references[follows[i, 2], k]
    task_rows(*rows)
    gather_rows(*gather)
    joint_bounds(*bounds)


@njit(cache=True)
def control_step(k, references, follows, targets, rows, gather, bounds, levels, model, data, qpos, dt, velocity,
                 contacts):
    """A whole control step in one compiled call: `control_rows`, the cascade's levels
    (`run_levels(*levels)`, its QPs included with DAQP's C entry point) and, if they are all
    done, the kinematic copy moved by their x (`bench.controller.mujoco_c.integrate`: mink's
    update through MuJoCo's C functions) and its contacts held (`mujoco_c.hold_contacts` on
    the ``contacts`` arguments). Returns run_levels' state: anything but DONE is the
    cascade's to resume, and the copy is then still where it was."""
    control_rows(k, references, follows, targets, rows, gather, bounds)
    state = run_levels(*levels)
    if state.status == DONE:
        mujoco_c.integrate(model, data, qpos, state.x, dt, velocity)
        mujoco_c.hold_contacts(model, data, qpos, *contacts)
    return state


@njit(cache=True)
def control_steps(k0, k1, out, references, follows, targets, rows, gather, bounds, levels, model, data,
                  qpos, dt, velocity, contacts):
    """Control periods k0..k1-1 (k1 > k0) in one compiled call, each a `control_step` toward the
    references at instant k + 1, the copy's configuration after it (qpos) into ``out[k - k0]``.
    Why: called from Python, a step pays numba's unboxing of its ~70 arguments and boxing of the
    cascade's state, about as much as its rows and update cost. Stops at the
    first period whose levels are not all done (the cascade's to resume; the copy not moved):
    returns (that period, its state), or (k1, the last period's state)."""
    k = k0
    while True:
        state = control_step(k + 1, references, follows, targets, rows, gather, bounds, levels, model, data, qpos,
                             dt, velocity, contacts)
        if state.status != DONE:
            return k, state
        for i in range(qpos.size):
            out[k - k0, i] = qpos[i]
        k += 1
        if k == k1:
            return k, state


@njit(cache=True)
def joint_bounds(q, joint_qpos, q_low, q_high, gain, dq_max, lo_out, hi_out):
    """The joints' dq bounds (rad per control period, see `StackController.joint_bounds`), lb
    into ``lo_out`` and ub into ``hi_out``, for the joints at qpos addresses `joint_qpos`.
    Compiled: in NumPy these are ~8 small calls per control step, each paying more dispatch than
    arithmetic (docs/performance.md)."""
    for i in range(joint_qpos.size):
        qi = q[joint_qpos[i]]
        hi = min(gain * (q_high[i] - qi), dq_max[i])
        hi_out[i] = hi
        lo_out[i] = min(max(gain * (q_low[i] - qi), -dq_max[i]), hi)
