"""bench/optimize.py: recording, memo, budget, best point, statuses, input errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bench.errors import BenchError
from bench.optimize import (
    BudgetExhausted,
    Evaluation,
    EvaluationRecord,
    ProblemView,
    RecordedProblem,
    run_optimizer,
)
from plugins.optimizers.none import NoOptimizer

from .problems import TR2, LinearSphere

pytestmark = pytest.mark.unit


class Scripted:
    """An optimizer that evaluates a fixed list of points, then returns `status`."""

    def __init__(self, points, budget, status=None):
        self.points, self.budget, self.status = points, budget, status

    def minimize(self, problem, seed):
        for x in self.points:
            problem.evaluate(x)
        return self.status


class Greedy:
    """An optimizer that ignores its budget (bench must stop it)."""

    def __init__(self, budget, swallow=False):
        self.budget, self.swallow = budget, swallow

    def minimize(self, problem, seed):
        rng = np.random.default_rng(seed)
        for _ in range(10 * self.budget):
            try:
                problem.evaluate(rng.uniform(problem.lower, problem.upper))
            except BudgetExhausted:
                if not self.swallow:
                    raise
        return "done"


def one_line(e: pytest.ExceptionInfo) -> str:
    msg = str(e.value)
    assert "\n" not in msg and msg
    return msg


def test_none_reports_x0_only():
    p = TR2()
    r = run_optimizer(NoOptimizer(budget=1), p, seed=0, budget=1)
    assert (r.n_evaluations, r.n_calls, r.status) == (1, 0, "ok")
    assert r.F_initial == r.F_best == 3.0**2 + 2.5**2
    assert r.feasible_initial and r.feasible_best and r.improvement == 0.0
    np.testing.assert_array_equal(r.x_best, p.x0)
    np.testing.assert_array_equal(r.constraints_initial, [2.0 - 5.5])
    assert p.n_simulated == 1


@pytest.mark.parametrize("bad", [0, -3, 1.5, 500.0, "500", None, True])
def test_budget_must_be_a_positive_integer(bad):
    with pytest.raises(BenchError) as e:
        run_optimizer(NoOptimizer(budget=1), TR2(), seed=0, budget=bad)
    msg = one_line(e)
    assert "optimizer.budget" in msg and repr(bad) in msg


def test_budget_must_match_the_optimizers_own():
    with pytest.raises(BenchError) as e:
        run_optimizer(NoOptimizer(budget=5), TR2(), seed=0, budget=6)
    assert "optimizer.budget" in one_line(e)


@pytest.mark.parametrize("bad", [-1, 1.0, "0"])
def test_seed_must_be_a_non_negative_integer(bad):
    with pytest.raises(BenchError) as e:
        run_optimizer(NoOptimizer(budget=1), TR2(), seed=bad, budget=1)
    assert "seed" in one_line(e)


def test_x0_outside_bounds_names_the_coordinates():
    p = LinearSphere(4)
    p.x0 = np.array([2.0, 7.0, 0.0, -6.0])
    with pytest.raises(BenchError) as e:
        run_optimizer(NoOptimizer(budget=1), p, seed=0, budget=1)
    msg = one_line(e)
    assert "x0" in msg and "[1, 3]" in msg and "x0[1]=7" in msg and "x0[3]=-6" in msg
    assert p.n_simulated == 0


def test_malformed_problem_and_x_are_reported():
    p = TR2()
    p.lower = np.zeros(3)
    with pytest.raises(BenchError) as e:
        run_optimizer(NoOptimizer(budget=1), p, seed=0, budget=1)
    assert "problem.lower" in one_line(e)
    for bad in ([1.0, 2.0, 3.0], [np.nan, 1.0], "ab"):
        with pytest.raises(BenchError) as e:
            run_optimizer(Scripted([bad], budget=3), TR2(), seed=0, budget=3)
        assert "problem.evaluate" in one_line(e)


def test_memo_answers_repeated_points_without_simulating():
    p = TR2()
    pts = [[1.0, 1.5], [1.0, 1.5], p.x0, [1.0, 1.5]]
    r = run_optimizer(Scripted(pts, budget=4), p, seed=0, budget=4)
    assert r.n_calls == 4  # every optimizer call counts against the budget ...
    assert r.n_evaluations == 2 == p.n_simulated  # ... but only new points are simulated
    assert [h.index for h in r.history] == [0, 1] and [h.call for h in r.history] == [0, 1]


def test_recorded_problem_memo_keys_on_exact_bytes():
    p = TR2()
    rp = RecordedProblem(p, budget=10)
    a = np.array([1.0, 1.5])
    e1 = rp.evaluate(a)
    a[0] = 2.0  # mutating the caller's array must not alter the record
    e2 = rp.evaluate(np.array([1.0, 1.5]))
    e3 = rp.evaluate(np.array([1.0, np.nextafter(1.5, 2.0)]))
    assert e1 is e2 and e3 is not e1
    assert rp.n_evaluations == 2 and rp.n_calls == 3
    np.testing.assert_array_equal(rp.history[0].x, [1.0, 1.5])
    with pytest.raises(ValueError):
        e1.g[0] = -100.0  # read-only: an optimizer cannot corrupt the memo


def test_budget_exhausted_stops_a_greedy_optimizer():
    p = TR2()
    r = run_optimizer(Greedy(budget=7), p, seed=3, budget=7)
    assert r.status == "budget_exhausted"
    assert r.n_calls == 7 and r.n_evaluations == 8 == p.n_simulated


def test_budget_exhausted_even_if_the_plugin_swallows_it():
    r = run_optimizer(Greedy(budget=5, swallow=True), TR2(), seed=3, budget=5)
    assert r.status == "budget_exhausted" and r.n_calls == 5 and r.n_evaluations == 6


def test_status_string_passes_through_and_other_returns_fail():
    r = run_optimizer(Scripted([], budget=2, status="infeasible_start"), TR2(), seed=0, budget=2)
    assert r.status == "infeasible_start"
    with pytest.raises(BenchError) as e:
        run_optimizer(Scripted([], budget=2, status=42), TR2(), seed=0, budget=2)
    assert "minimize returned 42" in one_line(e)


def test_best_feasible_includes_x0():
    p = TR2()  # x0 = (3, 2.5), f = 15.25, feasible
    worse = [[4.0, 4.0], [0.0, 0.0], [5.0, -1.0]]  # feasible but worse, infeasible, infeasible
    r = run_optimizer(Scripted(worse, budget=3), p, seed=0, budget=3)
    assert r.F_best == r.F_initial == 15.25 and r.feasible_best and r.improvement == 0.0
    np.testing.assert_array_equal(r.x_best, p.x0)
    r = run_optimizer(Scripted([[1.5, 1.0], [1.0, 1.0]], budget=2), TR2(), seed=0, budget=2)
    assert r.F_best == 2.0 and r.improvement == pytest.approx(1 - 2.0 / 15.25)


def test_least_infeasible_point_when_nothing_is_feasible():
    p = TR2()
    p.x0 = np.array([0.0, 0.0])  # g = 2 > 0
    pts = [[0.5, 0.5], [0.9, 0.9], [-1.0, -1.0]]  # g = 1, 0.2, 4
    r = run_optimizer(Scripted(pts, budget=3), p, seed=0, budget=3)
    assert not r.feasible_initial and not r.feasible_best and r.improvement is None
    np.testing.assert_array_equal(r.x_best, [0.9, 0.9])
    assert r.F_best == pytest.approx(1.62)


def test_points_outside_bounds_are_evaluated_but_never_best_feasible():
    p = TR2()
    r = run_optimizer(Scripted([[6.0, -2.9]], budget=1), p, seed=0, budget=1)  # g<0, f<f(x0)
    assert r.n_evaluations == 2 and p.n_simulated == 2
    assert r.history[1].in_bounds is False and r.history[1].feasible is False
    np.testing.assert_array_equal(r.x_best, p.x0)


class _FailingRollout(TR2):
    def evaluate(self, x):
        ev = super().evaluate(x)
        if x[0] > 4.0:
            return Evaluation(f=float("nan"), g=np.array([np.nan]), info={"reason": "diverged"})
        return ev


def test_a_failed_rollout_is_an_infeasible_record_with_its_reason():
    r = run_optimizer(Scripted([[4.5, 0.0]], budget=1), _FailingRollout(), seed=0, budget=1)
    rec = r.history[1]
    assert not rec.feasible and rec.info == {"reason": "diverged"} and rec.max_violation == np.inf
    assert r.F_best == r.F_initial


def test_json_dict_and_history_frame():
    seen: list[EvaluationRecord] = []
    p = TR2()
    r = run_optimizer(Scripted([[1.0, 1.5], [0.0, 0.0]], budget=2), p, seed=4, budget=2,
                      on_evaluation=seen.append)
    assert [s.index for s in seen] == [0, 1, 2]
    d = r.to_json_dict(optimizer="scripted", init="r1")
    assert list(d) == ["optimizer", "init", "seed", "budget", "n_evaluations", "F_initial",
                       "feasible_initial", "F_best", "feasible_best", "improvement", "x_best",
                       "status", "wall_s"]
    text = json.dumps(d, allow_nan=False)
    assert '"feasible_best": true' in text and d["x_best"] == [1.0, 1.5] and d["seed"] == 4
    p2 = TR2()
    p2.x0 = np.array([0.0, 0.0])
    d2 = run_optimizer(NoOptimizer(budget=1), p2, seed=0, budget=1).to_json_dict("none", "s1")
    assert d2["improvement"] is None and d2["feasible_initial"] is False
    assert '"improvement": null' in json.dumps(d2, allow_nan=False)

    df = r.history_frame()
    assert list(df.columns) == ["index", "x_0", "x_1", "f", "g_sum_ge_2", "feasible", "wall_s"]
    assert df["feasible"].tolist() == [True, True, False] and df["index"].tolist() == [0, 1, 2]


def test_view_exposes_exactly_the_contract():
    rp = RecordedProblem(TR2(), budget=1)
    view = rp.view
    assert isinstance(view, ProblemView)
    public = {a for a in dir(view) if not a.startswith("_")}
    assert public == {"dim", "n_constraints", "lower", "upper", "x0", "evaluate"}
    with pytest.raises(AttributeError):
        view.history  # noqa: B018 - bench-side state is not reachable through the view
    with pytest.raises(ValueError):
        view.lower[0] = 0.0
