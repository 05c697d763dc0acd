"""The robot's reach under the default stack's own constraints: the lowest palm Z at a palm X.

``python -m bench.reach`` (``make reach``) writes ``docs/results/reach.md`` and ``reach.csv``:
for each palm X of a grid (conf/reach.yaml), the lowest height both palms can reach together,
solved as a nonlinear program on the project's own robot model, with and without a cap on the
torso pitch, with the hands' Y as the stack treats it and with it held. `grasp_target` turns
the result into the task's grasp target (X = 0.20 m, Z halfway between the grasp threshold and
the lowest reachable palm Z there).

Units: metres and radians (degrees where named). World frame: X forward, Y left, Z up, origin
on the floor midway between the soles.

Everything the constraints depend on is read at run time from the composed run config, through
the objects a run builds (`bench.pipeline.build`): the robot (its model, initial posture and
static servo sag) and the controller bound to it (its stack, tasks and joint limits). The
program, over the floating base's position and the joints the controller moves:

- every task on a level above the hands' holds what it holds in a roll-out: a `FrameTask` its
  frame's position and/or orientation (the feet: both soles' 6-D pose; the waist: the root
  link's orientation), a `PositionTask` its axes that follow no reference (the waist's Z follows
  one: free), a `PostureTask` its joints (the head); the root orientation held fixes the base's
  quaternion at its initial value (checked by forward kinematics);
- joints whose speed bound is 0 (`controller.velocity_limits`: the wrists) at their initial angles;
- every joint inside the controller's own limits, ``controller._q_low``/``_q_high`` (the model's
  ranges less ``position_margin`` and, with ``sag_margin``, the robot's ``static_sag``), exactly
  as `StackController.bind` computed them; the capped variant also torso_pitch <= the cap;
- the whole-body CoM's ground projection at least ``reach.com_margin`` inside the support
  polygon, the convex hull of the sole boxes' bottom faces at the initial posture (the soles do
  not move), as `bench.robot.support` computes it for the roll-outs' plan_com_support_margin_min;
- both palms (the sites of the hand tasks' frames) at the given X; their other task axes that
  follow no reference held at their initial values (a hand task over x, y, z holds Y; over x, z
  leaves it free); the "Y held" variant holds Y whatever the stack does;
- objective: the higher of the two palms' Z (epigraph variable t >= z_l, t >= z_r), minimized.

SLSQP (scipy) with analytic Jacobians (MuJoCo's mj_jacSite, mj_jacSubtreeCom) from several
starting postures (conf/reach.yaml) and from the neighbouring X's solutions; the best verified
solution is kept. A solution is verified by forward kinematics: every constraint within
``reach.tolerance`` (1e-6 m or rad).
"""

from __future__ import annotations

import csv
import ctypes
import math
import subprocess
import sys
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import mujoco
import numpy as np
from omegaconf import DictConfig, OmegaConf
from scipy.optimize import minimize

from bench.config import CONF_DIR, PROJECT_DIR, load_config, load_file
from bench.errors import BenchError
from bench.robot.support import support_polygon

CONFIG_FILE = CONF_DIR / "reach.yaml"
AXES = "xyz"


# --------------------------------------------------------------------------------------------
# configuration


def load_settings(overrides: Sequence[str] = ()) -> DictConfig:
    """conf/reach.yaml with dotted overrides (``reach.x.step=0.025``); returns its ``reach`` node.

    Raises:
        BenchError: a malformed override or a value out of range, naming its key.
    """
    cfg = load_file(CONFIG_FILE, overrides)
    s = cfg.reach
    g = s.x
    if not (float(g.step) > 0 and float(g.stop) >= float(g.start)):
        raise BenchError(f"reach.x: expected start <= stop and step > 0 (m), got {OmegaConf.to_container(g)}")
    for key in ("com_margin", "tolerance", "binding_tolerance", "min_room", "spare"):
        if not float(s[key]) >= 0:
            raise BenchError(f"reach.{key}: expected a number >= 0, got {s[key]}")
    if not 0 < float(s.torso_cap_deg) < 180:
        raise BenchError(f"reach.torso_cap_deg: expected degrees in (0, 180), got {s.torso_cap_deg}")
    return s


def x_grid(settings: DictConfig) -> np.ndarray:
    """The palm X values (m) of ``reach.x``, both ends included, rounded to 0.1 mm."""
    start, stop, step = float(settings.x.start), float(settings.x.stop), float(settings.x.step)
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    return np.round(start + step * np.arange(n), 4)


BLAS_THREADS = (("scipy_openblas_set_num_threads64_", "scipy_openblas_get_num_threads64_"),  # NumPy's
                ("scipy_openblas_set_num_threads", "scipy_openblas_get_num_threads"),  # SciPy's
                ("openblas_set_num_threads", "openblas_get_num_threads"))  # a system OpenBLAS


@contextmanager
def single_threaded_blas() -> Iterator[None]:
    """OpenBLAS on one thread inside the block (restored after), for every OpenBLAS the process
    has loaded (NumPy's, SciPy's; found in /proc/self/maps, Linux). SLSQP's small dense steps
    (27 variables) run ~15x slower on OpenBLAS's threads on a busy 2-core machine than on one
    (measured). No-op where no such library or symbol is found; the numbers do not change."""
    libs: list[tuple[Any, Any]] = []
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as f:
            paths = sorted({line.split()[-1] for line in f if "openblas" in line.lower() and "/" in line})
    except OSError:
        paths = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for set_name, get_name in BLAS_THREADS:
            setter, getter = getattr(lib, set_name, None), getattr(lib, get_name, None)
            if setter is not None and getter is not None:
                libs.append((setter, int(getter())))
                setter(1)
                break
    try:
        yield
    finally:
        for setter, n in libs:
            setter(n)


# --------------------------------------------------------------------------------------------
# the program


@dataclass(frozen=True)
class Variant:
    """Which program: the hands' Y held at its initial value (True) or free (False); the torso
    pitch capped (rad) or not (None). `Reach.stack_variant` gives the stack's own choice."""

    hold_y: bool = False
    torso_cap: float | None = None

    @property
    def name(self) -> str:
        return ("y_held" if self.hold_y else "y_free") + ("_torso_capped" if self.torso_cap is not None else "")


@dataclass
class Solution:
    """One solved program at one palm X (m).

    Attributes:
        z: the higher palm's Z (m, world) at the solution, i.e. the lowest both palms reach.
        palms: the palms' world positions (2, 3), in ``Reach.hands`` order (m).
        qpos: the robot's configuration (MuJoCo qpos: base position m, quaternion, joints rad).
        success, status, message, nit: SLSQP's verdict on the kept run.
        start: which start the kept run came from.
        violation: the largest constraint violation by forward kinematics (m or rad).
        verified: violation <= reach.tolerance.
        com_margin: the CoM projection's distance inside the support polygon (m).
        com_edge: the polygon edge nearest the CoM (front, heel, left, right or a corner).
        binding: joints at a limit, as ``name>=lo`` / ``name<=hi`` with the angle in degrees.
        runs, runs_verified: starts tried, and those ending verified.
    """

    x: float
    variant: Variant
    z: float
    palms: np.ndarray
    qpos: np.ndarray
    success: bool
    status: int
    message: str
    nit: int
    start: str
    violation: float
    verified: bool
    com_margin: float
    com_edge: str
    binding: list[str] = field(default_factory=list)
    torso_pitch: float = 0.0
    root_z: float = 0.0
    runs: int = 0
    runs_verified: int = 0


def _inv_left_jacobian(phi: np.ndarray) -> np.ndarray:
    """SO(3)'s inverse left Jacobian at rotation vector phi (rad): d(phi)/dt = J^-1 omega for
    R = exp([phi]) R0 and world angular velocity omega."""
    x, y, z = float(phi[0]), float(phi[1]), float(phi[2])
    t2 = x * x + y * y + z * z
    if t2 < 1e-12:
        c = 1.0 / 12.0
    else:
        t = math.sqrt(t2)
        c = 1.0 / t2 - (1.0 + math.cos(t)) / (2.0 * t * math.sin(t))
    # I - [phi]x / 2 + c [phi]x^2, with [phi]x^2 = phi phi^T - |phi|^2 I
    return np.array([[1.0 + c * (x * x - t2), 0.5 * z + c * x * y, -0.5 * y + c * x * z],
                     [-0.5 * z + c * x * y, 1.0 + c * (y * y - t2), 0.5 * x + c * y * z],
                     [0.5 * y + c * x * z, -0.5 * x + c * y * z, 1.0 + c * (z * z - t2)]])


def _rotation_error(xmat: np.ndarray, target_quat: np.ndarray) -> np.ndarray:
    """The world rotation vector (rad) of R R0^T, R from `xmat` (9,), R0 from `target_quat`."""
    quat, inv, diff, vel = np.zeros(4), np.zeros(4), np.zeros(4), np.zeros(3)
    mujoco.mju_mat2Quat(quat, xmat)
    mujoco.mju_negQuat(inv, target_quat)
    mujoco.mju_mulQuat(diff, quat, inv)
    mujoco.mju_quat2Vel(vel, diff, 1.0)
    return vel


@dataclass
class _Hold:
    """A site held: its position along `axes` and, with `orientation`, its orientation."""

    label: str
    site: int
    axes: np.ndarray
    orientation: bool
    pos0: np.ndarray
    quat0: np.ndarray


class Reach:
    """The reach program on a robot and a controller bound to it (the pipeline's own).

    Args:
        robot: the `bench.robot.model.Robot` a run builds.
        controller: the controller the run built and bound to `robot` (its `model`, `levels`,
            ``_q_low``/``_q_high``, ``_dq_max``, ``joint_qpos``, ``joint_dof``).
        settings: conf/reach.yaml's ``reach`` node (`load_settings`).
    """

    def __init__(self, robot: Any, controller: Any, settings: DictConfig):
        self.robot, self.controller, self.settings = robot, controller, settings
        m = controller.model  # the controller's copy: its kinematics, without the box (zero payload)
        self.model, self.data = m, mujoco.MjData(m)
        self.q0 = np.array(robot.qpos0, dtype=float)
        self.data.qpos[:] = self.q0
        mujoco.mj_forward(m, self.data)
        self.joints = list(robot.joints)
        self.hands = list(settings.hands)
        self.margin = float(settings.com_margin)
        self.tol = float(settings.tolerance)
        free = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        if len(free) != 1:
            raise BenchError(f"reach: expected one floating base (free joint), found {len(free)}")
        self.base_qpos = int(m.jnt_qposadr[free[0]])
        self.base_dof = int(m.jnt_dofadr[free[0]])
        self.base_body = int(m.jnt_bodyid[free[0]])

        # Joints: the controller's limits, in the robot's joint order.
        qadr = np.asarray(controller.joint_qpos, dtype=np.intp)
        dadr = np.asarray(controller.joint_dof, dtype=np.intp)
        self.q_low = np.array(controller._q_low, dtype=float)
        self.q_high = np.array(controller._q_high, dtype=float)
        held = set(np.flatnonzero(np.asarray(controller._dq_max) == 0).tolist())
        self.held_reasons: dict[str, str] = {self.joints[i]: "speed bound 0" for i in held}

        # What the levels above the hands' hold (see the module docstring).
        hand_level = next((k for k, level in enumerate(controller.levels)
                           if any(t.name == self.hands[0] for t in level)), None)
        if hand_level is None:
            raise BenchError(f"reach.hands: no task named {self.hands[0]!r} in the stack")
        self.holds: list[_Hold] = []
        self.com_holds: list[int] = []
        self.base_orientation_held = False
        self.base_frames: list[tuple[str, int, np.ndarray]] = []  # held orientations fixed with the base
        qadr_index = {int(a): i for i, a in enumerate(qadr)}
        for level in controller.levels[:hand_level]:
            for task in level:
                kind = type(task).__name__
                if kind == "FrameTask":
                    pos, ori = (bool(h) for h in task.holds)
                    if ori and self._rigid_with_base(int(task.site_id)):
                        self.base_orientation_held = True  # the base quaternion is fixed instead
                        quat = np.zeros(4)
                        mujoco.mju_mat2Quat(quat, self.data.site_xmat[int(task.site_id)])
                        self.base_frames.append((f"{task.name} (orientation)", int(task.site_id), quat))
                        ori = False
                    if pos or ori:
                        self._add_hold(f"{task.name}", int(task.site_id), [0, 1, 2] if pos else [], ori)
                elif kind == "PositionTask":
                    axes = [int(a) for a in task.axes if AXES[int(a)] not in task.follow]
                    if axes:
                        self._add_hold(task.name, int(task.site_id), axes, False)
                elif kind == "PostureTask":
                    for a in task.joint_qpos:
                        i = qadr_index[int(a)]
                        held.add(i)
                        self.held_reasons.setdefault(self.joints[i], f"task {task.name}")
                elif kind == "ComTask":
                    self.com_holds += [int(a) for a in task.axes if AXES[int(a)] not in task.follow]
                else:
                    raise BenchError(f"reach: task {task.name!r} ({kind}) above the hands: the reach program "
                                     "knows FrameTask, PositionTask, PostureTask and ComTask")
        if not self.base_orientation_held:
            raise BenchError("reach: no task above the hands holds the root link's orientation; the reach "
                             "program fixes the base quaternion and needs that task")

        # The hands: their sites, the axes the stack holds besides X (Y if the task has it and
        # follows no reference for it), the palm X equality and the objective's Z.
        self.palm_sites: list[int] = []
        self.hand_held_axes: list[list[int]] = []
        self.hand_axes: dict[str, list[str]] = {}
        for name in self.hands:
            task = next((t for t in controller.levels[hand_level] if t.name == name), None)
            if task is None or type(task).__name__ != "PositionTask":
                raise BenchError(f"reach.hands: expected a PositionTask {name!r} on the hands' level")
            letters = [AXES[int(a)] for a in task.axes]
            if "x" not in letters or "z" not in letters:
                raise BenchError(f"task {name}.axes: the reach program needs x and z among them, got {letters}")
            self.palm_sites.append(int(task.site_id))
            self.hand_axes[name] = letters
            self.hand_held_axes.append([AXES.index(a) for a in letters if a not in ("x", "z") and a not in task.follow])
        holds_y = {1 in held_axes for held_axes in self.hand_held_axes}
        if len(holds_y) != 1:
            raise BenchError(f"reach.hands: the hand tasks treat Y differently ({self.hand_held_axes}); the reach "
                             "program holds both palms' Y or neither")
        self.stack_holds_y = holds_y.pop()
        self.palm0 = np.array([self.data.site_xpos[s] for s in self.palm_sites])

        # Variables: v = [t, base position (3), the joints the controller moves].
        self.free = np.array([i for i in range(len(self.joints)) if i not in held], dtype=np.intp)
        self.held = np.array(sorted(held), dtype=np.intp)
        self.var_qpos = qadr[self.free]
        self.cols = np.concatenate([np.arange(self.base_dof, self.base_dof + 3), dadr[self.free]]).astype(np.intp)
        self.n = 1 + self.cols.size
        for i in self.held:
            q = self.q0[qadr[i]]
            if not self.q_low[i] - 1e-12 <= q <= self.q_high[i] + 1e-12:
                raise BenchError(f"reach: held joint {self.joints[i]} starts outside the controller's limits")
        self.torso = self.joints.index(str(settings.torso_joint))

        # The support polygon: the hull of the support geoms' bottom faces, world XY, as the
        # roll-outs' plan_com_support_margin_min computes it (bench.robot.support), written as
        # half-planes: the CoM's distance inside edge i is normals[i] . c + offsets[i].
        self.polygon = support_polygon(m, self.data, [str(g) for g in settings.support_geoms])  # counter-clockwise
        edges = np.roll(self.polygon, -1, axis=0) - self.polygon
        self.normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1) / np.linalg.norm(edges, axis=1)[:, None]  # inward
        self.offsets = -np.sum(self.normals * self.polygon, axis=1)
        self.com0 = self.data.subtree_com[1].copy()
        self._key: bytes | None = None
        self._buf: dict[bool, tuple[np.ndarray, ...]] = {}
        self._jp, self._jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))

    # -- structure ----------------------------------------------------------------------------

    def _rigid_with_base(self, site: int) -> bool:
        """Whether a site moves rigidly with the floating base (no joint between them)."""
        b = int(self.model.site_bodyid[site])
        while b != self.base_body:
            if b == 0 or self.model.body_jntnum[b] > 0:
                return False
            b = int(self.model.body_parentid[b])
        return True

    def _add_hold(self, label: str, site: int, axes: Sequence[int], orientation: bool) -> None:
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, self.data.site_xmat[site])
        self.holds.append(_Hold(label, site, np.asarray(axes, dtype=np.intp), orientation,
                                self.data.site_xpos[site].copy(), quat))

    def qpos(self, v: np.ndarray) -> np.ndarray:
        """The configuration (qpos) of variables v: base quaternion and held joints initial."""
        q = self.q0.copy()
        q[self.base_qpos:self.base_qpos + 3] = v[1:4]
        q[self.var_qpos] = v[4:]
        return q

    def variables(self, qpos: np.ndarray) -> np.ndarray:
        """Variables v of a configuration (t: the higher palm's Z there)."""
        self._forward(qpos)
        t = max(float(self.data.site_xpos[s][2]) for s in self.palm_sites)
        return np.concatenate([[t], qpos[self.base_qpos:self.base_qpos + 3], qpos[self.var_qpos]])

    def _forward(self, qpos: np.ndarray) -> None:
        self.data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)

    # -- constraint functions -----------------------------------------------------------------

    def _buffers(self, hold_y: bool) -> tuple[np.ndarray, ...]:
        """The constraint rows' buffers of a variant (built once): values and full Jacobians
        (nv columns) of the equalities and inequalities, and their Jacobians over the variables."""
        if hold_y not in self._buf:
            nv = self.model.nv
            n_eq = sum(h.axes.size + 3 * h.orientation for h in self.holds) + len(self.com_holds) \
                + len(self.palm_sites) * (1 + hold_y)
            n_in = len(self.palm_sites) + len(self.offsets)
            jin = np.zeros((n_in, self.n))
            jin[: len(self.palm_sites), 0] = 1.0  # t >= z
            self._buf[hold_y] = (np.zeros(n_eq), np.zeros((n_eq, nv)), np.zeros((n_eq, self.n)),
                                 np.zeros(n_in), np.zeros((n_in, nv)), jin)
        return self._buf[hold_y]

    def _evaluate(self, v: np.ndarray, variant: Variant) -> None:
        key = v.tobytes() + bytes([variant.hold_y])
        if key == self._key:
            return
        self._forward(self.qpos(v))
        d, m, jp, jr = self.data, self.model, self._jp, self._jr
        eq, jeq_full, jeq, ineq, jin_full, jin = self._buffers(variant.hold_y)
        r = 0
        for h in self.holds:
            mujoco.mj_jacSite(m, d, jp, jr, h.site)
            na = h.axes.size
            if na:
                eq[r:r + na] = d.site_xpos[h.site][h.axes] - h.pos0[h.axes]
                jeq_full[r:r + na] = jp[h.axes]
                r += na
            if h.orientation:
                phi = _rotation_error(d.site_xmat[h.site], h.quat0)
                eq[r:r + 3] = phi
                jeq_full[r:r + 3] = _inv_left_jacobian(phi) @ jr
                r += 3
        if self.com_holds:
            mujoco.mj_jacSubtreeCom(m, d, jp, 1)
            nc = len(self.com_holds)
            eq[r:r + nc] = d.subtree_com[1][self.com_holds] - self.com0[self.com_holds]
            jeq_full[r:r + nc] = jp[self.com_holds]
            r += nc
        for k, site in enumerate(self.palm_sites):
            mujoco.mj_jacSite(m, d, jp, jr, site)
            pos = d.site_xpos[site]
            eq[r] = pos[0] - self.target_x
            jeq_full[r] = jp[0]
            r += 1
            if variant.hold_y:
                eq[r] = pos[1] - self.palm0[k][1]
                jeq_full[r] = jp[1]
                r += 1
            ineq[k] = v[0] - pos[2]
            jin_full[k] = -jp[2]
        mujoco.mj_jacSubtreeCom(m, d, jp, 1)
        npalm = len(self.palm_sites)
        ineq[npalm:] = self.normals @ d.subtree_com[1][:2] + self.offsets - self.margin
        jin_full[npalm:] = self.normals @ jp[:2]
        jeq[:, 1:] = jeq_full[:, self.cols]
        jin[:, 1:] = jin_full[:, self.cols]
        self._eq, self._jeq, self._ineq, self._jineq = eq, jeq, ineq, jin
        self._key = key

    def bounds(self, variant: Variant) -> list[tuple[float | None, float | None]]:
        """Variable bounds: t and the base free, the joints inside the controller's limits (rad)."""
        high = self.q_high.copy()
        if variant.torso_cap is not None:
            high[self.torso] = min(high[self.torso], variant.torso_cap)
        return [(None, None)] * 4 + [(float(lo), float(hi))
                                     for lo, hi in zip(self.q_low[self.free], high[self.free], strict=True)]

    def stack_variant(self, torso_cap: float | None = None) -> Variant:
        """The stack's own program: the hands' Y held if their tasks hold it (an axis of theirs
        following no reference), free if not; the torso capped at `torso_cap` (rad) or not."""
        return Variant(self.stack_holds_y, torso_cap)

    # -- solving ------------------------------------------------------------------------------

    def start(self, joints: Mapping[str, float]) -> np.ndarray:
        """The configuration of a start: the initial posture with `joints` (name -> rad) set;
        the controller-held joints stay initial."""
        q = self.q0.copy()
        for name, value in joints.items():
            i = self.joints.index(str(name))
            if i in self.free:
                q[self.controller.joint_qpos[i]] = float(value)
        return q

    def starts(self) -> dict[str, np.ndarray]:
        """The configured starting configurations (name -> qpos): ``reach.starts``' postures, then
        ``reach.random_starts.count`` postures drawn uniformly inside the controller's limits
        (NumPy's default_rng(``reach.random_starts.seed``): the same every run)."""
        out = {str(name): self.start(cast(Mapping[str, float], OmegaConf.to_container(j)) if j else {})
               for name, j in self.settings.starts.items()}
        spec = self.settings.get("random_starts") or {"count": 0, "seed": 0}
        rng = np.random.default_rng(int(spec["seed"]))
        lo, hi = self.q_low[self.free], self.q_high[self.free]
        for k in range(int(spec["count"])):
            q = self.q0.copy()
            q[self.var_qpos] = lo + rng.random(lo.size) * (hi - lo)
            out[f"random{k}"] = q
        return out

    def solve(self, x: float, variant: Variant, starts: Mapping[str, np.ndarray]) -> Solution:
        """The lowest palm Z at palm X = `x` (m) for `variant`, from each start configuration
        (name -> qpos); the best verified run is kept (the least violating one if none verifies)."""
        self.target_x = float(x)
        self._key = None
        bounds = self.bounds(variant)
        lo = np.array([b[0] if b[0] is not None else -np.inf for b in bounds])
        hi = np.array([b[1] if b[1] is not None else np.inf for b in bounds])
        best: Solution | None = None
        runs = verified = 0
        with single_threaded_blas():
            for name, qpos in starts.items():
                best, ok = self._run(name, qpos, x, variant, bounds, lo, hi, best)
                runs += 1
                verified += int(ok)
        assert best is not None
        best.runs, best.runs_verified = runs, verified
        return best

    def _run(self, name: str, qpos: np.ndarray, x: float, variant: Variant, bounds: list[Any], lo: np.ndarray,
             hi: np.ndarray, best: Solution | None) -> tuple[Solution, bool]:
        """One SLSQP run from configuration `qpos`; returns the better of its solution and
        `best`, and whether the run verified."""
        opts = self.settings.solver
        v0 = np.clip(self.variables(qpos), lo, hi)
        v0[0] = self.variables(self.qpos(v0))[0]
        cons = [
            {"type": "eq", "fun": lambda v: self._value(v, variant, "eq"),
             "jac": lambda v: self._value(v, variant, "jeq")},
            {"type": "ineq", "fun": lambda v: self._value(v, variant, "ineq"),
             "jac": lambda v: self._value(v, variant, "jineq")},
        ]
        e0 = np.zeros(self.n)
        e0[0] = 1.0
        res = minimize(lambda v: float(v[0]), v0, jac=lambda v: e0, bounds=bounds, constraints=cons,
                       method=str(opts.method), options={"maxiter": int(opts.maxiter), "ftol": float(opts.ftol)})
        sol = self.check(np.asarray(res.x), x, variant)
        sol.success, sol.status, sol.message = bool(res.success), int(res.status), str(res.message)
        sol.nit, sol.start = int(getattr(res, "nit", 0)), name
        if best is None or (sol.verified, -sol.z if sol.verified else -sol.violation) > (
                best.verified, -best.z if best.verified else -best.violation):
            return sol, sol.verified
        return best, sol.verified

    def _value(self, v: np.ndarray, variant: Variant, what: str) -> np.ndarray:
        """A constraint block at v (a copy: the buffers are refilled at the next point)."""
        self._evaluate(v, variant)
        return cast(np.ndarray, getattr(self, "_" + what)).copy()

    def check(self, v: np.ndarray, x: float, variant: Variant) -> Solution:
        """Forward kinematics of variables v: every constraint's violation, the binding joints,
        the CoM margin. The base quaternion and the held joints are set, not solved: their
        frames are checked too (the root orientation, the head, the wrists)."""
        qpos = self.qpos(v)
        self._forward(qpos)
        d = self.data
        viol = [0.0]
        for h in self.holds:
            viol.append(float(np.max(np.abs(d.site_xpos[h.site][h.axes] - h.pos0[h.axes]), initial=0.0)))
            if h.orientation:
                viol.append(float(np.linalg.norm(_rotation_error(d.site_xmat[h.site], h.quat0))))
        # the root orientation (fixed through the base quaternion): every rigidly attached held frame
        for _, site, quat in self.base_frames:
            viol.append(float(np.linalg.norm(_rotation_error(d.site_xmat[site], quat))))
        if self.com_holds:
            viol.append(float(np.max(np.abs(d.subtree_com[1][self.com_holds] - self.com0[self.com_holds]))))
        palms = np.array([d.site_xpos[s].copy() for s in self.palm_sites])
        for k in range(len(self.palm_sites)):
            viol.append(abs(palms[k][0] - x))
            for a in [1] if variant.hold_y else []:
                viol.append(abs(palms[k][a] - self.palm0[k][a]))
        q = qpos[self.controller.joint_qpos]
        high = self.q_high.copy()
        if variant.torso_cap is not None:
            high[self.torso] = min(high[self.torso], variant.torso_cap)
        viol.append(float(np.max(np.maximum(self.q_low - q, q - high))))
        viol.append(float(np.max(np.abs(q[self.held] - self.q0[self.controller.joint_qpos][self.held]), initial=0.0)))
        inside = self.normals @ d.subtree_com[1][:2] + self.offsets
        com_margin = float(inside.min())
        viol.append(self.margin - com_margin)
        violation = max(viol)
        tol = float(self.settings.binding_tolerance)
        binding = []
        for i in self.free:
            if q[i] - self.q_low[i] <= tol:
                binding.append(f"{self.joints[i]}>={math.degrees(self.q_low[i]):.1f}")
            if high[i] - q[i] <= tol:
                cap = " (cap)" if i == self.torso and variant.torso_cap is not None and high[i] < self.q_high[i] else ""
                binding.append(f"{self.joints[i]}<={math.degrees(high[i]):.1f}{cap}")
        return Solution(x=float(x), variant=variant, z=float(palms[:, 2].max()), palms=palms, qpos=qpos,
                        success=False, status=-1, message="", nit=0, start="", violation=violation,
                        verified=violation <= self.tol, com_margin=com_margin,
                        com_edge=self._edge_name(inside, tol), binding=binding,
                        torso_pitch=float(q[self.torso]), root_z=float(qpos[self.base_qpos + 2]))

    def _edge_name(self, inside: np.ndarray, tol: float) -> str:
        """The polygon edges within `tol` of the nearest one, named by their outward normal."""
        names = []
        for i in np.flatnonzero(inside <= inside.min() + tol):
            nx, ny = -self.normals[i]  # outward
            names.append(("front" if nx > 0 else "heel") if abs(nx) >= abs(ny) else ("left" if ny > 0 else "right"))
        return "+".join(sorted(set(names)))

    def sweep(self, xs: Sequence[float], variant: Variant) -> list[Solution]:
        """`solve` at each X of `xs` (m) from the configured starts, then (up to two passes) from
        the neighbouring X's best solutions: a neighbour's posture that reaches lower carries over."""
        base = self.starts()
        sols = [self.solve(x, variant, base) for x in xs]
        for _ in range(2):  # neighbours, forward and back: the continuation
            changed = False
            for k, x in enumerate(xs):
                near = {f"x={sols[j].x:.3f}": sols[j].qpos for j in (k - 1, k + 1)
                        if 0 <= j < len(xs) and sols[j].verified}
                if not near:
                    continue
                s = self.solve(x, variant, near)
                if s.verified and (not sols[k].verified or s.z < sols[k].z - 1e-9):
                    s.runs += sols[k].runs
                    s.runs_verified += sols[k].runs_verified
                    sols[k], changed = s, True
                else:
                    sols[k].runs += s.runs
                    sols[k].runs_verified += s.runs_verified
            if not changed:
                break
        return sols


# --------------------------------------------------------------------------------------------
# building from the run config


def build_reach(overrides: Sequence[str] = (), settings: DictConfig | None = None,
                cfg: DictConfig | None = None) -> Reach:
    """The reach program for the run config composed from `overrides` (or `cfg`), built exactly
    as a run builds it (`bench.pipeline.build`), with conf/reach.yaml's settings."""
    from bench.pipeline import build

    cfg = load_config(overrides) if cfg is None else cfg
    problem, _ = build(cfg)
    return Reach(problem.rollout.robot, problem.rollout.controller,
                 load_settings() if settings is None else settings)


def variants(settings: DictConfig) -> dict[str, Variant]:
    """The four programs: the hands' Y free or held, the torso free or capped."""
    cap = math.radians(float(settings.torso_cap_deg))
    return {v.name: v for v in (Variant(False, None), Variant(False, cap), Variant(True, None), Variant(True, cap))}


def lowest_palm_z(reach: Reach, x: float, variant: Variant | None = None) -> Solution:
    """The lowest palm Z (m) at palm X = `x` (m) for `variant` (default: the stack's, torso free),
    from the configured starts only (no neighbours): what the test and `grasp_target` use."""
    return reach.solve(float(x), variant or reach.stack_variant(), reach.starts())


def grasp_target(config: DictConfig | None = None, settings: DictConfig | None = None,
                 reach: Reach | None = None) -> tuple[float, float]:
    """The task's grasp target (m, world): X = ``reach.grasp_x`` (0.20), Z halfway between the
    grasp threshold ``task.grasp_region.z_max`` (0.30) and the lowest palm Z reachable at that X
    (the stack's hand axes, torso free), for the run config `config` (default: the default one).

    Raises:
        BenchError: the reach leaves less than ``reach.min_room`` (0.02 m) below the threshold
            (then no target is placed), or no solution verifies.
    """
    config = load_config() if config is None else config
    settings = load_settings() if settings is None else settings
    reach = build_reach(cfg=config, settings=settings) if reach is None else reach
    x = float(settings.grasp_x)
    sol = lowest_palm_z(reach, x)
    if not sol.verified:
        raise BenchError(f"reach: no verified solution at X = {x} m (violation {sol.violation:.2e})")
    z_max = float(config.task.grasp_region.z_max)
    room = z_max - sol.z
    if room < float(settings.min_room):
        raise BenchError(f"reach: the lowest palm Z at X = {x} m is {sol.z:.4f} m, {room * 100:.1f} cm below "
                         f"the grasp threshold {z_max} m (less than reach.min_room = {settings.min_room} m): "
                         "no grasp target inside the reach with margin")
    return x, round(0.5 * (z_max + sol.z), 4)


# --------------------------------------------------------------------------------------------
# the report


def _code_version(settings: DictConfig) -> str:
    """``reach.code_version`` if set, else the project's git commit (and whether the working
    tree has uncommitted changes to tracked files)."""
    if settings.get("code_version"):
        return str(settings.code_version)
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=PROJECT_DIR, capture_output=True,
                              text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=PROJECT_DIR,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"
    return head + (" with uncommitted changes to tracked files" if dirty else "")


CSV_COLUMNS = ("x", "variant", "stack", "hold_y", "torso_cap_deg", "z_min", "z_l", "z_r", "y_l", "y_r", "root_z",
               "torso_pitch_deg", "com_margin", "com_edge", "binding_joints", "violation", "verified",
               "solver_success", "solver_status", "solver_message", "nit", "start", "runs", "runs_verified")


def csv_rows(reach: Reach, results: Mapping[str, list[Solution]]) -> list[dict[str, Any]]:
    """reach.csv's rows: one per (X, variant); lengths in m, angles in degrees."""
    rows = []
    for name, sols in results.items():
        for s in sols:
            cap = s.variant.torso_cap
            rows.append({
                "x": f"{s.x:.4f}", "variant": name, "stack": int(s.variant.hold_y == reach.stack_holds_y),
                "hold_y": int(s.variant.hold_y),
                "torso_cap_deg": "" if cap is None else f"{math.degrees(cap):.1f}",
                "z_min": f"{s.z:.4f}", "z_l": f"{s.palms[0, 2]:.4f}", "z_r": f"{s.palms[1, 2]:.4f}",
                "y_l": f"{s.palms[0, 1]:.4f}", "y_r": f"{s.palms[1, 1]:.4f}", "root_z": f"{s.root_z:.4f}",
                "torso_pitch_deg": f"{math.degrees(s.torso_pitch):.2f}", "com_margin": f"{s.com_margin:.4f}",
                "com_edge": s.com_edge, "binding_joints": " ".join(s.binding), "violation": f"{s.violation:.1e}",
                "verified": int(s.verified), "solver_success": int(s.success), "solver_status": s.status,
                "solver_message": s.message, "nit": s.nit, "start": s.start, "runs": s.runs,
                "runs_verified": s.runs_verified,
            })
    return rows


def _mark(s: Solution) -> str:
    return f"{s.z:.3f}" + ("" if s.verified else " (unverified)")


def _joint(binding: str) -> str:
    return binding.split("<")[0].split(">")[0]


def report(reach: Reach, results: Mapping[str, list[Solution]], cfg: DictConfig, command: str,
           wall_s: float, target: tuple[float, float] | str) -> str:
    """reach.md: the table, the grasp target, the binding constraints, the solver, the program."""
    st = reach.settings
    c = reach.controller
    cap = float(st.torso_cap_deg)
    vs = variants(st)
    stack_y, other_y = ("held", "free") if reach.stack_holds_y else ("free", "held")
    order = [f"y_{stack_y}", f"y_{stack_y}_torso_capped", f"y_{other_y}", f"y_{other_y}_torso_capped"]
    assert set(order) == set(vs)
    stack_sols = results[order[0]]
    gx = float(st.grasp_x)
    lines = [
        "# Reach: the lowest palm Z at a palm X",
        "",
        f"Made by `{command}` ({wall_s:.0f} s) at code version {_code_version(st)}; every number is also in "
        "`reach.csv` beside this file (one row per X and program). Units: metres, degrees where named; world "
        "frame X forward, Y left, Z up, origin on the floor midway between the soles.",
        "",
        f"Stack `{cfg.controller.stack}`; the hand tasks' axes "
        + ", ".join(f"{h} {reach.hand_axes[h]}" for h in reach.hands)
        + f": the stack's hands' Y is **{stack_y}**. Lowest palm Z = the higher of the two palms' Z, both palms "
        "at the row's X.",
        "",
        f"| palm X | Y {stack_y} (the stack's), torso free | Y {stack_y} (the stack's), torso ≤ {cap:g}° "
        f"| Y {other_y}, torso free | Y {other_y}, torso ≤ {cap:g}° | binding joints (the stack's, torso free) "
        "| CoM margin (nearest edge) |",
        "|---|---|---|---|---|---|---|",
    ]
    for k, s in enumerate(stack_sols):
        row = [results[n][k] for n in order]
        lines.append(f"| {s.x:.3f} | " + " | ".join(_mark(r) for r in row)
                     + f" | {', '.join(s.binding) or '—'} | {s.com_margin:.4f} ({s.com_edge}) |")
    at = {n: next((s for s in results[n] if abs(s.x - gx) < 1e-9), None) for n in order}
    lines += ["", "## The grasp target (issue 24, item 4)", ""]
    if isinstance(target, str):
        lines.append(f"No target: {target}")
    else:
        lines.append(f"`bench.reach.grasp_target()`: **X = {target[0]:.2f} m, Z = {target[1]:.4f} m**, halfway "
                     f"between the grasp threshold task.grasp_region.z_max = {float(cfg.task.grasp_region.z_max):g} m "
                     f"and the lowest palm Z at X = {gx:.2f} m with the stack's hand axes and the torso free: "
                     f"{2 * target[1] - float(cfg.task.grasp_region.z_max):.4f} m, i.e. "
                     f"{(float(cfg.task.grasp_region.z_max) - target[1]) * 100:.1f} cm of spare below the target "
                     f"(the test asks ≥ {float(st.spare) * 100:g} cm). Not applied anywhere by this tool.")
    if all(at.values()):
        a = {n: cast(Solution, at[n]) for n in order}
        lines += ["", f"At X = {gx:.2f} m: " + "; ".join(
            f"{n}: {a[n].z:.4f} m (palms' Y {a[n].palms[0, 1]:+.3f}/{a[n].palms[1, 1]:+.3f}, root Z "
            f"{a[n].root_z:.3f}, torso pitch {math.degrees(a[n].torso_pitch):.1f}°)" for n in order) + "."]
    lines += ["", "## Binding constraints", ""]
    for n in order:
        sols = results[n]
        every = sorted(set.intersection(*(set(s.binding) for s in sols)))
        some = sorted({b for s in sols for b in s.binding} - set(every))
        margins = [s.com_margin for s in sols]
        on_margin = [f"{s.x:.3f} ({s.com_edge})" for s in sols if s.com_margin - reach.margin <= float(
            st.binding_tolerance)]
        at_n = at[n]
        lines.append(
            f"- **{n}**: at a limit in every row: {', '.join(every) or 'none'}; in some rows: "
            f"{', '.join(some) or 'none'}"
            + (f"; at X = {gx:.2f}: {', '.join(at_n.binding)}" if at_n else "")
            + f". CoM margin {min(margins):.4f}–{max(margins):.4f} m"
            + (f", on the {reach.margin:g} m bound at X = {', '.join(on_margin)}." if on_margin
               else f", never on the {reach.margin:g} m bound."))
    statuses: dict[str, int] = {}
    for sols in results.values():
        for s in sols:
            key = f"status {s.status} ({s.message})"
            statuses[key] = statuses.get(key, 0) + 1
    n_all = sum(len(v) for v in results.values())
    n_ver = sum(s.verified for v in results.values() for s in v)
    worst = max(s.violation for v in results.values() for s in v)
    runs = sum(s.runs for v in results.values() for s in v)
    runs_ok = sum(s.runs_verified for v in results.values() for s in v)
    starts = list(reach.starts())
    lines += [
        "",
        "## Solver",
        "",
        f"scipy.optimize.minimize {st.solver.method} (ftol {float(st.solver.ftol):g}, maxiter "
        f"{int(st.solver.maxiter)}), analytic Jacobians (mj_jacSite, mj_jacSubtreeCom; the soles' orientation "
        "error through SO(3)'s inverse left Jacobian). Kept run per cell: "
        + ", ".join(f"{k}: {v}" for k, v in statuses.items())
        + f". {n_ver} of {n_all} cells verified by forward kinematics (largest violation of any constraint "
        f"{worst:.1e}; tolerance {float(st.tolerance):g} m or rad); {runs_ok} of {runs} runs verified. Each cell "
        f"ran from the starts {', '.join(starts)} and from its neighbours' solutions (two passes), keeping the "
        "lowest verified; each row's kept start, status and iterations are in reach.csv.",
        "",
        "## The program",
        "",
        "Everything below is read at run time from the composed run config, through the objects a run builds "
        "(`bench.pipeline.build`: the robot, and the controller bound to it), on the controller's kinematic copy "
        "(no box; the box weighs from the grasp on). Variables: the floating base's position and every joint the "
        "controller moves.",
        "",
        "- held by the levels above the hands: " + ", ".join(
            f"{h.label} ({'position ' + ''.join(AXES[a] for a in h.axes) if h.axes.size else ''}"
            f"{' and ' if h.axes.size and h.orientation else ''}{'orientation' if h.orientation else ''})"
            for h in reach.holds)
        + (" — the soles' 6-D pose" if reach.holds else "") + "; "
        + ", ".join(f"{label}" for label, _, _ in reach.base_frames)
        + ": the root link's orientation, by fixing the base quaternion at its initial value (checked by FK); "
        "the root's position free (the waist's Z follows a reference: free here);",
        "- joints at their initial angles: " + ", ".join(f"{j} ({why})" for j, why in reach.held_reasons.items())
        + ";",
        f"- every other joint inside the controller's limits: the model's ranges less position_margin = "
        f"{c.position_margin} rad" + (" and each joint's static_sag (sag_margin: true)" if c.sag_margin else "")
        + f", `StackController.bind`'s `_q_low`/`_q_high` (listed below); the capped columns also "
        f"{st.torso_joint} ≤ {cap:g}°;",
        f"- the whole-body CoM's ground projection ≥ {reach.margin:g} m inside the support polygon, the convex "
        f"hull of {', '.join(st.support_geoms)}'s bottom faces at the initial posture: "
        + ", ".join(f"({p[0]:.3f}, {p[1]:.3f})" for p in reach.polygon) + ";",
        f"- both palms ({', '.join(reach.hands)}: the sites of the hand tasks' frames) at the row's X; Y held "
        "columns: each palm's Y at its initial value (" + ", ".join(f"{y:+.4f}" for y in reach.palm0[:, 1])
        + " m); objective: the higher palm's Z, minimized.",
        "",
        "Not in the program, as not in the controller: collisions between the robot's own links (the model has "
        "none: only the soles collide, with the floor), the hands' orientation, the box.",
        "",
        "The controller's limits at this code version (rad): " + ", ".join(
            f"{j} [{lo:.3f}, {hi:.3f}]" for j, lo, hi in zip(reach.joints, reach.q_low, reach.q_high, strict=True)
            if j not in reach.held_reasons) + ".",
    ]
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m bench.reach [reach.KEY=VALUE ...] [run-config overrides ...]``: the table for
    the run config composed from the overrides (conf/config.yaml's defaults without them)."""
    args = list(sys.argv[1:] if argv is None else argv)
    t0 = time.perf_counter()
    try:
        settings = load_settings([a for a in args if a.startswith("reach.")])
        cfg = load_config([a for a in args if not a.startswith("reach.")])
        reach = build_reach(cfg=cfg, settings=settings)
        xs = list(x_grid(settings))
        results = {name: reach.sweep(xs, v) for name, v in variants(settings).items()}
        target: tuple[float, float] | str
        try:
            target = grasp_target(cfg, settings, reach)
        except BenchError as err:
            target = str(err)
        out = Path(str(settings.out_dir))
        out = out if out.is_absolute() else PROJECT_DIR / out
        out.mkdir(parents=True, exist_ok=True)
        with open(out / "reach.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(CSV_COLUMNS))
            w.writeheader()
            w.writerows(csv_rows(reach, results))
        shown = [a for a in args if not a.startswith("reach.code_version=")]  # a label, not an input
        command = "python -m bench.reach" + ("" if not shown else " " + " ".join(shown))
        (out / "reach.md").write_text(report(reach, results, cfg, command, time.perf_counter() - t0, target))
    except BenchError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"wrote {out / 'reach.md'} and reach.csv ({time.perf_counter() - t0:.1f} s)")
    for name, sols in results.items():
        print(f"  {name}: " + " ".join(f"{s.x:.3f}:{s.z:.4f}{'' if s.verified else '?'}" for s in sols))
    print(f"  grasp target: {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
