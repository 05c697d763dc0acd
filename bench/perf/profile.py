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

from bench.controller.cascade_kernels import daqp_level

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
    `hot_qp_us` can time the same QPs again back to back, out of the roll-out's loop)."""

    def __init__(self) -> None:
        self.solves: list[tuple[tuple[str, ...], float]] = []
        self.qps: list[tuple[tuple[Any, ...], float]] = []
        self._wrapped: list[tuple[Any, str]] = []

    def attach(self, cascade: Any) -> CascadeProfile:
        clock = time.perf_counter
        solve, backend = cascade.solve, cascade.solver
        ranged = getattr(backend, "solve_ranged", None)

        def timed_solve(*args: Any, **kwargs: Any) -> Any:
            t0 = clock()
            x = solve(*args, **kwargs)
            self.solves.append((cascade.last_paths, (clock() - t0) * 1e6))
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
