"""An example controller plugin that lives outside bench: the weighted QP with per-joint damping.

Use it without touching bench (from the repository root)::

    PYTHONPATH=examples/damped_weighted_controller python -m bench controller=damped_weighted \
        'hydra.searchpath=[file://examples/damped_weighted_controller/conf]'

The controller contract (docs/plugins.md): built from its config (Hydra, ``_recursive_=False``:
``tasks`` stay configs) with the run's QP ``solver``; ``bind(model, sites, joints,
joint_margins)`` once, ``reset(qpos)`` at every roll-out's start and ``step(references, k)`` at
every control period, both returning the joint references (rad) the servos track;
``qp_fallbacks`` counts the QPs the fallback solver solved. Subclassing `StackController`
(here through `WeightedController`) gives all of it but `solve`, which returns dq, the
configuration displacement over one control period.

This one adds a Tikhonov term λ_j dq_j² for the joints j matching a regex on top of the
controller's ``damping`` (same units): the weighted QP of `WeightedController` (mink's
``build_ik``, what ``mink.solve_ik`` solves) with a larger diagonal on those joints.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from typing import Any

import mink
import mujoco
import numpy as np

from bench.controller.controller import WeightedController
from bench.errors import BenchError


class DampedWeightedController(WeightedController):
    """`WeightedController` with extra damping on some joints.

    Args:
        joint_damping: joint-name regex -> λ (≥ 0, units of controller.damping; first match wins).
        The rest as `WeightedController`.
    """

    def __init__(self, joint_damping: Mapping[str, float] | None = None, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.joint_damping = {pattern: float(v) for pattern, v in (joint_damping or {}).items()}

    def bind(self, model: mujoco.MjModel, sites: Mapping[str, str], joints: Sequence[str],
             joint_margins: Mapping[str, float] | None = None) -> None:
        super().bind(model, sites, joints, joint_margins)
        self.extra_damping = np.zeros(self.model.nv)  # the floating base's 6 dofs first: none
        for joint, dof in zip(joints, self.joint_dof, strict=True):
            self.extra_damping[dof] = next(
                (v for p, v in self.joint_damping.items() if re.fullmatch(p, joint)), 0.0)

    def solve(self) -> np.ndarray:
        problem = mink.build_ik(self.configuration, self.tasks, self.dt, self.damping, self.limits)
        P = problem.P + np.diag(self.extra_damping)
        dq = self.solver.solve(P, problem.q, problem.G, problem.h, None, None, None, None)
        if dq is None and self.fallback is not None:
            dq = self.fallback.solve(P, problem.q, problem.G, problem.h, None, None, None, None)
            self._fallbacks += dq is not None
        if dq is None:
            raise BenchError(f"controller: the damped weighted QP has no solution ({self.solver})")
        return dq
