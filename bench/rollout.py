"""One episode: references -> controller -> physics -> a record of what was measured.

The controller runs at the control period `dt` on its kinematic copy; the physics runs
`substeps` MuJoCo steps per control period with the joint servos tracking the controller's
joint references (zero-order hold). Joint torques are recorded every physics step and averaged
over each control period (Eq. 13's tau_i per step). The box (`robot.payload_mass`, split
between the palms) is added at the first control instant at which both measured palm points
are in the grasp region (Eqs. 15–16).

Schedule: the controller never reads the physics (it integrates its own kinematic copy, see
`bench.controller.controller`), so its joint references are computed `controller_block` control
periods ahead of the physics, block by block (the controller's `plan`), and played period by
period. The record is the same, bit for bit, for any block size (tested): only the order of the
work changes. Why: the strict controller runs a block's steps in one compiled call, where a call
per step pays, each time, about as much to hand its arguments over as its rows and update cost
(docs/performance.md, "a block of control steps in one compiled call"). A roll-out that stops
early wastes at most one block's steps, which are left out of the record.

Early stop (`EarlyStop`): a roll-out whose root has tilted past `tilt` or sunk below
`root_height` — both beyond the standing constraints' limits, whose margins are running
maxima — is infeasible whatever follows, and is ended there (a fall: at ~1 rad the robot is
~0.15 s from the floor). The record is completed as if time stood still: every measured series
holds its last value and the remaining control periods are charged at the effort limits
(as a roll-out whose controller or physics failed). So the feasibility is the one the full
roll-out would reach; the standing margins are the full ones capped near the stop thresholds
(a min of continuous functions: continuous); the other margins are those of the motion up to
the stop, held; and F counts every period of the episode, those not simulated at the effort
limits (normalized torque 1 on every joint: what the motors can deliver at most, since the
servos saturate there), so a fall is never cheaper than the motor effort it would have cost.

Units: seconds, metres, radians, N·m; world frame X forward, Y left, Z up.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import mujoco
import numpy as np

from bench.controller.controller import StackController
from bench.errors import BenchError
from bench.robot.model import Robot


@dataclass(frozen=True)
class GraspRegion:
    """Eqs. 15–17: the grasp region (x > x_min and z < z_max for both palms) and the return
    height (z > return_z after the grasp), metres in the world frame."""

    x_min: float = 0.15
    z_max: float = 0.30
    return_z: float = 0.40


@dataclass(frozen=True)
class EarlyStop:
    """End a roll-out once its root tilted past `tilt` (rad, from the vertical) or sank below
    `root_height` (m, world Z): thresholds beyond the standing constraints' own limits."""

    tilt: float = 1.0
    root_height: float = 0.15


@dataclass
class Record:
    """What one roll-out measured, sampled at the control instants k = 0..T.

    `torque` (T, n_joints) is the mean motor torque over each control period (N·m);
    `limit_torque` the mean torque the joint stops carried (N·m, signed in joint space: + from a
    lower stop, − from an upper one), which a cost may charge too.
    """

    time: np.ndarray
    references: dict[str, np.ndarray]
    root_pos: np.ndarray  # (T+1, 3) m
    root_tilt: np.ndarray  # (T+1,) rad, angle of the root link's z axis from the vertical
    com: np.ndarray  # (T+1, 3) m
    palms: np.ndarray  # (T+1, 2, 3) m, left then right palm point
    torque: np.ndarray  # (T, n_joints) N·m
    limit_torque: np.ndarray  # (T, n_joints) N·m
    joint_pos: np.ndarray  # (T+1, n_joints) rad, measured
    ctrl: np.ndarray  # (T, n_actuators) actuator controls sent (joint references, rad)
    payload: np.ndarray  # (T+1,) kg carried by the hands at each instant
    grasp_step: int | None
    failure: str | None = None
    info: dict = field(default_factory=dict)
    stopped: str | None = None  # why the roll-out was ended early (see `EarlyStop`), if it was
    n_simulated: int | None = None  # control periods actually simulated (None: all of them)
    # (T+1, nq): the controller's kinematic copy (the plan) at each instant — its configuration
    # after the step toward that instant (floating base position m and quaternion, joints rad);
    # row 0 the start. NaN where the joint references came from elsewhere (`Rollout.run`'s
    # `commands`); held at its last value after an early end, as the measured series are.
    plan_qpos: np.ndarray | None = None


CONTROLLER_BLOCK = 10  # control periods the controller runs ahead of the physics (see the module docstring)


class Rollout:
    """Owns a robot's physics data and a controller; `run(references)` plays one episode.

    Args:
        robot: the compiled scene.
        controller: a bound `StackController` (any backend).
        region: the grasp region and return height.
        early_stop: when to end a fallen roll-out (None: always play it to the end).
        controller_block: control periods whose joint references are computed at a time, ahead
            of their physics (>= 1; the record does not depend on it).
    """

    def __init__(self, robot: Robot, controller: StackController, region: GraspRegion,
                 early_stop: EarlyStop | None = None, controller_block: int = CONTROLLER_BLOCK):
        if int(controller_block) < 1:
            raise BenchError(f"rollout: controller_block must be >= 1 control period, got {controller_block}")
        self.controller_block = int(controller_block)
        self.robot = robot
        self.early_stop = early_stop
        self.model = robot.model
        self.controller = controller
        self.region = region
        self.data = mujoco.MjData(self.model)
        ratio = controller.dt / self.model.opt.timestep
        self.substeps = int(round(ratio))
        if self.substeps < 1 or abs(ratio - self.substeps) > 1e-9:
            raise BenchError(
                f"controller.dt = {controller.dt} s is not a multiple of robot.timestep = {self.model.opt.timestep} s"
            )
        self.payload_ids = [self.model.body(b).id for b in robot.payload_bodies]
        self.palm_ids = np.array([self.model.site(robot.sites[r]).id for r in ("l_hand", "r_hand")])
        self.root_id = self.model.body(robot.root).id
        self.joint_qpos = np.asarray(robot.qpos_adr, dtype=np.intp)  # intp: NumPy's fastest index type
        # MuJoCo's own divergence checks (NaN, inf or |x| > 1e10 in qpos, qvel, qacc) count a
        # warning and reset the data, so after mj_step only the counters tell; the wrappers
        # are live views of MjData's (mj_resetData zeroes them).
        self._divergence = [self.data.warning[w] for w in (mujoco.mjtWarning.mjWARN_BADQPOS,
                                                            mujoco.mjtWarning.mjWARN_BADQVEL,
                                                            mujoco.mjtWarning.mjWARN_BADQACC)]
        self.limit_sensor_adr, self.motor_sensor_adr = (
            np.array([self.model.sensor_adr[self.model.sensor(f"{j}_{kind}").id] for j in robot.joints])
            for kind in ("limitfrc", "motorfrc"))
        # MuJoCo's jointlimitfrc sensor is unsigned (the limit constraint's force); in joint
        # space a lower stop pushes +, an upper one −. A period's stop is the one its joint was
        # nearer to at either end of the period: right unless it touched both within 10 ms.
        self.joint_range = self.model.jnt_range[[self.model.joint(j).id for j in robot.joints]]

    def run(self, references: Mapping[str, np.ndarray],
            commands: Callable[[int], np.ndarray] | None = None) -> Record:
        """Play the references (name -> values at the T+1 control instants). `commands(k)`
        gives the joint references (rad) for control period k; by default the controller's
        step toward the references at instant k + 1 (`bench.perf` replays recorded ones). Either
        is asked `controller_block` periods ahead of the physics (see the module docstring)."""
        m, d = self.model, self.data
        lengths = {len(v) for v in references.values()}
        if len(lengths) != 1:
            raise BenchError(f"rollout: references have different lengths {sorted(lengths)}")
        n = lengths.pop()
        n_steps = n - 1
        mujoco.mj_resetData(m, d)
        m.body_mass[self.payload_ids] = 0.0
        d.qpos[:] = self.robot.qpos0
        mujoco.mj_forward(m, d)
        self.controller.reset(self.robot.qpos0)
        fallback_counts = np.full(n_steps + 1, self.controller.qp_fallbacks)  # [j + 1]: after step j (_plan)

        nj = len(self.robot.joints)
        root_pos = np.zeros((n, 3))
        tilt = np.zeros(n)
        com = np.zeros((n, 3))
        palms = np.zeros((n, 2, 3))
        payload = np.zeros(n)
        joint_pos = np.zeros((n, nj))
        torque = np.zeros((n_steps, nj))
        limit_torque = np.zeros((n_steps, nj))
        ctrl = np.zeros((n_steps, m.nu))
        plan_qpos = np.full((n, m.nq), np.nan)
        plan_qpos[0] = self.robot.qpos0
        sensor_sums = np.zeros((n_steps, m.nsensordata))  # per control period, over its substeps
        grasp_step = None
        failure = stopped = None
        stop = self.early_stop
        bad_qpos, bad_qvel, bad_qacc = self._divergence

        carried = float(m.body_mass[self.payload_ids].sum())  # kg; changes only at the grasp

        # Views of MjData's arrays (live across mj_step): reading through them saves an
        # attribute lookup and an array object per measured series and control step.
        root_xpos, root_xmat, whole_com = d.xpos[self.root_id], d.xmat[self.root_id], d.subtree_com[1]
        site_xpos, qpos = d.site_xpos, d.qpos
        palm_ids, joint_qpos = self.palm_ids, self.joint_qpos

        def measure(k: int) -> None:
            root_pos[k] = root_xpos
            tilt[k] = math.acos(min(1.0, max(-1.0, float(root_xmat[8]))))
            com[k] = whole_com
            site_xpos.take(palm_ids, axis=0, out=palms[k])
            joint_pos[k] = qpos[joint_qpos]
            payload[k] = carried

        measure(0)
        k_done = 0
        planned, plan_failure = 0, None  # ctrl[:planned] computed; why the step at `planned` failed
        played = 0  # control periods whose physics ran: their references are the record's ctrl
        steps_used = 0  # controller steps the episode used: those played, and one that failed
        for k in range(n_steps):
            if k == planned and plan_failure is None:
                planned, plan_failure = self._plan(references, commands, ctrl, plan_qpos, fallback_counts, k,
                                                   min(k + self.controller_block, n_steps))
            if k == planned:  # the controller failed at this step
                failure, steps_used = plan_failure, k + 1
                break
            played = steps_used = k + 1
            d.ctrl[:] = ctrl[k]
            self.physics_period(sensor_sums[k])
            if bad_qpos.number or bad_qvel.number or bad_qacc.number:
                failure = f"physics diverged at t = {(k + 1) * self.controller.dt:.2f} s"
                break
            measure(k + 1)
            if grasp_step is None and self._in_grasp_region(palms[k + 1]):
                grasp_step = k + 1
                m.body_mass[self.payload_ids] = self.robot.payload_mass / len(self.payload_ids)
                carried = payload[k + 1] = float(m.body_mass[self.payload_ids].sum())
            k_done = k + 1
            if stop is not None and (tilt[k_done] > stop.tilt or root_pos[k_done, 2] < stop.root_height):
                stopped = (f"fell at t = {k_done * self.controller.dt:.2f} s (root tilt {tilt[k_done]:.2f} rad, "
                           f"height {root_pos[k_done, 2]:.2f} m)")
                break

        torque[:k_done] = sensor_sums[:k_done, self.motor_sensor_adr] / self.substeps
        limit_torque[:k_done] = sensor_sums[:k_done, self.limit_sensor_adr] / self.substeps
        limit_torque[:k_done] *= self._stop_sign(joint_pos[:k_done + 1])
        if failure is not None or stopped is not None:  # hold the last measurement
            for arr in (root_pos, tilt, com, palms, joint_pos, payload):
                arr[k_done + 1:] = arr[k_done]
            # Never reward failing: the periods not simulated are charged at the effort limits,
            # the most the motors could spend (a falling robot's last torques can be small: its
            # feet leave the floor, and charging those made a fall look 4x cheaper than a lift).
            torque[k_done:] = self.robot.effort_limit
        ctrl[played:] = 0.0  # planned ahead, never played
        plan_qpos[played + 1:] = plan_qpos[played]
        times = np.arange(n) * self.controller.dt
        fallbacks = int(fallback_counts[steps_used] - fallback_counts[0])
        return Record(times, {k: np.asarray(v) for k, v in references.items()}, root_pos, tilt, com, palms,
                      torque, limit_torque, joint_pos, ctrl, payload, grasp_step, failure,
                      info={"qp_fallbacks": fallbacks} if fallbacks else {}, stopped=stopped, n_simulated=k_done,
                      plan_qpos=plan_qpos)

    def _plan(self, references: Mapping[str, np.ndarray], commands: Callable[[int], np.ndarray] | None,
              ctrl: np.ndarray, plan_qpos: np.ndarray, fallbacks: np.ndarray, start: int,
              stop: int) -> tuple[int, str | None]:
        """The joint references of control periods start..stop-1 into ``ctrl`` (the controller's
        `plan`, whose configurations go into ``plan_qpos[j + 1]``, or `commands`), and the
        controller's fallback count after each step into ``fallbacks[j + 1]``. Returns (the
        first period not planned, and why, if a step failed)."""
        if commands is None:
            j, err = self.controller.plan(references, start, stop, plan_qpos[start + 1:stop + 1],
                                          fallbacks[start + 1:stop + 1])
            ctrl[start:j] = plan_qpos[start + 1:j + 1][:, self.joint_qpos]
        else:
            fallbacks[start + 1:stop + 1] = self.controller.qp_fallbacks
            j, err = start, None
            while j < stop and err is None:
                try:
                    ctrl[j] = commands(j)
                    j += 1
                except BenchError as error:
                    err = error
        return j, None if err is None else f"controller failed at t = {j * self.controller.dt:.2f} s: {err}"

    def physics_period(self, period_sum: np.ndarray) -> None:
        """One control period of physics: `substeps` MuJoCo steps, the sensors summed into
        `period_sum` (nsensordata,). The whole sensor vector (motor and limit torques among it)
        is summed, one vector operation per substep, and the torques are picked from the sums
        once, after the episode: the same numbers as per-step means."""
        m, d, sensors = self.model, self.data, self.data.sensordata
        for _ in range(self.substeps):
            mujoco.mj_step(m, d)
            period_sum += sensors

    def _stop_sign(self, joint_pos: np.ndarray) -> np.ndarray:
        """+1 where a period's joint was nearer its lower stop than its upper one (at the
        period's start or end, rad), else −1: the sign of that stop's torque in joint space."""
        lo, hi = self.joint_range[:, 0], self.joint_range[:, 1]
        to_low = np.minimum(joint_pos[:-1] - lo, joint_pos[1:] - lo)
        to_high = np.minimum(hi - joint_pos[:-1], hi - joint_pos[1:])
        return np.where(to_low < to_high, 1.0, -1.0)

    def _in_grasp_region(self, palms: np.ndarray) -> bool:
        """Both palm points (rows of `palms`, m, world frame) in the grasp region (Eqs. 15–16)."""
        x_min, z_max = self.region.x_min, self.region.z_max
        for i in range(len(palms)):  # element by element: a generator over rows costs more than the test
            if not (palms[i, 0] > x_min and palms[i, 2] < z_max):
                return False
        return True
