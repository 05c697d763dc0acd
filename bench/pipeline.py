"""Compose the pipeline from a config: demos -> retarget -> ProMPs -> controller -> roll-out ->
cost -> the optimizer-facing problem. Every stage is built from its config group; nothing here
names a plugin.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, cast

import mujoco
import numpy as np
from omegaconf import DictConfig, OmegaConf

from bench.config import instantiate_plugin
from bench.constraints import LiftConstraints
from bench.demos.mvnx import Recording, read_mvnx
from bench.errors import BenchError
from bench.problem import LiftProblem
from bench.promp import ProMP, fit_promp
from bench.retarget import FLOOR, chain_length, ratios, retarget
from bench.robot.model import Robot
from bench.rollout import EarlyStop, GraspRegion, Rollout

DEMO_DIR = Path(__file__).parent / "data" / "demos"


def resolve_demo(path: str, demos_dir: str | Path | None = None) -> Path:
    """A demonstration file: as given (absolute or relative to the working directory), else
    the file of that name in `demos_dir` (the config's ``demos_dir``: e.g. the embedded set
    generated for another grasp target), else one of the embedded files in bench/data/demos."""
    p = Path(path).expanduser()
    if p.is_file() or p.is_absolute():
        return p
    for folder in ([Path(demos_dir).expanduser()] if demos_dir else []) + [DEMO_DIR]:
        if (folder / p).is_file():
            return folder / p
    return p


def load_demos(paths: Sequence[str], demos_dir: str | Path | None = None, n_basis: int | None = None,
               dt: float | None = None) -> list[Recording]:
    """The recordings of `paths` (see `resolve_demo`), each checked by `check_length` when
    `n_basis` and `dt` are given."""
    if not paths:
        raise BenchError("init.paths: expected at least one demonstration file")
    if demos_dir and not Path(demos_dir).expanduser().is_dir():
        raise BenchError(f"demos_dir: expected a folder of demonstration files, got {demos_dir}")
    recordings = [read_mvnx(resolve_demo(str(p), demos_dir)) for p in paths]
    if n_basis is not None and dt is not None:
        for recording in recordings:
            check_length(recording, n_basis, dt)
    return recordings


def check_length(recording: Recording, n_basis: int, dt: float) -> None:
    """Refuse a demonstration too short for the pipeline, with its length and the minimum.

    - frames: at least `n_basis`, at increasing times. Each reference's ProMP weights are a
      least-squares fit of the n_basis weights to the demonstration's frames (`bench.promp.
      fit_weights`): with fewer frames (or frames at the same phase) Phi^T Phi is singular and
      the weights are set by the 1e-12 ridge alone, not by the recording;
    - duration: at least `n_basis` control periods. The movement phase of the roll-out lasts
      the demonstration's duration (`bench.problem.LiftProblem`: z = k dt / duration), so a
      shorter one is followed in fewer control steps than the reference has weights.

    Raises:
        BenchError: ``<file>: expected at least ... frames over at least ... s (...), got ...``.
    """
    times = recording.time_s
    n, duration = recording.n_frames, float(times[-1]) if recording.n_frames else 0.0
    increasing = bool(np.all(np.diff(times) > 0))
    min_s = n_basis * dt
    if n >= n_basis and increasing and duration >= min_s - 1e-9:
        return
    got = f"{n} frames over {duration:.3g} s" + ("" if increasing else " (times not increasing)")
    raise BenchError(f"{recording.path}: expected at least {n_basis} frames at increasing times over at least "
                     f"{min_s:.3g} s (promp.n_basis = {n_basis}: the ProMP fits {n_basis} weights per reference "
                     f"to the frames and the movement lasts the recording, at least {n_basis} control periods of "
                     f"controller.dt = {dt:g} s), got {got}")


def human_limbs(recording: Recording, limbs: Mapping[str, Sequence[str]]) -> dict[str, float]:
    """Limb lengths (m) of the demonstrator, measured on the first frame."""
    out = {}
    for name, points in limbs.items():
        out[name] = chain_length([p if p == FLOOR else recording.segment(p)[0] for p in points])
    return out


def robot_point(model: mujoco.MjModel, data: mujoco.MjData, robot: Robot, spec: str) -> np.ndarray | str:
    """A point of the robot at its initial posture: ``joint:NAME`` (the joint's anchor),
    ``body:ROLE``/``site:ROLE`` (a frame role), ``com`` or ``floor``."""
    if spec == FLOOR:
        return spec
    if spec == "com":
        return data.subtree_com[1].copy()
    kind, _, name = spec.partition(":")
    try:
        if kind == "joint":
            return data.joint(name).xanchor.copy()
        if kind in ("body", "site"):
            return data.site(robot.sites[name]).xpos.copy()
    except (KeyError, IndexError):
        pass
    raise BenchError(f"robot point '{spec}': expected joint:NAME, site:ROLE, body:ROLE, com or floor")


def initial_data(robot: Robot) -> mujoco.MjData:
    """The robot's kinematics at its initial posture."""
    data = mujoco.MjData(robot.model)
    data.qpos[:] = robot.qpos0
    mujoco.mj_forward(robot.model, data)
    return data


def robot_limbs(robot: Robot, data: mujoco.MjData, limbs: Mapping[str, Sequence[str]]) -> dict[str, float]:
    """Limb lengths (m) of the robot at its initial posture (`data`)."""
    return {name: chain_length([robot_point(robot.model, data, robot, p) for p in pts]) for name, pts in limbs.items()}


def fit_references(
    recordings: Sequence[Recording], robot: Robot, limbs: Mapping[str, Sequence[str]],
    robot_limb_points: Mapping[str, Sequence[str]], trajectories: Mapping[str, Mapping[str, Any]],
    n_basis: int, width: float, ridge: float,
) -> tuple[dict[str, ProMP], dict[str, float]]:
    """Retarget each demonstration's trajectories (Eq. 10) and fit one ProMP per trajectory
    (Eqs. 5-9), each demonstration on its own phase z = t / t_end. Returns the ProMPs and the
    ratios k used."""
    data = initial_data(robot)
    k_robot = robot_limbs(robot, data, robot_limb_points)
    k_demo = [ratios(k_robot, human_limbs(rec, limbs)) for rec in recordings]
    axes = {"x": 0, "y": 1, "z": 2}
    promps, used = {}, {}
    for name, spec in trajectories.items():
        axis = axes[spec["axis"]]
        y_r0 = float(robot_point(robot.model, data, robot, spec["robot"])[axis])
        demos = []
        for rec, k_rec in zip(recordings, k_demo, strict=True):
            k = k_rec[spec["limb"]]
            source = rec.com if spec["human"] == "com" else rec.segment(spec["human"])
            z = rec.time_s / rec.time_s[-1]
            demos.append((z, retarget(source[:, axis], k, y_r0)))
            used[f"{name}:{Path(rec.path).name}"] = k
        promps[name] = fit_promp(demos, n_basis=n_basis, width=width, ridge=ridge)
    return promps, used


def check_initial_posture(robot: Robot, controller: Any) -> None:
    """The start must lie inside the controller's joint limits (the ranges less its margins):
    a start outside them is pushed back by the limits in the first steps, a motion nobody asked for."""
    model = getattr(controller, "model", None)
    margin = getattr(controller, "position_margin", None)
    if model is None or margin is None:
        return
    for joint, adr in zip(robot.joints, robot.qpos_adr, strict=True):
        lo, hi = model.jnt_range[model.joint(joint).id]
        q = robot.qpos0[adr]
        if not lo + margin - 1e-12 <= q <= hi - margin + 1e-12:
            raise BenchError(f"robot.initial_posture.{joint}: {q:.4f} rad is outside the controller's joint limits "
                             f"[{lo + margin:.4f}, {hi - margin:.4f}] rad "
                             f"(the range less position_margin and the servo's sag)")


def early_stop(task: DictConfig) -> EarlyStop | None:
    """`task.early_stop` (null: off), checked to stop only where the standing constraints are
    already violated for good."""
    spec = task.get("early_stop")
    if spec is None:
        return None
    stop = EarlyStop(**cast(dict[str, Any], OmegaConf.to_container(spec)))
    if not stop.tilt > float(task.max_tilt):
        raise BenchError(f"task.early_stop.tilt: expected more than task.max_tilt = {task.max_tilt} rad, "
                         f"got {stop.tilt}")
    if not stop.root_height < float(task.min_root_height):
        raise BenchError(f"task.early_stop.root_height: expected less than task.min_root_height = "
                         f"{task.min_root_height} m, got {stop.root_height}")
    return stop


def build(cfg: DictConfig) -> tuple[LiftProblem, dict[str, Any]]:
    """The problem for a composed config, and facts worth reporting (ratios, robot changes)."""
    if cfg.get("alias"):  # a config choice kept under an old name says what it now means
        print(f"note: {cfg.alias}", file=sys.stderr)
    robot: Robot = instantiate_plugin(cfg.robot, "robot", _convert_="all")
    solver = instantiate_plugin(cfg.solver, "solver", _convert_="all")
    controller = instantiate_plugin(cfg.controller, "controller", solver=solver, _recursive_=False)
    controller.bind(robot.model, robot.sites, robot.joints, robot.static_sag)
    check_initial_posture(robot, controller)
    task = cfg.task
    region = GraspRegion(**cast(dict[str, Any], OmegaConf.to_container(task.grasp_region)))
    rollout = Rollout(robot, controller, region, early_stop(task))
    recordings = load_demos(list(cfg.init.paths), cfg.get("demos_dir"), int(cfg.promp.n_basis), float(controller.dt))
    rt = cfg.retarget
    promps, k_used = fit_references(
        recordings, robot, cast(dict[str, list[str]], OmegaConf.to_container(rt.human_limbs)), robot.limbs,
        cast(dict[str, dict[str, Any]], OmegaConf.to_container(rt.trajectories)), int(cfg.promp.n_basis),
        float(cfg.promp.width), float(cfg.promp.ridge),
    )
    cost = instantiate_plugin(cfg.cost, "cost", _convert_="all")
    constraints = LiftConstraints(region, float(task.min_root_height), float(task.max_tilt))
    duration = float(np.mean([r.time_s[-1] for r in recordings]))
    problem = LiftProblem(
        rollout, cost, constraints, promps, list(task.optimized),
        cast(dict[str, list[float]], OmegaConf.to_container(task.bounds)), duration, float(task.hold_s),
        float(task.failure_margin),
        x0_perturbation=(cast(dict[str, float], OmegaConf.to_container(task.x0_perturbation))
                         if task.get("x0_perturbation") else None),
    )
    diagnostics = (instantiate_plugin(cfg.diagnostics, "diagnostics", _convert_="all")
                   if cfg.get("diagnostics") else None)
    return problem, {"ratios": k_used, "robot_changes": robot.changes, "duration_s": duration,
                     "diagnostics": diagnostics}
