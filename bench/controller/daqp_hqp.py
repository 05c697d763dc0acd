"""The strict hierarchy of `bench.controller.cascade` as ONE call to DAQP's hierarchical solver.

Same problem and contract as `Cascade.solve`: levels (A_k, b_k), highest first, shared hard
constraints G x ≤ h and lb ≤ x ≤ ub, the variable x = q̇ ∈ R^n. Instead of an SVD and a QP per
level, the whole stack goes to `daqp.Model` once per call (``break_points``): DAQP's C core walks
down the levels itself, with its recursive LDLᵀ updates and no Python in between. The model is
set up once per problem structure (n, rows of G, rows per level) and then only updated in
place, since the controller solves the same shapes every 10 ms.

How the problem is posed to DAQP
--------------------------------
Cost ½ xᵀI x (H = I, f = 0); the constraint list is, in this order,

    n simple bounds    lb ≤ x ≤ ub          hard  (±inf → ±1e30, DAQP's "no bound")
    rows of G          −1e30 ≤ G x ≤ h      hard  (h = +inf → 1e30)
    level 1 rows       A_1 x = b_1          soft  (blower = bupper = b_1, sense 5)
    ...
    level K rows       A_K x = b_K          soft

with ``break_points`` at the end of each group: the first group (bounds and G) is hard, every
later group is one soft priority level. Every soft row gets the same reciprocal quadratic weight
ρ = ε (`Model.soft_weights`, given in the problem's own units: DAQP converts it to its row-
normalized formulation itself; the ``rho_soft`` of `daqp.solve` is in normalized units, which
would weight each row by 1/‖a_i‖² and change the answer, so the Model API is required).

What DAQP minimizes (daqp 0.11.0, observed)
-------------------------------------------
The wheel ships no C source, so this is DAQP's behaviour as measured (and pinned by
``tests/controller/test_daqp_hqp.py``), with the mechanism as far as upstream's
``src/hierarchical.c`` shows it. With H = I and weight ρ, a soft level is first solved as

    min_x ½‖x‖² + 1/(2ρ) ‖s‖²,  s = A_k x − b_k,   s.t. hard rows, higher levels held,

i.e. exactly `Cascade`'s level  min ‖A_k x − b_k‖² + ε‖x‖²  when ρ = ε: the slack is the whole
residual, and its plain 2-norm (rows unweighted, thanks to the per-row weights above) is what is
minimized. Then one of two things happens:

1. every slack of the level is within ``primal_tol`` (in DAQP's normalized units, residual /
   ‖a_i‖): the damped solution stands and the level is held at A_k x = A_k x_k* below; x is
   `Cascade`'s to rounding (1e-15 measured on iCub S1 with free or level-2 bounds);
2. some slack is larger (a real conflict: an overdetermined level, a bound or a higher level in
   the way): DAQP re-solves the level with its targets shifted by the slack until what is left
   is within ``primal_tol`` (one row 2 x₀ = 100, ε = 1e-6: x₀ − 50 is −1.25e-5 damped, −3e-12
   refined), i.e. the level minimizes ‖A_k x − b_k‖² *alone*, the ε → 0 limit of `Cascade`'s
   level; the lower levels then keep its rows at that optimum (upstream: each row held within
   [b_i, b_i + s_i], which at the least-squares optimum pins A_k x).

So ε regularizes a level only while that level has no conflict; a conflicting level is solved
lexicographically exactly, and ½‖x‖² (H = I, so ε's scale plays no role there) is the final
tie-break among the points that keep every level. The solution is unique either way.

Consequences for agreement with `Cascade(n, QpsolversSolver("daqp"))` (same ε)
-----------------------------------------------------------------------------
- No level refined: the same x (≤ 1e-12 measured).
- A level refined: x differs by `Cascade`'s own ε-bias, x_Cascade(ε) − x_Cascade(ε → 0), which
  is linear in ε, O(ε/σ²) (σ: the level's singular values in the null space left to it), and is
  not a DAQP error: where both levels conflict (rank-deficient level 1, many bounds active at
  level 1) DaqpHierarchy equals the Richardson extrapolation of `Cascade` at ε = 1e-7, 1e-8 to
  ≤ 3e-8, while `Cascade` at 1e-6 is off by up to 2.5e-5. Measured |x − x_Cascade| over 50
  seeds of each small family and 20 iCub seeds per scenario: median 1e-7–1e-6, max 2.5e-5
  (rank-deficient), 3.9e-5 (eight bounds active from level 1), ~1e-6 median (S1 + a 32-row
  posture level, always refined); 1e-15 for S1 without conflicts.
- Mixed cases (a level barely within ``primal_tol`` kept damped, a lower one refined) sit in
  between: ~2e-6 from either limit. The switch between 1. and 2. is discontinuous by the size
  of the bias (~1e-6 rad/s here).
- The level-1 residual agrees with `Cascade`'s to ≤ 1e-9 (stationary in x); lower residuals
  can differ by as much as x (up to 9e-5 measured) because the higher levels are held at
  slightly different values. The strict-hierarchy invariants hold to ≤ 5e-10 (measured): each
  level's residual is that of the higher levels solved alone, each level is optimal given the
  higher ones (against an independent brute-force QP), the constraints hold.
- A very small ρ with a tight ``primal_tol`` (always refine, ε → 0 everywhere) was tried and
  is less accurate (1.2e-5 off the ε → 0 limit on a rank-deficient case, ρ = 1e-9): ρ = ε keeps
  DAQP's soft levels well conditioned.

Other differences from `Cascade`
- No rank decisions: dependent rows (rank-deficient levels, a lower task sharing directions with
  a higher one) are handled by DAQP's active-set factorization, not by ``rank_tol``.
- Rows of a level whose norm is below ``rank_tol`` × the level's largest row norm (e.g. a task
  of weight 0 folded in by `weighted_sum`) are constants of the residual and are dropped (DAQP
  rejects an all-zero equality row as infeasible). Zero rows of G are dropped, or `QPError` if
  h < −``primal_tol``.
- Rows of G with a single nonzero (c x_j ≤ h_i: joint limits as mink states them) are passed
  as simple bounds, which DAQP handles far more cheaply than general rows; exact.
- With no task rows at all, x is the least-norm point of the hard constraints (0 if 0 is
  feasible; `Cascade` returns 0 without looking at the constraints).
- Failures: see below.

Failures, and the recovery of a failed lower level
--------------------------------------------------
DAQP's hierarchical solver reports a failure at any level as exitflag 3 (returning the point of
the level before), not as a negative flag. At level 1 that is an infeasible hard set: the hard
constraints are solved together with level 1, and a soft level cannot be infeasible. At a lower
level it can also be a numerical failure of DAQP on a problem `Cascade` solves. The cases met
in iCub roll-outs (init r1 at t = 2.18 s, rall at 2.01 s and later, s1 at its first step; the
first is pinned in ``tests/controller/data/daqp_degenerate_vertex.npz``) all fail at level 3
(the posture) on a degenerate vertex left by levels 1 and 2. A combination of level-2 rows
(always with row 6, the CoM's x) is pinned not by its own level but by joint bounds that
became active: it is implied by rows of level 1 (feet, waist height) and those bounds. DAQP
holds every row of levels 1 and 2 as an immutable equality, and these 27 rows with the active
bounds are linearly dependent (rall, s1: 27 + 12 bounds = 39 rows in R^38, well conditioned
otherwise) or nearly so (r1: 27 + 11 = 38 rows, σ_min = 7.4e-9; the combination weights by
0.12 the lower bound of the left knee, which sits at its straight-leg limit, q̇ ≥ −4e-11). The
level-3 LDP then ends "infeasible" (DAQP's flag −1, reported as 3 with the level-2 point),
although the hard set is feasible (the level-2 point satisfies it to 1e-13), `Cascade` solves
the step, and clarabel (quadprog in 3 of the 4 cases) solves the level-3 QP posed with levels
1–2 as equalities, on which DAQP fails as well (on r1 also with level 3 as soft rows).
Presumably DAQP's LDLᵀ of M = A Aᵀ meets a zero pivot (σ² ≈ 5e-17 on r1: rounding level) for
a constraint dependent on the immutable rows, and its singular step finds nothing it may drop;
the wheel ships no C source to confirm it. Small degenerate vertices of the same kind (a
level-2 row blocked by a bound) and 2000 random three-level problems in R^8 with tight boxes
do not fail. On r1 no DAQP setting helps (tried: ``sing_tol``, ``zero_tol``, ``pivot_tol``,
``dual_tol``, ``progress_tol``, ``fval_bound``, ``cycle_tol``, ``presolve``,
``eq_reduction``; only ``primal_tol`` ≥ 1e-4 passes, too loose for the constraints), nor do
reordered rows or the bounds as general rows; relaxing a single active bound by 1e-3 does (on
r1 only the knee's, of 11). It is not about level-3 rows parallel to
active bounds (dropping those rows changes nothing), nor fixed variables (lb < ub everywhere
there), nor a tolerance of ours.

So, on any exitflag outside {1, 2}:

1. the longest prefix levels[:j] that DAQP does solve is looked for, longest first (usually the
   last level is the one failing: one more DAQP call, on a model of its own, cached);
2. levels j+1.. are solved from that point by `Cascade`'s level QPs: in the null space of the
   rows of levels 1..j (one SVD, ``rank_tol``), DAQP through qpsolvers in the cascade's
   scaled coordinates, where this vertex is no trouble; ``recoveries`` counts such calls and
   ``last_recovered_level`` gives the first (nonempty) level so solved. Levels 1..j keep
   DAQP's solution; the recovered levels get the cascade's damped one (a mixed case, above);
3. no prefix with a task row solved means level 1 fails (infeasible hard constraints, or a
   failed setup/update such as lb > ub): `QPError` naming that level, as before. A failure of
   the cascade's re-solve is a `QPError` too.

Measured on the roll-outs' failing steps (1–2 per roll-out of 510–575 calls, 0 for init=all):
level 1's residual is level 1's alone to 1e-19, level 2's is at or below the brute force's
given level 1, level 3's within 8e-8 of the brute force given levels 1–2, the bounds hold to
2e-12, and x is within 1.2e-6 of DAQP's point for levels[:2] (the vertex leaves level 3 next to
nothing). A recovered call costs ~0.8 ms (one failed and one good DAQP call, one cascade level)
against ~0.18 ms for a normal one; a roll-out's solver time stays ~3.5x below the cascade's.

At such a vertex x is ill-determined: level 2 leaves a direction its residual barely sees, so
the ε-bias above saturates. The pinned step's x is 5.6e-3 from `Cascade`'s (x for levels[:2]
already is: the recovery adds nothing to it) with level residuals equal to 1e-17 (level 1) and
2e-10 (level 2, DAQP's lower). Along whole roll-outs (DaqpHierarchy run on the cascade's own
inputs step by step) |x − x_Cascade| is ~1e-9 at the median but above 1e-4 on 2–14 % of the
steps, up to 0.06 (a joint's whole velocity box), every level still optimal given the higher
ones (≤ 5e-9 against the brute force); that is why the roll-outs' F differ by ~1.5 % between
the two (13 % for init=rall, which is bimodal: the cascade itself gives 115 instead of 132 with
ε = 5e-7, and moves by 1.3 % on init=r1 with ε = 2e-6).

Each call starts DAQP from the hard rows' empty working set (``sense`` reset): warm starting
from the previous call's working set was measured slower (more refinement iterations) on iCub.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import daqp
import numpy as np

from bench.controller.cascade import Cascade, QPError, check_level
from bench.errors import BenchError

DAQP_INF = 1e30  # DAQP ignores bounds beyond this magnitude
SENSE_EQUALITY = 5  # DAQP's ACTIVE + IMMUTABLE: an equality row
OK_FLAGS = (1, 2)  # optimal; optimal with soft constraints violated


class _Workspace:
    """DAQP model and buffers for one problem structure (n, rows of G, rows per level)."""

    def __init__(self, n: int, m_G: int, sizes: tuple[int, ...]) -> None:
        m_tasks = sum(sizes)
        self.m_G = m_G
        self.A = np.zeros((m_G + m_tasks, n))
        self.bu = np.empty(n + m_G + m_tasks)
        self.bl = np.empty(n + m_G + m_tasks)
        self.sense_template = np.zeros(n + m_G + m_tasks, dtype=np.intc)
        self.sense_template[n + m_G :] = SENSE_EQUALITY
        self.sense = self.sense_template.copy()
        self.sense_dirty = False  # rows were freed by a previous call
        self.break_points = np.cumsum((n + m_G, *sizes)).astype(np.intc)
        bounds = np.cumsum((m_G, *sizes))  # rows of A: G, then level by level
        self.level_slices = [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]
        self.level_starts = (bounds[:-1] - m_G).astype(np.intp)  # within the task rows
        self.row_level = np.repeat(np.arange(len(sizes)), sizes)  # level index of a task row
        self.model: daqp.Model | None = None


class DaqpHierarchy:
    """Solve a strict hierarchy of least-squares levels with one DAQP hierarchical QP per call.

    Parameters
    ----------
    n
        Number of variables (iCub: 6 base + 32 joints = 38).
    regularization
        ε > 0: DAQP's soft weight ρ of every task row (reciprocal, in the tasks' own units), so a
        level without conflict solves min ‖A_k x − b_k‖² + ε‖x‖² exactly as `Cascade` does; a
        conflicting level is refined to ε → 0 (see the module docstring).
    primal_tol
        DAQP's primal feasibility tolerance (normalized rows), also the slack below which a
        level is not refined. 1e-6 is DAQP's default and what `Cascade`'s daqp backend uses.
    rank_tol
        A task row with norm below ``rank_tol`` × its level's largest row norm is dropped; also
        the relative singular value below which the recovery (module docstring) counts a
        direction as taken by the higher levels, as `Cascade` does.
    settings
        Further DAQP settings (``iter_limit``, ``dual_tol``, ...), passed to `daqp.Model`.
    """

    solver_name = "daqp-hierarchical"

    def __init__(
        self,
        n: int,
        regularization: float = 1e-6,
        primal_tol: float = 1e-6,
        rank_tol: float = 1e-9,
        **settings: float,
    ) -> None:
        if n < 1:
            raise BenchError(f"daqp hierarchy: n must be >= 1, got {n}")
        if not regularization > 0:
            raise BenchError(f"daqp hierarchy: regularization must be > 0, got {regularization}")
        if not primal_tol > 0:
            raise BenchError(f"daqp hierarchy: primal_tol must be > 0, got {primal_tol}")
        if not 0 <= rank_tol < 1:
            raise BenchError(f"daqp hierarchy: rank_tol must be in [0, 1), got {rank_tol}")
        self.n = n
        self.regularization = float(regularization)
        self.primal_tol = float(primal_tol)
        self.rank_tol = float(rank_tol)
        self.settings = {"primal_tol": self.primal_tol, **settings}
        self._eye = np.eye(n)
        self._zero = np.zeros(n)
        self._no_G = np.zeros((0, n)), np.zeros(0)
        self._workspaces: dict[tuple[int, tuple[int, ...]], _Workspace] = {}
        self._pattern: tuple[np.ndarray, ...] | None = None  # see _rows_to_bounds
        self.last_exitflag = 0
        """DAQP's exitflag of the last `solve` (1: optimal, 2: optimal, some slack nonzero;
        negative: setup/update failed, e.g. lb > ub; 3: a level failed, see `QPError`)."""
        self.last_iterations = 0
        """DAQP's active-set iterations (all levels) of the last `solve` (with a recovery:
        summed over its DAQP calls)."""
        self.last_recovered_level = 0
        """0, or the first level of the last `solve` that DAQP failed on and `Cascade`'s level
        QPs solved instead (see "Failures" in the module docstring)."""
        self.recoveries = 0
        """How many `solve` calls so far needed that recovery."""
        self._cascade: Cascade | None = None  # built on the first recovery

    def solve(
        self,
        levels: Sequence[tuple[np.ndarray, np.ndarray]],
        G: np.ndarray | None = None,
        h: np.ndarray | None = None,
        lb: np.ndarray | None = None,
        ub: np.ndarray | None = None,
    ) -> np.ndarray:
        """The velocity x (shape (n,)) of the strict hierarchy ``levels``, highest first.

        ``G`` (m, n) and ``h`` (m,) give G x ≤ h (h may hold +inf); ``lb``, ``ub`` (n,) give
        lb ≤ x ≤ ub with ±inf for unbounded entries. When DAQP fails on a lower level, that
        level and the ones below are re-solved by `Cascade`'s level QPs from DAQP's solution of
        the higher ones (counted in ``recoveries``; see the module docstring). Raises
        `QPError`, naming the level, when level 1 fails (infeasible hard constraints) or the
        re-solve does.
        """
        x, flag = self._run(levels, G, h, lb, ub)
        self.last_exitflag = flag
        self.last_recovered_level = 0
        if flag not in OK_FLAGS:
            x = self._recover(levels, G, h, lb, ub, flag)
        return x

    # -- the DAQP call ----------------------------------------------------------------------

    def _run(
        self,
        levels: Sequence[tuple[np.ndarray, np.ndarray]],
        G: np.ndarray | None,
        h: np.ndarray | None,
        lb: np.ndarray | None,
        ub: np.ndarray | None,
    ) -> tuple[np.ndarray | None, int]:
        """Fill the workspace, update the model, solve: (x, exitflag), x None on failure.

        Shapes are checked here; values (finite A and b, no NaN, h > -inf) by one finiteness
        test of the filled buffers, with the detailed checks only when it fails.
        """
        n = self.n
        nonempty = []
        for k, (A, b) in enumerate(levels, start=1):
            A = np.asarray(A, dtype=float)
            b = np.asarray(b, dtype=float)
            if A.ndim != 2 or A.shape[1] != n or b.shape != (A.shape[0],):
                self._check_level(k, A, b)
            if A.shape[0]:
                nonempty.append((A, b))
        G, h = self._check_G(G, h)
        lb, ub = self._check_box(lb, ub)
        if G.shape[0]:
            G, h, lb, ub = self._rows_to_bounds(G, h, lb, ub)
        key = (G.shape[0], tuple(A.shape[0] for A, _ in nonempty))
        ws = self._workspaces.get(key)
        if ws is None:
            ws = self._workspaces[key] = _Workspace(n, *key)
        A_buf, bu, bl, sense = ws.A, ws.bu, ws.bl, ws.sense
        m_G = ws.m_G
        if ub is None:
            bu[:n] = DAQP_INF
        else:
            np.maximum(np.minimum(ub, DAQP_INF, out=bu[:n]), -DAQP_INF, out=bu[:n])
        if lb is None:
            bl[:n] = -DAQP_INF
        else:
            np.maximum(np.minimum(lb, DAQP_INF, out=bl[:n]), -DAQP_INF, out=bl[:n])
        if m_G:
            A_buf[:m_G] = G
            np.minimum(h, DAQP_INF, out=bu[n : n + m_G])
            bl[n : n + m_G] = -DAQP_INF
        for rows, (A, b) in zip(ws.level_slices, nonempty):
            A_buf[rows] = A
            bu[n + rows.start : n + rows.stop] = b
            bl[n + rows.start : n + rows.stop] = b
        norms = np.einsum("ij,ij->i", A_buf, A_buf)
        # One test for NaN/inf anywhere (bounds are clipped to ±1e30, so finite when valid); a
        # nonfinite sum from overflow alone passes the detailed checks below and goes on.
        if not math.isfinite(float(norms.sum()) + float(bu.sum()) + float(bl.sum())):
            for k, (A, b) in enumerate(levels, start=1):
                self._check_level(k, A, b)
            self._check_G(G, h, values=True)
            self._check_box(lb, ub, values=True)
        if ws.sense_dirty:
            np.copyto(sense, ws.sense_template)
            ws.sense_dirty = False
        if m_G:
            zero = norms[:m_G] == 0.0
            if zero.any():  # 0 ≤ h_i: vacuous (DAQP would normalize by 0); h_i < 0: infeasible
                if np.any(h[zero] < -self.primal_tol):
                    return None, -1
                bu[n : n + m_G][zero] = DAQP_INF
        task = norms[m_G:]
        tol2 = self.rank_tol**2
        if task.size and task.min() <= tol2 * task.max():  # else no row is below its level's
            level_max = np.maximum.reduceat(task, ws.level_starts)
            zero = task <= tol2 * level_max[ws.row_level]
            if zero.any():  # constant residual rows: free, with no bound
                idx = n + m_G + np.flatnonzero(zero)
                bu[idx], bl[idx], sense[idx] = DAQP_INF, -DAQP_INF, 0
                ws.sense_dirty = True
        model = ws.model
        if model is None:
            model = daqp.Model()
            flag, _ = model.setup(self._eye, self._zero, A_buf, bu, bl, sense, ws.break_points)
            if flag < 0:
                return None, int(flag)
            model.settings = self.settings
            rho = np.full(bu.size, self.regularization)
            model.soft_weights(rho_l=rho, rho_u=rho)
            ws.model = model
        else:
            flag = model.update(A=A_buf, bupper=bu, blower=bl, sense=sense)
            if flag < 0:
                return None, int(flag)
        x, _, flag, info = model.solve()
        self.last_iterations = int(info["iterations"])
        return (x if flag in OK_FLAGS else None), int(flag)

    def _rows_to_bounds(
        self, G: np.ndarray, h: np.ndarray, lb: np.ndarray | None, ub: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
        """Rows of G with one nonzero, c x_j ≤ h_i, as bounds on x_j (mink's joint limits are
        such rows): DAQP treats simple bounds far more cheaply than general rows. Exact.

        The sign pattern of G is cached: the controller's limits keep theirs between calls.
        """
        pattern = np.sign(G)
        cached = self._pattern
        if cached is None or cached[0].shape != G.shape or not (cached[0] == pattern).all():
            nz = pattern != 0.0
            single = np.add.reduce(nz, axis=1) == 1
            cols = nz.argmax(axis=1)
            up = np.flatnonzero(single & (pattern[np.arange(G.shape[0]), cols] > 0))
            down = np.flatnonzero(single & (pattern[np.arange(G.shape[0]), cols] < 0))
            keep = np.flatnonzero(~single)
            cached = self._pattern = (pattern, up, cols[up], down, cols[down], keep)
        _, up, up_cols, down, down_cols, keep = cached
        if up.size:  # c > 0: x_j ≤ h/c (h = +inf: no bound)
            ub = np.full(self.n, np.inf) if ub is None else ub.copy()
            np.minimum.at(ub, up_cols, h[up] / G[up, up_cols])
        if down.size:  # c < 0: x_j ≥ h/c
            lb = np.full(self.n, -np.inf) if lb is None else lb.copy()
            np.maximum.at(lb, down_cols, h[down] / G[down, down_cols])
        if keep.size == G.shape[0]:
            return G, h, lb, ub
        return G[keep], h[keep], lb, ub

    def _recover(
        self,
        levels: Sequence[tuple[np.ndarray, np.ndarray]],
        G: np.ndarray | None,
        h: np.ndarray | None,
        lb: np.ndarray | None,
        ub: np.ndarray | None,
        flag: int,
    ) -> np.ndarray:
        """DAQP failed: keep its solution of the longest prefix levels[:j] it does solve and
        finish levels j+1.. with `Cascade`'s level QPs from there (see "Failures" in the module
        docstring). `QPError` when no prefix with a task row is solved (level 1 fails: the
        hard constraints are infeasible) or when the cascade fails too.
        """
        iterations = self.last_iterations
        sizes = [np.shape(A)[0] for A, _ in levels]
        first = next((k for k, m in enumerate(sizes, start=1) if m), 1)  # first nonempty level
        x = None
        # Longest prefix first: usually the last level is the one that fails, one DAQP call.
        for j in range(len(levels) - 1, first - 1, -1):
            if not sizes[j - 1]:  # the same DAQP problem as levels[:j - 1]
                continue
            x, prefix_flag = self._run(levels[:j], G, h, lb, ub)
            iterations += self.last_iterations
            if prefix_flag in OK_FLAGS:
                break
            x = None
        self.last_iterations = iterations
        if x is None:
            raise QPError(
                f"QP solver {self.solver_name!r} found no solution at level {first} "
                f"(infeasible constraints or solver failure, DAQP exitflag {flag})"
            )
        cascade = self._cascade
        if cascade is None:
            from bench.controller.qp import QpsolversSolver  # lazily, as in DaqpNative

            cascade = self._cascade = Cascade(self.n, QpsolversSolver("daqp"),
                                              regularization=self.regularization,
                                              rank_tol=self.rank_tol)
        rows = cascade._constraint_rows(G, h, lb, ub)
        held = np.vstack([np.asarray(A, dtype=float) for A, _ in levels[:j]])
        _, s, Vt = np.linalg.svd(held, full_matrices=True)  # the directions levels[:j] leave
        rank = int(np.count_nonzero(s > self.rank_tol * s[0])) if s.size and s[0] > 0 else 0
        N = Vt[rank:].T
        self.last_recovered_level = next(
            (k for k in range(j + 1, len(levels) + 1) if sizes[k - 1]), j + 1)
        self.recoveries += 1
        for k in range(j + 1, len(levels) + 1):
            A, b = cascade._check_level(k, *levels[k - 1])
            if A.shape[0] == 0 or N.shape[1] == 0:
                continue
            try:
                x, N, _ = cascade._level(k, A, b, x, N, rows)
            except QPError as error:
                raise QPError(
                    f"QP solver {self.solver_name!r} found no solution at level {k} (DAQP "
                    f"exitflag {flag}, then the cascade's re-solve from level "
                    f"{self.last_recovered_level} failed)"
                ) from error
        return x

    # -- input checks (messages as in Cascade) ----------------------------------------------

    def _check_level(self, k: int, A: np.ndarray, b: np.ndarray) -> None:
        check_level("daqp hierarchy", k, A, b, self.n)

    def _check_G(
        self, G: np.ndarray | None, h: np.ndarray | None, values: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        n = self.n
        if G is None and h is None:
            return self._no_G
        if G is None or h is None:
            raise BenchError("daqp hierarchy: G and h must be given together")
        G = np.asarray(G, dtype=float)
        h = np.asarray(h, dtype=float)
        if G.ndim != 2 or G.shape[1] != n or h.shape != (G.shape[0],):
            raise BenchError(
                f"daqp hierarchy: expected G of shape (m, {n}) and h of shape (m,), "
                f"got {G.shape} and {h.shape}"
            )
        if values and (not np.isfinite(G).all() or np.isnan(h).any() or np.isneginf(h).any()):
            raise BenchError("daqp hierarchy: G must be finite and h finite or +inf")
        return G, h

    def _check_box(
        self, lb: np.ndarray | None, ub: np.ndarray | None, values: bool = False
    ) -> tuple[np.ndarray | None, np.ndarray | None]:
        n = self.n
        out = []
        for name, v in (("lb", lb), ("ub", ub)):
            if v is not None:
                v = np.asarray(v, dtype=float)
                if v.shape != (n,) or (values and np.isnan(v).any()):
                    raise BenchError(
                        f"daqp hierarchy: {name} must have shape ({n},) without NaN, "
                        f"got {v.shape}"
                    )
            out.append(v)
        return out[0], out[1]


class DaqpNative:
    """The `solver=daqp_hierarchy` choice: DAQP solving the whole strict hierarchy natively
    (`DaqpHierarchy`) instead of `Cascade` running one QP per level; single QPs (the weighted
    backend) go to DAQP through qpsolvers."""

    name = "daqp-hierarchical"

    def __init__(self, primal_tol: float = 1e-6, rank_tol: float = 1e-9, **settings: float) -> None:
        from bench.controller.qp import QpsolversSolver

        self.primal_tol = primal_tol
        self.rank_tol = rank_tol
        self.settings = settings
        self._single = QpsolversSolver("daqp")

    def hierarchy(self, n: int, regularization: float) -> DaqpHierarchy:
        return DaqpHierarchy(n, regularization=regularization, primal_tol=self.primal_tol,
                             rank_tol=self.rank_tol, **self.settings)

    def solve(self, P, q, G, h, A, b, lb, ub, initvals=None):  # noqa: ANN001, D102 - QP seam
        return self._single.solve(P, q, G, h, A, b, lb, ub, initvals)

    def __repr__(self) -> str:
        return f"DaqpNative(primal_tol={self.primal_tol})"
