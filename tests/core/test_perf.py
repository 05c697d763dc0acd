"""`make bench` (bench.perf) on a tiny budget: it runs on the real stack and writes every field
issue users read from perf.json. Timings themselves are not tested (a benchmark, not a test)."""

import json

import pytest

from bench.config import load_config
from bench.controller.stack import parse_stack
from bench.perf import benchmark as perf

pytestmark = pytest.mark.integration

FIELDS = ("rollout_wall_s", "physics_floor_s", "ratio", "overhead_us_per_control_step", "breakdown_s", "solvers",
          "peer", "rollouts_per_s", "projected_full_table2_h", "projected_full_table2_h_with_falls", "far_points",
          "peak_rss_mb_per_worker", "peers", "cascade")


def test_perf_json_has_every_field(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert perf.main(["repeats=1", "samples=2", "grid_rollouts=1", "peer_steps=20", "hot_repeats=1"]) == 0
    data = json.loads((tmp_path / "outputs" / "bench" / "perf.json").read_text())
    for key in FIELDS:
        assert key in data, key
    assert data["ratio"] == data["rollout_wall_s"] / data["physics_floor_s"] and data["ratio"] > 1
    assert set(data["breakdown_s"]) == {"physics", "kinematics_and_jacobians", "qp", "bookkeeping"}
    assert set(perf.SOLVERS) <= set(data["solvers"]) and data["solvers"]["daqp"]["max_deviation"] == 0.0
    # the direct call is qpsolvers' call, but for the held joints' bounds (lo = hi = 0), one
    # ranged row there and two one-sided rows through qpsolvers: the same to DAQP's tolerance
    assert data["solvers"]["daqp_qpsolvers"]["max_deviation"] <= 1e-9
    rollouts = data["solver_rollouts"]
    assert set(rollouts) == set(perf.SOLVERS)
    assert rollouts["daqp"]["failure"] is None and rollouts["daqp"]["F"] == data["F"]  # the same roll-out
    # see max_deviation: per step the same to 1e-9; over a whole roll-out of the v3 stack (the
    # feet's level on top, the soles projected back every step) and the PID servos that grows
    # to 1.0e-5 of F on `all` (v2's stack and PD servos: 7e-11; v3's stack with the PD: 4e-6)
    assert rollouts["daqp_qpsolvers"]["F"] == pytest.approx(data["F"], rel=1e-4)
    assert data["physics_steps"] == 10 * data["control_steps"]
    assert 0 < data["far_points"]["simulated_fraction"] <= 1
    assert data["full_table2_rollouts"] == 12 * 2000 + 12 * 500 + 12 * 30 * 500
    n_levels = len(parse_stack(load_config().controller.stack).levels)  # the default stack's (v3: four)
    table = data["peers"]
    assert set(table["rows"]) == {"ours", "mink"} and "make peers" in table["placo"]  # no peers.json here
    for row in table["rows"].values():
        assert row["steps"] == 20 and row["us_per_step_p90"] >= row["us_per_step_median"] > 0
        assert row["stack"] and row["max_joint_difference_rad"] >= 0
    assert table["rows"]["ours"]["max_joint_difference_rad"] == 0
    assert f"strict: {parse_stack(load_config().controller.stack)};" in table["rows"]["ours"]["stack"]
    # mink's soft stack: one weight per strict level of the default four, 100 times the level below
    assert table["rows"]["mink"]["stack"].startswith("soft: our tasks weighted 100 / 1 / 0.01 / 0.0001 by level")
    cascade = data["cascade"]  # inside the cascade: every control step's solve, its levels' paths
    assert cascade["steps"] == data["control_steps"]
    assert sum(v["steps"] for v in cascade["by_paths"].values()) == cascade["steps"]
    assert all(len(k.split(", ")) == n_levels for k in cascade["by_paths"])
    assert cascade["qp_per_step"] > 0 and cascade["qp_backend_us_hot_median"] > 0
    assert cascade["qp_c_entry_us_hot_median"] > 0 and cascade["solve_us_median_python_qp"] > 0
    hot = cascade["hot"]  # the same solves replayed: from Python, compiled alone, factorizations alone
    assert hot["steps"] == data["control_steps"]
    assert all(hot[f"{k}_us_median"] > 0 for k in ("solve", "compiled", "factorizations"))
