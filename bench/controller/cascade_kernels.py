"""The cascade's per-level linear algebra, compiled with numba (see `bench.controller.cascade`).

Why compiled: a level is one factorization and ~30 small array operations on matrices of at
most 38 columns. In NumPy each operation's interpreter and dispatch overhead costs more than its
arithmetic, and the cascade runs three levels per 10 ms control step over ~10^5 roll-outs, so
that overhead was a large share of the controller's time (docs/performance.md). Compiled, a
level costs little more than its factorization (LAPACK, as in NumPy: a QR or a Cholesky, the SVD
only where those cannot tell the rank, see `_level_basis`). The functions are plain NumPy code:
with ``NUMBA_DISABLE_JIT=1`` they run as Python, unchanged (``level_setup.py_func`` is that
Python function).

``cache=True`` compiles once per machine and Python and keeps the machine code next to this
file; ``fastmath`` stays off, so the arithmetic is IEEE's, as NumPy's.

Notation as in `bench.controller.cascade`: a level (A, b) solved around x in span(N), the
constraints C x ≤ e with row norms and the ranged box rows (`bench.controller.cascade.Rows`), ε the
damping; u the level's variable in coordinates where its Hessian is the identity,
x_new = x + B (d ∘ u).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from bench.controller.daqp_c import solve_ranged as daqp_solve_ranged


@njit(cache=True)
def level_setup(A, b, x, N, first, last, C, e, row_norms, box_index, box_lo, box_hi, eps, rank_tol, tol):
    """One level's QP in u: min ½‖u‖² + qᵀu s.t. lo ≤ Cu u ≤ hi.

    Args:
        A, b: the level, shapes (m, n) and (m,), C-contiguous.
        x: the higher levels' solution (n,); zeros when ``first``.
        N: orthonormal basis (n, r) of the directions the higher levels left free (ignored
            when ``first``: every direction is free).
        first, last: whether this is the hierarchy's first (x = 0, N = I) or last level
            (nothing below needs its null space).
        C, e, row_norms: general constraint rows C x ≤ e, shapes (p, n), (p,), (p,).
        box_index, box_lo, box_hi: box rows box_lo_i ≤ x[index_i] ≤ box_hi_i, shapes (q,)
            (±inf where a side is unbounded).
        eps, rank_tol, tol: damping, relative rank tolerance, feasibility tolerance.

    Returns:
        (B, d, q, Cu, lo, hi, rank, feasible, finite). finite is False if A or b holds a NaN
        or an infinity (then nothing else is computed: empty arrays). Otherwise B (n, r')
        spans the free directions, the level's own first and its null space after them,
        scaled by d (r',) so that the level's Hessian is the identity in u (see
        `_level_basis`); lo ≤ Cu u ≤ hi the rows (general, lo = −inf, then box: one ranged
        row per bounded variable) still live in span(N) (rows N has zeroed are constants,
        satisfied by x); rank the number of directions this level locks (B[:, rank:] is an
        orthonormal basis of the rest); feasible whether u = −q, the unconstrained minimizer,
        satisfies every row within ``tol`` (then it is the QP's solution too).
    """
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(b))):
        empty = np.zeros(0)
        return np.zeros((A.shape[1], 0)), empty, empty, np.zeros((0, 0)), empty, empty, 0, False, False
    B, d, rank = _level_basis(A, N, first, last, eps, rank_tol)
    # x_new = x + B (d ∘ u) makes the level's Hessian the identity in u:
    # ½‖A x_new − b‖² + ½ε‖x_new‖² = ½‖u‖² + qᵀu + const, q = d ∘ Bᵀ(Aᵀ(A x − b) + ε x).
    q = d * (B.T @ (A.T @ (A @ x - b) + eps * x))

    # Every row in u: (C B) ∘ d, the box rows gathered (rows of B, exactly what the product
    # with their unit rows gives). A box row is ranged, lo ≤ x_j ≤ hi, rather than a pair of
    # rows x_j ≤ hi and −x_j ≤ −lo: half the rows to build, test and hand to the backend.
    # Rows N has zeroed (below rank_tol of their norm) are constants, satisfied by x: dropped
    # after the first level. The bounds are clipped at 0 there (hi ≥ 0 ≥ lo): u = 0 (the
    # higher levels' solution) stays feasible although their solver may have left an active
    # row violated by its tolerance. Loops rather than array expressions: no temporary per row.
    p, n_box, free = C.shape[0], box_index.size, B.shape[1]
    CB = C @ B if p > 0 else np.empty((0, free))  # the controller passes no general rows
    Cu = np.empty((p + n_box, free))
    lo = np.empty(p + n_box)
    hi = np.empty(p + n_box)
    kept = 0
    for i in range(p):
        norm2 = 0.0
        for j in range(free):
            norm2 += CB[i, j] * CB[i, j]
        if first or norm2 > (rank_tol * row_norms[i]) ** 2:
            for j in range(free):
                Cu[kept, j] = CB[i, j] * d[j]
            lo[kept] = -np.inf
            hi[kept] = e[i] if first else max(e[i] - np.dot(C[i], x), 0.0)
            kept += 1
    for i in range(n_box):
        row = box_index[i]
        norm2 = 0.0
        for j in range(free):
            norm2 += B[row, j] * B[row, j]
        if first or norm2 > rank_tol ** 2:
            for j in range(free):
                Cu[kept, j] = B[row, j] * d[j]
            lo[kept] = box_lo[i] if first else min(box_lo[i] - x[row], 0.0)
            hi[kept] = box_hi[i] if first else max(box_hi[i] - x[row], 0.0)
            kept += 1
    Cu, lo, hi = Cu[:kept], lo[:kept], hi[:kept]
    v = Cu @ q  # the rows at u = −q are −v
    feasible = not (np.any(v < -(hi + tol)) or np.any(v > tol - lo))
    return B, d, q, Cu, lo, hi, rank, feasible, True


@njit(cache=True)
def _level_basis(A, N, first, last, eps, rank_tol):
    """(B, d, rank): a basis B of the free directions, whitening the level's Hessian
    Bᵀ(AᵀA + εI)B = diag(1/d²) on span(N), and the number of directions the level locks.

    Three factorizations of the same problem, the cheapest that applies (a QR costs a fraction
    of an SVD, a Cholesky a fraction of a QR):
    - a tall last level (iCub's posture: 32 rows on 11 free directions): nothing below needs
      its null space, so B = N L⁻ᵀ with L the Cholesky factor of Nᵀ(AᵀA + εI)N, d = 1;
    - a wide level (fewer rows m than free directions k) of full row rank: (AN)ᵀ = Q₁R with
      Q = [Q₁ Q₂] orthonormal; B = N [Q₁L⁻ᵀ, Q₂] with L Lᵀ = RRᵀ + εI, d = (1, 1/√ε); it
      locks m directions and N Q₂ is the rest. Keeping the k − m directions only the damping
      sees apart (not mixed by a k × k Cholesky factor) keeps first-order and interior-point
      backends as accurate as with the SVD there;
    - otherwise (a tall level, or |R_ii| below √rank_tol of the largest: numerically rank
      deficient, where QR without pivoting cannot tell the rank) the SVD, which counts the
      singular values above rank_tol × the largest.
    The minimizer is the same whichever is used (ε > 0: unique); only rounding differs.

    On the first level N = I, and the columns A never touches (iCub: the torso and arms, 17 of
    38) are exact null directions, spanned by unit vectors: only the others are factorized.
    """
    n = A.shape[1]
    if first:
        support = np.zeros(n, dtype=np.bool_)
        for i in range(A.shape[0]):
            for j in range(n):
                if A[i, j] != 0.0:
                    support[j] = True
        cols = np.nonzero(support)[0]
        AN = np.ascontiguousarray(A[:, cols])
    else:
        cols = np.arange(0)
        AN = A @ N
    m, k = AN.shape
    free = n if first else k
    d = np.full(free, 1.0 / np.sqrt(eps))  # null directions: only the damping sees them
    if k == 0:  # A = 0 on the first level: no direction is the level's, all are free
        return np.eye(n), d, 0
    if last and m >= k:
        H = AN.T @ AN
        for i in range(k):
            H[i, i] += eps
        d[:k] = 1.0
        W = _right_solve_lower_t(np.eye(k), np.linalg.cholesky(H))  # L⁻ᵀ
        return _embed(W, N, first, cols, n), d, k
    if m < k:
        M = np.zeros((k, k))
        M[:, :m] = AN.T
        Q, R = np.linalg.qr(M)
        diag = np.abs(np.diag(R)[:m])
        if diag.min() > np.sqrt(rank_tol) * diag.max():
            R1 = np.ascontiguousarray(R[:m, :m])
            RRt = R1 @ R1.T
            for i in range(m):
                RRt[i, i] += eps
            W = Q.copy()
            W[:, :m] = _right_solve_lower_t(np.ascontiguousarray(Q[:, :m]), np.linalg.cholesky(RRt))
            d[:m] = 1.0
            return _embed(W, N, first, cols, n), d, m
    # The SVD: Vt must span all free directions (the level's and its null space); U only
    # needs its first min(rows, k) columns, so the full U of a tall level is not computed.
    _, s, Vt = np.linalg.svd(AN, full_matrices=m < k)
    rank = 0
    if s[0] > 0:
        rank = int(np.count_nonzero(s > rank_tol * s[0]))
    d[:s.size] = 1.0 / np.sqrt(s * s + eps)
    return _embed(np.ascontiguousarray(Vt.T), N, first, cols, n), d, rank


@njit(cache=True)
def _embed(W, N, first, cols, n):
    """The basis W (k, k) of the factorized coordinates as directions of R^n: N W, or on the
    first level W's rows placed at `cols`, then unit vectors for the untouched columns."""
    if not first:
        return N @ W
    k = cols.size
    B = np.zeros((n, n))
    touched = np.zeros(n, dtype=np.bool_)
    for i in range(k):
        touched[cols[i]] = True
        for a in range(k):
            B[cols[i], a] = W[i, a]
    c = k
    for j in range(n):
        if not touched[j]:
            B[j, c] = 1.0
            c += 1
    return B


@njit(cache=True)
def _right_solve_lower_t(Q, L):
    """Q L⁻ᵀ for L lower triangular (k, k): row by row, L wᵀ = qᵀ by forward substitution
    (numba has no solve_triangular; at k ≤ 21 the loops cost less than a LAPACK call)."""
    W = np.empty_like(Q)
    for r in range(Q.shape[0]):
        for i in range(L.shape[0]):
            acc = Q[r, i]
            for j in range(i):
                acc -= L[i, j] * W[r, j]
            W[r, i] = acc / L[i, i]
    return W


@njit(cache=True)
def advance(x, B, d, u, rank):
    """x + B (d ∘ u), and the basis B[:, rank:] of the directions left free (C-contiguous)."""
    return x + B @ (d * u), np.ascontiguousarray(B[:, rank:])


# Outcome codes of `run_levels` (per level, and for the call).
SKIPPED_LEVEL, CLOSED_FORM_LEVEL, QP_LEVEL = 0, 1, 2
DONE, NEEDS_QP, NOT_FINITE, BACKEND_FAILED = 0, 1, 2, 3


class LevelState(NamedTuple):
    """Where `run_levels` stopped: at level `k` (0-based) with the solution `x` of the levels
    above and the basis `N` of the directions they left free (`first`: none solved yet);
    `status` DONE (x is the hierarchy's solution), NEEDS_QP (level k's QP, set up as
    `level_setup` returns it in B, d, q, Cu, lo, hi, rank, is the caller's to solve),
    BACKEND_FAILED (the same, after the compiled QP backend found no solution: the caller's
    fallbacks are next) or NOT_FINITE (level k holds a NaN or an infinity); ``codes[i]`` is
    SKIPPED_LEVEL, CLOSED_FORM_LEVEL or QP_LEVEL for each level run, −1 for the others."""

    k: int
    x: np.ndarray
    N: np.ndarray
    first: bool
    B: np.ndarray
    d: np.ndarray
    q: np.ndarray
    Cu: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    rank: int
    status: int
    codes: np.ndarray


@njit(cache=True)
def run_levels(A, b, edges, k, x, N, first, pending_B, pending_d, pending_u, pending_rank,
               C, e, row_norms, box_index, box_lo, box_hi, eps, rank_tol, tol, closed_form, qp_entry):
    """The levels k, k+1, ... of a stacked hierarchy, as far as they go in closed form or by
    the compiled QP backend.

    Why one call for several levels: calling the kernels from Python (arguments checked,
    results boxed) costs about as much as a level's own algebra; most levels of a control step
    need no QP, so these run here back to back. With ``qp_entry`` (DAQP's C entry point,
    `bench.controller.daqp_c`) a level's QP is solved here too, by the call `daqp.solve` would
    make; Python only sees a level whose QP that backend failed (or every QP, without it).

    Args:
        A, b: every level's rows stacked, shapes (M, n) and (M,); level i is rows
            edges[i]:edges[i + 1].
        k: the first level to run (0-based); x, N, first: the state after the levels above
            (as `level_setup` takes them).
        pending_B, pending_d, pending_u, pending_rank: a level solved by a QP just before
            (its B, d, its solution u, and the directions it locks), advanced first; an empty
            ``pending_u`` means none.
        C ... box_hi: the constraint rows (`bench.controller.cascade.Rows`); eps, rank_tol, tol
            as in `level_setup`; closed_form: whether the closed-form shortcut is allowed.
        qp_entry: a `bench.controller.daqp_c.Entry` (DAQP's struct buffers and settings), or None
            (the QPs are the caller's; numba then compiles this function without the call).

    Returns:
        a `LevelState`.
    """
    n_levels = edges.size - 1
    codes = np.full(n_levels, -1, dtype=np.int64)
    if pending_u.size > 0:
        x, N = advance(x, pending_B, pending_d, pending_u, pending_rank)
        first = False
    while k < n_levels:
        Ak, bk = A[edges[k]:edges[k + 1]], b[edges[k]:edges[k + 1]]
        if Ak.shape[0] == 0 or (not first and N.shape[1] == 0):
            codes[k] = SKIPPED_LEVEL
            k += 1
            continue
        last = k == n_levels - 1
        B, d, q, Cu, lo, hi, rank, feasible, finite = level_setup(
            Ak, bk, x, N, first, last, C, e, row_norms, box_index, box_lo, box_hi, eps, rank_tol, tol)
        if not finite:
            return LevelState(k, x, N, first, B, d, q, Cu, lo, hi, rank, NOT_FINITE, codes)
        if closed_form and feasible:
            u, code = -q, CLOSED_FORM_LEVEL
        elif qp_entry is None:
            return LevelState(k, x, N, first, B, d, q, Cu, lo, hi, rank, NEEDS_QP, codes)
        else:
            u = daqp_level(q, Cu, lo, hi, qp_entry)
            if u.size == 0:
                return LevelState(k, x, N, first, B, d, q, Cu, lo, hi, rank, BACKEND_FAILED, codes)
            code = QP_LEVEL
        x, N = advance(x, B, d, u, B.shape[1] if last else rank)
        first = False
        codes[k] = code
        k += 1
    # Done: only x (and codes) are read; the other slots return arrays the caller passed in,
    # which cost nothing to hand back (a new array would have to be boxed).
    return LevelState(k, x, pending_B, first, pending_B, pending_d, pending_u, pending_B, pending_d, pending_d, 0,
                      DONE, codes)


@njit(cache=True)
def daqp_level(q, Cu, lo, hi, qp_entry):
    """A level's QP, min ½‖u‖² + qᵀu s.t. lo ≤ Cu u ≤ hi, by DAQP's C entry point with the
    arguments `bench.controller.qp.DaqpSolver.solve_ranged` gives `daqp.solve` (H = I, every
    row an inequality): u, or an empty array when DAQP reports no solution or u is not finite
    (what `DaqpSolver` maps to None)."""
    u = np.empty(q.size)
    lam = np.empty(hi.size)
    sense = np.zeros(hi.size, dtype=np.int32)
    flag = daqp_solve_ranged(np.eye(q.size), q, Cu, lo, hi, u, lam, sense, qp_entry.problem, qp_entry.settings,
                             qp_entry.result)
    if flag <= 0 or not np.all(np.isfinite(u)):
        return np.empty(0)
    return u
