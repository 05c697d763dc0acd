"""The cascade's per-level linear algebra, compiled with numba (see `bench.controller.cascade`).

Why compiled: a level is one SVD and ~30 small array operations on matrices of at most 38
columns. In NumPy each operation costs 1–3 µs of interpreter and dispatch overhead, more than
its arithmetic; at three levels per 10 ms control step and ~10^5 roll-outs of 550 steps, that
overhead was about half of the controller's time. Compiled, a level costs its SVD (LAPACK,
as in NumPy) plus a few µs. The functions are plain NumPy code: with ``NUMBA_DISABLE_JIT=1``
they run as Python, unchanged (``level_setup.py_func`` is that Python function).

``cache=True`` compiles once per machine and Python (~10 s) and keeps the machine code next
to this file; ``fastmath`` stays off, so the arithmetic is IEEE's, as NumPy's.

Notation as in `bench.controller.cascade`: a level (A, b) solved around x in span(N), the
constraints C x ≤ e with row norms, ε the damping; u the level's variable in its scaled SVD
coordinates, x_new = x + B (d ∘ u).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def level_setup(A, b, x, N, first, C, e, row_norms, eps, rank_tol, tol):
    """One level's QP in u: min ½‖u‖² + qᵀu s.t. Cu u ≤ hu.

    Args:
        A, b: the level, shapes (m, n) and (m,), C-contiguous.
        x: the higher levels' solution (n,); zeros when ``first``.
        N: orthonormal basis (n, r) of the directions the higher levels left free (ignored
            when ``first``: every direction is free).
        C, e, row_norms: the constraint rows C x ≤ e, shapes (p, n), (p,), (p,).
        eps, rank_tol, tol: damping, relative rank tolerance, feasibility tolerance.

    Returns:
        (B, d, q, Cu, hu, rank, feasible, finite). finite is False if A or b holds a NaN or an
        infinity (then nothing else is computed: empty arrays). Otherwise B (n, r') spans the
        free directions ordered as the level's singular directions then its null space; d (r',)
        the scaling; Cu, hu the rows still live in span(N) (rows N has zeroed are constants,
        satisfied by x); rank the number of directions this level locks; feasible whether
        u = −q, the unconstrained minimizer, satisfies every row within ``tol`` (then it is
        the QP's solution too).
    """
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(b))):
        empty = np.zeros(0)
        return np.zeros((A.shape[1], 0)), empty, empty, np.zeros((0, 0)), empty, 0, False, False
    if first:
        U, s, B = _first_level_svd(A)
    else:
        # Vt must span all of span(N) (the level's directions and its null space); U only
        # needs its first min(rows, r) columns, so the full U of a tall level is not computed.
        AN = A @ N
        U, s, Vt = np.linalg.svd(AN, full_matrices=AN.shape[0] < AN.shape[1])
        B = N @ Vt.T
    free = B.shape[1]
    m = s.size
    # x_new = x + B (d ∘ u) makes the level's Hessian the identity in u:
    # ‖A x_new − b‖² + ε‖x_new‖² = ‖u‖² + 2 qᵀu + const.
    d = np.full(free, 1.0 / np.sqrt(eps))
    d[:m] = 1.0 / np.sqrt(s * s + eps)
    if first:
        g = np.zeros(free)
        g[:m] = s * (U.T @ b)
    else:
        g = -eps * (B.T @ x)
        g[:m] += s * (U.T @ (b - A @ x))
    q = -d * g

    CB = C @ B
    if first:
        Cu = CB * d
        hu = e.copy()
    else:
        live = np.nonzero((CB * CB).sum(axis=1) > (rank_tol * row_norms) ** 2)[0]
        Cu = CB[live] * d
        # Clipped at 0: u = 0 (the higher levels' solution) stays feasible although their
        # solver may have left an active row violated by its tolerance.
        hu = np.maximum(e[live] - C[live] @ x, 0.0)
    feasible = not np.any(Cu @ q < -(hu + tol))

    rank = 0
    if m > 0 and s[0] > 0:
        rank = int(np.count_nonzero(s > rank_tol * s[0]))
    return B, d, q, Cu, hu, rank, feasible, True


@njit(cache=True)
def advance(x, B, d, u, rank):
    """x + B (d ∘ u), and the basis B[:, rank:] of the directions left free (C-contiguous)."""
    return x + B @ (d * u), np.ascontiguousarray(B[:, rank:])


@njit(cache=True)
def _first_level_svd(A):
    """SVD of the first level, A = U diag(s) Vᵀ, with V completed to an orthonormal basis B of
    R^n (the level's m = min(rows, support) directions first, then its null space).

    Only the columns where A has a nonzero take part: the others (iCub's first level, the
    feet, head and waist, never touches the torso and arms: 17 of 38 columns) are exact null
    directions, which unit vectors span. A 19 × 21 SVD instead of 19 × 38 halves the cost.
    """
    rows, n = A.shape
    support = np.zeros(n, dtype=np.bool_)
    for i in range(rows):
        for j in range(n):
            if A[i, j] != 0.0:
                support[j] = True
    cols = np.nonzero(support)[0]
    zero = np.nonzero(~support)[0]
    if cols.size == 0:  # A = 0: no direction is the level's, all are free
        return np.zeros((0, rows)).T, np.zeros(0), np.eye(n)  # U as LAPACK's: Fortran order
    AS = np.ascontiguousarray(A[:, cols])
    U, s, Vt = np.linalg.svd(AS, full_matrices=rows < cols.size)
    B = np.zeros((n, n))
    # Order: the level's directions (support), the support's own null directions, then the
    # untouched columns' unit vectors (all null).
    for a in range(Vt.shape[0]):
        for i in range(cols.size):
            B[cols[i], a] = Vt[a, i]
    for c in range(zero.size):
        B[zero[c], Vt.shape[0] + c] = 1.0
    return U, s, B
