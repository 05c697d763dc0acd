"""A run's files, the same for ``python -m bench`` and every run of the grid (`bench.table2.worker`).

`write_run` writes, in a run's folder:

- ``result.json`` (atomically): `RunResult.to_json_dict` (optimizer, init, seed, budget,
  n_evaluations, F_initial, feasible_initial, F_best, feasible_best, improvement, x_best,
  status, wall_s), then the caller's extra keys (the grid's ``key`` and ``code_version``),
  ``n_calls``, ``constraints_initial`` and ``constraints_best`` (name -> margin, <= 0 holds),
  ``failure_initial``, ``grasp_time_initial_s``, ``x_initial``, ``duration_s``,
  ``retarget_ratios`` and the start's physics (`bench.diagnostics`: ``stop_torque_share``,
  ``joints_at_stop``, ``F_by_group``, ...);
- ``history.csv``: every roll-out (`RunResult.history_frame`);
- ``trajectory.csv`` and, when the best point's roll-out is given, ``trajectory_best.csv``
  (`trajectory_frame`); compressed (``.csv.gz``, 7 significant digits) for the grid.

These names and columns are a contract (docs/outputs.md, docs/table2.md): add, never rename.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from bench.atomic import write_json
from bench.diagnostics import plan_series
from bench.optimize import RunResult

RESULT = "result.json"
HISTORY = "history.csv"
TRAJECTORY = "trajectory"  # + .csv (python -m bench) or .csv.gz (the grid)
TRAJECTORY_BEST = "trajectory_best"
TRAJECTORY_FORMAT = "%.7g"  # compressed trajectories are for figures: 7 significant digits
F_MISMATCH_RTOL = 1e-9  # relative difference tolerated between the best F and its re-simulation

__all__ = ["best_outcome", "result_dict", "trajectory_frame", "write_json", "write_run"]


def trajectory_frame(problem: Any, outcome: Any) -> pd.DataFrame:
    """The roll-out's time series: references and measured waist Z, CoM X, palms X/Z, joint
    torques (N·m, mean over the control period ending at t; empty at t = 0), margins, and the
    plan's palms X/Z, sole drift and CoM support margin (m)."""
    rec = outcome.record
    cols: dict[str, np.ndarray] = {"t": rec.time}
    cols["waist_z_ref"] = rec.references["waist_z"]
    cols["waist_z"] = rec.root_pos[:, 2]
    cols["com_x_ref"] = rec.references["com_x"]
    cols["com_x"] = rec.com[:, 0]
    cols["hand_x_ref"] = rec.references["hand_x"]
    cols["hand_z_ref"] = rec.references["hand_z"]
    for i, side in enumerate(("l_hand", "r_hand")):
        cols[f"{side}_x"] = rec.palms[:, i, 0]
        cols[f"{side}_z"] = rec.palms[:, i, 2]
    tau = np.vstack([np.full((1, rec.torque.shape[1]), np.nan), rec.torque + rec.limit_torque])
    for j, joint in enumerate(problem.robot.joints):
        cols[f"tau_{joint}"] = tau[:, j]
    for name, series in problem.constraints.series(rec).items():
        cols[f"margin_{name}"] = series
    if rec.plan_qpos is not None:  # the controller's kinematic copy (bench.diagnostics.plan_series)
        plan = plan_series(problem.rollout.controller.model, problem.robot.sites, rec.plan_qpos)
        for i, side in enumerate(("l_hand", "r_hand")):
            cols[f"plan_{side}_x"] = plan["palms"][:, i, 0]
            cols[f"plan_{side}_z"] = plan["palms"][:, i, 2]
        cols["plan_sole_drift"] = plan["sole_drift"]
        cols["plan_com_support_margin"] = plan["com_support_margin"]
    return pd.DataFrame(cols)


def best_outcome(problem: Any, result: RunResult, initial: Any,
                 warn: Callable[[str], None] | None = None) -> Any:
    """The best point's roll-out: the start's when the best is x0, else simulated once more
    (roll-outs are deterministic; `warn` is told when its F differs from the run's)."""
    if np.array_equal(result.x_best, problem.x0):
        return initial
    best = problem.simulate(result.x_best)
    again = best.evaluation.f
    if warn is not None and not math.isclose(again, result.F_best, rel_tol=F_MISMATCH_RTOL):
        warn(f"re-simulated best point: F={again:.10g}, the run recorded {result.F_best:.10g} (not deterministic?)")
    return best


def _margins(problem: Any, g: Any) -> dict[str, float]:
    return dict(zip(problem.constraint_names, map(float, g), strict=True))


def _best_record_g(result: RunResult) -> np.ndarray:
    """The margins the run recorded at its best point."""
    key = np.ascontiguousarray(result.x_best, dtype=np.float64).tobytes()
    for record in result.history:
        if np.ascontiguousarray(record.x, dtype=np.float64).tobytes() == key:
            return record.g
    return result.constraints_initial  # not reached: the best point is one of the history's


def result_dict(problem: Any, result: RunResult, facts: Mapping[str, Any], *, optimizer: str, init: str,
                initial: Any, best: Any = None, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """result.json's content (see the module doc).

    Args:
        problem: the `bench.problem.LiftProblem` the run optimized.
        result: the run (`bench.optimize.run_optimizer`).
        facts: the second value of `bench.pipeline.build` (ratios, duration, diagnostics).
        optimizer, init: the optimizer's and the initial set's names.
        initial: the start's roll-out (`bench.problem.Outcome`).
        best: the best point's roll-out, if simulated (its margins are ``constraints_best``;
            else the margins the run recorded there).
        extra: keys added right after the run's own (the grid's ``key`` and ``code_version``).
    """
    summary = result.to_json_dict(optimizer=optimizer, init=init)
    summary.update(extra or {})
    record = initial.record
    summary.update({
        "n_calls": int(result.n_calls),
        "constraints_initial": _margins(problem, result.constraints_initial),
        "constraints_best": _margins(problem, best.evaluation.g if best is not None else _best_record_g(result)),
        "failure_initial": record.failure,
        "grasp_time_initial_s": None if record.grasp_step is None else float(record.time[record.grasp_step]),
        "x_initial": [float(v) for v in problem.x0],
        "duration_s": facts["duration_s"],
        "retarget_ratios": facts["ratios"],
    })
    if facts.get("diagnostics") is not None:  # the start's physics (bench/diagnostics.py)
        summary.update(facts["diagnostics"](problem, record))
    return summary


def write_run(out: Path, problem: Any, result: RunResult, facts: Mapping[str, Any], *, optimizer: str, init: str,
              initial: Any, best: Any = None, extra: Mapping[str, Any] | None = None,
              compressed: bool = False) -> dict[str, Any]:
    """Write result.json, history.csv and the trajectories of a run into `out`; result.json's
    content. `best`: the best point's roll-out (`best_outcome`), or None for no
    trajectory_best. `compressed`: trajectories as ``.csv.gz`` with 7 significant digits (the
    grid), else plain ``.csv`` (``python -m bench``)."""
    out = Path(out)
    summary = result_dict(problem, result, facts, optimizer=optimizer, init=init, initial=initial, best=best,
                          extra=extra)
    write_json(out / RESULT, summary)
    result.history_frame().to_csv(out / HISTORY, index=False)
    suffix, fmt = (".csv.gz", TRAJECTORY_FORMAT) if compressed else (".csv", None)
    trajectory_frame(problem, initial).to_csv(out / f"{TRAJECTORY}{suffix}", index=False, float_format=fmt)
    if best is not None:
        trajectory_frame(problem, best).to_csv(out / f"{TRAJECTORY_BEST}{suffix}", index=False, float_format=fmt)
    return summary
