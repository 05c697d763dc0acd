"""The cascade's compiled per-level algebra (bench.controller.cascade_kernels), against NumPy.

The kernels run compiled here (numba), as in every roll-out; `.py_func` is the same source run
as Python with NumPy's LAPACK. Bases are unique only up to signs and rotations, so the
comparisons use what is basis-free: the whitened Hessian, the rank, the level's solution x
and the projector onto the free directions N Nᵀ.
"""

import numpy as np
import pytest
import qpsolvers

from bench.controller.cascade import Cascade, Rows, one_sided
from bench.controller.cascade_kernels import _level_basis, advance, level_setup
from bench.controller.qp import DaqpSolver

pytestmark = pytest.mark.unit

EPS, RANK_TOL, TOL = 1e-6, 1e-9, 1e-9


def sparse_level(rng, m=7, n=15, zero_cols=(3, 4, 9, 14)):
    """A level that never touches some columns (as iCub's first level the torso and arms)."""
    A = rng.standard_normal((m, n))
    A[:, list(zero_cols)] = 0.0
    return A, rng.standard_normal(m)


def box(n, bound=0.3, n_base=2):
    """Box rows C x ≤ e for |x_j| ≤ bound on the joints (the base free), with row norms."""
    eye = np.eye(n)[n_base:]
    return np.vstack([eye, -eye]), np.full(2 * (n - n_base), bound), np.ones(2 * (n - n_base))


def box_as_rows(n, as_indices):
    """`box` as the kernels' constraint arguments (`bench.controller.cascade.Rows`): dense
    general rows, or ranged box rows given by index (the cascade's form for lb, ub)."""
    C, e, norms = box(n)
    if as_indices:
        bound = np.full(n - 2, e[0])
        return Rows(np.zeros((0, n)), np.zeros(0), np.zeros(0), np.arange(2, n), -bound, bound)
    return Rows(C, e, norms, np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0))


def orthonormal_basis(rng, n, r):
    return np.linalg.qr(rng.standard_normal((n, r)))[0]


def level_cases(rng):
    """(A, N, first, last) reaching each factorization of `_level_basis`."""
    n = 15
    N = orthonormal_basis(rng, n, 9)
    deficient = rng.standard_normal((5, 2)) @ rng.standard_normal((2, n))  # rank 2 of 5 rows
    return {
        "first, wide: QR on the touched columns": (sparse_level(rng)[0], None, True, False),
        "first and last, wide: QR": (sparse_level(rng)[0], None, True, True),
        "wide in span(N): QR": (rng.standard_normal((4, n)), N, False, False),
        "tall last in span(N): Cholesky": (rng.standard_normal((12, n)), N, False, True),
        "first and last, tall: Cholesky": (sparse_level(rng, m=14)[0], None, True, True),
        "tall, not last: SVD": (rng.standard_normal((12, n)), N, False, False),
        "rank deficient: SVD": (deficient, N, False, False),
        "rank deficient, first: SVD": (deficient, None, True, False),
    }


@pytest.mark.parametrize("case", list(level_cases(np.random.default_rng(0))))
@pytest.mark.parametrize("seed", range(3))
def test_level_basis_whitens_the_level_and_spans_its_null_space(case, seed):
    """Whichever factorization: B spans the free directions, B d whitens the level's Hessian,
    `rank` is the level's rank in span(N) and B[:, rank:] an orthonormal basis of its null
    space there (unless it is the last level, which locks everything anyway)."""
    A, N, first, last = level_cases(np.random.default_rng(seed))[case]
    n = A.shape[1]
    N_eff = np.eye(n) if first else N
    B, d, rank = _level_basis(A, np.zeros((n, 0)) if first else N, first, last, EPS, RANK_TOL)
    assert B.shape == (n, N_eff.shape[1]) and d.shape == (B.shape[1],)
    assert np.allclose(N_eff @ (N_eff.T @ B), B, atol=1e-12)  # in span(N) ...
    assert np.linalg.matrix_rank(B) == N_eff.shape[1]  # ... and all of it
    Bd = B * d
    H = Bd.T @ (A.T @ A + EPS * np.eye(n)) @ Bd
    assert np.allclose(H, np.eye(B.shape[1]), atol=1e-8)
    if not last:
        assert rank == np.linalg.matrix_rank(A @ N_eff, tol=1e-9 * np.linalg.norm(A @ N_eff, 2))
        free = B[:, rank:]
        assert np.allclose(free.T @ free, np.eye(free.shape[1]), atol=1e-12)
        assert np.abs(A @ free).max(initial=0.0) < 1e-10


def test_a_zero_first_level_frees_everything():
    B, d, rank = _level_basis(np.zeros((3, 5)), np.zeros((5, 0)), True, False, EPS, RANK_TOL)
    assert rank == 0 and np.array_equal(B, np.eye(5))
    assert np.allclose(d, 1 / np.sqrt(EPS))


@pytest.mark.parametrize("seed", range(4))
def test_compiled_levels_match_the_python_source(seed):
    """Two levels through the compiled kernels and through their Python source, with the box
    as dense rows and as indices: the same x (to rounding) and the same free subspace,
    whichever signs each factorization picked."""
    rng = np.random.default_rng(seed)
    n = 15
    levels = [sparse_level(rng), sparse_level(rng, m=4, zero_cols=())]
    results = []
    for setup, step, rows in ((level_setup, advance, box_as_rows(n, True)),
                              (level_setup, advance, box_as_rows(n, False)),
                              (level_setup.py_func, advance.py_func, box_as_rows(n, True))):
        x, N = np.zeros(n), np.zeros((n, 0))
        for k, (A, b) in enumerate(levels):
            B, d, q, Cu, lo, hi, rank, feasible, finite = setup(A, b, x, N, k == 0, k == len(levels) - 1, *rows,
                                                                 EPS, RANK_TOL, TOL)
            assert finite
            assert Cu.shape[1] == q.size and lo.size == hi.size == Cu.shape[0]
            G, h = one_sided(Cu, lo, hi)
            u = -q if feasible else qpsolvers.solve_qp(np.eye(q.size), q, G, h, solver="daqp")
            x, N = step(x, B, d, u, rank)
        results.append((x, N @ N.T))
    (x_jit, P_jit), *others = results
    for x_other, P_other in others:
        assert np.abs(x_jit - x_other).max() < 1e-9
        assert np.abs(P_jit - P_other).max() < 1e-9


@pytest.mark.parametrize("seed", range(4))
def test_cascade_with_untouched_columns_keeps_level_one(seed):
    """A first level that leaves columns untouched (the compiled shortcut) against the level
    solved directly as one QP: same optimum, and level 2 keeps it."""
    rng = np.random.default_rng(seed)
    n = 15
    A1, b1 = sparse_level(rng)
    A2, b2 = rng.standard_normal((6, n)), 2.0 * rng.standard_normal(6)
    C, e, _ = box(n)
    lb, ub = np.r_[-np.inf, -np.inf, np.full(n - 2, -0.3)], np.r_[np.inf, np.inf, np.full(n - 2, 0.3)]
    cascade = Cascade(n, DaqpSolver(), regularization=EPS)
    x1 = cascade.solve_arrays([(A1, b1)], lb=lb, ub=ub)
    ref = qpsolvers.solve_qp(A1.T @ A1 + EPS * np.eye(n), -A1.T @ b1, C, e, solver="daqp")
    assert np.abs(x1 - ref).max() < 1e-6
    x12 = cascade.solve_arrays([(A1, b1), (A2, b2)], lb=lb, ub=ub)
    assert np.abs(A1 @ x12 - A1 @ x1).max() < 1e-6  # level 1's task value is kept
    assert np.all(C @ x12 <= e + 1e-9)


@pytest.mark.parametrize("level", [1, 2])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_a_non_finite_level_is_a_bench_error_naming_it(level, bad):
    """The compiled kernel tests finiteness (the cascade no longer does it before calling it):
    a NaN or an infinity in A or b at any level is a BenchError naming that level."""
    from bench.errors import BenchError

    rng = np.random.default_rng(0)
    n = 15
    levels = [sparse_level(rng), sparse_level(rng, m=4, zero_cols=())]
    for which in (0, 1):  # in A, then in b
        broken = [(A.copy(), b.copy()) for A, b in levels]
        broken[level - 1][which].flat[2] = bad
        with pytest.raises(BenchError, match=f"cascade level {level}: A and b must be finite"):
            Cascade(n, DaqpSolver(), regularization=EPS).solve_arrays(broken)


@pytest.mark.parametrize("bound", [10.0, 0.3, 0.05])  # no bound active; some; many (QPs)
@pytest.mark.parametrize("seed", range(3))
def test_stacked_run_is_the_level_by_level_cascade(seed, bound):
    """`Cascade.solve` (the closed-form levels in one compiled call, `run_levels`) against the
    levels one at a time (`level_setup`, the closed form or the cascade's QP, `advance`): the same
    x bit for bit and the same paths, with an empty level and a level left no free direction
    among them; the cached QP Hessian is still I afterwards."""
    from bench.controller.hierarchy import constraint_rows

    rng = np.random.default_rng(seed)
    n = 15
    levels = [sparse_level(rng), (np.zeros((0, n)), np.zeros(0)), sparse_level(rng, m=4, zero_cols=()),
              (rng.standard_normal((9, n)), rng.standard_normal(9)), (rng.standard_normal((3, n)), np.ones(3))]
    lb, ub = np.r_[-np.inf, -np.inf, np.full(n - 2, -bound)], np.r_[np.inf, np.inf, np.full(n - 2, bound)]
    cascade = Cascade(n, DaqpSolver(primal_tol=1e-9), regularization=EPS)
    x = cascade.solve_arrays(levels, lb=lb, ub=ub)
    paths = cascade.last_paths
    rows = constraint_rows(n, lb=lb, ub=ub)
    x_ref, N, first, ref_paths = np.zeros(n), np.zeros((n, 0)), True, []
    for k, (A, b) in enumerate(levels, start=1):
        if A.shape[0] == 0 or (not first and N.shape[1] == 0):
            ref_paths.append("skipped")
            continue
        last = k == len(levels)
        B, d, q, Cu, lo, hi, rank, feasible, _ = level_setup(
            np.ascontiguousarray(A), b, x_ref, N, first, last, *rows, EPS, cascade.rank_tol, cascade.feasibility_tol)
        u, path = (-q, "closed-form") if feasible else cascade._qp(k, q, Cu, lo, hi, first)
        x_ref, N = advance(x_ref, B, d, u, B.shape[1] if last else rank)
        first = False
        ref_paths.append(path)
    assert np.array_equal(x, x_ref) and paths == tuple(ref_paths)
    assert paths[1] == paths[4] == "skipped"  # empty; no free direction left after level 4
    if bound == 0.05:
        assert "qp" in paths
    for size, eye in cascade._eyes.items():
        assert np.array_equal(eye, np.eye(size))
