"""The support polygon of a standing robot and a point's margin to its edge.

The polygon is the convex hull, in the floor plane, of the corners of the sole boxes' bottom
faces (the only collision geometry of the feet, see `bench.robot.model`): where the ground
reaction can act while both soles are flat. A whole-body CoM whose projection lies inside it,
for a robot standing still, is statically balanced.

Units: metres; world frame X forward, Y left, Z up.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

SOLE_GEOMS = ("l_sole_box", "r_sole_box")  # the geoms `bench.robot.model.build_robot` gives the soles


def sole_corners(model: mujoco.MjModel, data: mujoco.MjData, geoms: Sequence[str] = SOLE_GEOMS) -> np.ndarray:
    """(4 per box, 3): the world positions of the bottom-face corners of each sole box at the
    configuration whose kinematics `data` holds (`mj_kinematics` called)."""
    out = []
    for name in geoms:
        g = model.geom(name).id
        half = model.geom_size[g]
        for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1)):
            local = np.array([sx * half[0], sy * half[1], -half[2]])
            out.append(data.geom_xpos[g] + data.geom_xmat[g].reshape(3, 3) @ local)
    return np.array(out)


def convex_hull(points: np.ndarray) -> np.ndarray:
    """(k, 2): the convex hull of 2-D points, counter-clockwise (Andrew's monotone chain;
    a dozen points, so no library call is worth its import)."""
    pts = sorted(map(tuple, np.asarray(points, dtype=float)))

    def half(seq: list[tuple[float, float]]) -> list[tuple[float, float]]:
        hull: list[tuple[float, float]] = []
        for p in seq:
            while len(hull) >= 2 and ((hull[-1][0] - hull[-2][0]) * (p[1] - hull[-2][1])
                                      - (hull[-1][1] - hull[-2][1]) * (p[0] - hull[-2][0])) <= 0:
                hull.pop()
            hull.append(p)
        return hull

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def support_polygon(model: mujoco.MjModel, data: mujoco.MjData, geoms: Sequence[str] = SOLE_GEOMS) -> np.ndarray:
    """(k, 2): the support polygon (X, Y), counter-clockwise, at `data`'s kinematics."""
    return convex_hull(sole_corners(model, data, geoms)[:, :2])


def edge_margin(polygon: np.ndarray, point: np.ndarray) -> float:
    """Signed distance (m) from a point (X, Y) to the edge of a convex counter-clockwise
    polygon: positive inside, negative outside (then the distance to the nearest edge line
    it lies beyond, which is exact near an edge and a lower bound near a corner)."""
    p = np.asarray(point, dtype=float)[:2]
    a, b = polygon, np.roll(polygon, -1, axis=0)
    edge = b - a
    inward = np.stack([-edge[:, 1], edge[:, 0]], axis=1) / np.linalg.norm(edge, axis=1)[:, None]
    return float(np.min(np.sum((p - a) * inward, axis=1)))
