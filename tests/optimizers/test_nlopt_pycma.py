"""COBYLA and AGS (real NLopt) and pycma's constrained CMA-ES on problems with known optima."""

from __future__ import annotations

import numpy as np
import pytest

from bench.errors import BenchError
from bench.optimize import BudgetExhausted, RecordedProblem, run_optimizer
from plugins.optimizers.nlopt import NLopt
from plugins.optimizers.pycma import PyCMA

from .problems import ALL, G06, G09, TR2, LinearSphere

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("make", ALL, ids=[P.name for P in ALL])
def test_cobyla_reaches_the_known_optimum(make):
    # COBYLA is deterministic and converges to machine precision on these smooth problems;
    # 1e-6 relative leaves room for its final trust radius, not for a wrong optimum.
    p = make()
    r = run_optimizer(NLopt("LN_COBYLA", budget=2000), p, seed=0, budget=2000)
    assert r.feasible_best and r.status in ("ok", "roundoff_limited")
    assert abs(r.F_best - p.f_star) <= 1e-6 * abs(p.f_star), (r.F_best, p.f_star)
    assert r.n_calls <= 2000 and r.n_evaluations <= 2001


def test_cobyla_climbs_out_of_an_infeasible_start():
    p = G06()
    p.x0 = np.array([20.0, 10.0])  # inside the first circle: g_1 > 0
    r = run_optimizer(NLopt("LN_COBYLA", budget=500), p, seed=0, budget=500)
    assert not r.feasible_initial and r.improvement is None
    assert r.feasible_best and abs(r.F_best - p.f_star) <= 1e-6 * abs(p.f_star)


def test_ags_gets_close_on_a_2d_problem():
    # AGS is a global search that does not refine (paper, Sec. V): 1 % of f* on TR2 in
    # 500 trials (it reaches 0.56 %), far from x0's 660 %.
    p = TR2()
    r = run_optimizer(NLopt("GN_AGS", budget=500), p, seed=0, budget=500)
    assert r.feasible_best and abs(r.F_best - p.f_star) <= 1e-2 * p.f_star
    assert r.n_calls <= 500


def test_ags_ignores_x0_but_the_best_includes_it():
    # 10-D linear sphere: AGS never comes near x0 = (2, 1, ..., 1) in 200 trials.
    p = LinearSphere(10)
    r = run_optimizer(NLopt("GN_AGS", budget=200), p, seed=0, budget=200)
    assert r.F_best == r.F_initial and r.improvement == 0.0
    np.testing.assert_array_equal(r.x_best, p.x0)
    assert r.n_calls == 200 and r.n_evaluations == 201


def test_ags_limits_are_config_errors():
    p = LinearSphere(11)
    with pytest.raises(BenchError, match="GN_AGS"):
        run_optimizer(NLopt("GN_AGS", budget=10), p, seed=0, budget=10)
    with pytest.raises(BenchError, match="optimizer.algorithm"):
        NLopt("LN_BOBYQA", budget=10)
    with pytest.raises(BenchError, match="optimizer.xtol_rell"):
        run_optimizer(NLopt("LN_COBYLA", budget=10, xtol_rell=1e-3), TR2(), seed=0, budget=10)


def test_nlopt_options_are_applied():
    r = run_optimizer(NLopt("LN_COBYLA", budget=500, xtol_rel=1e-2), TR2(), seed=0, budget=500)
    assert r.n_calls < 60  # stopped by the loose x tolerance, not by the budget


@pytest.mark.parametrize("algorithm", ["LN_COBYLA", "GN_AGS"])
def test_budget_exhausted_propagates_through_nlopt(algorithm):
    # The plugin believes it has 100 evaluations; bench allows 10: bench's exception must
    # cross NLopt's C callback layer unchanged instead of being turned into a status.
    rp = RecordedProblem(TR2(), budget=10)
    rp.evaluate_initial()
    with pytest.raises(BudgetExhausted):
        NLopt(algorithm, budget=100).minimize(rp.view, seed=0)
    assert rp.n_calls == 10


@pytest.mark.parametrize("budget", [1, 2, 3, 7])
def test_ags_never_exceeds_a_tiny_budget(budget):
    # AGS's first iteration makes two trials before it checks maxeval: the plugin stops it.
    r = run_optimizer(NLopt("GN_AGS", budget=budget), G06(), seed=0, budget=budget)
    assert r.status != "budget_exhausted" and r.n_calls <= budget


@pytest.mark.parametrize("make, budget", [(TR2, 1000), (G09, 2000)], ids=["tr2", "g09"])
def test_pycma_finds_a_feasible_near_optimal_point(make, budget):
    # The augmented Lagrangian approaches the boundary from both sides, so the best *feasible*
    # point lags its mean; 1e-4 relative is reached by every seed tried (worst 2e-7).
    for seed in (0, 1):
        p = make()
        r = run_optimizer(PyCMA(budget=budget, sigma0=0.1), p, seed=seed, budget=budget)
        assert r.feasible_best and abs(r.F_best - p.f_star) <= 1e-4 * abs(p.f_star)
        assert r.n_calls <= budget and r.n_evaluations <= budget + 1
        X = np.array([h.x for h in r.history])
        assert np.all(X >= p.lower) and np.all(X <= p.upper)


def test_pycma_from_an_infeasible_start():
    p = TR2()
    p.x0 = np.array([-1.0, -1.0])
    r = run_optimizer(PyCMA(budget=1000), p, seed=3, budget=1000)
    assert not r.feasible_initial and r.feasible_best
    assert abs(r.F_best - 2.0) <= 1e-3 * 2.0


def test_pycma_rejects_unknown_and_reserved_options():
    with pytest.raises(BenchError, match="optimizer.popsizee"):
        PyCMA(budget=10, popsizee=5)
    with pytest.raises(BenchError, match="optimizer.seed"):
        PyCMA(budget=10, seed=5)


def test_pycma_leaves_no_files_behind(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    run_optimizer(PyCMA(budget=100), G09(), seed=0, budget=100)
    assert list(tmp_path.iterdir()) == []
