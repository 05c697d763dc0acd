"""Strict task priorities ("/", Sec. III-B, Eqs. 1–4) as a cascade of QPs over the velocity.

The variable is x = q̇ ∈ R^n (iCub: n = 38): the floating base's linear (m/s) and angular
(rad/s) velocity, then the joint velocities (rad/s). A level is a pair (A_k, b_k), A_k of shape
(m_k, n) and b_k of shape (m_k,), in the task's units (m/s, rad/s); the soft priorities ("+")
inside a level are already folded in as row weights (see `weighted_sum`). Level k solves

    min_x ‖A_k x − b_k‖² + ε ‖x‖²   s.t.  G x ≤ h,  lb ≤ x ≤ ub,  and every higher level kept,

where "kept" is what *strict* means: a lower level never degrades a higher level's optimum,
however much that would help it. Each level's objective is strictly convex in the task value
A_k x, so all of its optima share one A_k x: keeping the optimum ⟺ A_j x = A_j x_j* for every
higher level j (the higher residuals stay exactly what they were).

Design — null-space reparametrization rather than equality constraints. After a level the
admissible set is x = x* + N z, N an orthonormal basis (from a QR, or an SVD) of the null
space of the stacked higher-level matrices, and the next level is a QP in z alone. Adding
A_j x = A_j x_j* as equalities describes the same set but (1) degenerates as soon as the
stacked A's are rank deficient (dependent rows in a level, or a lower task sharing directions
with a higher one, as the CoM does with the feet): the equalities are then dependent and,
after rounding, slightly inconsistent, which active-set solvers (daqp, quadprog) reject; (2)
the QPs grow with every level, while here they shrink (iCub S1: 38 variables, then 38 − 19).
A singular value below ``rank_tol`` × the largest counts as zero; once the null space is
empty, the remaining levels cannot move x and are skipped. Constraints become rows in z (box
bounds included); rows that N has (numerically) zeroed are constants, already satisfied, and
dropped.

Each level's QP is posed in coordinates where its Hessian is the identity:
z = V diag(1/√(σ² + ε)) u with the SVD A N = U Σ Vᵀ, or the same whitening from a QR and a
Cholesky factor, which cost a fraction of an SVD (`bench.controller.cascade_kernels`). The
problem is unchanged, but the directions only the damping ε sees (curvature ε against
σ² ≈ 1–40) no longer make the Hessian ill-conditioned, which is what limits first-order
backends (osqp, proxqp) there: their x error is about tolerance / ε in those directions
otherwise.

Robustness:
- ε > 0 makes every level strictly convex: the solution is unique, so all backends must agree.
- Lower levels' right-hand sides are clipped at 0 (h − G x* ≥ 0): z = 0, keeping the higher
  levels' solution, is always feasible, so a lower level cannot fail because a higher level's
  solver left an active constraint violated by its tolerance. Only the first level can be
  infeasible.
- Bounds active at a higher level often pin a lower level's feasible set to (nearly) a point
  with no interior: degenerate, and quadprog, proxqp, clarabel or osqp then fail now and then
  (over whole roll-outs, often enough to end them), DAQP at a tight primal_tol more rarely.
  When the backend fails, the level goes to the ``fallback`` solvers in turn, if any (the
  controller's default: quadprog, then DAQP, each solving levels the other rejects; path
  "fallback", counted in `fallbacks`); if they fail too (or there are none) it is re-solved
  by a few primal-dual active-set steps from the rows the higher levels left active (exact
  equality-constrained solves, cheap since the Hessian is I), kept only if it passes the KKT
  test (primal feasibility, and λ ≥ 0 found by NNLS so dependent rows are fine); otherwise
  `QPError`.

Fast path: when the level's unconstrained minimizer (damped least squares, read off the same
factorization) satisfies every constraint within ``feasibility_tol``, it is the constrained
minimizer too (convex problem) and the QP is skipped.

The per-level algebra (the factorization, the scaling, the live constraint rows, the
closed-form test) is compiled, in `bench.controller.cascade_kernels`, and so are the levels'
QPs when the backend has a C entry point (DAQP: `bench.controller.daqp_c`); this class keeps
the control flow, the calls of a backend without one, the fallbacks and the active-set re-solve.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import NamedTuple, Protocol

import numpy as np
from scipy.optimize import nnls

from bench.controller.cascade_kernels import (
    BACKEND_FAILED,
    CLOSED_FORM_LEVEL,
    DONE,
    NOT_FINITE,
    QP_LEVEL,
    SKIPPED_LEVEL,
    LevelState,
    advance,
    run_levels,
)
from bench.controller.hierarchy import Levels, QPError, Rows, solve_arrays
from bench.errors import BenchError

CLOSED_FORM = "closed-form"
QP = "qp"
FALLBACK = "fallback"
ACTIVE_SET = "active-set"
SKIPPED = "skipped"
_PATHS = {SKIPPED_LEVEL: SKIPPED, CLOSED_FORM_LEVEL: CLOSED_FORM, QP_LEVEL: QP}  # run_levels' codes
# run_levels' arguments (`Cascade.kernel_arguments`): the levels (A, b, edges), where to start
# (k, x, N, first) from _START, a pending level's QP solution (B, d, u, rank), the rows from _ROWS,
# then the settings.
_START, _ROWS = 3, 11

__all__ = ["Cascade", "QPError", "Rows", "Start", "one_sided", "weighted_sum"]


class Start(NamedTuple):
    """Where a cascade starts instead of at the top: level `k` (0-based), the solution `x` (n,)
    of the levels above and an orthonormal basis `N` (n, r) of the directions they left free."""

    k: int
    x: np.ndarray
    N: np.ndarray


class Solver(Protocol):
    """The QP-solver seam: min ½xᵀPx + qᵀx s.t. Gx ≤ h, Ax = b, lb ≤ x ≤ ub; None if it fails.

    A solver may also offer ``solve_ranged(P, q, C, lo, hi)``: the same with ranged rows
    lo ≤ Cx ≤ hi (±inf for an open side) and nothing else, the form of a cascade level; the
    cascade then uses it (see `bench.controller.qp.DaqpSolver`). And ``c_entry()``: the buffers
    with which compiled code makes the same solve through the backend's C entry point
    (`bench.controller.daqp_c`), or None; the cascade then solves those QPs without leaving
    its compiled levels."""

    def solve(
        self,
        P: np.ndarray,
        q: np.ndarray,
        G: np.ndarray | None,
        h: np.ndarray | None,
        A: np.ndarray | None,
        b: np.ndarray | None,
        lb: np.ndarray | None,
        ub: np.ndarray | None,
        initvals: np.ndarray | None = None,
    ) -> np.ndarray | None: ...


def one_sided(C: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """lo ≤ C u ≤ hi as G u ≤ h: the rows with a finite upper side, then the negated rows
    with a finite lower side (for the iCub limits: every joint's upper bound, then every
    lower one)."""
    up, down = np.isfinite(hi), np.isfinite(lo)
    if not down.any():
        return (C, hi) if up.all() else (C[up], hi[up])
    return np.concatenate([C[up], -C[down]]), np.concatenate([hi[up], -lo[down]])


def weighted_sum(
    tasks: Iterable[tuple[np.ndarray, np.ndarray, float | np.ndarray]],
) -> tuple[np.ndarray, np.ndarray]:
    """One level from soft-prioritized tasks ("+"): Σ_i w_i ‖A_i x − b_i‖² as one (A, b).

    Each task is (A_i, b_i, w_i) with w_i ≥ 0 a scalar or one weight per row; rows are scaled by
    √w_i, so ‖A x − b‖² equals the weighted sum (the W-norm of Eq. 1 with W diagonal).
    """
    rows_A, rows_b = [], []
    for A, b, w in tasks:
        w = np.asarray(w, dtype=float)
        if np.any(w < 0) or not np.all(np.isfinite(w)):
            raise BenchError(f"task weight must be finite and >= 0, got {w.tolist()}")
        scale = np.sqrt(w)
        rows_A.append(np.atleast_2d(A) * (scale[:, None] if scale.ndim else scale))
        rows_b.append(np.atleast_1d(b) * scale)
    if not rows_A:
        raise BenchError("a level needs at least one task")
    return np.vstack(rows_A), np.concatenate(rows_b)


class Cascade:
    """Solve a strict hierarchy of least-squares levels under shared constraints.

    Parameters
    ----------
    n
        Number of variables (iCub: 6 base + 32 joints = 38).
    solver
        Any object with ``solve(P, q, G, h, A, b, lb, ub, initvals)`` (see `bench.controller.qp`).
    regularization
        ε > 0, the weight of ‖x‖² in every level: a damping toward zero velocity, in squared
        task units per squared variable unit. Small enough not to bias the tasks, large enough
        to make each QP strictly convex.
    rank_tol
        A singular value below ``rank_tol`` × the largest one of a level (restricted to the
        remaining null space) is treated as zero when locking that level's directions.
    closed_form
        Try the unconstrained damped least-squares solution first and skip the QP when it is
        feasible (same answer, much faster).
    feasibility_tol
        Constraint excess tolerated, in the constraint's units (rad/s for velocity limits): by
        the closed-form solution, and by the active-set re-solve.
    kkt_tol
        Stationarity residual, relative to the level's gradient, accepted by the active-set
        re-solve (see the module docstring).
    active_set_iter
        Working-set changes the active-set re-solve may make before giving up (0: never
        re-solve; a backend failure the fallback does not mend is then a `QPError` at once).
    fallback
        Solvers (same seam) for the levels the backend fails, tried in order, the first answer
        kept: one solver, a sequence of them, or None (none).
    compiled_qp
        Solve the levels' QPs inside the compiled levels when the backend offers a C entry
        point (``solver.c_entry()``, DAQP): the same solve as its ``solve_ranged``, bit for bit,
        without a return to Python per QP. False: every QP through ``solve_ranged``/``solve``.
    """

    def __init__(
        self,
        n: int,
        solver: Solver,
        regularization: float = 1e-6,
        rank_tol: float = 1e-9,
        closed_form: bool = True,
        feasibility_tol: float = 1e-9,
        kkt_tol: float = 1e-9,
        active_set_iter: int = 20,
        fallback: Solver | Sequence[Solver] | None = None,
        compiled_qp: bool = True,
    ) -> None:
        if n < 1:
            raise BenchError(f"cascade: n must be >= 1, got {n}")
        if not regularization > 0:
            raise BenchError(f"cascade: regularization must be > 0, got {regularization}")
        if not 0 <= rank_tol < 1:
            raise BenchError(f"cascade: rank_tol must be in [0, 1), got {rank_tol}")
        if not (feasibility_tol >= 0 and kkt_tol >= 0 and active_set_iter >= 0):
            raise BenchError("cascade: feasibility_tol, kkt_tol, active_set_iter must be >= 0")
        self.n = n
        self.solver = solver
        self.regularization = float(regularization)
        self.rank_tol = float(rank_tol)
        self.closed_form = closed_form
        self.feasibility_tol = float(feasibility_tol)
        self.kkt_tol = float(kkt_tol)
        self.active_set_iter = int(active_set_iter)
        self.fallback = tuple(fallback) if isinstance(fallback, Sequence) else () if fallback is None else (fallback,)
        self.fallbacks = 0
        """Levels the backend failed and the fallback solved, since this cascade was built."""
        self._no_basis = np.zeros((n, 0))  # N's placeholder at the first level (unused there)
        self._no_pending = (np.zeros((n, 0)), np.zeros(0), np.zeros(0), 0)  # see `run_levels`
        self._eyes: dict[int, np.ndarray] = {}
        self._paths: list = []  # the last solve's: run_levels' code arrays and QP paths, in order
        c_entry = getattr(solver, "c_entry", None)
        self._qp_entry = c_entry() if c_entry is not None else None  # see `run_levels`
        self.compiled_qp = compiled_qp
        """Whether `solve` hands the QPs to the backend's C entry point (when it has one); may be
        switched between solves (`bench.perf` times both ways)."""

    @property
    def last_paths(self) -> tuple[str, ...]:
        """How each level of the last `solve` went: "closed-form", "qp", "fallback", "active-set",
        "skipped" (built on demand: a control step need not pay for it)."""
        out: list[str] = []
        for part in self._paths:
            out.extend([part] if isinstance(part, str) else [_PATHS[c] for c in part.tolist() if c >= 0])
        return tuple(out)

    @property
    def solver_name(self) -> str:
        return str(getattr(self.solver, "name", type(self.solver).__name__))

    def solve(self, levels: Levels, rows: Rows, start: Start | None = None) -> np.ndarray:
        """The velocity x (shape (n,)) of the strict hierarchy `levels` under `rows` (see
        `bench.controller.hierarchy`), from the top or from `start`. Raises `QPError`, naming the
        solver and the level, when a level's QP has no solution. With no task rows, x = 0.

        The levels run in one compiled call (`run_levels`), their QPs included when the backend
        has a C entry point; Python takes over only for a QP backend without one, or for a level
        whose QP the backend failed (the fallbacks and the active-set re-solve)."""
        args = self.kernel_arguments(levels, rows, start)
        return self.resume(levels, args, run_levels(*args))

    def resume(self, levels: Levels, args: tuple, state: LevelState) -> np.ndarray:
        """The rest of a `solve` after its first compiled call, ``state = run_levels(*args)``:
        the levels it handed back (a QP through Python, the fallbacks, the active-set re-solve)
        and the compiled calls after each; x. A caller that made the first call inside its own
        compiled code (`bench.controller.controller.control_step`) finishes here."""
        edges = levels.edges
        n_levels = edges.size - 1
        paths: list = [state.codes]
        while state.status != DONE:
            k = state.k
            if state.status == NOT_FINITE:
                raise BenchError(f"cascade level {k + 1}: A and b must be finite")
            u, path = self._qp(k + 1, state.q, state.Cu, state.lo, state.hi, state.first,
                               backend_failed=state.status == BACKEND_FAILED)
            paths.append(path)
            if k == n_levels - 1:  # the last level: nothing below needs its free directions
                self._paths = paths
                return advance(state.x, state.B, state.d, u, state.B.shape[1])[0]
            # On from the next level, this one's QP solution pending (advanced first); the levels,
            # the rows and the settings unchanged.
            args = (*args[:_START], k + 1, state.x, state.N, state.first, state.B, state.d, u, state.rank,
                    *args[_ROWS:])
            state = run_levels(*args)
            paths.append(state.codes)
        self._paths = paths
        return state.x

    def kernel_arguments(self, levels: Levels, rows: Rows, start: Start | None = None) -> tuple:
        """`run_levels`' arguments for the first call of a `solve` of `levels` under `rows`, from
        the top or from `start` (`bench.perf` replays a solve's compiled part with them)."""
        A, b, edges = levels
        if start is None:
            k, x, N, first = 0, np.zeros(self.n), self._no_basis, True
        else:
            k, x, N, first = start.k, start.x, start.N, False
        entry = self._qp_entry if self.compiled_qp else None
        return (A, b, edges, k, x, N, first, *self._no_pending, *rows, self.regularization, self.rank_tol,
                self.feasibility_tol, self.closed_form, entry)

    def solve_arrays(self, levels: Iterable[tuple[np.ndarray, np.ndarray]], G: np.ndarray | None = None,
                     h: np.ndarray | None = None, lb: np.ndarray | None = None,
                     ub: np.ndarray | None = None) -> np.ndarray:
        """`solve` for plain arrays: levels [(A_1, b_1), ...], G x ≤ h, lb ≤ x ≤ ub (checked
        by `bench.controller.hierarchy.solve_arrays`)."""
        return solve_arrays(self, list(levels), self.n, G, h, lb, ub, owner="cascade",
                            feasibility_tol=self.feasibility_tol)

    # -- one level's QP -----------------------------------------------------------------------

    def _qp(self, k: int, q: np.ndarray, Cu: np.ndarray, lo: np.ndarray, hi: np.ndarray,
            first: bool, backend_failed: bool = False) -> tuple[np.ndarray, str]:
        """Level k's QP in u (min ½‖u‖² + qᵀu s.t. lo ≤ Cu u ≤ hi) by the backend (unless its
        compiled call already failed: ``backend_failed``), else by the fallback solver, else by
        the active-set re-solve; (u, path), or `QPError`."""
        u, path = (None if backend_failed else self._backend_solve(self.solver, q, Cu, lo, hi)), QP
        for fallback in self.fallback if u is None else ():
            u, path = self._backend_solve(fallback, q, Cu, lo, hi), FALLBACK
            if u is not None:
                self.fallbacks += 1
                break
        if u is None:  # start from the rows the higher levels left active
            G, h = one_sided(Cu, lo, hi)
            working = np.zeros(h.size, bool) if first else h <= self.feasibility_tol
            u, path = self._active_set(q, G, h, working), ACTIVE_SET
        if u is None:
            raise QPError(
                f"QP solver {self.solver_name!r} found no solution at level {k} "
                "(infeasible constraints or solver failure)"
            )
        return u, path

    def _backend_solve(self, solver: Solver, q: np.ndarray, Cu: np.ndarray, lo: np.ndarray,
                       hi: np.ndarray) -> np.ndarray | None:
        """A solver's u for the level QP, or None: a backend with ``solve_ranged`` (DAQP) takes
        the ranged rows as they are; any other gets them as one-sided rows G u ≤ h."""
        P = self._identity(q.size)
        if hasattr(solver, "solve_ranged"):
            return solver.solve_ranged(P, q, Cu, lo, hi)
        G, h = one_sided(Cu, lo, hi)
        return solver.solve(P, q, G, h, None, None, None, None, None)

    def _identity(self, k: int) -> np.ndarray:
        """The level's Hessian in u, I (k, k), kept per size: no backend writes into it (DAQP's
        Cython wrapper needs it writable, so this is tested, not enforced)."""
        eye = self._eyes.get(k)
        if eye is None:
            eye = self._eyes[k] = np.eye(k)
        return eye

    def _active_set(
        self, q: np.ndarray, Cu: np.ndarray, hu: np.ndarray, working: np.ndarray
    ) -> np.ndarray | None:
        """min ½‖u‖² + qᵀu s.t. Cu u ≤ hu by a few primal-dual active-set steps from the
        ``working`` rows; the result is returned only if it passes the KKT test."""
        tol = self.feasibility_tol
        working = working.copy()
        for _ in range(self.active_set_iter):
            Ca, ha = Cu[working], hu[working]
            u = -q
            if Ca.shape[0]:
                # Projection of the unconstrained minimizer onto {Ca u = ha} (the Hessian is I).
                u = u + np.linalg.lstsq(Ca, ha - Ca @ u, rcond=self.rank_tol)[0]
                if np.any(np.abs(Ca @ u - ha) > tol):
                    return None  # inconsistent working set
            excess = np.where(working, 0.0, Cu @ u - hu)
            if excess.max(initial=0.0) > tol:
                working[np.argmax(excess)] = True  # the most violated row joins
                continue
            if not Ca.shape[0]:
                return u
            # Stationarity: u + q = −Caᵀλ for some λ ≥ 0 (λ need not be unique: dependent rows).
            grad = u + q
            if nnls(Ca.T, -grad)[1] <= self.kkt_tol * max(1.0, float(np.linalg.norm(q))):
                return u
            lam = np.linalg.lstsq(Ca.T, -grad, rcond=self.rank_tol)[0]
            working[np.flatnonzero(working)[np.argmin(lam)]] = False
        return None
