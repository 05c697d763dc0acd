"""The optimizer contract on the real stack, at small budgets."""

import numpy as np
import pytest
from hydra.utils import instantiate

from bench.config import load_config
from bench.optimize import run_optimizer
from bench.pipeline import build

pytestmark = pytest.mark.integration


def _run(overrides, budget, seed=0):
    cfg = load_config([*overrides, f"optimizer.budget={budget}"])
    problem, _ = build(cfg)
    return run_optimizer(instantiate(cfg.optimizer), problem, seed=seed, budget=budget)


def test_cobyla_lowers_F_on_a_feasible_start():
    """s1's start (feasible at v3; r1's falls). At NLopt's default initial step (about a quarter
    of the bounds' range) every point after the start is infeasible on s1 and `all` at K = 12
    (as on the stoops at K = 500 in v2, docs/findings.md, 24 Dec), so the test sets an initial
    step of 0.005, from which all 12 points are feasible and F falls by ~2.5 %."""
    result = _run(["init=s1", "optimizer=cobyla", "+optimizer.initial_step=0.005"], budget=12)
    assert result.feasible_initial and result.feasible_best
    assert result.F_best < result.F_initial
    assert 0 < result.improvement < 1
    assert result.n_evaluations <= 13
    best = min(r.f for r in result.history if r.feasible)
    assert best == result.F_best


def test_ccmaes_refuses_an_infeasible_start():
    """A grasp region out of reach (palms below 5 cm) makes every start infeasible: CCMA-ES
    stops at once (the paper's "//"); x0's roll-out is the only one."""
    result = _run(["init=s1", "optimizer=ccmaes", "task.grasp_region.z_max=0.05"], budget=20)
    assert not result.feasible_initial
    assert result.status == "infeasible_start"
    assert result.n_evaluations == 1 and not result.feasible_best and result.improvement is None
    g = dict(zip(result.constraint_names, result.constraints_initial))
    assert g["grasp"] > 0 and g["standing_height"] < 0


def test_same_seed_same_run():
    a = _run(["init=r1", "optimizer=ccmaes"], budget=4, seed=3)
    b = _run(["init=r1", "optimizer=ccmaes"], budget=4, seed=3)
    assert [r.f for r in a.history] == [r.f for r in b.history]
    np.testing.assert_array_equal(a.x_best, b.x_best)
