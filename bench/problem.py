"""The optimizer-facing problem: ProMP weights -> references -> roll-out -> (F, g).

The decision vector is the concatenated weights of the optimized ProMPs (Eq. 14: waist Z, then
CoM X; metres in the world frame, because the bases are normalized). The other references
(the hands) follow their ProMPs' mean weights and are never optimized.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from bench.constraints import LiftConstraints
from bench.cost import EffortCost
from bench.optimize import Evaluation
from bench.promp import ProMP
from bench.rollout import Record, Rollout


@dataclass
class Outcome:
    """A simulated point: the evaluation the optimizer sees and the full record."""

    evaluation: Evaluation
    record: Record
    margins: dict[str, float]


def perturbed_start(x0: np.ndarray, lower: np.ndarray, upper: np.ndarray, index: int, scale: float) -> np.ndarray:
    """Start number `index` near `x0`: ``clip(x0 + scale * (upper - lower) * z, lower, upper)``
    with ``z = numpy.random.default_rng(index).standard_normal(len(x0))``, the same z for every
    initial set (scale 1e-6: a micrometre on the bounds' 1 m range)."""
    z = np.random.default_rng(int(index)).standard_normal(len(x0))
    return np.clip(x0 + float(scale) * (upper - lower) * z, lower, upper)


class LiftProblem:
    """Black box of the lift (see `bench.optimize.BlackBox`).

    Args:
        rollout: the episode runner (robot, controller, grasp region).
        cost: Eq. 13 (or any cost plugin with the same call).
        constraints: the margins.
        promps: reference name -> ProMP (robot terms, metres, world frame).
        optimized: the reference names whose weights form x, in order.
        bounds: reference name -> (lower, upper) for each of its weights (metres).
        duration_s: time over which the phase runs from 0 to 1 (the mean demonstration length).
        hold_s: time the final reference is held after z = 1.
        failure_margin: added to the standing margin of a roll-out that failed (the physics
            diverged or a QP had no solution), so that it is infeasible with a reason.
        x0_perturbation: ``{index: p, scale: s}`` (``task.x0_perturbation``): start from
            `perturbed_start` of the mean weights instead of the mean weights themselves (a
            deterministic optimizer's spread, ``grid.perturb_starts``); None or p = -1: the plain
            start.
    """

    def __init__(self, rollout: Rollout, cost: EffortCost, constraints: LiftConstraints,
                 promps: Mapping[str, ProMP], optimized: Sequence[str],
                 bounds: Mapping[str, Sequence[float]], duration_s: float, hold_s: float,
                 failure_margin: float, x0_perturbation: Mapping[str, float] | None = None):
        self.rollout = rollout
        self.cost = cost
        self.constraints = constraints
        self.promps = dict(promps)
        self.optimized = tuple(optimized)
        dt = rollout.controller.dt
        self.n_steps = int(round((duration_s + hold_s) / dt))
        self.phase = np.minimum(np.arange(self.n_steps + 1) * dt / duration_s, 1.0)
        self.duration_s = duration_s
        self._sizes = [self.promps[n].n_basis for n in self.optimized]
        self.x0 = np.concatenate([self.promps[n].mean_w for n in self.optimized])
        self.lower = np.concatenate([np.full(s, float(bounds[n][0]))
                                     for n, s in zip(self.optimized, self._sizes, strict=True)])
        self.upper = np.concatenate([np.full(s, float(bounds[n][1]))
                                     for n, s in zip(self.optimized, self._sizes, strict=True)])
        if x0_perturbation is not None and int(x0_perturbation.get("index", -1)) >= 0:
            self.x0 = perturbed_start(self.x0, self.lower, self.upper, int(x0_perturbation["index"]),
                                      float(x0_perturbation["scale"]))
        self.dim = len(self.x0)
        self.constraint_names = tuple(constraints.names)
        self.n_constraints = len(self.constraint_names)
        self.robot = rollout.robot
        self.failure_margin = failure_margin
        self.initial: Outcome | None = None

    def weights(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Reference name -> weights: the optimized ones from x, the others their means."""
        out = {name: p.mean_w for name, p in self.promps.items()}
        for name, part in zip(self.optimized, np.split(np.asarray(x, dtype=float), np.cumsum(self._sizes)[:-1]),
                              strict=True):
            out[name] = part
        return out

    def references(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Reference name -> values at the control instants (metres)."""
        return {name: self.promps[name].mean(self.phase, w) for name, w in self.weights(x).items()}

    def simulate(self, x: np.ndarray) -> Outcome:
        record = self.rollout.run(self.references(x))
        f = self.cost.of(record, self.robot.effort_limit, self.robot.joints)
        margins = self.constraints(record)
        info = {"failure": record.failure} if record.failure else {}
        if record.stopped:
            info["stopped"] = record.stopped
        info.update(record.info)  # e.g. qp_fallbacks: levels the QP backend failed, re-solved by the fallback
        if record.failure:  # a failed roll-out is infeasible whatever its margins say
            margins["standing_height"] = max(margins["standing_height"], 0.0) + self.failure_margin
        g = np.array([margins[n] for n in self.constraint_names])
        return Outcome(Evaluation(f=f, g=g, info=info), record, margins)

    def evaluate(self, x: np.ndarray) -> Evaluation:
        outcome = self.simulate(x)
        if np.array_equal(np.asarray(x, dtype=float), self.x0):
            self.initial = outcome  # kept for reporting: the start's record is written out
        return outcome.evaluation
