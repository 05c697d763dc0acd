"""Time a roll-out's stages by wrapping, on the instances, the methods that do them.

A control step of the strict controller is `controller.prepare` (the targets, the tasks'
Jacobians and errors, the levels' rows, the limits' bounds), the hierarchy's `solve` (the QPs)
and `controller.integrate` (the kinematic copy's update);
a control period's physics is `rollout.physics_period`. `StageTimer.attach` replaces those
bound methods by timed ones on the objects given, `detach` restores them: the library has no
timing code of its own, and nothing is measured unless a timer is attached.
"""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Callable
from functools import partial
from typing import Any

import mujoco
import numpy as np
from numba import njit

from bench.controller.cascade_kernels import _level_basis, advance, daqp_level, level_setup, run_levels
from bench.controller.hierarchy import Levels, Rows

STAGES = {"tasks": ("controller", "prepare"), "qp": ("hierarchy", "solve"), "kinematics": ("controller", "integrate"),
          "physics": ("rollout", "physics_period")}


class StageTimer:
    """Seconds spent in each stage while attached (``seconds[stage]``)."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self._wrapped: list[tuple[Any, str]] = []

    def wrap(self, owner: Any, method: str, stage: str) -> None:
        """Time every call of ``owner.<method>`` into `stage`."""
        original: Callable = getattr(owner, method)
        seconds, clock = self.seconds, time.perf_counter

        def timed(*args: Any, **kwargs: Any) -> Any:
            t0 = clock()
            try:
                return original(*args, **kwargs)
            finally:
                seconds[stage] += clock() - t0

        setattr(owner, method, timed)
        self._wrapped.append((owner, method))

    def attach(self, rollout: Any, stages: tuple[str, ...] = tuple(STAGES)) -> StageTimer:
        """Time `stages` of `rollout` (a `bench.rollout.Rollout` with an `HQPController`)."""
        owners = {"rollout": rollout, "controller": rollout.controller,
                  "hierarchy": getattr(rollout.controller, "hierarchy", None)}
        for stage in stages:
            name, method = STAGES[stage]
            if owners[name] is not None and hasattr(owners[name], method):
                self.wrap(owners[name], method, stage)
        return self

    def detach(self) -> None:
        """Restore every wrapped method (the instance attributes go; the class's show again)."""
        for owner, method in reversed(self._wrapped):
            delattr(owner, method)
        self._wrapped.clear()


class StepTimer:
    """Seconds spent in MuJoCo's `mj_step` alone, while attached: the bare physics floor."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self._original: Callable | None = None

    def attach(self) -> StepTimer:
        original = self._original = mujoco.mj_step
        clock = time.perf_counter

        def timed(m: mujoco.MjModel, d: mujoco.MjData) -> None:
            t0 = clock()
            original(m, d)
            self.seconds += clock() - t0

        mujoco.mj_step = timed
        return self

    def detach(self) -> None:
        if self._original is not None:
            mujoco.mj_step = self._original
            self._original = None


class CascadeProfile:
    """Where a cascade's time goes, while attached to a `bench.controller.cascade.Cascade`: each
    `solve` (µs) keyed by how its levels went (``last_paths``, e.g. closed-form, qp, qp), and
    each call of its QP backend's ``solve_ranged`` (µs, with the QP's arguments kept so that
    `hot_qp_us` can time the same QPs again back to back, out of the roll-out's loop). With
    ``keep_inputs`` each solve's levels and rows are kept too (copies, made after its timing),
    for `hot_solve_us`."""

    def __init__(self, keep_inputs: bool = False) -> None:
        self.solves: list[tuple[tuple[str, ...], float]] = []
        self.qps: list[tuple[tuple[Any, ...], float]] = []
        self.inputs: list[tuple[Levels, Rows]] = []
        self.keep_inputs = keep_inputs
        self._wrapped: list[tuple[Any, str]] = []

    def attach(self, cascade: Any) -> CascadeProfile:
        clock = time.perf_counter
        solve, backend = cascade.solve, cascade.solver
        ranged = getattr(backend, "solve_ranged", None)

        def timed_solve(*args: Any, **kwargs: Any) -> Any:
            t0 = clock()
            x = solve(*args, **kwargs)
            self.solves.append((cascade.last_paths, (clock() - t0) * 1e6))
            if self.keep_inputs:
                (A, b, edges), rows = args[:2]
                self.inputs.append((Levels(A.copy(), b.copy(), edges.copy()), Rows(*(a.copy() for a in rows))))
            return x

        def timed_qp(*args: Any) -> Any:
            t0 = clock()
            u = ranged(*args)  # type: ignore[misc]
            self.qps.append((tuple(a.copy() for a in args), (clock() - t0) * 1e6))
            return u

        cascade.solve = timed_solve
        self._wrapped.append((cascade, "solve"))
        if ranged is not None:
            backend.solve_ranged = timed_qp
            self._wrapped.append((backend, "solve_ranged"))
        self._backend = backend
        self._cascade = cascade
        return self

    def detach(self) -> None:
        for owner, method in reversed(self._wrapped):
            delattr(owner, method)
        self._wrapped.clear()

    def hot_qp_us(self, repeats: int = 20, entry: bool = False) -> list[float]:
        """Each recorded QP solved `repeats` times back to back (detached): µs per solve, by the
        backend's ``solve_ranged``, or with ``entry`` through its C entry point
        (`bench.controller.cascade_kernels.daqp_level`, the call the cascade's compiled levels
        make; empty if the backend has none)."""
        c_entry = getattr(self._backend, "c_entry", None)
        buffers = c_entry() if entry and c_entry is not None else None
        if entry and buffers is None:
            return []
        out = []
        for P, q, C, lo, hi in (args for args, _ in self.qps):
            solve = (partial(daqp_level, q, C, lo, hi, buffers) if buffers is not None
                     else partial(self._backend.solve_ranged, P, q, C, lo, hi))
            solve()  # loaded, compiled
            t0 = time.perf_counter()
            for _ in range(repeats):
                solve()
            out.append((time.perf_counter() - t0) / repeats * 1e6)
        return out

    def hot_solve_us(self, repeats: int = 20) -> dict[str, list[float]]:
        """Each kept solve (``keep_inputs``) replayed `repeats` times back to back (detached), out
        of the roll-out's loop, µs per control step three ways:

        - ``solve``: the cascade's `solve` from Python, as the roll-out calls it;
        - ``compiled``: its first `run_levels` call alone, repeated inside one compiled loop (no
          Python at all: the levels, and their QPs when the backend has a C entry point);
        - ``factorizations``: each level's basis alone (`_level_basis`: the product with the
          higher levels' null space, the QR, Cholesky or SVD, the triangular solve), repeated
          in a compiled loop, summed over the levels.

        The bases do not depend on the levels' solutions, so the levels' null spaces are
        followed here with each level's unconstrained step (`level_setup`, `advance`), in the
        order `run_levels` takes them (a level without rows, or with no direction left, is
        skipped)."""
        cascade = self._cascade
        out: dict[str, list[float]] = {"solve": [], "compiled": [], "factorizations": []}
        clock = time.perf_counter
        for levels, rows in self.inputs:
            cascade.solve(levels, rows)  # loaded, compiled
            t0 = clock()
            for _ in range(repeats):
                cascade.solve(levels, rows)
            out["solve"].append((clock() - t0) / repeats * 1e6)
            args = cascade.kernel_arguments(levels, rows)
            _repeat_levels(1, *args)
            t0 = clock()
            _repeat_levels(repeats, *args)
            out["compiled"].append((clock() - t0) / repeats * 1e6)
            out["factorizations"].append(self._factorizations_us(cascade, levels, rows, repeats))
        return out

    @staticmethod
    def _factorizations_us(cascade: Any, levels: Levels, rows: Rows, repeats: int) -> float:
        A, b, edges = levels
        eps, rank_tol, tol = cascade.regularization, cascade.rank_tol, cascade.feasibility_tol
        x, N, first, us = np.zeros(A.shape[1]), np.zeros((A.shape[1], 0)), True, 0.0
        n_levels = edges.size - 1
        for k in range(n_levels):
            Ak, bk = A[edges[k]:edges[k + 1]], b[edges[k]:edges[k + 1]]
            if Ak.shape[0] == 0 or (not first and N.shape[1] == 0):
                continue
            last = k == n_levels - 1
            _repeat_basis(1, Ak, N, first, last, eps, rank_tol)
            t0 = time.perf_counter()
            _repeat_basis(repeats, Ak, N, first, last, eps, rank_tol)
            us += (time.perf_counter() - t0) / repeats * 1e6
            B, d, q, _, _, _, rank, _, _ = level_setup(Ak, bk, x, N, first, last, *rows, eps, rank_tol, tol)
            x, N = advance(x, B, d, -q, B.shape[1] if last else rank)
            first = False
        return us


@njit(cache=True)
def _repeat_levels(n, *args):
    """`run_levels(*args)` n times in one compiled loop (the timing's call costs once); a sum
    of the results is returned so that no call can be optimized away."""
    total = 0.0
    for _ in range(n):
        total += run_levels(*args).x[0]
    return total


@njit(cache=True)
def _repeat_basis(n, A, N, first, last, eps, rank_tol):
    """`_level_basis` n times in one compiled loop (a sum of the results returned, as above)."""
    total = 0.0
    for _ in range(n):
        total += _level_basis(A, N, first, last, eps, rank_tol)[0][0, 0]
    return total
