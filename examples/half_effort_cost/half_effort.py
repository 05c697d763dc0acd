"""An example cost plugin that lives outside bench: a scaled Eq. 13 (half of it by default).

Use it without touching bench (from the repository root)::

    PYTHONPATH=examples/half_effort_cost python -m bench cost=half_effort \
        'hydra.searchpath=[file://examples/half_effort_cost/conf]'

The cost contract (docs/plugins.md): ``of(record, effort_limit, joints) -> float`` is the F of
one roll-out, given its `bench.rollout.Record` (torques in N·m, sampled per control period),
the robot's effort limits (N·m) and joint names. ``per_joint`` and ``charged`` are optional:
the start's diagnostics in result.json (``F_by_group``, ``stop_torque_share``) use them; a cost
without them runs with ``diagnostics=null``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from bench.cost import EffortCost


class HalfEffort:
    """F = `scale` × Eq. 13, Eq. 13 configured by the remaining keys (those of
    `bench.cost.EffortCost`: ``weights``, ``default_weight``, ``count_limit_torque``).

    Args:
        scale: the factor (dimensionless, > 0); 0.5 halves F.
    """

    def __init__(self, scale: float = 0.5, **effort: Any) -> None:
        if not scale > 0:
            raise ValueError(f"cost.scale: expected a number > 0, got {scale}")
        self.scale = float(scale)
        self.effort = EffortCost(**effort)

    def of(self, record: Any, effort_limit: np.ndarray, joints: Sequence[str]) -> float:
        """F of one roll-out (what the optimizer minimizes)."""
        return self.scale * self.effort.of(record, effort_limit, joints)

    def charged(self, record: Any) -> np.ndarray:
        """The torque series F charges (T, n_joints), N·m."""
        return self.effort.charged(record)

    def per_joint(self, torque: np.ndarray, effort_limit: np.ndarray, joints: Sequence[str]) -> np.ndarray:
        """Each joint's share of F (n_joints,) for a torque series (T, n_joints); they sum to F."""
        return self.scale * self.effort.per_joint(torque, effort_limit, joints)
