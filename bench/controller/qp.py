"""The QP-solver plugin seam: any object with this ``solve`` method can drive the cascade.

    solve(P, q, G, h, A, b, lb, ub, initvals=None) -> x or None

solves  min ½ xᵀP x + qᵀx  s.t.  G x ≤ h,  A x = b,  lb ≤ x ≤ ub  (any block may be None) and
returns None when the solver fails or the problem is infeasible. `QpsolversSolver` is a thin
layer over `qpsolvers.solve_qp` (any backend by name); `DaqpSolver`, the default, calls DAQP
directly. Configs pick one (``conf/solver/*.yaml``).
"""

from __future__ import annotations

from ctypes import c_int
from typing import Any, cast

import daqp
import numpy as np
import qpsolvers
import scipy.sparse as spa

from bench.controller.daqp_c import Entry, entry
from bench.errors import BenchError

# Backends whose qpsolvers interface hands lb/ub to the solver as bounds and which treat ±inf
# entries as "no bound" (daqp: a bound beyond DAQP_INF = 1e30 is inactive; osqp clamps to 1e30;
# proxqp: checked on this stack's tests). Every other backend gets its finite box entries as
# rows of G instead: quadprog and clarabel have no native box, and qpsolvers would otherwise
# add rows with an infinite right-hand side, which several backends mishandle (qpsolvers
# issues #137, #159, #160, #161). Dropping the rows is exact; a large finite bound instead
# would be a magic number that hurts the conditioning of the interior-point backends.
INF_SAFE_BOX = frozenset({"daqp", "osqp", "proxqp"})

# Backends that only take sparse matrices: converting here avoids qpsolvers' per-call
# "converted to csc_matrix" warning (and its cost) on every control step.
SPARSE_ONLY = frozenset({"clarabel", "osqp"})


Block = np.ndarray | None  # a part of the QP that may be absent


class Backend:
    """The seam's `solve`: checks nothing, drops rows and bounds that bound nothing, and hands
    the rest to the backend's `_solve` (same arguments)."""

    def solve(self, P: np.ndarray, q: np.ndarray, G: Block = None, h: Block = None, A: Block = None,
              b: Block = None, lb: Block = None, ub: Block = None, initvals: Block = None) -> np.ndarray | None:
        """The minimizer (shape (n,)), or None if the backend reports no solution."""
        G, h, lb, ub = _bounding_only(G, h, lb, ub)
        return self._solve(P, q, G, h, A, b, lb, ub, initvals)

    def _solve(self, P: np.ndarray, q: np.ndarray, G: Block, h: Block, A: Block, b: Block, lb: Block, ub: Block,
               initvals: Block) -> np.ndarray | None:  # pragma: no cover - every backend has one
        raise NotImplementedError


class QpsolversSolver(Backend):
    """A `qpsolvers` backend by name; ``options`` go to `qpsolvers.solve_qp` unchanged.

    Example: ``QpsolversSolver("osqp", eps_abs=1e-8, eps_rel=1e-8, polishing=True)``.
    """

    def __init__(self, name: str = "daqp", **options: Any) -> None:
        if name not in qpsolvers.available_solvers:
            raise BenchError(
                f"solver.name: unknown QP solver {name!r}; available: "
                f"{', '.join(sorted(qpsolvers.available_solvers))}"
            )
        self.name = name
        self.options = dict(options)
        self._native_box = name in INF_SAFE_BOX
        self._sparse = name in SPARSE_ONLY

    def __repr__(self) -> str:
        return f"QpsolversSolver({self.name!r}, **{self.options!r})"

    def _solve(self, P: np.ndarray, q: np.ndarray, G: Block, h: Block, A: Block, b: Block, lb: Block, ub: Block,
               initvals: Block) -> np.ndarray | None:
        n = q.shape[0]
        if not self._native_box and (lb is not None or ub is not None):
            G, h = _box_as_rows(G, h, lb, ub, n)
            lb = ub = None
        if self._sparse:
            P = spa.csc_matrix(P)
            G = None if G is None else spa.csc_matrix(G)
            A = None if A is None else spa.csc_matrix(A)
        try:
            x = qpsolvers.solve_qp(
                P, q, G, h, A, b, lb, ub, solver=self.name, initvals=initvals, **self.options
            )
        except qpsolvers.SolverError:
            return None
        if x is None or x.shape != (n,) or not np.isfinite(x).all():
            return None
        return x


class DaqpSolver(Backend):
    """DAQP called directly: the same call `qpsolvers` makes for ``solver="daqp"`` (same
    packing of the bounds and rows, hence the same iterates and the same x), without its
    per-call `Problem` object, dense unpacking and `Solution` bookkeeping, most of what a cascade
    level's QP cost through qpsolvers (docs/performance.md). The constant arrays (lower bounds
    of G's rows, constraint senses) are kept per problem size, not rebuilt every 10 ms.
    ``options`` are DAQP settings (e.g. ``primal_tol``, ``iter_limit``).
    """

    name = "daqp"
    _NO_BOUND = 1e30  # DAQP_INF: a bound beyond it is inactive

    def __init__(self, **options: Any) -> None:
        self.options = dict(options)
        self._senses: dict[tuple[int, int, int], tuple[np.ndarray, np.ndarray]] = {}

    def __repr__(self) -> str:
        return f"DaqpSolver(**{self.options!r})"

    def _solve(self, P: np.ndarray, q: np.ndarray, G: Block, h: Block, A: Block, b: Block, lb: Block, ub: Block,
               initvals: Block) -> np.ndarray | None:
        # ``initvals`` is ignored: DAQP is not warm-started from a primal point
        n = q.shape[0]
        ms = n if lb is not None or ub is not None else 0
        mi = 0 if G is None else G.shape[0]
        me = 0 if A is None else A.shape[0]
        sense, lower = self._constants(ms, mi, me)
        if ms or (mi and me):
            upper = np.empty(ms + mi + me)
            blower = lower.copy()
            if ms:
                upper[:ms] = self._NO_BOUND if ub is None else ub
                if lb is not None:
                    blower[:ms] = lb
            if mi:
                upper[ms:ms + mi] = h
            if me:
                upper[ms + mi:] = b
            rows = [M for M in (G, A) if M is not None]
            M = np.vstack(rows) if len(rows) > 1 else (rows[0] if rows else np.zeros((0, n)))
        else:
            # mi > 0: G and h are given (_bounding_only keeps them in pairs); me > 0: A and b
            upper = cast(np.ndarray, h if mi else (b if me else np.zeros(0)))
            blower = lower
            M = cast(np.ndarray, G if mi else (A if me else np.zeros((0, n))))
        return self._call(P, q, M, upper, blower, sense)

    def solve_ranged(self, P: np.ndarray, q: np.ndarray, C: np.ndarray, lo: np.ndarray,
                     hi: np.ndarray) -> np.ndarray | None:
        """min ½xᵀPx + qᵀx s.t. lo ≤ Cx ≤ hi (±inf: an open side), or None: DAQP's own form
        of a row (upper and lower bound), so a variable bounded on both sides is one row, not
        two. A cascade level's rows are C-contiguous floats, as DAQP reads them."""
        return self._call(P, q, C, hi, lo, self._constants(0, C.shape[0], 0)[0])

    def c_entry(self) -> Entry | None:
        """The buffers with which compiled code makes `solve_ranged`'s `daqp.solve` call through
        DAQP's C entry point, with these options (`bench.controller.daqp_c`; checked bit for
        bit against `solve_ranged`), or None where the installed daqp's structs are unknown."""
        return entry(self.options)

    def _constants(self, ms: int, mi: int, me: int) -> tuple[np.ndarray, np.ndarray]:
        """(senses, default lower bounds) of ms bounds, mi inequality rows and me equality
        rows, kept per size rather than rebuilt every 10 ms."""
        key = (ms, mi, me)
        if key not in self._senses:
            sense = np.zeros(ms + mi + me, dtype=c_int)
            sense[ms + mi:] = 5  # equality rows
            self._senses[key] = (sense, np.full(ms + mi + me, -self._NO_BOUND))
        return self._senses[key]

    def _call(self, P: np.ndarray, q: np.ndarray, M: np.ndarray, upper: np.ndarray, lower: np.ndarray,
              sense: np.ndarray) -> np.ndarray | None:
        x, _, exitflag, _ = daqp.solve(P, q, M, upper, lower, sense, **self.options)
        if exitflag <= 0 or x is None or not np.isfinite(x).all():
            return None
        return x


def _bounding_only(
    G: np.ndarray | None, h: np.ndarray | None, lb: np.ndarray | None, ub: np.ndarray | None
) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None, np.ndarray | None]:
    """(G, h, lb, ub) without what bounds nothing: rows with h = +inf, and a bound vector that
    is infinite everywhere (each becomes None)."""
    G, h = _finite_rows(G, h)
    lb = None if lb is None or (lb == -np.inf).all() else lb
    ub = None if ub is None or (ub == np.inf).all() else ub
    return G, h, lb, ub


def _finite_rows(
    G: np.ndarray | None, h: np.ndarray | None
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Drop the rows of G x ≤ h with h = +inf: they constrain nothing (no rows left: None)."""
    if G is None or h is None or G.shape[0] == 0:
        return None, None
    keep = h != np.inf
    if keep.all():
        return G, h
    if not keep.any():
        return None, None
    return G[keep], h[keep]


def _box_as_rows(
    G: np.ndarray | None,
    h: np.ndarray | None,
    lb: np.ndarray | None,
    ub: np.ndarray | None,
    n: int,
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Append the finite entries of lb ≤ x ≤ ub to G x ≤ h as ±unit rows."""
    eye = np.eye(n)
    # G may come as a scipy sparse matrix (scipy is untyped: Any)
    blocks_G = [] if G is None else [np.asarray(cast(Any, G).todense() if spa.issparse(G) else G)]
    blocks_h = [] if h is None else [h]
    if ub is not None:
        up = np.isfinite(ub)
        blocks_G.append(eye[up])
        blocks_h.append(ub[up])
    if lb is not None:
        low = np.isfinite(lb)
        blocks_G.append(-eye[low])
        blocks_h.append(-lb[low])
    G_all = np.vstack(blocks_G)
    if G_all.shape[0] == 0:
        return None, None
    return G_all, np.concatenate(blocks_h)
