"""The comparison's statistics on hand-made samples with known answers (bench/table2/stats.py)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from bench.table2 import stats

pytestmark = pytest.mark.unit


def test_identical_samples_give_p_1_and_a12_one_half():
    x = [1.0, 2.0, 3.0, 4.0, 5.0]
    test = stats.mann_whitney(x, x)
    assert test.p_value == pytest.approx(1.0)
    assert stats.a12(x, x) == 0.5
    constant = stats.mann_whitney([7.0] * 4, [7.0] * 6)
    assert (constant.p_value, constant.method) == (1.0, "constant")
    assert stats.a12([7.0] * 4, [7.0] * 6) == 0.5


@pytest.mark.parametrize("n_a, n_b", [(5, 5), (3, 7), (10, 10), (10, 30)])
def test_fully_separated_samples_give_the_smallest_p_and_a12_1(n_a, n_b):
    a = np.arange(n_a) + 100.0  # every value of a above every value of b
    b = np.arange(n_b, dtype=float)
    test = stats.mann_whitney(a, b)
    assert test.method == "exact"
    assert test.p_value == pytest.approx(2.0 / math.comb(n_a + n_b, n_a), rel=1e-9)
    assert test.p_value == pytest.approx(stats.smallest_p(n_a, n_b))
    assert stats.a12(a, b) == 1.0 and stats.a12(b, a) == 0.0
    assert stats.mann_whitney(b, a).p_value == pytest.approx(test.p_value)  # two-sided


def test_ties_use_the_normal_approximation_and_a12_counts_half():
    a, b = [1.0, 2.0, 2.0, 3.0], [2.0, 2.0, 4.0]
    assert stats.mann_whitney(a, b).method == "asymptotic"
    # pairs: a > b: (3,2)x2 = 2; a == b: (2,2)x4 = 4; of 12 pairs
    assert stats.a12(a, b) == pytest.approx((2 + 0.5 * 4) / 12)
    assert math.isnan(stats.mann_whitney([], b).p_value) and math.isnan(stats.a12(a, [math.nan]))


def test_holm_step_down():
    p = [0.01, 0.04, 0.03, 0.005]
    # sorted: 0.005*4 = 0.02, 0.01*3 = 0.03, 0.03*2 = 0.06, 0.04*1 = 0.04 -> monotone 0.06
    assert stats.holm(p) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert stats.holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])
    out = stats.holm([0.02, math.nan, 0.01])
    assert math.isnan(out[1]) and out[[0, 2]] == pytest.approx([0.02, 0.02])


def test_bootstrap_ci_of_the_median_is_seeded_and_brackets_it():
    v = np.random.default_rng(1).normal(20.0, 5.0, size=30)
    lo, hi = stats.median_ci(v)
    assert lo < np.median(v) < hi
    assert stats.median_ci(v) == (lo, hi)  # the fixed seed: the same interval every time
    assert (hi - lo) < (stats.median_ci(v[:8])[1] - stats.median_ci(v[:8])[0])  # fewer runs, wider
    assert stats.median_ci([3.0, 3.0, 3.0]) == (3.0, 3.0)
    assert all(math.isnan(x) for x in stats.median_ci([1.0]))


def _history(f, feasible=None):
    f = np.asarray(f, dtype=float)
    return pd.DataFrame({"index": np.arange(f.size), "f": f,
                         "feasible": np.ones(f.size, bool) if feasible is None else np.asarray(feasible)})


def test_improvement_at_a_budget_and_first_hits():
    h = _history([100.0, 95.0, 120.0, 85.0, 60.0], feasible=[True, True, True, True, False])
    assert stats.improvement_at(h, 100.0, 0) == 0.0
    assert stats.improvement_at(h, 100.0, 2) == pytest.approx(5.0)
    assert stats.improvement_at(h, 100.0, 4) == pytest.approx(15.0)  # the infeasible 60 does not count
    assert stats.first_hits(h, 100.0, (5.0, 10.0, 30.0)) == [2.0, 4.0, math.inf]


def _runs(groups):
    """Runs from {(init, optimizer, source, budget): [I in %, ...]}."""
    rows = []
    for (init, opt, source, budget), values in groups.items():
        for seed, i in enumerate(values):
            rows.append({"init": init, "optimizer": opt, "source": source, "budget": budget, "seed": seed,
                         "status": "ok", "feasible_initial": True, "feasible_best": True, "F_initial": 100.0,
                         "F_best": 100.0 - i, "improvement": i / 100.0, "key": f"{opt}{source}{init}{seed}"})
    return pd.DataFrame(rows)


def test_summary_tests_and_ranking_on_hand_made_runs():
    runs = _runs({
        ("r1", "mine", "this", 100): [30.0, 31.0, 32.0, 33.0, 34.0],
        ("r1", "cobyla", "reference", 100): [10.0, 11.0, 12.0, 13.0, 14.0],
        ("r1", "ags", "reference", 100): [0.0],  # one run: no test
        ("rall", "mine", "this", 100): [10.0, 11.0, 12.0, 13.0, 14.0],
        ("rall", "cobyla", "reference", 100): [10.0, 11.0, 12.0, 13.0, 14.0],
    })
    table = stats.summary(runs, inits=["r1", "rall"])
    row = table[(table["init"] == "r1") & (table["optimizer"] == "mine")].iloc[0]
    assert (row["n_runs"], row["median_improvement"], row["q1"], row["q3"]) == (5, 32.0, 31.0, 33.0)
    assert row["ci_low"] <= 32.0 <= row["ci_high"]
    ags = table[table["optimizer"] == "ags"].iloc[0]
    assert ags["n_runs"] == 1 and math.isnan(ags["ci_low"])

    tests = stats.pairwise_tests(runs, inits=["r1", "rall"])
    assert len(tests) == 2  # mine vs cobyla on r1 and on rall; ags has one run
    r1 = tests[tests["init"] == "r1"].iloc[0]
    assert (r1["optimizer_a"], r1["source_a"], r1["optimizer_b"], r1["source_b"]) == ("mine", "this", "cobyla",
                                                                                      "reference")
    assert r1["p_value"] == pytest.approx(2 / 252) and r1["a12"] == 1.0 and r1["method"] == "exact"
    rall = tests[tests["init"] == "rall"].iloc[0]
    assert rall["p_value"] == pytest.approx(1.0) and rall["a12"] == 0.5
    # Holm over the two sets of the pair: 2/252 * 2, and max(that, 1.0)
    assert r1["p_holm"] == pytest.approx(4 / 252) and rall["p_holm"] == pytest.approx(1.0)

    ranking = stats.fixed_budget_ranking(runs, inits=["r1", "rall"])
    r1_rank = ranking[ranking["init"] == "r1"]
    assert r1_rank["optimizer"].tolist() == ["mine", "cobyla", "ags"] and r1_rank["rank"].tolist() == [1, 2, 3]
    assert ranking[ranking["init"] == "rall"]["rank"].tolist() == [1, 1]  # a tie shares the rank


def test_groups_with_different_budgets_are_compared_at_the_smaller_one():
    runs = _runs({("r1", "mine", "this", 10): [5.0, 6.0, 7.0], ("r1", "cobyla", "reference", 50): [40.0, 41.0, 42.0]})
    seen = []

    def at_budget(rows, budget):
        seen.append((rows["optimizer"].iloc[0], budget))
        return np.array([1.0, 2.0, 3.0])  # what the reference's runs had after 10 roll-outs

    test = stats.pairwise_tests(runs, at_budget).iloc[0]
    assert seen == [("cobyla", 10)] and test["budget"] == 10
    assert test["a12"] == 1.0 and test["median_b"] == 2.0
    no_history = stats.pairwise_tests(runs, lambda rows, b: np.full(len(rows), np.nan)).iloc[0]
    assert math.isnan(no_history["budget"]) and no_history["a12"] == 0.0  # each at its own budget
