"""The cascade's compiled per-level algebra (bench.controller.cascade_kernels), against NumPy.

The kernels run compiled here (numba), as in every roll-out; `.py_func` is the same source run
as Python with NumPy's LAPACK. SVD bases are unique only up to signs and rotations of equal
singular values, so the comparisons use what is basis-free: singular values, the level's
solution x and the projector onto the free directions N Nᵀ.
"""

import numpy as np
import pytest
import qpsolvers

from bench.controller.cascade import Cascade
from bench.controller.cascade_kernels import _first_level_svd, advance, level_setup
from bench.controller.qp import DaqpSolver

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


@pytest.mark.parametrize("seed", range(3))
def test_first_level_svd_is_an_svd_with_a_completed_basis(seed):
    A, _ = sparse_level(np.random.default_rng(seed))
    U, s, B = _first_level_svd(A)
    n = A.shape[1]
    assert np.allclose(B.T @ B, np.eye(n), atol=1e-13)  # orthonormal basis of R^n
    assert np.allclose(s, np.linalg.svd(A, compute_uv=False), atol=1e-12)
    assert np.allclose(A @ B[:, : s.size], U * s, atol=1e-12)  # the level's directions
    assert np.abs(A @ B[:, s.size:]).max() < 1e-12  # the rest is null


def test_first_level_svd_of_a_zero_level_frees_everything():
    U, s, B = _first_level_svd(np.zeros((3, 5)))
    assert s.size == 0 and U.shape == (3, 0)
    assert np.array_equal(B, np.eye(5))


@pytest.mark.parametrize("seed", range(4))
def test_compiled_levels_match_the_python_source(seed):
    """Two levels through the compiled kernels and through their Python source: the same
    x (to rounding) and the same free subspace, whichever signs each SVD picked."""
    rng = np.random.default_rng(seed)
    n = 15
    C, e, norms = box(n)
    levels = [sparse_level(rng), sparse_level(rng, m=4, zero_cols=())]
    results = []
    for setup, step in ((level_setup, advance), (level_setup.py_func, advance.py_func)):
        x, N = np.zeros(n), np.zeros((n, 0))
        for k, (A, b) in enumerate(levels):
            B, d, q, Cu, hu, rank, feasible, finite = setup(A, b, x, N, k == 0, C, e, norms, EPS, RANK_TOL, TOL)
            assert finite
            assert Cu.shape[1] == q.size and hu.size == Cu.shape[0]
            u = -q if feasible else qpsolvers.solve_qp(np.eye(q.size), q, Cu, hu, solver="daqp")
            x, N = step(x, B, d, u, rank)
        results.append((x, N @ N.T))
    (x_jit, P_jit), (x_py, P_py) = results
    assert np.abs(x_jit - x_py).max() < 1e-9
    assert np.abs(P_jit - P_py).max() < 1e-9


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
    x1 = cascade.solve([(A1, b1)], lb=lb, ub=ub)
    ref = qpsolvers.solve_qp(A1.T @ A1 + EPS * np.eye(n), -A1.T @ b1, C, e, solver="daqp")
    assert np.abs(x1 - ref).max() < 1e-6
    x12 = cascade.solve([(A1, b1), (A2, b2)], lb=lb, ub=ub)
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
            Cascade(n, DaqpSolver(), regularization=EPS).solve(broken)
