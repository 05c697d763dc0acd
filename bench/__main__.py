"""`python -m bench`: compose the config with Hydra, run one optimizer on one initial set, and
write `result.json`, `history.csv` and `trajectory.csv` in the run directory.

    python -m bench optimizer=none init=rall
    python -m bench -m optimizer=cobyla,ags init=r1,rall

Bad input ends with one line on stderr naming the key or file, and exit status 2.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import hydra
import numpy as np
import pandas as pd
from hydra.core.hydra_config import HydraConfig
from hydra.utils import instantiate
from hydra.errors import InstantiationException
from omegaconf import DictConfig
from omegaconf.errors import OmegaConfBaseException

from bench.config import CONF_DIR
from bench.errors import BenchError


def trajectory_frame(problem: Any, outcome: Any) -> pd.DataFrame:
    """The roll-out's time series: references and measured waist Z, CoM X, palms X/Z, joint
    torques (N·m, mean over the control period ending at t; empty at t = 0) and margins."""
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
    return pd.DataFrame(cols)


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(data, indent=2) + "\n")
    tmp.replace(path)


def run(cfg: DictConfig) -> dict:
    from bench.optimize import run_optimizer
    from bench.pipeline import build

    out = Path(HydraConfig.get().runtime.output_dir)
    problem, facts = build(cfg)
    optimizer = instantiate(cfg.optimizer)
    name = HydraConfig.get().runtime.choices.get("optimizer", "optimizer")
    budget = cfg.optimizer.budget  # validated by run_optimizer
    progress = _progress(budget + 1 if isinstance(budget, int) else None, enabled=name != "none")
    result = run_optimizer(optimizer, problem, seed=int(cfg.seed), budget=cfg.optimizer.budget,
                           on_evaluation=progress)
    progress.close()
    summary = result.to_json_dict(optimizer=name, init=str(cfg.init.name))
    summary["constraints_initial"] = dict(zip(problem.constraint_names, map(float, result.constraints_initial)))
    initial = problem.initial or problem.simulate(problem.x0)
    summary["failure_initial"] = initial.record.failure
    summary["grasp_time_initial_s"] = (
        None if initial.record.grasp_step is None else float(initial.record.time[initial.record.grasp_step])
    )
    summary["x_initial"] = [float(v) for v in problem.x0]
    if facts["diagnostics"] is not None:  # the start's physics (bench/diagnostics.py)
        summary.update(facts["diagnostics"](problem, initial.record))
    summary["retarget_ratios"] = facts["ratios"]
    summary["duration_s"] = facts["duration_s"]
    _write_json(out / "result.json", summary)
    result.history_frame().to_csv(out / "history.csv", index=False)
    trajectory_frame(problem, initial).to_csv(out / "trajectory.csv", index=False)
    if name != "none" and result.feasible_best:
        trajectory_frame(problem, problem.simulate(result.x_best)).to_csv(out / "trajectory_best.csv", index=False)
    margins = ", ".join(f"{k} {v:+.3f}" for k, v in summary["constraints_initial"].items())
    line = (f"{name} init={summary['init']} seed={summary['seed']}: F_initial={summary['F_initial']:.2f} "
            f"({'feasible' if summary['feasible_initial'] else 'infeasible'}; {margins})")
    if name != "none":
        imp = summary["improvement"]
        line += (f" -> F_best={summary['F_best']:.2f} ({'feasible' if summary['feasible_best'] else 'infeasible'}"
                 f"{'' if imp is None else f', I={100 * imp:.1f}%'}) in {summary['n_evaluations']} roll-outs,"
                 f" {summary['wall_s']:.1f} s, status {summary['status']}")
    print(line, flush=True)
    return summary


def _progress(total: int | None, enabled: bool):
    """A progress bar over the run's roll-outs, opened at the first one (so that an input
    error is reported on a clean line)."""
    from tqdm import tqdm

    class _Progress:
        best = np.inf
        bar = None

        def __call__(self, record: Any) -> None:
            if self.bar is None:
                self.bar = tqdm(total=total, disable=not enabled, unit="roll-out", dynamic_ncols=True, file=sys.stderr)
            if record.feasible and record.f < self.best:
                self.best = record.f
                self.bar.set_postfix(best_F=f"{self.best:.2f}")
            self.bar.update(1)

        def close(self) -> None:
            if self.bar is not None:
                self.bar.close()

    return _Progress()


GROUPS = ("init", "robot", "controller", "solver", "cost", "optimizer")


def check_choices(argv: list[str], conf_dir: Path = CONF_DIR) -> None:
    """Fail in one line on an unknown config-group choice (``optimizer=nope``), looking in the
    project's conf/ and in every ``hydra.searchpath`` folder, before Hydra prints its
    multi-line report."""
    dirs = [conf_dir]
    for arg in argv:
        if arg.startswith("hydra.searchpath="):
            for item in arg.split("=", 1)[1].strip("[]").split(","):
                item = item.strip().strip("'\"")
                if item.startswith("file://"):
                    dirs.append(Path(item[len("file://"):]))
    for arg in argv:
        key, sep, value = arg.lstrip("+~").partition("=")
        if not sep or key not in GROUPS:
            continue
        for choice in value.split(","):
            if not any((d / key / f"{choice}.yaml").is_file() for d in dirs):
                known = sorted({p.stem for d in dirs for p in (d / key).glob("*.yaml") if not p.stem.startswith("_")})
                raise BenchError(f"{key}={choice}: unknown choice (known: {', '.join(known)})")


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def _hydra_main(cfg: DictConfig) -> None:
    try:
        run(cfg)
    except (BenchError, OmegaConfBaseException, InstantiationException) as err:
        print(f"error: {str(err).splitlines()[0]}", file=sys.stderr)
        sys.exit(2)


def main() -> None:
    try:
        check_choices(sys.argv[1:])
    except BenchError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    _hydra_main()


if __name__ == "__main__":
    main()
