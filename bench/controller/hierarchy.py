"""The contract "solve this strict hierarchy": what a hierarchy solver takes, and its checks.

A strict hierarchy (Sec. III-B, Eqs. 1–4) is levels (A_k, b_k), highest priority first, over
the velocity x = q̇ ∈ R^n (iCub: the floating base's 6, then 32 joints), under shared hard
constraints: general rows C x ≤ e and box rows lo_i ≤ x[i] ≤ hi_i. Level k minimizes
‖A_k x − b_k‖² (plus a small damping) without degrading any level above it.

`Levels` holds the levels stacked (level k is rows edges[k]:edges[k + 1]) and `Rows` the
constraints, both as the controller builds them once and refills every control step; `levels`
and `constraint_rows` build and check them from plain arrays, once, for every solver. A
hierarchy solver (`Hierarchy`) takes them and returns x:

- `bench.controller.cascade.Cascade`: the damped cascade, one QP per level through a QP backend
  (`solver=`), skipped where the level's damped least-squares optimum already meets the limits;
- `bench.controller.daqp_hierarchy.DaqpHierarchy`: DAQP's native hierarchical solver, the
  whole stack in one call (a different algorithm: see docs/controller.md).

`controller.hierarchy=cascade|daqp` chooses one (`bench.controller.controller.HQPController`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple, Protocol

import numpy as np

from bench.errors import BenchError


class QPError(BenchError):
    """A level's QP had no solution (infeasible constraints or a solver failure)."""


class Rows(NamedTuple):
    """The hard constraints: general rows C x ≤ e (with their norms), then the box rows
    box_lo_i ≤ x[box_index_i] ≤ box_hi_i (±inf for an unbounded side). Box rows are kept as
    indices and ranged (one per variable, not a pair): gathering rows of a basis costs a
    fraction of the product with dense unit rows, with the same numbers, and ranged rows halve
    the rows of every level's QP."""

    C: np.ndarray  # (p, n)
    e: np.ndarray  # (p,)
    row_norms: np.ndarray  # (p,)
    box_index: np.ndarray  # (q,) int, distinct
    box_lo: np.ndarray  # (q,)
    box_hi: np.ndarray  # (q,)


class Levels(NamedTuple):
    """The levels stacked: level k is rows edges[k]:edges[k + 1] of A (M, n) and b (M,), both
    C-contiguous floats."""

    A: np.ndarray
    b: np.ndarray
    edges: np.ndarray  # (L + 1,) int

    @property
    def n_levels(self) -> int:
        """L, the number of levels (not `count`: that would shadow tuple.count)."""
        return self.edges.size - 1

    def level(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Level k's (A_k, b_k), 0-based (views)."""
        return self.A[self.edges[k]:self.edges[k + 1]], self.b[self.edges[k]:self.edges[k + 1]]

    def prefix(self, j: int) -> Levels:
        """The first j levels."""
        return Levels(self.A[:self.edges[j]], self.b[:self.edges[j]], self.edges[:j + 1])


class Hierarchy(Protocol):
    """A strict-hierarchy solver: the velocity x (n,) of `levels` under `rows`, or `QPError`
    (naming the level) when there is none. ``fallbacks`` counts levels its QP backend failed and
    a fallback solver solved (0 for a solver without one)."""

    @property
    def fallbacks(self) -> int: ...  # read-only here: an attribute or a property

    def solve(self, levels: Levels, rows: Rows) -> np.ndarray: ...


def check_level(owner: str, k: int, A: np.ndarray, b: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Level k's (A, b) as float arrays of shapes (m, n) and (m,), or a BenchError naming
    `owner` and the level. Finiteness is tested by the solvers themselves (cheaply, per call)."""
    A = np.ascontiguousarray(A, dtype=float)  # the compiled kernels take C-ordered arrays
    b = np.ascontiguousarray(b, dtype=float)
    if A.ndim != 2 or A.shape[1] != n or b.shape != (A.shape[0],):
        raise BenchError(f"{owner} level {k}: expected A of shape (m, {n}) and b of shape (m,), "
                         f"got {A.shape} and {b.shape}")
    return A, b


def stack_levels(levels: Sequence[tuple[np.ndarray, np.ndarray]], n: int, owner: str = "hierarchy") -> Levels:
    """`Levels` from a list of (A_k, b_k), checked (`check_level`)."""
    checked = [check_level(owner, k, A, b, n) for k, (A, b) in enumerate(levels, start=1)]
    edges = np.cumsum([0] + [b.size for _, b in checked]).astype(np.int64)
    A = np.concatenate([A for A, _ in checked]) if checked else np.zeros((0, n))
    b = np.concatenate([b for _, b in checked]) if checked else np.zeros(0)
    return Levels(np.ascontiguousarray(A), b, edges)


def constraint_rows(n: int, G: np.ndarray | None = None, h: np.ndarray | None = None, lb: np.ndarray | None = None,
                    ub: np.ndarray | None = None, feasibility_tol: float = 1e-9, owner: str = "hierarchy") -> Rows:
    """`Rows` from G x ≤ h (h may hold +inf: such rows bound nothing) and lb ≤ x ≤ ub (±inf
    for unbounded entries; their finite entries become box rows), checked. A zero row of G with
    h < −feasibility_tol is infeasible: `QPError`."""
    C, e, norms = np.zeros((0, n)), np.zeros(0), np.zeros(0)
    if G is not None or h is not None:
        if G is None or h is None:
            raise BenchError(f"{owner}: G and h must be given together")
        G = np.asarray(G, dtype=float)
        h = np.asarray(h, dtype=float)
        if G.ndim != 2 or G.shape[1] != n or h.shape != (G.shape[0],):
            raise BenchError(f"{owner}: expected G of shape (m, {n}) and h of shape (m,), got {G.shape} and {h.shape}")
        if not np.isfinite(G).all() or np.isnan(h).any() or np.isneginf(h).any():
            raise BenchError(f"{owner}: G must be finite and h finite or +inf")
        keep = ~np.isposinf(h)
        G, h = G[keep], h[keep]
        g_norms = np.sqrt(np.einsum("ij,ij->i", G, G))
        zero = g_norms == 0  # 0 ≤ h_i: vacuous; 0 ≤ h_i < 0: infeasible
        if np.any(h[zero] < -feasibility_tol):
            raise QPError(f"{owner}: no solution at level 1: a zero row of G has h < 0 (infeasible constraints)")
        C, e, norms = np.ascontiguousarray(G[~zero]), h[~zero], g_norms[~zero]
    if lb is None and ub is None:
        return Rows(C, e, norms, np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0))
    bound = {}
    for name, v, missing in (("ub", ub, np.inf), ("lb", lb, -np.inf)):
        v = np.full(n, missing) if v is None else np.asarray(v, dtype=float)
        if v.shape != (n,) or np.isnan(v).any():
            raise BenchError(f"{owner}: {name} must have shape ({n},) without NaN, got {v.shape}")
        bound[name] = v
    index = np.flatnonzero(np.isfinite(bound["ub"]) | np.isfinite(bound["lb"]))
    return Rows(C, e, norms, index, bound["lb"][index], bound["ub"][index])


def box_bounds(rows: Rows, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The box rows as dense bounds lb, ub (n,), ±inf where unbounded."""
    lb, ub = np.full(n, -np.inf), np.full(n, np.inf)
    lb[rows.box_index] = rows.box_lo
    ub[rows.box_index] = rows.box_hi
    return lb, ub


def solve_arrays(solver: Hierarchy, levels: Sequence[tuple[np.ndarray, np.ndarray]], n: int,
                 G: np.ndarray | None = None, h: np.ndarray | None = None, lb: np.ndarray | None = None,
                 ub: np.ndarray | None = None, owner: str = "hierarchy", feasibility_tol: float = 1e-9) -> np.ndarray:
    """`solver.solve` for plain arrays: levels [(A_1, b_1), ...] highest first, G x ≤ h and
    lb ≤ x ≤ ub, checked once here for every solver (errors name `owner`)."""
    rows = constraint_rows(n, G, h, lb, ub, feasibility_tol=feasibility_tol, owner=owner)
    return solver.solve(stack_levels(levels, n, owner), rows)
