"""Motion retargeting, Eq. 10: y_r(t) = k (y_h(t) - y_h(0)) + y_r(0).

k is the ratio of a robot limb's length to the matching human limb's length. Limbs are named
chains of points (config `robot.limbs` and `init.limbs`); a limb's length is the summed distance
along its points, so it does not depend on the posture it is measured in.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from bench.errors import BenchError

FLOOR = "floor"


def chain_length(points: Sequence[np.ndarray | str]) -> float:
    """Summed distance along points (3-vectors, metres); the string 'floor', first or last,
    stands for the vertical projection of its neighbour onto z = 0."""
    for p in points:
        if isinstance(p, str) and p != FLOOR:
            raise BenchError(f"limb point '{p}': expected a position or '{FLOOR}'")
    positions = [np.asarray(p, dtype=float) for p in points if not isinstance(p, str)]
    length = sum(float(np.linalg.norm(b - a)) for a, b in zip(positions[:-1], positions[1:], strict=True))
    # 'floor' at either end adds the drop from its neighbouring point to z = 0
    if points and isinstance(points[0], str):
        length += float(positions[0][2])
    if len(points) > 1 and isinstance(points[-1], str):
        length += float(positions[-1][2])
    return length


def retarget(y_human: np.ndarray, k: float, y_robot0: float) -> np.ndarray:
    """Eq. 10 for one 1-D trajectory (metres): the human's displacement from its first sample,
    scaled by k, added to the robot's initial value."""
    y_human = np.asarray(y_human, dtype=float)
    return k * (y_human - y_human[0]) + y_robot0


def ratios(robot_limbs: Mapping[str, float], human_limbs: Mapping[str, float]) -> dict[str, float]:
    """k = robot / human length for every limb both sides define."""
    missing = sorted(set(robot_limbs) ^ set(human_limbs))
    if missing:
        raise BenchError(f"retarget: limbs {missing} are defined for only one of robot.limbs and init.limbs")
    return {name: robot_limbs[name] / human_limbs[name] for name in robot_limbs}
