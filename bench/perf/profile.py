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
from typing import Any

import mujoco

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
