"""The objective: Eq. 13, a weighted sum of squared normalized joint torques.

F = sum_t (1/n_j) sum_i (v_i tau_i(t) / tau_i^max)^2, t over the controller's steps, tau_i(t) the
mean torque of joint i over that control period (N·m, see `bench.rollout`), tau_i^max its
effort limit from the robot model, v_i a per-joint weight chosen by regex on the joint name.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence

import numpy as np

from bench.rollout import Record


class EffortCost:
    """Eq. 13. `weights` maps a joint-name regex to v_i (first match wins); other joints get
    `default_weight`. With `count_limit_torque`, the torque a joint stop carries counts as
    effort too: Eq. 13 counts motor torque only, and a joint resting on its stop (the torso in
    a stoop) would otherwise look cheaper than it is (the joint-stop loophole)."""

    def __init__(self, weights: Mapping[str, float], default_weight: float = 1.0, count_limit_torque: bool = True):
        self.weights = dict(weights)
        self.default_weight = float(default_weight)
        self.count_limit_torque = count_limit_torque

    def joint_weights(self, joints: Sequence[str]) -> np.ndarray:
        """v_i for each joint name."""
        out = []
        for joint in joints:
            v = next((w for pattern, w in self.weights.items() if re.fullmatch(pattern, joint)), self.default_weight)
            out.append(float(v))
        return np.array(out)

    def __call__(self, torque: np.ndarray, effort_limit: np.ndarray, joints: Sequence[str]) -> float:
        """F for a torque series (T, n_j) in N·m."""
        normalized = self.joint_weights(joints) * torque / effort_limit
        return float(np.sum(normalized**2) / torque.shape[1])

    def per_joint(self, torque: np.ndarray, effort_limit: np.ndarray, joints: Sequence[str]) -> np.ndarray:
        """Each joint's term of Eq. 13 (n_j,) for a torque series (T, n_j) in N·m; F is their sum."""
        normalized = self.joint_weights(joints) * torque / effort_limit
        return np.sum(normalized**2, axis=0) / torque.shape[1]

    def charged(self, record: Record) -> np.ndarray:
        """The torque series Eq. 13 charges (N·m): the motors', plus the joint stops' with
        `count_limit_torque`."""
        return record.torque + record.limit_torque if self.count_limit_torque else record.torque

    def of(self, record: Record, effort_limit: np.ndarray, joints: Sequence[str]) -> float:
        return self(self.charged(record), effort_limit, joints)
