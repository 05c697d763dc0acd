"""Seeded random hierarchies shaped like stack S1, for the tests of the hierarchy solvers.

n = 38 (6 base + 32 joints), level 1 with 6 + 6 + 3 + 4 = 19 rows (feet, head, waist), level 2
with 3 + 3 + 2 = 8 rows (hands, CoM), box bounds on the 32 joints (the base unbounded); a few
joint bounds can be made tight so they bind.
"""

from __future__ import annotations

import numpy as np

from bench.controller.cascade import Cascade

N_BASE, N_JOINTS = 6, 32
LEVEL_ROWS = ((6, 6, 3, 4), (3, 3, 2))


class _NoQP:
    """A solver for problems without constraints: the closed form never needs it."""

    name = "none"

    def solve(self, *args, **kwargs):  # pragma: no cover - never reached without constraints
        return None


def make_problem(seed: int = 0, n_active: int = 4, tight: float = 0.6, loose: float = 2.0,
                 pick_level: int = 2) -> tuple[list[tuple[np.ndarray, np.ndarray]], np.ndarray, np.ndarray]:
    """Levels and joint bounds (rad/s). The ``n_active`` joints moving fastest in the unbounded
    solution of the first ``pick_level`` levels get bounds ``tight`` × their speed (so they
    bind), the others ``loose`` × the fastest speed."""
    rng = np.random.default_rng(seed)
    n = N_BASE + N_JOINTS
    levels = []
    for rows in LEVEL_ROWS:
        A = np.vstack([rng.standard_normal((m, n)) for m in rows])
        levels.append((A, rng.standard_normal(A.shape[0])))
    free = Cascade(n, _NoQP()).solve_arrays(levels[:pick_level])[N_BASE:]
    bound = np.full(N_JOINTS, loose * np.abs(free).max())
    fastest = np.argsort(-np.abs(free))[:n_active]
    bound[fastest] = tight * np.abs(free[fastest])
    inf = np.full(N_BASE, np.inf)
    return levels, np.concatenate([-inf, -bound]), np.concatenate([inf, bound])
