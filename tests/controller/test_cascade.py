"""The strict-priority cascade and the qpsolvers seam, with every configured backend (no mocks).

Problems are seeded random least squares with conflicting levels and active bounds. The
"brute force" references are independent formulations solved directly by qpsolvers/daqp in
the original variables: level 1 alone as one QP, and level 2 as the equality-constrained QP
"min ‖A2 x − b2‖² + ε‖x‖² s.t. constraints, Q1ᵀ x = Q1ᵀ x1*" (Q1 an orthonormal basis of
level 1's rows, so the equalities stay independent when A1 is rank deficient).
"""

from pathlib import Path

import numpy as np
import pytest
import qpsolvers
from hydra.utils import instantiate
from omegaconf import OmegaConf

from bench.controller.cascade import ACTIVE_SET, CLOSED_FORM, FALLBACK, QP, SKIPPED, Cascade, QPError
from bench.controller.cascade import weighted_sum
from bench.controller.qp import DaqpSolver, QpsolversSolver
from bench.errors import BenchError
from .problems import make_problem

pytestmark = pytest.mark.unit

SOLVERS = ["daqp", "quadprog", "proxqp", "clarabel", "osqp"]
CONF = Path(__file__).resolve().parents[2] / "conf" / "solver"
EPS = 1e-6  # the cascade's default regularization
ACTIVE_TOL = 1e-7
SEEDS = range(4)


def solver(name: str):
    """The backend exactly as configured in conf/solver/<name>.yaml."""
    return instantiate(OmegaConf.load(CONF / f"{name}.yaml"))


def problem(seed, n=12, n_base=2, m1=4, m2=8, rank1=None, bound=1.0):
    """Two conflicting levels, a box on the joints (base free) and two general rows."""
    rng = np.random.default_rng(seed)
    A1 = rng.standard_normal((m1, n))
    if rank1 is not None:
        A1 = rng.standard_normal((m1, rank1)) @ A1[:rank1]
    b1 = rng.standard_normal(m1)
    A2 = rng.standard_normal((m2, n))
    A2[0] = A1[0]  # level 2 wants something else of a level-1 direction: a conflict
    b2 = 2.0 * rng.standard_normal(m2)
    lb = np.r_[np.full(n_base, -np.inf), np.full(n - n_base, -bound)]
    G = rng.standard_normal((2, n))
    h = np.array([0.2, np.inf])
    return [(A1, b1), (A2, b2)], dict(G=G, h=h, lb=lb, ub=-lb)


def rows(cons):
    """All constraints as C x ≤ e (finite rows only)."""
    n = cons["lb"].size
    eye = np.eye(n)
    fin = np.isfinite(cons["ub"])
    keep = np.isfinite(cons["h"])
    C = np.vstack([cons["G"][keep], eye[fin], -eye[fin]])
    return C, np.concatenate([cons["h"][keep], cons["ub"][fin], -cons["lb"][fin]])


def n_active(x, cons):
    C, e = rows(cons)
    return int(np.sum(C @ x >= e - ACTIVE_TOL))


def residual(level, x):
    A, b = level
    return float(np.linalg.norm(A @ x - b))


def brute_force(levels, cons, x_keep=None):
    """The last level of ``levels`` as one QP in x, higher levels held at x_keep (daqp)."""
    A, b = levels[-1]
    n = A.shape[1]
    C, e = rows(cons)
    Aeq = beq = None
    if x_keep is not None:
        stacked = np.vstack([Ak for Ak, _ in levels[:-1]])
        U, s, Vt = np.linalg.svd(stacked)
        Q = Vt[: int(np.sum(s > 1e-9 * s[0]))]
        Aeq, beq = Q, Q @ x_keep
    x = qpsolvers.solve_qp(
        A.T @ A + EPS * np.eye(n), -A.T @ b, C, e, Aeq, beq, solver="daqp"
    )
    assert x is not None
    return x


# -- hierarchy ------------------------------------------------------------------------------


@pytest.mark.parametrize("name", SOLVERS)
def test_level1_kept_and_level2_optimal(name):
    cascade = Cascade(12, solver(name))
    for seed in SEEDS:
        levels, cons = problem(seed)
        x1 = cascade.solve_arrays(levels[:1], **cons)
        x12 = cascade.solve_arrays(levels, **cons)
        assert n_active(x12, cons) >= 1, "the test needs active constraints"
        # (a) adding level 2 leaves level 1's residual at its optimum, = the plain level-1 QP
        assert residual(levels[0], x12) == pytest.approx(residual(levels[0], x1), abs=1e-6)
        assert residual(levels[0], x1) == pytest.approx(
            residual(levels[0], brute_force(levels[:1], cons)), abs=1e-6
        )
        # (b) level 2 is as good as it can be without touching level 1
        best = brute_force(levels, cons, x_keep=x1)
        assert residual(levels[1], x12) == pytest.approx(residual(levels[1], best), abs=1e-6)
        # (c) the constraints hold
        C, e = rows(cons)
        assert np.all(C @ x12 <= e + 1e-7)


@pytest.mark.parametrize("name", SOLVERS)
def test_rank_deficient_levels(name):
    """(d) A1 of rank 3 with 5 rows, and a level-2 row inside level 1's row space."""
    cascade = Cascade(12, solver(name))
    for seed in SEEDS:
        levels, cons = problem(seed, m1=5, rank1=3)
        x1 = cascade.solve_arrays(levels[:1], **cons)
        x12 = cascade.solve_arrays(levels, **cons)
        assert residual(levels[0], x12) == pytest.approx(residual(levels[0], x1), abs=1e-6)
        assert residual(levels[0], x1) == pytest.approx(
            residual(levels[0], brute_force(levels[:1], cons)), abs=1e-6
        )
        best = brute_force(levels, cons, x_keep=x1)
        assert residual(levels[1], x12) == pytest.approx(residual(levels[1], best), abs=1e-6)
        C, e = rows(cons)
        assert np.all(C @ x12 <= e + 1e-7)


def test_three_levels_each_kept():
    cascade = Cascade(12, solver("daqp"))
    levels, cons = problem(0, m1=3, m2=4)
    rng = np.random.default_rng(7)
    levels.append((rng.standard_normal((6, 12)), rng.standard_normal(6)))
    x12 = cascade.solve_arrays(levels[:2], **cons)
    x123 = cascade.solve_arrays(levels, **cons)
    for level in levels[:2]:
        assert residual(level, x123) == pytest.approx(residual(level, x12), abs=1e-6)
    best = brute_force(levels, cons, x_keep=x12)
    assert residual(levels[2], x123) == pytest.approx(residual(levels[2], best), abs=1e-6)


def test_empty_null_space_skips_lower_levels():
    cascade = Cascade(12, solver("daqp"))
    rng = np.random.default_rng(3)
    full = (rng.standard_normal((12, 12)), rng.standard_normal(12))
    other = (rng.standard_normal((3, 12)), rng.standard_normal(3))
    x = cascade.solve_arrays([full, other])
    assert cascade.last_paths == (CLOSED_FORM, SKIPPED)
    np.testing.assert_allclose(x, cascade.solve_arrays([full]), atol=0)


def test_level_without_rows_is_skipped():
    cascade = Cascade(12, solver("daqp"))
    levels, cons = problem(1)
    x = cascade.solve_arrays([(np.zeros((0, 12)), np.zeros(0)), *levels], **cons)
    assert cascade.last_paths[0] == SKIPPED
    np.testing.assert_allclose(x, cascade.solve_arrays(levels, **cons), atol=1e-12)


# -- closed-form fast path --------------------------------------------------------------------


@pytest.mark.parametrize("name", SOLVERS)
def test_closed_form_equals_qp(name):
    """(e) Loose bounds: both levels in closed form; tight bounds: level 2 needs the QP."""
    fast, slow = Cascade(12, solver(name)), Cascade(12, solver(name), closed_form=False)
    levels, cons = problem(2, bound=100.0)
    cons["h"] = np.array([100.0, np.inf])
    x_fast, x_slow = fast.solve_arrays(levels, **cons), slow.solve_arrays(levels, **cons)
    assert fast.last_paths == (CLOSED_FORM, CLOSED_FORM) and slow.last_paths == (QP, QP)
    np.testing.assert_allclose(x_fast, x_slow, atol=1e-6)

    levels, lb, ub = make_problem(0, n_active=4)  # iCub size; the bounds bind at level 2
    fast, slow = Cascade(38, solver(name)), Cascade(38, solver(name), closed_form=False)
    x_fast, x_slow = fast.solve_arrays(levels, lb=lb, ub=ub), slow.solve_arrays(levels, lb=lb, ub=ub)
    assert fast.last_paths == (CLOSED_FORM, QP)
    np.testing.assert_allclose(x_fast, x_slow, atol=1e-6)


@pytest.mark.parametrize("name", SOLVERS)
def test_unconstrained_qp_equals_closed_form(name):
    levels, _ = problem(0)
    fast, slow = Cascade(12, solver(name)), Cascade(12, solver(name), closed_form=False)
    np.testing.assert_allclose(slow.solve_arrays(levels), fast.solve_arrays(levels), atol=1e-6)
    assert slow.last_paths == (QP, QP)


# -- backends -------------------------------------------------------------------------------


def test_solvers_agree():
    """(f) Every backend gives daqp's x to 1e-5, on the small problems and on iCub-sized ones
    (whose last level leaves 11 directions to the damping alone)."""
    cases = [(12, *problem(seed)) for seed in SEEDS]
    for seed in range(2):
        levels, lb, ub = make_problem(seed, n_active=4)
        cases.append((38, levels, dict(lb=lb, ub=ub)))
    cascades = {(name, n): Cascade(n, solver(name)) for name in SOLVERS for n in (12, 38)}
    for n, levels, cons in cases:
        reference = cascades["daqp", n].solve_arrays(levels, **cons)
        for name in SOLVERS[1:]:
            x = cascades[name, n].solve_arrays(levels, **cons)
            np.testing.assert_allclose(x, reference, atol=1e-5, err_msg=name)


@pytest.mark.parametrize("name", SOLVERS)
def test_pinned_lower_level(name):
    """Many bounds active at level 1 leave level 2 a feasible set with no interior (degenerate
    for quadprog and proxqp): the result must still be daqp's, through the QP or the re-solve
    on the inherited active set."""
    reference, cascade = Cascade(12, solver("daqp")), Cascade(12, solver(name))
    for seed in SEEDS:
        levels, cons = problem(seed, m1=8, m2=6, bound=0.05)
        x = cascade.solve_arrays(levels, **cons)
        assert cascade.last_paths[1] in (QP, ACTIVE_SET, CLOSED_FORM)
        np.testing.assert_allclose(x, reference.solve_arrays(levels, **cons), atol=1e-6)


def test_backend_failure_recovered_by_active_set():
    """A backend that gives up (osqp stopped after one iteration, a real failure) on feasible
    levels: the active-set re-solve returns the exact solution; without it, QPError."""
    stalling = QpsolversSolver("osqp", max_iter=1, raise_error=False)
    reference = Cascade(12, solver("daqp"))
    cascade = Cascade(12, stalling, closed_form=False)
    for seed in SEEDS:
        levels, cons = problem(seed)
        np.testing.assert_allclose(
            cascade.solve_arrays(levels, **cons), reference.solve_arrays(levels, **cons), atol=1e-9
        )
        assert cascade.last_paths == (ACTIVE_SET, ACTIVE_SET)
    levels, cons = problem(2, bound=100.0)  # level 1 in closed form, level 2 needs the QP
    cons["h"] = np.array([100.0, np.inf])
    levels[1][1][:] *= 1e3
    strict = Cascade(12, stalling, active_set_iter=0)
    with pytest.raises(QPError, match="'osqp' found no solution at level 2"):
        strict.solve_arrays(levels, **cons)


def test_backend_failure_goes_to_the_fallback_solver():
    """The same stalling backend with a fallback solver: every level it fails is solved by the
    fallback (path "fallback", counted), exactly as the fallback alone would; of several, the
    first that answers (counted once); fallbacks that all fail leave the active-set re-solve."""
    stalling = QpsolversSolver("osqp", max_iter=1, raise_error=False)
    reference = Cascade(12, solver("daqp"), closed_form=False)
    cascade = Cascade(12, stalling, closed_form=False, fallback=DaqpSolver(primal_tol=1e-9))
    for i, seed in enumerate(SEEDS, start=1):
        levels, cons = problem(seed)
        assert np.array_equal(cascade.solve_arrays(levels, **cons), reference.solve_arrays(levels, **cons))
        assert cascade.last_paths == (FALLBACK, FALLBACK) and cascade.fallbacks == 2 * i
    chain = Cascade(12, stalling, closed_form=False, fallback=[stalling, DaqpSolver(primal_tol=1e-9)])
    levels, cons = problem(SEEDS[0])
    assert np.array_equal(chain.solve_arrays(levels, **cons), reference.solve_arrays(levels, **cons))
    assert chain.last_paths == (FALLBACK, FALLBACK) and chain.fallbacks == 2
    both_stall = Cascade(12, stalling, closed_form=False, fallback=stalling)
    np.testing.assert_allclose(both_stall.solve_arrays(levels, **cons), reference.solve_arrays(levels, **cons), atol=1e-9)
    assert both_stall.last_paths == (ACTIVE_SET, ACTIVE_SET) and both_stall.fallbacks == 0


@pytest.mark.parametrize("name", SOLVERS)
@pytest.mark.parametrize("closed_form", [True, False])
def test_infeasible_constraints_raise(name, closed_form):
    """(g) x_3 <= -1 and x_3 >= 1 together: QPError naming the solver and the level."""
    levels, cons = problem(0)
    G = np.zeros((2, 12))
    G[0, 3], G[1, 3] = 1.0, -1.0
    with pytest.raises(QPError) as info:
        Cascade(12, solver(name), closed_form=closed_form).solve_arrays(levels, G, np.array([-1.0, -1.0]))
    message = str(info.value)
    assert repr(name) in message and "level 1" in message and "\n" not in message


def test_unknown_solver_name():
    """(h)"""
    with pytest.raises(BenchError) as info:
        QpsolversSolver("nosuchqp")
    message = str(info.value)
    assert "'nosuchqp'" in message and "daqp" in message and "osqp" in message


def test_configs_name_their_backend():
    for name in SOLVERS:
        assert solver(name).name == name
    assert isinstance(solver("daqp"), DaqpSolver)  # the default calls DAQP directly
    via = solver("daqp_qpsolvers")
    assert isinstance(via, QpsolversSolver) and via.name == "daqp"


@pytest.mark.parametrize("blocks", ["box", "G", "A", "box+G", "box+G+A", "G+A", "none"])
def test_direct_daqp_is_qpsolvers_daqp(blocks):
    """DaqpSolver packs the problem as qpsolvers does: the same x, bit for bit."""
    rng = np.random.default_rng(len(blocks))
    n = 9
    direct, via = DaqpSolver(), QpsolversSolver("daqp")
    for trial in range(20):
        M = rng.standard_normal((12, n))
        P, q = M.T @ M + 1e-3 * np.eye(n), -M.T @ (3.0 * rng.standard_normal(12))
        G = h = A = b = lb = ub = None
        if "box" in blocks:
            lb, ub = np.full(n, -0.3), np.full(n, 0.3)
            lb[0], ub[1] = -np.inf, np.inf
        if "G" in blocks:
            G, h = rng.standard_normal((4, n)), rng.uniform(0.0, 0.5, 4)
        if "A" in blocks:
            A, b = rng.standard_normal((2, n)), 0.1 * rng.standard_normal(2)
        x = direct.solve(P, q, G, h, A, b, lb, ub)
        y = via.solve(P, q, G, h, A, b, lb, ub)
        assert x is not None and y is not None
        np.testing.assert_array_equal(x, y)
    # infeasible: both report None
    G, h = np.vstack([np.eye(n)[:1], -np.eye(n)[:1]]), np.array([-1.0, -1.0])
    assert direct.solve(np.eye(n), np.zeros(n), G, h) is None
    assert via.solve(np.eye(n), np.zeros(n), G, h) is None


@pytest.mark.parametrize("name", SOLVERS)
def test_seam_handles_infinite_bounds(name):
    """±inf in lb/ub and +inf in h mean "no bound" for every backend."""
    rng = np.random.default_rng(5)
    n = 8
    M = rng.standard_normal((10, n))
    P, q = M.T @ M + 1e-3 * np.eye(n), -M.T @ (3.0 * rng.standard_normal(10))
    lb, ub = np.full(n, -0.2), np.full(n, 0.2)
    lb[:3], ub[:2] = -np.inf, np.inf
    G, h = rng.standard_normal((2, n)), np.array([0.1, np.inf])
    x = solver(name).solve(P, q, G, h, None, None, lb, ub)
    finite = np.isfinite(ub), np.isfinite(lb)
    C = np.vstack([G[:1], np.eye(n)[finite[0]], -np.eye(n)[finite[1]]])
    e = np.concatenate([h[:1], ub[finite[0]], -lb[finite[1]]])
    reference = qpsolvers.solve_qp(P, q, C, e, solver="daqp")
    assert np.sum(C @ reference >= e - ACTIVE_TOL) >= 2
    np.testing.assert_allclose(x, reference, atol=1e-6)


# -- small pieces -----------------------------------------------------------------------------


def test_weighted_sum_is_the_weighted_objective():
    rng = np.random.default_rng(0)
    tasks = [(rng.standard_normal((3, 5)), rng.standard_normal(3), 4.0),
             (rng.standard_normal((2, 5)), rng.standard_normal(2), np.array([0.5, 2.0]))]
    A, b = weighted_sum(tasks)
    x = rng.standard_normal(5)
    expected = sum(np.sum(np.asarray(w) * (Ai @ x - bi) ** 2) for Ai, bi, w in tasks)
    assert np.sum((A @ x - b) ** 2) == pytest.approx(expected)
    with pytest.raises(BenchError):
        weighted_sum([(tasks[0][0], tasks[0][1], -1.0)])


def test_bad_shapes_are_bench_errors():
    cascade = Cascade(4, solver("daqp"))
    with pytest.raises(BenchError, match="level 1"):
        cascade.solve_arrays([(np.zeros((2, 3)), np.zeros(2))])
    with pytest.raises(BenchError, match="G and h"):
        cascade.solve_arrays([(np.eye(4), np.zeros(4))], G=np.eye(4))
    with pytest.raises(BenchError, match="regularization"):
        Cascade(4, solver("daqp"), regularization=0.0)
