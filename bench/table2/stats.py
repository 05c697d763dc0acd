"""Statistics that tell two optimizers apart on a set, and the tables of the comparison.

What is compared is Eq. 18's improvement I = 1 − F*/F_initial, in % (larger is better), one value
per run, over the runs of a *group*: one optimizer on one initial set at one budget K, from one
*source* (``this`` grid or the ``reference`` one, `bench.table2.reference`). A run whose start is
infeasible has no I and is not a sample; a failed run neither.

- `median_ci`: the median's 95 % confidence interval by the percentile bootstrap: 10,000
  resamples of the runs with replacement, drawn by ``numpy.random.default_rng(BOOTSTRAP_SEED)``
  (the same draws for every group, so a table is reproducible to the bit); the 2.5 % and 97.5 %
  quantiles of the resampled medians. Fewer than 2 runs: no interval (NaN).
- `mann_whitney`: the two-sided Mann–Whitney U test (`scipy.stats.mannwhitneyu`): its *exact*
  null distribution when the pooled samples have no ties (every p is then exact: fully separated
  samples of sizes m and n give the smallest p there is, 2 / C(m + n, m)); the normal
  approximation with the tie correction and the continuity correction when they have ties.
  Identical constant samples: p = 1.
- `holm`: Holm's step-down correction of a family of p-values (controls the family-wise error
  rate): the family is one pair of groups across the sets it meets on.
- `a12`: the Vargha–Delaney effect size A12 = P(I_a > I_b) + ½ P(I_a = I_b): the probability
  that a run of a improves more than a run of b (0.5: no difference; 1: every run of a beats
  every run of b; 0: the reverse). Vargha & Delaney's thresholds: 0.56 small, 0.64 medium,
  0.71 large (and symmetrically below 0.5).
- `improvement_at`: a run's I after its first B roll-outs (x0 and B more, read from its
  history), so that groups with different budgets are compared at the smaller one.

The tables (`summary`, `pairwise_tests`, `fixed_budget_ranking`) take the runs of every source
as one DataFrame (the columns of runs.csv, plus ``source``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import combinations

import numpy as np
import pandas as pd
from scipy import stats as sps

RESAMPLES = 10_000  # bootstrap resamples of a median's confidence interval
CI_LEVEL = 0.95
BOOTSTRAP_SEED = 15  # numpy.random.default_rng seed of every bootstrap (issue 15)
EXACT_MAX_N = 200  # the exact U distribution up to this many pooled runs (without ties)
TARGETS = (10.0, 20.0, 30.0)  # I (%) of the data profile (Fig. 11)
ALPHA = 0.05  # the level the report reads p_holm at
FAILED = "failed"
INFEASIBLE_START = "infeasible_start"
THIS, REFERENCE = "this", "reference"
GROUP = ("init", "optimizer", "source", "budget")

#: Values at a budget: (the group's runs, budget B) -> each run's I (%) after B roll-outs (NaN
#: where its history is not available).
AtBudget = Callable[[pd.DataFrame, int], np.ndarray]


def _finite(values: Sequence[float] | np.ndarray) -> np.ndarray:
    v = np.asarray(values, dtype=float).ravel()
    return v[np.isfinite(v)]


# -- the statistics --------------------------------------------------------------------------

def median_ci(values: Sequence[float] | np.ndarray, resamples: int = RESAMPLES, level: float = CI_LEVEL,
              seed: int = BOOTSTRAP_SEED) -> tuple[float, float]:
    """The percentile-bootstrap confidence interval of the median of `values` (NaNs dropped):
    `resamples` resamples with replacement from ``numpy.random.default_rng(seed)``, the
    ``(1 − level)/2`` and ``(1 + level)/2`` quantiles of their medians. (NaN, NaN) for fewer
    than 2 values."""
    v = _finite(values)
    if v.size < 2:
        return (math.nan, math.nan)
    if np.ptp(v) == 0:
        return (float(v[0]), float(v[0]))
    rng = np.random.default_rng(seed)
    medians = np.empty(resamples)
    chunk = max(1, 2_000_000 // v.size)  # at most ~16 MB of indices at a time
    for start in range(0, resamples, chunk):
        stop = min(resamples, start + chunk)
        medians[start:stop] = np.median(v[rng.integers(0, v.size, size=(stop - start, v.size))], axis=1)
    lo, hi = np.quantile(medians, [(1 - level) / 2, (1 + level) / 2])
    return (float(lo), float(hi))


@dataclass(frozen=True)
class MannWhitney:
    """A two-sided Mann–Whitney U test: U of the first sample, its p-value and how it was
    computed (``exact``, ``asymptotic`` with the tie and continuity corrections, ``constant``:
    every value equal, p = 1; ``none``: a sample is empty)."""

    u: float
    p_value: float
    method: str


def mann_whitney(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> MannWhitney:
    """The two-sided Mann–Whitney U test of samples `a` and `b` (NaNs dropped; see the module
    doc for the method)."""
    x, y = _finite(a), _finite(b)
    if x.size == 0 or y.size == 0:
        return MannWhitney(math.nan, math.nan, "none")
    pooled = np.concatenate([x, y])
    if np.ptp(pooled) == 0:
        return MannWhitney(x.size * y.size / 2.0, 1.0, "constant")
    ties = np.unique(pooled).size < pooled.size
    method = "exact" if not ties and pooled.size <= EXACT_MAX_N else "asymptotic"
    res = sps.mannwhitneyu(x, y, alternative="two-sided", method=method, use_continuity=True)
    return MannWhitney(float(res.statistic), float(min(1.0, res.pvalue)), method)


def smallest_p(n_a: int, n_b: int) -> float:
    """The smallest two-sided p-value the exact test can give for sizes `n_a`, `n_b`: that of
    fully separated samples, 2 / C(n_a + n_b, n_a) (at most 1)."""
    if n_a < 1 or n_b < 1:
        return math.nan
    return min(1.0, 2.0 / math.comb(n_a + n_b, n_a))


def a12(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> float:
    """Vargha–Delaney A12 = P(A > B) + ½ P(A = B) over every pair of a value of `a` and one of
    `b` (NaNs dropped); NaN when a sample is empty."""
    x, y = _finite(a), _finite(b)
    if x.size == 0 or y.size == 0:
        return math.nan
    greater = (x[:, None] > y[None, :]).mean()
    equal = (x[:, None] == y[None, :]).mean()
    return float(greater + 0.5 * equal)


def holm(p_values: Sequence[float] | np.ndarray) -> np.ndarray:
    """Holm's step-down adjusted p-values, in the order given (NaNs stay NaN and are not
    counted in the family): the i-th smallest of m p-values becomes
    ``max over j <= i of min(1, (m − j + 1) p_(j))``."""
    p = np.asarray(p_values, dtype=float)
    out = np.full(p.shape, math.nan)
    ok = np.flatnonzero(np.isfinite(p))
    m = ok.size
    if m == 0:
        return out
    order = ok[np.argsort(p[ok], kind="stable")]
    adjusted = np.minimum(1.0, (m - np.arange(m)) * p[order])
    out[order] = np.maximum.accumulate(adjusted)
    return out


# -- one run ---------------------------------------------------------------------------------

def _start_f(history: pd.DataFrame, f_initial: float) -> float:
    """F of the start: the history's roll-out 0 (full precision: runs.csv rounds F_initial to 10
    digits), else `f_initial`."""
    first = history[history["index"] == 0]
    if len(first):
        return float(first["f"].iloc[0])
    return float(f_initial)


def improvement_at(history: pd.DataFrame, f_initial: float, budget: int) -> float:
    """A run's I (%) after its first `budget` roll-outs past x0 (history rows with index <=
    budget): 100 (F_initial − best feasible f) / |F_initial| (0 when none beats the start), with
    F_initial the history's roll-out 0 where it has one (else `f_initial`); NaN when it is not
    finite or 0."""
    f_initial = _start_f(history, f_initial)
    if not math.isfinite(f_initial) or f_initial == 0:
        return math.nan
    h = history[history["index"] <= budget]
    f = h.loc[h["feasible"].astype(bool), "f"].to_numpy(dtype=float)
    best = min(float(f.min()) if f.size else math.inf, f_initial)
    return 100.0 * (f_initial - best) / abs(f_initial)


def first_hits(history: pd.DataFrame, f_initial: float, targets: Sequence[float] = TARGETS) -> list[float]:
    """For each target I (%), the roll-outs a run had simulated (x0 included: history index + 1)
    when its best feasible F first reached it; inf when it never did (F_initial: as in
    `improvement_at`)."""
    f_initial = _start_f(history, f_initial)
    out = []
    feasible = history["feasible"].astype(bool).to_numpy()
    f = np.where(feasible, history["f"].to_numpy(dtype=float), np.inf)
    best = np.minimum.accumulate(f) if f.size else f
    index = history["index"].to_numpy()
    for t in targets:
        hit = np.flatnonzero(best <= f_initial * (1 - t / 100.0)) if math.isfinite(f_initial) else np.array([])
        out.append(float(index[hit[0]] + 1) if hit.size else math.inf)
    return out


# -- the tables ------------------------------------------------------------------------------

def _prepare(runs: pd.DataFrame) -> pd.DataFrame:
    """The runs with a fresh index and a ``source`` column (``this`` where there is none)."""
    out = runs.reset_index(drop=True)
    if "source" not in out:
        out = out.assign(source=THIS)
    return out


def samples(runs: pd.DataFrame) -> pd.DataFrame:
    """The runs that are samples of I: not failed, with an improvement; column ``I`` in %."""
    runs = _prepare(runs)
    ok = runs[(runs["status"] != FAILED) & runs["improvement"].notna()].copy()
    ok["I"] = ok["improvement"].astype(float) * 100.0
    return ok


def _note(rows: pd.DataFrame) -> str:
    """"failed", "//" (the optimizer cannot start), "/" (the start is infeasible: no I) or ""."""
    done = rows[rows["status"] != FAILED]
    if len(rows) and not len(done):
        return FAILED
    if len(done) and (done["status"] == INFEASIBLE_START).all():
        return "//"
    if len(done) and not done["feasible_initial"].astype(bool).any():
        return "/"
    return ""


def _group_order(runs: pd.DataFrame) -> list[tuple]:
    """The groups (init, optimizer, source, budget) in the order of the runs (this grid first)."""
    ordered = runs.assign(_src=(runs["source"] != THIS).astype(int))
    ordered = ordered.sort_values("_src", kind="stable")
    return list(dict.fromkeys(tuple(r) for r in ordered[list(GROUP)].itertuples(index=False)))


def summary(runs: pd.DataFrame, inits: Sequence[str] | None = None) -> pd.DataFrame:
    """comparison.csv: one row per group: ``init, optimizer, source, budget, n_runs,
    median_improvement, q1, q3, ci_low, ci_high`` (I in %; the CI of the median, `median_ci`),
    then ``n_failed``, ``median_F_best`` (the runs whose best point is feasible), ``note``
    ("/", "//", "failed" as in Table II) and ``code_version`` where the runs have one."""
    records = []
    runs = _prepare(runs)
    order = _group_order(runs)
    if inits is not None:
        rank = {i: k for k, i in enumerate(inits)}
        order = sorted(order, key=lambda g: rank.get(g[0], len(rank)))
    ok_all = samples(runs)
    for init, opt, source, budget in order:
        rows = runs[(runs["init"] == init) & (runs["optimizer"] == opt) & (runs["source"] == source)
                    & (runs["budget"] == budget)]
        ok = ok_all.loc[ok_all.index.intersection(rows.index), "I"].to_numpy(dtype=float)
        q1, med, q3 = np.quantile(ok, [0.25, 0.5, 0.75]) if ok.size else (math.nan,) * 3
        lo, hi = median_ci(ok)
        best = rows[(rows["status"] != FAILED) & rows["feasible_best"].astype(bool)]["F_best"]
        codes = sorted(set(rows["code_version"].dropna().astype(str))) if "code_version" in rows else []
        records.append({
            "init": init, "optimizer": opt, "source": source, "budget": int(budget), "n_runs": int(ok.size),
            "median_improvement": float(med), "q1": float(q1), "q3": float(q3), "ci_low": lo, "ci_high": hi,
            "n_failed": int((rows["status"] == FAILED).sum()),
            "median_F_best": float(best.median()) if len(best) else math.nan,
            "note": _note(rows), "code_version": " ".join(codes),
        })
    return pd.DataFrame(records, columns=[*GROUP, "n_runs", "median_improvement", "q1", "q3", "ci_low", "ci_high",
                                          "n_failed", "median_F_best", "note", "code_version"])


def _values(rows: pd.DataFrame, budget: int, at_budget: AtBudget | None) -> tuple[np.ndarray, bool]:
    """The group's I (%) at `budget`: its own values when it ran with that budget, else from the
    histories; (values, True) when they are at `budget`, (own values, False) when a history
    was missing."""
    own = rows["I"].to_numpy(dtype=float)
    if int(rows["budget"].iloc[0]) <= budget:
        return own, True
    if at_budget is None:
        return own, False
    at = np.asarray(at_budget(rows, budget), dtype=float)
    if at.size != own.size or not np.isfinite(at).all():
        return own, False
    return at, True


TEST_COLUMNS = ["init", "optimizer_a", "source_a", "budget_a", "optimizer_b", "source_b", "budget_b", "budget",
                "n_a", "n_b", "median_a", "median_b", "u", "p_value", "method", "p_holm", "a12", "smallest_p"]


def pairwise_tests(runs: pd.DataFrame, at_budget: AtBudget | None = None, min_runs: int = 2,
                   inits: Sequence[str] | None = None) -> pd.DataFrame:
    """comparison_tests.csv: for every two groups on the same set with at least `min_runs` runs
    each: ``init, optimizer_a, source_a, budget_a, optimizer_b, source_b, budget_b, budget`` (the
    roll-outs compared at: the smaller budget, read from the histories for the larger one; empty
    when a history was missing and each group is taken at its own budget), ``n_a, n_b,
    median_a, median_b`` (I in %), ``u`` (U of a), ``p_value`` (`mann_whitney`), ``method``,
    ``p_holm`` (`holm` over the sets of the same pair of groups), ``a12`` (`a12`: P(a's run
    improves more than b's)), ``smallest_p`` (`smallest_p` for these sizes). Group a is the
    first of the two in `summary`'s order (this grid's before the reference's)."""
    runs = _prepare(runs)
    ok = samples(runs)
    order = _group_order(runs)
    if inits is not None:
        rank = {i: k for k, i in enumerate(inits)}
        order = sorted(order, key=lambda g: rank.get(g[0], len(rank)))
    groups: dict[tuple, pd.DataFrame] = {}
    for g in order:
        rows = ok[(ok["init"] == g[0]) & (ok["optimizer"] == g[1]) & (ok["source"] == g[2]) & (ok["budget"] == g[3])]
        if len(rows) >= min_runs:
            groups[g] = rows
    records = []
    for ga, gb in combinations(groups, 2):
        if ga[0] != gb[0]:
            continue
        budget = min(int(ga[3]), int(gb[3]))
        xa, at_a = _values(groups[ga], budget, at_budget)
        xb, at_b = _values(groups[gb], budget, at_budget)
        test = mann_whitney(xa, xb)
        records.append({
            "init": ga[0], "optimizer_a": ga[1], "source_a": ga[2], "budget_a": int(ga[3]),
            "optimizer_b": gb[1], "source_b": gb[2], "budget_b": int(gb[3]),
            "budget": budget if at_a and at_b else math.nan,
            "n_a": int(xa.size), "n_b": int(xb.size),
            "median_a": float(np.median(xa)), "median_b": float(np.median(xb)),
            "u": test.u, "p_value": test.p_value, "method": test.method, "a12": a12(xa, xb),
            "smallest_p": smallest_p(int(xa.size), int(xb.size)),
        })
    df = pd.DataFrame(records, columns=[c for c in TEST_COLUMNS if c != "p_holm"])
    df["p_holm"] = math.nan
    family = ["optimizer_a", "source_a", "budget_a", "optimizer_b", "source_b", "budget_b"]
    for _, idx in df.groupby(family, sort=False).groups.items():
        df.loc[idx, "p_holm"] = holm(df.loc[idx, "p_value"].to_numpy())
    return df[TEST_COLUMNS]


RANKING_COLUMNS = ["init", "budget", "rank", "optimizer", "source", "budget_run", "n_runs", "median_improvement"]


def fixed_budget_ranking(runs: pd.DataFrame, at_budget: AtBudget | None = None,
                         inits: Sequence[str] | None = None) -> pd.DataFrame:
    """comparison_ranking.csv: per set, the groups ranked by their median I (%) after the
    smallest budget any group of the set ran with (`improvement_at` from the histories for the
    larger budgets; a group whose histories are missing is left out): ``init, budget, rank``
    (1 = the largest median; ties share the better rank), ``optimizer, source, budget_run`` (the
    group's own K), ``n_runs, median_improvement``."""
    ok = samples(runs)
    records = []
    set_order = list(dict.fromkeys(ok["init"]))
    if inits is not None:
        set_order = [i for i in inits if i in set_order] + [i for i in set_order if i not in inits]
    order = _group_order(ok)
    for init in set_order:
        mine = [g for g in order if g[0] == init]
        if not mine:
            continue
        budget = min(int(g[3]) for g in mine)
        rows = []
        for g in mine:
            sel = ok[(ok["init"] == g[0]) & (ok["optimizer"] == g[1]) & (ok["source"] == g[2]) & (ok["budget"] == g[3])]
            values, at = _values(sel, budget, at_budget)
            if at:
                rows.append({"init": init, "budget": budget, "optimizer": g[1], "source": g[2],
                             "budget_run": int(g[3]), "n_runs": int(values.size),
                             "median_improvement": float(np.median(values))})
        ranked = pd.DataFrame(rows)
        if ranked.empty:
            continue
        ranked["rank"] = ranked["median_improvement"].rank(ascending=False, method="min").astype(int)
        records.extend(ranked.sort_values(["rank"], kind="stable").to_dict("records"))
    return pd.DataFrame(records, columns=RANKING_COLUMNS)
