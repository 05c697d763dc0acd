"""What a roll-out's physics did, in the terms a reader checks a lift by.

- `stop_torque_share`: Eq. 13 applied to the joint stops' torques alone, over F: how much of
  the effort the mechanical stops carried (the joint-stop loophole, if it is large);
- `joints_at_stop`: joint -> seconds spent within `stop_distance` of a physical stop, for the
  joints that spent more than `stop_time_s` there;
- `F_by_group`: F split over joint groups (hips, torso, shoulders, …; regexes on joint names);
- the deepest torso pitch, the lowest palm against the grasp threshold, the knee flexion at the
  grasp instant, and how far the waist and the palms went down by then: a squat lowers its
  hands mainly with the legs (the waist drops), a stoop mainly with the trunk;
- the plan (the controller's kinematic copy, `plan_series`): how far its soles ever moved
  (`plan_sole_drift_max`, m; `plan_sole_rotation_max`, rad), its CoM's smallest margin to the
  edge of the support polygon (`plan_com_support_margin_min`, m, negative outside), its lowest
  palm (`plan_palm_z_min`); and the servos' sag, physics against plan, while the robot holds
  still with the box at the end (the phase at 1: the final reference held, `task.hold_s`): the palms' largest
  distance (`palm_sag_max`, m) and the torso pitch's largest lag (`torso_sag_max`, rad), None
  if the box was never grasped.

Units: seconds, metres, degrees where the key says so; world frame X forward, Z up.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from bench.robot.support import edge_margin, support_polygon
from bench.rollout import Record


def plan_series(model: mujoco.MjModel, sites: Mapping[str, str], plan_qpos: np.ndarray) -> dict[str, np.ndarray]:
    """The plan's time series from its configurations (`Record.plan_qpos`, (T+1, nq)) on the
    controller's model (the copy's, which never carries the box):

    - ``sole_drift`` (T+1,): the larger of the two soles' distance from their start (m);
    - ``sole_rotation`` (T+1,): the larger of their rotation angles from their start (rad);
    - ``com_support_margin`` (T+1,): the CoM's margin to the support polygon's edge, the polygon
      of the soles at the start (m, positive inside);
    - ``palms`` (T+1, 2, 3): the left and right palm points (m).
    NaN rows (a plan that was not recorded) give NaN."""
    data = mujoco.MjData(model)
    n = len(plan_qpos)
    soles = [model.site(sites[r]).id for r in ("l_sole", "r_sole")]
    palms_id = [model.site(sites[r]).id for r in ("l_hand", "r_hand")]
    drift, rotation, margin = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    palms = np.full((n, 2, 3), np.nan)
    start: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # the soles' positions, rotations, polygon
    for k in range(n):
        if not np.all(np.isfinite(plan_qpos[k])):
            continue
        data.qpos[:] = plan_qpos[k]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        pos, rot = data.site_xpos[soles].copy(), data.site_xmat[soles].reshape(-1, 3, 3).copy()
        if start is None:
            start = pos, rot, support_polygon(model, data)
        start_pos, start_rot, polygon = start
        drift[k] = np.linalg.norm(pos - start_pos, axis=1).max()
        # angle of R0ᵀR: arccos((trace - 1) / 2), clipped against rounding
        cos = (np.einsum("sij,sij->s", start_rot, rot) - 1.0) / 2.0
        rotation[k] = float(np.arccos(np.clip(cos, -1.0, 1.0)).max())
        margin[k] = edge_margin(polygon, data.subtree_com[1])  # body 1: the floating base's subtree, all of it
        palms[k] = data.site_xpos[palms_id]
    return {"sole_drift": drift, "sole_rotation": rotation, "com_support_margin": margin, "palms": palms}


class Diagnostics:
    """The `diagnostics:` config (see conf/config.yaml).

    Args:
        joint_groups: group -> joint-name regex.
        stop_distance: rad from a stop that counts as resting on it.
        stop_time_s: s a joint must spend there to be listed.
        torso_pitch: the torso's pitch joint. knees: the knee joints, with
        knee_flexion_sign: the sign of a flexion in their angles (iCub's knees flex negative).
    """

    def __init__(self, joint_groups: Mapping[str, str], stop_distance: float, stop_time_s: float,
                 torso_pitch: str, knees: list[str], knee_flexion_sign: float):
        self.joint_groups = dict(joint_groups)
        self.stop_distance = float(stop_distance)
        self.stop_time_s = float(stop_time_s)
        self.torso_pitch = torso_pitch
        self.knees = list(knees)
        self.knee_flexion_sign = float(knee_flexion_sign)

    def __call__(self, problem: Any, record: Record) -> dict[str, Any]:
        """The diagnostics of one roll-out of `problem` (a `bench.problem.LiftProblem`)."""
        robot, cost = problem.robot, problem.cost
        joints, limit = list(robot.joints), robot.effort_limit
        terms = cost.per_joint(cost.charged(record), limit, joints)
        F = float(terms.sum())
        stops = float(cost.per_joint(record.limit_torque, limit, joints).sum())
        by_group = {group: float(terms[[i for i, j in enumerate(joints) if re.fullmatch(rx, j)]].sum())
                    for group, rx in self.joint_groups.items()}
        model = problem.rollout.model
        lo, hi = model.jnt_range[[model.joint(j).id for j in joints]].T
        near = np.minimum(record.joint_pos - lo, hi - record.joint_pos) < self.stop_distance
        dt = float(record.time[1] - record.time[0])
        at_stop = {joints[i]: round(float(near[:, i].sum() * dt), 3) for i in range(len(joints))
                   if near[:, i].sum() * dt > self.stop_time_s}
        q = dict(zip(joints, record.joint_pos.T, strict=True))
        k = record.grasp_step
        knee = (None if k is None else
                float(np.degrees(self.knee_flexion_sign * np.mean([q[j][k] for j in self.knees]))))
        palm_z = record.palms[..., 2]
        region = problem.constraints.region
        reach = k if k is not None else int(np.argmin(problem.constraints.series(record)["grasp"]))
        plan = self._plan(problem, record)
        return {
            "stop_torque_share": stops / F if F > 0 else 0.0,
            "joints_at_stop": at_stop,
            "F_by_group": by_group,
            "torso_pitch_max_deg": float(np.degrees(q[self.torso_pitch].max())),
            "palm_z_min": float(palm_z.min()),
            "palm_z_below_threshold": float(region.z_max - palm_z.min()),
            "knee_flexion_at_grasp_deg": knee,
            # m, from the start to the grasp instant (the closest approach if never reached)
            "waist_drop_at_grasp": float(record.root_pos[0, 2] - record.root_pos[reach, 2]),
            "palm_drop_at_grasp": float((palm_z[0] - palm_z[reach]).mean()),  # both palms' mean
            **plan,
        }

    def _plan(self, problem: Any, record: Record) -> dict[str, Any]:
        """The plan's keys (see the module docstring); None for each where no plan was recorded."""
        keys = ("plan_sole_drift_max", "plan_sole_rotation_max", "plan_com_support_margin_min", "plan_palm_z_min",
                "palm_sag_max", "torso_sag_max")
        if record.plan_qpos is None or not np.isfinite(record.plan_qpos).all():
            return dict.fromkeys(keys)
        controller = problem.rollout.controller
        series = plan_series(controller.model, problem.robot.sites, record.plan_qpos)
        out: dict[str, Any] = {
            "plan_sole_drift_max": float(series["sole_drift"].max()),
            "plan_sole_rotation_max": float(series["sole_rotation"].max()),
            "plan_com_support_margin_min": float(series["com_support_margin"].min()),
            "plan_palm_z_min": float(series["palms"][..., 2].min()),
            "palm_sag_max": None,
            "torso_sag_max": None,
        }
        # the final hold: the last reference held still for hold_s, the box carried
        hold = (problem.phase >= 1.0) & (record.payload > 0)
        if hold.any():
            sag = np.linalg.norm(series["palms"][hold] - record.palms[hold], axis=2)
            out["palm_sag_max"] = float(sag.max())
            i = problem.robot.joints.index(self.torso_pitch)
            planned = record.plan_qpos[hold][:, problem.robot.qpos_adr[i]]
            out["torso_sag_max"] = float(np.abs(planned - record.joint_pos[hold][:, i]).max())
        return out
