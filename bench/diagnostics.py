"""What a roll-out's physics did, in the terms a reader checks a lift by.

- `stop_torque_share`: Eq. 13 applied to the joint stops' torques alone, over F: how much of
  the effort the mechanical stops carried (the joint-stop loophole, if it is large);
- `joints_at_stop`: joint -> seconds spent within `stop_distance` of a physical stop, for the
  joints that spent more than `stop_time_s` there;
- `F_by_group`: F split over joint groups (hips, torso, shoulders, …; regexes on joint names);
- the deepest torso pitch, the lowest palm against the grasp threshold, the knee flexion at the
  grasp instant, and how far the waist and the palms went down by then: a squat lowers its
  hands mainly with the legs (the waist drops), a stoop mainly with the trunk.

Units: seconds, metres, degrees where the key says so; world frame X forward, Z up.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

import numpy as np

from bench.rollout import Record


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
        }
