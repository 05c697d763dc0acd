"""CCMA-ES ((1+1)-CMA-ES with constrained covariance adaptation) on problems with known optima.

Tolerance: the relative error |F_best - f*| / |f*| must be below 1e-4 (1e-3 on g07). Every x0
here is 50 %-1200 % off f*, and a run whose update rules are wrong stalls orders of magnitude
above that (a broken step-size or constraint update leaves 1e-2..1), while at these budgets
the median run is at 1e-7 or better. The budgets were chosen from 20 seeds each (worst seed
at least 3x under the tolerance: linear sphere 5e-8, TR2 3e-6, g06 2e-9, g07 3e-4, g09 8e-7),
so the test does not depend on lucky seeds. g07 (10-D, 6 of 8 constraints active) is the
slowest of Arnold & Hansen's set for the (1+1) strategy, hence its looser tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest

from bench.optimize import run_optimizer
from plugins.optimizers.ccmaes import CCMAES

from .problems import G06, G07, G09, TR2, LinearSphere

pytestmark = pytest.mark.unit

CASES = [
    # problem, budget, relative tolerance, seeds
    (LinearSphere, 3000, 1e-4, range(5)),
    (TR2, 600, 1e-4, range(5)),
    (G06, 1500, 1e-4, range(5)),
    (G07, 10000, 1e-3, range(3)),
    (G09, 4000, 1e-4, range(5)),
]


@pytest.mark.parametrize("make, budget, rtol, seeds", CASES, ids=[c[0].name for c in CASES])
def test_reaches_the_known_optimum(make, budget, rtol, seeds):
    for seed in seeds:
        p = make()
        r = run_optimizer(CCMAES(budget=budget, sigma=0.1), p, seed=seed, budget=budget)
        assert r.status == "ok" and r.feasible_best
        assert r.n_calls == budget and r.n_evaluations <= budget + 1 == r.n_calls + 1
        assert abs(r.F_best - p.f_star) <= rtol * abs(p.f_star), (seed, r.F_best, p.f_star)
        # bound rejections are free: no roll-out is ever spent outside the box
        X = np.array([h.x for h in r.history])
        assert np.all(X >= p.lower) and np.all(X <= p.upper)


def test_infeasible_start_returns_at_once():
    p = TR2()
    p.x0 = np.array([0.0, 0.0])  # g = 2 > 0
    r = run_optimizer(CCMAES(budget=500), p, seed=0, budget=500)
    assert r.status == "infeasible_start"
    assert r.n_evaluations == 1 and r.n_calls == 1 and p.n_simulated == 1
    assert not r.feasible_best and r.improvement is None


def test_same_seed_same_history_other_seed_differs():
    def run(seed):
        return run_optimizer(CCMAES(budget=300), G09(), seed=seed, budget=300).history

    a, b, c = run(11), run(11), run(12)
    assert [h.x.tobytes() for h in a] == [h.x.tobytes() for h in b]
    assert [h.f for h in a] == [h.f for h in b]
    assert [h.x.tobytes() for h in a] != [h.x.tobytes() for h in c]


def test_sample_cap_ends_a_run_that_only_hits_the_bounds():
    # A step size a million times the bound range: every sample leaves the box, and the
    # free rejections are capped at max_samples_factor * budget, so the run still ends.
    p = LinearSphere(4)
    r = run_optimizer(CCMAES(budget=50, sigma=1e6, max_samples_factor=3), p, seed=0, budget=50)
    assert r.status == "sample_limit" and r.n_calls == 1 and r.n_evaluations == 1
