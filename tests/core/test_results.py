"""bench/results.py: one writer of a run's files for `python -m bench` and the grid."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from bench.results import best_outcome, trajectory_frame, write_run

# result.json's keys (a contract: add, never rename); the grid adds its key and code version
RUN_KEYS = {"optimizer", "init", "seed", "budget", "n_evaluations", "F_initial", "feasible_initial", "F_best",
            "feasible_best", "improvement", "x_best", "status", "wall_s", "n_calls", "constraints_initial",
            "constraints_best", "failure_initial", "grasp_time_initial_s", "x_initial", "duration_s",
            "retarget_ratios"}
DIAGNOSTICS = {"stop_torque_share", "joints_at_stop", "F_by_group", "torso_pitch_max_deg", "palm_z_min",
               "palm_z_below_threshold", "knee_flexion_at_grasp_deg", "waist_drop_at_grasp", "palm_drop_at_grasp",
               "plan_sole_drift_max", "plan_sole_rotation_max", "plan_com_support_margin_min", "plan_palm_z_min",
               "palm_sag_max", "torso_sag_max"}
TRAJECTORY_COLUMNS = {"t", "waist_z_ref", "waist_z", "com_x_ref", "com_x", "hand_x_ref", "hand_z_ref", "l_hand_x",
                      "l_hand_z", "r_hand_x", "r_hand_z", "tau_torso_pitch", "margin_grasp", "plan_sole_drift",
                      "plan_com_support_margin", "plan_r_hand_z"}


class _OneStep:
    """Evaluates one point next to x0: a run whose best may differ from its start."""

    budget = 1

    def minimize(self, problem, seed):
        problem.evaluate(np.clip(problem.x0 + 0.002, problem.lower, problem.upper))


@pytest.fixture(scope="module")
def run_r1():
    from bench.config import load_config
    from bench.optimize import run_optimizer
    from bench.pipeline import build

    problem, facts = build(load_config(["init=r1"]))
    result = run_optimizer(_OneStep(), problem, seed=0, budget=1)
    initial = problem.initial or problem.simulate(problem.x0)
    return problem, facts, result, initial, best_outcome(problem, result, initial)


@pytest.mark.integration
def test_the_cli_and_the_grid_write_the_same_contract(run_r1, tmp_path):
    problem, facts, result, initial, best = run_r1
    cli, grid = tmp_path / "cli", tmp_path / "grid"
    cli.mkdir()
    grid.mkdir()
    a = write_run(cli, problem, result, facts, optimizer="mine", init="r1", initial=initial, best=best)
    b = write_run(grid, problem, result, facts, optimizer="mine", init="r1", initial=initial, best=best,
                  extra={"key": "k", "code_version": "c"}, compressed=True)
    assert sorted(p.name for p in cli.iterdir()) == ["history.csv", "result.json", "trajectory.csv",
                                                      "trajectory_best.csv"]
    assert sorted(p.name for p in grid.iterdir()) == ["history.csv", "result.json", "trajectory.csv.gz",
                                                       "trajectory_best.csv.gz"]
    assert json.loads((cli / "result.json").read_text()) == a
    assert json.loads((grid / "result.json").read_text()) == b
    assert set(a) == RUN_KEYS | DIAGNOSTICS
    assert set(b) == set(a) | {"key", "code_version"}
    assert list(b)[:15] == [*list(a)[:13], "key", "code_version"]  # the grid's keys after the run's own
    assert {k: v for k, v in b.items() if k not in ("key", "code_version")} == a
    assert a["n_evaluations"] == 2 and a["n_calls"] == 1
    assert set(a["constraints_best"]) == set(a["constraints_initial"]) == set(problem.constraint_names)
    assert a["constraints_best"] == dict(zip(problem.constraint_names, map(float, best.evaluation.g)))
    assert a["x_initial"] == [float(v) for v in problem.x0]
    history = pd.read_csv(cli / "history.csv")
    assert list(history.columns) == ["index", *[f"x_{i}" for i in range(problem.dim)], "f",
                                     *[f"g_{n}" for n in problem.constraint_names], "feasible", "wall_s"]
    assert history.equals(pd.read_csv(grid / "history.csv"))
    for name in ("trajectory", "trajectory_best"):
        plain, packed = pd.read_csv(cli / f"{name}.csv"), pd.read_csv(grid / f"{name}.csv.gz")
        assert TRAJECTORY_COLUMNS <= set(plain.columns) and list(plain.columns) == list(packed.columns)
        np.testing.assert_allclose(packed.to_numpy(), plain.to_numpy(), rtol=1e-6, atol=1e-12)  # 7 digits
    assert not list(tmp_path.rglob("*.tmp"))


@pytest.mark.integration
def test_without_the_best_roll_out_no_trajectory_best(run_r1, tmp_path):
    problem, facts, result, initial, _ = run_r1
    summary = write_run(tmp_path, problem, result, facts, optimizer="mine", init="r1", initial=initial)
    assert not (tmp_path / "trajectory_best.csv").exists()
    recorded = next(r for r in result.history if np.array_equal(r.x, result.x_best))
    assert summary["constraints_best"] == dict(zip(problem.constraint_names, map(float, recorded.g)))


@pytest.mark.integration
def test_trajectory_frame_is_the_start_roll_out(run_r1):
    problem, _, _, initial, _ = run_r1
    frame = trajectory_frame(problem, initial)
    assert len(frame) == len(initial.record.time) and np.isnan(frame["tau_torso_pitch"].iloc[0])
    np.testing.assert_array_equal(frame["waist_z"], initial.record.root_pos[:, 2])


@pytest.mark.unit
def test_best_outcome_reuses_the_start_and_checks_the_re_simulation():
    x0 = np.zeros(2)
    initial = SimpleNamespace(evaluation=SimpleNamespace(f=1.0))
    again = SimpleNamespace(evaluation=SimpleNamespace(f=2.0 + 1e-6))
    problem = SimpleNamespace(x0=x0, simulate=lambda x: again)
    warnings: list[str] = []
    assert best_outcome(problem, SimpleNamespace(x_best=x0.copy(), F_best=1.0), initial, warnings.append) is initial
    assert best_outcome(problem, SimpleNamespace(x_best=x0 + 1, F_best=2.0), initial, warnings.append) is again
    assert len(warnings) == 1 and "not deterministic" in warnings[0]
    assert best_outcome(problem, SimpleNamespace(x_best=x0 + 1, F_best=2.0 + 1e-6), initial, warnings.append) is again
    assert len(warnings) == 1
