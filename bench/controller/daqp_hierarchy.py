"""DAQP's native hierarchical solver as a `bench.controller.hierarchy.Hierarchy`: the whole
strict hierarchy in ONE call to `daqp.Model` (``break_points``), DAQP's C core walking down the
levels itself with its recursive LDLᵀ updates.

The problem posed (H = I, f = 0): the n simple bounds and the general rows hard, then each
level's rows soft (``A_k x = b_k``, sense 5), all soft rows weighted ρ = ε through
`Model.soft_weights` (in the problem's own units; `daqp.solve`'s ``rho_soft`` is in row-
normalized units and would change the answer). A level without conflict then solves
min ‖A_k x − b_k‖² + ε‖x‖², the cascade's level exactly; a conflicting level is refined to
ε → 0 (solved lexicographically exactly), so this is another algorithm than the damped cascade,
not another QP backend (docs/controller.md has the measurements). The model is set up once per
problem structure and updated in place.

When DAQP fails on a lower level (a degenerate vertex: exitflag 3; cases met on iCub are in
docs/controller.md), the longest prefix it does solve is kept and the remaining levels are
solved by the damped cascade from there (`recoveries` counts those calls); a failure at level 1
(infeasible hard constraints) is a `QPError`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import daqp
import numpy as np

from bench.controller.cascade import Cascade, Start
from bench.controller.hierarchy import Levels, QPError, Rows, box_bounds, solve_arrays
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
        self.level_slices = [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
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

    @property
    def fallbacks(self) -> int:
        """A native hierarchy has no fallback QP solver (its recoveries are counted apart)."""
        return 0

    def solve(self, levels: Levels, rows: Rows) -> np.ndarray:
        """The velocity x (shape (n,)) of the strict hierarchy `levels` under `rows` (see
        `bench.controller.hierarchy`). When DAQP fails on a lower level, that level and the ones
        below are re-solved by the damped cascade from DAQP's solution of the higher ones
        (counted in ``recoveries``). Raises `QPError`, naming the level, when level 1 fails
        (infeasible hard constraints) or the re-solve does."""
        lb, ub = box_bounds(rows, self.n)
        G, h = (rows.C, rows.e) if rows.C.shape[0] else (None, None)
        blocks = [levels.level(k) for k in range(levels.n_levels)]
        x, flag = self._run(blocks, G, h, lb, ub)
        self.last_exitflag = flag
        self.last_recovered_level = 0
        if flag not in OK_FLAGS:
            x = self._recover(levels, rows, blocks, G, h, lb, ub, flag)
        assert x is not None  # _run returns an x with every flag in OK_FLAGS
        return x

    def solve_arrays(self, levels: Sequence[tuple[np.ndarray, np.ndarray]], G: np.ndarray | None = None,
                     h: np.ndarray | None = None, lb: np.ndarray | None = None,
                     ub: np.ndarray | None = None) -> np.ndarray:
        """`solve` for plain arrays (checked by `bench.controller.hierarchy.solve_arrays`)."""
        return solve_arrays(self, list(levels), self.n, G, h, lb, ub, owner="daqp hierarchy",
                            feasibility_tol=self.primal_tol)

    # -- the DAQP call ----------------------------------------------------------------------

    def _run(self, levels: Sequence[tuple[np.ndarray, np.ndarray]], G: np.ndarray | None, h: np.ndarray | None,
             lb: np.ndarray, ub: np.ndarray) -> tuple[np.ndarray | None, int]:
        """Fill the workspace, update the model, solve: (x, exitflag), x None on failure.
        Shapes come checked (`bench.controller.hierarchy`); values by one finiteness test."""
        n = self.n
        nonempty = [(A, b) for A, b in levels if A.shape[0]]
        G, h = (G, h) if G is not None else self._no_G
        assert h is not None  # G and h come together (constraint_rows, Rows)
        if G.shape[0]:
            G, h, lb, ub = self._rows_to_bounds(G, h, lb, ub)
        key = (G.shape[0], tuple(A.shape[0] for A, _ in nonempty))
        ws = self._workspaces.get(key)
        if ws is None:
            ws = self._workspaces[key] = _Workspace(n, *key)
        A_buf, bu, bl, sense = ws.A, ws.bu, ws.bl, ws.sense
        m_G = ws.m_G
        np.maximum(np.minimum(ub, DAQP_INF, out=bu[:n]), -DAQP_INF, out=bu[:n])
        np.maximum(np.minimum(lb, DAQP_INF, out=bl[:n]), -DAQP_INF, out=bl[:n])
        if m_G:
            A_buf[:m_G] = G
            np.minimum(h, DAQP_INF, out=bu[n : n + m_G])
            bl[n : n + m_G] = -DAQP_INF
        for rows, (A, b) in zip(ws.level_slices, nonempty, strict=True):
            A_buf[rows] = A
            bu[n + rows.start : n + rows.stop] = b
            bl[n + rows.start : n + rows.stop] = b
        norms = np.einsum("ij,ij->i", A_buf, A_buf)
        # One test for NaN/inf anywhere (bounds are clipped to ±1e30, so finite when valid).
        if not math.isfinite(float(norms.sum()) + float(bu.sum()) + float(bl.sum())):
            bad = next((k for k, (A, b) in enumerate(levels, start=1)
                        if not (np.isfinite(A).all() and np.isfinite(b).all())), None)
            if bad is not None:
                raise BenchError(f"daqp hierarchy level {bad}: A and b must be finite")
            if not (np.isfinite(norms).all() and not np.isnan(bu).any() and not np.isnan(bl).any()):
                raise BenchError("daqp hierarchy: the constraints must be finite (h may be +inf)")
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
        self, G: np.ndarray, h: np.ndarray, lb: np.ndarray, ub: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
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
            ub = ub.copy()
            np.minimum.at(ub, up_cols, h[up] / G[up, up_cols])
        if down.size:  # c < 0: x_j ≥ h/c
            lb = lb.copy()
            np.maximum.at(lb, down_cols, h[down] / G[down, down_cols])
        if keep.size == G.shape[0]:
            return G, h, lb, ub
        return G[keep], h[keep], lb, ub

    def _recover(self, levels: Levels, rows: Rows, blocks: list, G: np.ndarray | None, h: np.ndarray | None,
                 lb: np.ndarray, ub: np.ndarray, flag: int) -> np.ndarray:
        """DAQP failed: keep its solution of the longest prefix of levels it does solve and
        finish the levels below with the damped cascade from there. `QPError` when no prefix
        with a task row is solved (level 1 fails: the hard constraints are infeasible) or when
        the cascade fails too."""
        iterations = self.last_iterations
        sizes = [A.shape[0] for A, _ in blocks]
        first = next((k for k, m in enumerate(sizes, start=1) if m), 1)  # first nonempty level
        x = None
        # Longest prefix first: usually the last level is the one that fails, one DAQP call.
        for j in range(len(blocks) - 1, first - 1, -1):
            if not sizes[j - 1]:  # the same DAQP problem as blocks[:j - 1]
                continue
            x, prefix_flag = self._run(blocks[:j], G, h, lb, ub)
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
            from bench.controller.qp import QpsolversSolver  # lazily: most calls never recover

            cascade = self._cascade = Cascade(self.n, QpsolversSolver("daqp"), regularization=self.regularization,
                                              rank_tol=self.rank_tol)
        held = levels.A[:levels.edges[j]]
        _, s, Vt = np.linalg.svd(held, full_matrices=True)  # the directions blocks[:j] leave
        rank = int(np.count_nonzero(s > self.rank_tol * s[0])) if s.size and s[0] > 0 else 0
        self.last_recovered_level = next((k for k in range(j + 1, len(blocks) + 1) if sizes[k - 1]), j + 1)
        self.recoveries += 1
        try:
            return cascade.solve(levels, rows, start=Start(j, x, np.ascontiguousarray(Vt[rank:].T)))
        except QPError as error:
            raise QPError(
                f"QP solver {self.solver_name!r} found no solution at a level from {self.last_recovered_level} (DAQP "
                f"exitflag {flag}, then the cascade's re-solve failed)"
            ) from error
