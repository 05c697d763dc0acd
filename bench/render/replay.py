"""A run folder -> its points re-simulated, with the full state at every control instant.

A run folder holds ``result.json`` (``x_initial``, ``x_best``, ``F_initial``, ``F_best``, ...)
and its config: ``config.yaml`` (a grid run, `bench.table2`: the resolved config) or
``.hydra/config.yaml`` (``python -m bench``). `load_run` rebuilds the problem with
`bench.pipeline.build` from that config, exactly as the run did; `replay` simulates one point
and refuses when its F differs from the stored one by more than the grid's own tolerance
(`bench.table2.worker.F_MISMATCH_RTOL`): then the code or the packages changed since the run,
and a video would show another motion than the one measured.

The roll-out's MuJoCo state is read at each control instant through a thin wrapper around its
physics period (`_StateTap`), which copies ``qpos`` before every period's physics: the roll-out
itself (`bench.rollout.Rollout.run`) is the one that produced the run's F, untouched.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
from omegaconf import DictConfig, OmegaConf, open_dict

from bench.errors import BenchError

RESULT = "result.json"
CONFIGS = ("config.yaml", ".hydra/config.yaml")
WHICH = ("initial", "best")


@dataclass
class Run:
    """A run folder read back: its result, its config and the rebuilt problem."""

    path: Path
    result: dict
    config: DictConfig
    problem: Any  # bench.problem.LiftProblem

    @property
    def label(self) -> str:
        """``optimizer init seed`` for titles."""
        r = self.result
        return f"{r.get('optimizer', '?')} {r.get('init', '?')} s{r.get('seed', '?')}"


@dataclass
class Replay:
    """One point of a run, re-simulated.

    `qpos` (T+1, nq) is the MuJoCo state at each control instant k = 0..T (held after an early
    stop or a failure, as the record's measurements are); `record` the roll-out's
    `bench.rollout.Record`; `f` the F re-simulated, equal to the stored `f_stored`.
    """

    which: str  # "initial" or "best"
    x: np.ndarray
    qpos: np.ndarray
    record: Any
    f: float
    f_stored: float
    feasible: bool
    dt: float  # s, control period


def run_config(run_dir: Path) -> DictConfig:
    """The config a run ran with (``config.yaml`` or ``.hydra/config.yaml``)."""
    for name in CONFIGS:
        path = run_dir / name
        if path.is_file():
            return cast(DictConfig, OmegaConf.load(path))
    raise BenchError(f"run_dir={run_dir}: no {' or '.join(CONFIGS)} (is it a run folder of bench or bench.table2?)")


def load_run(run_dir: Path | str) -> Run:
    """Read a run folder and rebuild its problem.

    Raises:
        BenchError: no such folder, no result.json, no config, or a result without weights.
    """
    from bench.pipeline import build

    path = Path(run_dir).expanduser()
    if not path.is_dir():
        raise BenchError(f"run_dir={run_dir}: no such folder")
    if not (path / RESULT).is_file():
        raise BenchError(f"run_dir={run_dir}: no {RESULT} (the run did not finish, or this is not a run folder)")
    result = json.loads((path / RESULT).read_text())
    for key in ("x_initial", "x_best"):
        if not isinstance(result.get(key), list) or not result[key]:
            raise BenchError(f"{path / RESULT}: no weights '{key}' (a run of an older bench?): nothing to re-simulate")
    cfg = run_config(path)
    problem, _ = build(cfg)
    if len(result["x_initial"]) != problem.dim:
        raise BenchError(f"{path / RESULT}: x_initial has {len(result['x_initial'])} weights, "
                         f"the problem {problem.dim}")
    return Run(path, result, cfg, problem)


class _StateTap:
    """The physics state at each control instant k, copied as the roll-out starts period k's
    physics (the state that period starts from), while attached to a `bench.rollout.Rollout`
    (its `physics_period` wrapped on the instance; `detach` restores it)."""

    def __init__(self, rollout: Any) -> None:
        self.states: list[np.ndarray] = []
        self._rollout = rollout
        period, qpos = rollout.physics_period, rollout.data.qpos

        def tapped(period_sum: np.ndarray) -> None:
            self.states.append(qpos.copy())
            period(period_sum)

        rollout.physics_period = tapped

    def detach(self) -> None:
        del self._rollout.physics_period


def replay(run: Run, which: str) -> Replay:
    """Re-simulate the run's start (``initial``) or best point (``best``) and check its F.

    Raises:
        BenchError: `which` unknown, no stored F to compare with, or the F re-simulated differs
            from the stored one (both values in the message).
    """
    from bench.table2.worker import F_MISMATCH_RTOL

    if which not in WHICH:
        raise BenchError(f"which={which}: expected one of {', '.join(WHICH)}")
    key_x, key_f = ("x_initial", "F_initial") if which == "initial" else ("x_best", "F_best")
    stored = run.result.get(key_f)
    if stored is None:
        raise BenchError(f"{run.path / RESULT}: {key_f} is null (no finite F stored): "
                         "nothing to check a re-simulation against")
    x = np.asarray(run.result[key_x], dtype=float)
    rollout = run.problem.rollout
    tap = _StateTap(rollout)
    try:
        outcome = run.problem.simulate(x)
    finally:
        tap.detach()
    f = float(outcome.evaluation.f)
    if not math.isclose(f, float(stored), rel_tol=F_MISMATCH_RTOL):
        raise BenchError(f"{run.path / RESULT}: re-simulated {key_f} = {f:.10g}, stored {float(stored):.10g} "
                         f"(relative difference {abs(f - stored) / abs(stored):.2e} > {F_MISMATCH_RTOL:g}): "
                         f"the code or packages changed since the run (its code_version: "
                         f"{run.result.get('code_version', '?')}); refusing to film another motion")
    record = outcome.record
    n = len(record.time)
    done = record.n_simulated if record.n_simulated is not None else n - 1
    states = tap.states[:done + 1]
    if len(states) < done + 1:  # the state after the last simulated period
        states.append(rollout.data.qpos.copy())
    qpos = np.vstack(states + [states[-1]] * (n - len(states)))  # held after a stop, as the record is
    feasible = bool(np.all(outcome.evaluation.g <= 0))
    return Replay(which, x, qpos, record, f, float(stored), feasible, float(run.problem.rollout.controller.dt))


def torso_pitch_deg(run: Run, rp: Replay) -> np.ndarray | None:
    """The torso's measured pitch at each control instant (deg, + bends forward; the joint named
    by the run's ``diagnostics.torso_pitch``): how far the motion bends the back. None when the
    run's config names no such joint."""
    name = OmegaConf.select(run.config, "diagnostics.torso_pitch")
    joints = list(run.problem.robot.joints)
    if name is None or str(name) not in joints:
        return None
    return np.degrees(rp.record.joint_pos[:, joints.index(str(name))])


def torso_pitch_max_deg(run: Run, rp: Replay) -> float | None:
    """The deepest torso pitch of the roll-out (deg), see `torso_pitch_deg`."""
    pitch = torso_pitch_deg(run, rp)
    return None if pitch is None else float(pitch.max())


def render_robot(run: Run, meshes: Any) -> Any:
    """The run's robot compiled again with its visual meshes (`bench.robot.visual`): the same
    bodies and joints as the physics model (checked), for drawing only."""
    from hydra.utils import instantiate

    cfg = run.config.robot.copy()
    with open_dict(cfg):
        cfg.visual_meshes = meshes
    robot = instantiate(cfg, _convert_="all")
    physics = run.problem.robot.model
    if robot.model.nq != physics.nq or robot.model.nbody != physics.nbody:
        raise BenchError(f"meshes: the render model has nq = {robot.model.nq}, nbody = {robot.model.nbody}; "
                         f"the physics model {physics.nq}, {physics.nbody}")
    return robot
