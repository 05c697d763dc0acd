"""Fixtures of the rendering tests: a real run folder of r1's start, made once."""

from __future__ import annotations

import json

import pytest
from omegaconf import OmegaConf

from bench.config import load_config


@pytest.fixture(scope="session")
def r1_outcome(problem_r1):
    """r1's start simulated once on the physics model (no meshes)."""
    return problem_r1.simulate(problem_r1.x0)


@pytest.fixture(scope="session")
def r1_run_dir(tmp_path_factory, problem_r1, r1_outcome):
    """A grid-style run folder (result.json, config.yaml, history.csv, trajectories) whose best
    point is r1's start: what bench.render and the report read, without running an optimizer."""
    from bench.__main__ import trajectory_frame

    folder = tmp_path_factory.mktemp("runs") / "r1key"
    folder.mkdir()
    f = float(r1_outcome.evaluation.f)
    x0 = [float(v) for v in problem_r1.x0]
    margins = dict(zip(problem_r1.constraint_names, map(float, r1_outcome.evaluation.g), strict=True))
    feasible = all(v <= 0 for v in margins.values())
    result = {"optimizer": "cobyla", "init": "r1", "seed": 0, "budget": 1, "n_evaluations": 1,
              "F_initial": f, "feasible_initial": feasible, "F_best": f, "feasible_best": feasible,
              "improvement": 0.0, "x_best": x0, "x_initial": x0, "status": "ok", "wall_s": 1.0,
              "key": "r1key", "code_version": "test", "constraints_initial": margins, "constraints_best": margins}
    (folder / "result.json").write_text(json.dumps(result))
    (folder / "config.yaml").write_text(OmegaConf.to_yaml(load_config(["init=r1", "optimizer=cobyla"]), resolve=True))
    frame = trajectory_frame(problem_r1, r1_outcome)
    frame.to_csv(folder / "trajectory.csv.gz", index=False)
    frame.to_csv(folder / "trajectory_best.csv.gz", index=False)
    names = [f"g_{n}" for n in problem_r1.constraint_names]
    header = ["index", *[f"x_{i}" for i in range(len(x0))], "f", *names, "feasible", "wall_s"]
    row = [0, *x0, f, *margins.values(), feasible, 1.0]
    (folder / "history.csv").write_text(",".join(header) + "\n" + ",".join(map(str, row)) + "\n")
    (folder / "complete.json").write_text("{}")
    return folder
