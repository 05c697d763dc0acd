"""DaqpHierarchy (one DAQP hierarchical QP per solve) against the cascade, on the same families.

DAQP's hierarchy is lexicographic: a level whose damped slack exceeds DAQP's primal_tol is
refined to its undamped least-squares optimum, so on such levels x differs from
`Cascade(ε = 1e-6)` by the cascade's own ε-bias (O(ε/σ²)), not by a solver error (see the
`bench.controller.daqp_hierarchy` docstring). Hence three kinds of checks:

- exact agreement (1e-8) where no level conflicts (iCub-sized S1 with free or level-2 bounds);
- on every family: the invariants of a strict hierarchy to 1e-6 (level 1's residual is level 1
  solved alone, level 2's residual optimal given level 1, constraints hold) and agreement with
  the cascade within the measured ε-bias bound X_TOL;
- DAQP's semantics pinned on a one-row problem (damped below primal_tol, undamped above), so
  that a DAQP upgrade that changes them fails here;
- the recovery of a level DAQP fails on (the lower levels re-solved by the cascade's level QPs),
  on the iCub roll-out step that showed it and on failures forced on the families above.
"""

from pathlib import Path

import numpy as np
import pytest
import qpsolvers
from .test_cascade import EPS, brute_force, n_active, problem, residual, rows

from bench.controller.cascade import Cascade, QPError, weighted_sum
from bench.controller.daqp_hierarchy import DaqpHierarchy
from bench.controller.qp import QpsolversSolver
from bench.errors import BenchError
from .problems import make_problem

pytestmark = pytest.mark.unit

SEEDS = range(4)
DATA = Path(__file__).resolve().parent / "data"
X_TOL = 5e-5  # |x - x_cascade| bound: the cascade's eps-bias on refined levels (<= 3.9e-5 seen)
FAMILIES = {  # keyword arguments of test_cascade.problem
    "plain": {},
    "rank-deficient": dict(m1=5, rank1=3),
    "pinned": dict(m1=8, m2=6, bound=0.05),
}


def cascade(n):
    return Cascade(n, QpsolversSolver("daqp"))


def icub(seed, active, pick):
    levels, lb, ub = make_problem(
        seed, n_active=active, pick_level=pick, loose=2.0 if active else 10.0
    )
    return levels, dict(lb=lb, ub=ub)


def posture(seed):
    """A third level: all 32 joints toward a random posture (overdetermined: a conflict)."""
    rng = np.random.default_rng(100 + seed)
    return np.hstack([np.zeros((32, 6)), np.eye(32)]), 0.5 * rng.standard_normal(32)


def box_ok(x, cons, tol=1e-7):
    lb = cons.get("lb", np.full(x.size, -np.inf))
    ub = cons.get("ub", np.full(x.size, np.inf))
    return np.all(x <= ub + tol) and np.all(x >= lb - tol)


# -- agreement ------------------------------------------------------------------------------


@pytest.mark.parametrize("active, pick", [(0, 2), (4, 2)])
def test_equals_cascade_without_conflicts(active, pick):
    """iCub S1, bounds free or binding at level 2 only: no level is refined, same x as the
    cascade to rounding."""
    d = DaqpHierarchy(38)
    for seed in SEEDS:
        levels, cons = icub(seed, active, pick)
        np.testing.assert_allclose(d.solve_arrays(levels, **cons), cascade(38).solve_arrays(levels, **cons),
                                   atol=1e-8)


@pytest.mark.parametrize("family", FAMILIES)
def test_invariants_and_agreement(family):
    """Small problems with conflicts and active bounds at levels 1 and 2 (and rank-deficient
    level 1): level 1 kept and optimal, level 2 optimal given it, constraints hold, x within the
    cascade's eps-bias."""
    d = DaqpHierarchy(12)
    for seed in SEEDS:
        levels, cons = problem(seed, **FAMILIES[family])
        x1 = d.solve_arrays(levels[:1], **cons)
        x12 = d.solve_arrays(levels, **cons)
        assert n_active(x12, cons) >= 1, "the test needs active constraints"
        assert residual(levels[0], x12) == pytest.approx(residual(levels[0], x1), abs=1e-6)
        # level 1 solved lexicographically: as good as the damped brute force, not worse
        assert residual(levels[0], x1) == pytest.approx(
            residual(levels[0], brute_force(levels[:1], cons)), abs=1e-6
        )
        assert residual(levels[0], x1) <= residual(levels[0], brute_force(levels[:1], cons)) + 1e-9
        best = brute_force(levels, cons, x_keep=x1)
        assert residual(levels[1], x12) == pytest.approx(residual(levels[1], best), abs=1e-6)
        C, e = rows(cons)
        assert np.all(C @ x12 <= e + 1e-6)
        np.testing.assert_allclose(x12, cascade(12).solve_arrays(levels, **cons), atol=X_TOL)


@pytest.mark.parametrize("family", ["rank-deficient", "pinned"])
def test_conflicting_levels_are_the_cascades_eps_to_zero_limit(family):
    """Both levels conflict (large residuals), so DAQP refines both: x is the cascade's limit
    eps -> 0 (Richardson extrapolation of eps = 1e-7 and 1e-8, whose bias is linear in eps),
    while the cascade at eps = 1e-6 is off by its bias."""
    d = DaqpHierarchy(12)
    for seed in SEEDS:
        levels, cons = problem(seed, **FAMILIES[family])
        x7, x8 = (Cascade(12, QpsolversSolver("daqp"), regularization=eps).solve_arrays(levels, **cons)
                  for eps in (1e-7, 1e-8))
        np.testing.assert_allclose(d.solve_arrays(levels, **cons), x8 + (x8 - x7) / 9, atol=1e-7)


@pytest.mark.parametrize("active, pick", [(4, 1), (8, 1)])
def test_icub_bounds_active_at_level1(active, pick):
    d = DaqpHierarchy(38)
    for seed in range(2):
        levels, cons = icub(seed, active, pick)
        x1, x12 = d.solve_arrays(levels[:1], **cons), d.solve_arrays(levels, **cons)
        assert residual(levels[0], x12) == pytest.approx(residual(levels[0], x1), abs=1e-6)
        assert box_ok(x12, cons, 1e-6)
        np.testing.assert_allclose(x12, cascade(38).solve_arrays(levels, **cons), atol=X_TOL)


def test_three_levels_each_kept():
    d = DaqpHierarchy(12)
    levels, cons = problem(0, m1=3, m2=4)
    rng = np.random.default_rng(7)
    levels.append((rng.standard_normal((6, 12)), rng.standard_normal(6)))
    x12 = d.solve_arrays(levels[:2], **cons)
    x123 = d.solve_arrays(levels, **cons)
    for level in levels[:2]:
        assert residual(level, x123) == pytest.approx(residual(level, x12), abs=1e-6)
    best = brute_force(levels, cons, x_keep=x12)
    assert residual(levels[2], x123) == pytest.approx(residual(levels[2], best), abs=1e-6)
    np.testing.assert_allclose(x123, cascade(12).solve_arrays(levels, **cons), atol=X_TOL)


@pytest.mark.parametrize("active", [0, 4])
def test_icub_three_levels_with_posture(active):
    d = DaqpHierarchy(38)
    for seed in range(2):
        levels, cons = icub(seed, active, 2)
        levels.append(posture(seed))
        x12, x123 = d.solve_arrays(levels[:2], **cons), d.solve_arrays(levels, **cons)
        for level in levels[:2]:
            assert residual(level, x123) == pytest.approx(residual(level, x12), abs=1e-6)
        assert box_ok(x123, cons, 1e-6)
        np.testing.assert_allclose(x123, cascade(38).solve_arrays(levels, **cons), atol=X_TOL)


# -- DAQP's semantics, pinned -----------------------------------------------------------------


@pytest.mark.parametrize("eps", [1e-6, 1e-4])
def test_level_damped_below_primal_tol_undamped_above(eps):
    """One row 2 x_0 = b. DAQP's normalized slack is eps b / ((4 + eps) 2): below primal_tol
    (1e-6) the level is the cascade's damped one, b·2/(4 + eps) with eps = the soft weight;
    above it, DAQP refines to the undamped b/2."""
    d = DaqpHierarchy(3, regularization=eps)
    A = np.array([[2.0, 0.0, 0.0]])
    small = 0.01 if eps == 1e-4 else 1.0
    x = d.solve_arrays([(A, np.array([small]))])
    assert x[0] == pytest.approx(2 * small / (4 + eps), abs=1e-15)
    np.testing.assert_allclose(x, Cascade(3, QpsolversSolver("daqp"), regularization=eps).solve_arrays(
        [(A, np.array([small]))]), atol=1e-15)
    x = d.solve_arrays([(A, np.array([100.0]))])  # refined until the slack is within primal_tol
    assert abs(2 * x[0] - 100.0) <= 2 * d.primal_tol  # (normalized slack: residual / |a|)
    assert abs(x[0] - 200.0 / (4 + eps)) > 10 * eps  # not the damped 50 - 50 eps / (4 + eps)


def test_lower_level_cannot_degrade_a_refined_level():
    """Level 1 conflicts (x_0 = 1 and x_0 = 3: LS 2), level 2 wants x_0 = 10: x_0 stays 2."""
    d = DaqpHierarchy(3)
    level1 = (np.array([[1.0, 0, 0], [1.0, 0, 0]]), np.array([1.0, 3.0]))
    level2 = (np.array([[1.0, 0, 0], [0, 1.0, 0]]), np.array([10.0, 4.0]))
    x = d.solve_arrays([level1, level2])
    np.testing.assert_allclose(x, [2.0, 4.0, 0.0], atol=1e-9)


# -- structure -------------------------------------------------------------------------------


def test_reused_model_gives_a_fresh_models_answer():
    """Alternating problems of the same shape through one object: no state carried over."""
    d = DaqpHierarchy(12)
    cases = [problem(seed) for seed in SEEDS]
    first = [d.solve_arrays(levels, **cons) for levels, cons in cases]
    for (levels, cons), x in zip(cases * 2, first * 2):
        np.testing.assert_allclose(d.solve_arrays(levels, **cons), x, atol=1e-12)
        np.testing.assert_allclose(DaqpHierarchy(12).solve_arrays(levels, **cons), x, atol=1e-12)


def test_empty_null_space_and_empty_levels():
    d = DaqpHierarchy(12)
    rng = np.random.default_rng(3)
    full = (rng.standard_normal((12, 12)), rng.standard_normal(12))
    other = (rng.standard_normal((3, 12)), rng.standard_normal(3))
    np.testing.assert_allclose(d.solve_arrays([full, other]), d.solve_arrays([full]), atol=1e-9)
    levels, cons = problem(1)
    empty = (np.zeros((0, 12)), np.zeros(0))
    np.testing.assert_allclose(d.solve_arrays([empty, *levels, empty], **cons), d.solve_arrays(levels, **cons),
                               atol=1e-12)
    assert np.all(d.solve_arrays([], **cons) == 0.0)  # 0 is feasible: the least-norm point


def test_zero_weight_rows_are_dropped():
    """A task of weight 0 folded into a level (zero rows: DAQP alone would call them
    infeasible) changes nothing."""
    d = DaqpHierarchy(12)
    levels, cons = problem(2)
    (A1, b1), level2 = levels
    rng = np.random.default_rng(1)
    off = weighted_sum([(A1, b1, 1.0), (rng.standard_normal((2, 12)), rng.standard_normal(2), 0.0)])
    np.testing.assert_allclose(d.solve_arrays([off, level2], **cons), d.solve_arrays(levels, **cons), atol=1e-9)


def test_single_entry_rows_of_G_are_bounds():
    """Joint limits as rows of G (as mink states them; scaled, duplicated, mixed with general
    rows and with lb/ub) give the box form's x; a changed sign pattern is picked up."""
    d = DaqpHierarchy(38)
    levels, cons = icub(0, 4, 2)
    lb, ub = cons["lb"], cons["ub"]
    eye = np.eye(38)[6:]
    G = np.vstack([2.0 * eye, -eye, eye[:5]])  # 2 x_j <= 2 ub_j, -x_j <= -lb_j, x_j <= 0.9 ub_j
    h = np.concatenate([2.0 * ub[6:], -lb[6:], 0.9 * ub[6:11]])
    tight = ub.copy()
    tight[6:11] *= 0.9
    x_box = d.solve_arrays(levels, lb=lb, ub=tight)
    np.testing.assert_allclose(d.solve_arrays(levels, G=G, h=h), x_box, atol=1e-12)
    np.testing.assert_allclose(d.solve_arrays(levels, G=G, h=h), cascade(38).solve_arrays(levels, G=G, h=h),
                               atol=1e-8)
    general = np.random.default_rng(4).standard_normal((1, 38))
    G2, h2 = np.vstack([G, general]), np.r_[h, 0.1]
    np.testing.assert_allclose(d.solve_arrays(levels, G=G2, h=h2),
                               d.solve_arrays(levels, G=general, h=np.array([0.1]), lb=lb, ub=tight),
                               atol=1e-12)
    np.testing.assert_allclose(d.solve_arrays(levels, G=-G, h=h), d.solve_arrays(levels, lb=-tight, ub=-lb),
                               atol=1e-12)  # the cached pattern flipped sign


# -- failures --------------------------------------------------------------------------------


@pytest.mark.parametrize("case", ["G", "box", "zero-row"])
def test_infeasible_hard_constraints_raise(case):
    """DAQP reports these as exitflag 3 (or a failed setup), with a point: QPError, level 1."""
    levels, cons = problem(0)
    if case == "G":  # x_3 <= -1 and x_3 >= 1
        G = np.zeros((2, 12))
        G[0, 3], G[1, 3] = 1.0, -1.0
        kwargs = dict(G=G, h=np.array([-1.0, -1.0]))
    elif case == "box":
        kwargs = dict(lb=np.full(12, 0.5), ub=np.full(12, 0.2))
    else:  # 0 x <= -1
        kwargs = dict(G=np.zeros((1, 12)), h=np.array([-1.0]))
    d = DaqpHierarchy(12)
    with pytest.raises(QPError) as info:
        d.solve_arrays(levels, **kwargs)
    message = str(info.value)
    assert "level 1" in message and "daqp" in message and "\n" not in message
    x = d.solve_arrays(levels, **cons)  # the object stays usable
    assert box_ok(x, cons)


def test_bad_input_is_a_bench_error():
    d = DaqpHierarchy(4)
    with pytest.raises(BenchError, match="level 1"):
        d.solve_arrays([(np.zeros((2, 3)), np.zeros(2))])
    with pytest.raises(BenchError, match="level 2"):
        d.solve_arrays([(np.eye(4), np.zeros(4)), (np.eye(4), np.array([0.0, np.nan, 0, 0]))])
    with pytest.raises(BenchError, match="G and h"):
        d.solve_arrays([(np.eye(4), np.zeros(4))], G=np.eye(4))
    with pytest.raises(BenchError, match="lb"):
        d.solve_arrays([(np.eye(4), np.zeros(4))], lb=np.full(4, np.nan))
    with pytest.raises(BenchError, match="regularization"):
        DaqpHierarchy(4, regularization=0.0)


# -- a lower level DAQP fails on: the recovery --------------------------------------------------


def degenerate_vertex():
    """The iCub roll-out step (init=r1, t = 2.18 s) on which DAQP's hierarchy fails at level 3
    (exitflag 3): levels 1 and 2 end on a vertex of 27 held task rows and 11 joint bounds whose
    stacked rows have sigma_min 7.4e-9 (the left knee at its straight-leg limit)."""
    d = np.load(DATA / "daqp_degenerate_vertex.npz")
    posture = np.hstack([np.zeros((32, 6)), np.eye(32)])  # level 3: every joint, identity rows
    levels = [(d["A0"], d["b0"]), (d["A1"], d["b1"]), (posture, d["b2"])]
    return levels, dict(lb=d["lb"], ub=d["ub"])


def box_brute_force(levels, cons, x_keep=None):
    """`test_cascade.brute_force` for box constraints only, by quadprog: DAQP itself fails on
    this vertex also as one flat QP."""
    A, b = levels[-1]
    n = A.shape[1]
    Aeq = beq = None
    if x_keep is not None:
        U, s, Vt = np.linalg.svd(np.vstack([Ak for Ak, _ in levels[:-1]]))
        Q = Vt[: int(np.sum(s > 1e-9 * s[0]))]
        Aeq, beq = Q, Q @ x_keep
    x = qpsolvers.solve_qp(A.T @ A + EPS * np.eye(n), -A.T @ b, None, None, Aeq, beq,
                           cons["lb"], cons["ub"], solver="quadprog")
    assert x is not None
    return x


def test_degenerate_vertex_is_recovered():
    levels, cons = degenerate_vertex()
    d = DaqpHierarchy(38)
    x = d.solve_arrays(levels, **cons)
    # pinned: DAQP 0.11.0 fails here at level 3; levels 1-2 stay DAQP's, level 3 is re-solved
    assert (d.last_exitflag, d.last_recovered_level, d.recoveries) == (3, 3, 1)
    x1, x12 = d.solve_arrays(levels[:1], **cons), d.solve_arrays(levels[:2], **cons)
    assert d.last_recovered_level == 0 and d.recoveries == 1
    # level 1 kept and optimal
    assert residual(levels[0], x) == pytest.approx(residual(levels[0], x1), abs=1e-9)
    assert residual(levels[0], x1) == pytest.approx(
        residual(levels[0], box_brute_force(levels[:1], cons)), abs=1e-6)
    # level 2 kept (as DAQP solved it) and optimal given level 1: refined, so not above the
    # damped brute force
    assert residual(levels[1], x) == pytest.approx(residual(levels[1], x12), abs=1e-9)
    best2 = residual(levels[1], box_brute_force(levels[:2], cons, x_keep=x1))
    assert best2 - 1e-6 <= residual(levels[1], x) <= best2 + 1e-9
    # level 3 optimal given levels 1-2, and the box holds
    best3 = residual(levels[2], box_brute_force(levels, cons, x_keep=x))
    assert residual(levels[2], x) == pytest.approx(best3, abs=1e-6)
    assert box_ok(x, cons, 1e-9)
    # the vertex leaves level 3 next to nothing
    np.testing.assert_allclose(x, x12, atol=1e-5)
    # The cascade: same level-1 and level-2 residuals. Its x is 5.6e-3 away, already for levels
    # 1-2 (level 2 leaves a direction its residual barely sees: the damped and the refined level 2
    # part there), not because of the recovery.
    c = cascade(38)
    xc, xc12 = c.solve_arrays(levels, **cons), c.solve_arrays(levels[:2], **cons)
    assert residual(levels[0], x) == pytest.approx(residual(levels[0], xc), abs=1e-9)
    assert residual(levels[1], x) == pytest.approx(residual(levels[1], xc), abs=1e-6)
    assert np.abs(x - xc).max() == pytest.approx(np.abs(x12 - xc12).max(), abs=1e-5)
    # the same object solves the next problems as a fresh one, and this one again alike
    for seed in range(2):
        other, other_cons = icub(seed, 4, 2)
        other.append(posture(seed))
        np.testing.assert_allclose(d.solve_arrays(other, **other_cons),
                                   DaqpHierarchy(38).solve_arrays(other, **other_cons), atol=1e-12)
    np.testing.assert_allclose(d.solve_arrays(levels, **cons), x, atol=1e-12)
    assert d.recoveries == 2


def failing_from(d, k):
    """Make DAQP "fail" (exitflag 3) on any call of ``d`` with at least k nonempty levels."""
    run = d._run

    def fake(levels, *args):
        if sum(np.shape(A)[0] > 0 for A, _ in levels) >= k:
            return None, 3
        return run(levels, *args)

    d._run = fake
    return d


@pytest.mark.parametrize("k", [2, 3])
@pytest.mark.parametrize("active", [0, 4])
def test_forced_failure_is_recovered_from_the_solved_levels(k, active):
    """DAQP made to fail from level k on: levels < k are DAQP's, the rest the cascade's, from
    DAQP's point. Each level is kept and optimal given the higher ones, and x stays within the
    eps-bias of the cascade (the cascade alone where levels 1..k-1 are not refined)."""
    for seed in range(2):
        levels, cons = icub(seed, active, 2)
        levels.append(posture(seed))
        d = failing_from(DaqpHierarchy(38), k)
        x = d.solve_arrays(levels, **cons)
        assert (d.last_exitflag, d.last_recovered_level, d.recoveries) == (3, k, 1)
        prefix = DaqpHierarchy(38).solve_arrays(levels[: k - 1], **cons)
        for level in levels[: k - 1]:
            assert residual(level, x) == pytest.approx(residual(level, prefix), abs=1e-9)
        x12 = DaqpHierarchy(38).solve_arrays(levels[:2], **cons) if k == 3 else x
        best = box_brute_force(levels, cons, x_keep=x12)
        assert residual(levels[2], x) == pytest.approx(residual(levels[2], best), abs=1e-6)
        assert box_ok(x, cons, 1e-9)
        np.testing.assert_allclose(x, cascade(38).solve_arrays(levels, **cons), atol=X_TOL)
        # the joint limits as rows of G (as mink states them): the same recovery
        eye = np.eye(38)[6:]
        G, h = np.vstack([eye, -eye]), np.concatenate([cons["ub"][6:], -cons["lb"][6:]])
        np.testing.assert_allclose(failing_from(DaqpHierarchy(38), k).solve_arrays(levels, G=G, h=h), x,
                                   atol=1e-8)


def test_empty_levels_and_a_failure_at_level_1():
    """Empty levels are skipped by the recovery; a failure of the first nonempty level is a
    QPError naming it (no prefix with a task row to keep)."""
    levels, cons = icub(0, 4, 2)
    empty = (np.zeros((0, 38)), np.zeros(0))
    d = failing_from(DaqpHierarchy(38), 2)
    x = d.solve_arrays([empty, levels[0], empty, levels[1]], **cons)
    assert d.last_recovered_level == 4
    np.testing.assert_allclose(x, failing_from(DaqpHierarchy(38), 2).solve_arrays(levels, **cons),
                               atol=1e-12)
    with pytest.raises(QPError, match="level 2 .*exitflag 3"):
        failing_from(DaqpHierarchy(38), 1).solve_arrays([empty, *levels], **cons)
