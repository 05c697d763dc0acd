"""`python -m bench` as a user runs it: the output contract and one-line errors."""

import importlib
import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[2]


def bench(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    # a generous timeout: in a fresh clone the first call also compiles the numba kernels
    return subprocess.run([sys.executable, "-m", "bench", *args], cwd=cwd, capture_output=True, text=True, timeout=900)


@pytest.mark.integration
def test_optimizer_none_writes_the_contract(tmp_path):
    proc = bench("optimizer=none", "init=r1", f"hydra.run.dir={tmp_path}")
    assert proc.returncode == 0, proc.stderr
    assert "F_initial=" in proc.stdout and len(proc.stdout.strip().splitlines()) == 1
    result = json.loads((tmp_path / "result.json").read_text())
    assert result["init"] == "r1"
    assert isinstance(result["F_initial"], float) and result["F_initial"] > 0
    assert isinstance(result["feasible_initial"], bool)
    assert set(result["constraints_initial"]) == {"standing_height", "standing_tilt", "grasp", "return"}
    assert result["n_evaluations"] == 1 and result["n_calls"] == 0
    assert result["constraints_best"] == result["constraints_initial"]  # the best point is the start
    # the start's physics: stops, effort by joint group, how it reaches the box
    assert 0 <= result["stop_torque_share"] <= 1 and isinstance(result["joints_at_stop"], dict)
    assert set(result["F_by_group"]) == {"hips", "torso", "shoulders", "elbows", "wrists", "neck", "knees", "ankles"}
    assert sum(result["F_by_group"].values()) == pytest.approx(result["F_initial"], rel=1e-9)
    for key in ("torso_pitch_max_deg", "palm_z_min", "palm_z_below_threshold", "knee_flexion_at_grasp_deg",
                "waist_drop_at_grasp", "palm_drop_at_grasp"):
        assert isinstance(result[key], float), key
    traj = pd.read_csv(tmp_path / "trajectory.csv")
    for col in ["t", "waist_z_ref", "waist_z", "com_x_ref", "com_x", "hand_x_ref", "hand_z_ref", "r_hand_x",
                "r_hand_z", "tau_torso_pitch", "margin_grasp"]:
        assert col in traj.columns
    assert len(pd.read_csv(tmp_path / "history.csv")) == 1


def _one_line_error(proc: subprocess.CompletedProcess, *needles: str) -> None:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = [ln for ln in proc.stderr.strip().splitlines() if ln.startswith("error:")]
    assert len(lines) == 1, proc.stderr
    for needle in needles:
        assert needle in lines[0]


@pytest.mark.integration
def test_unknown_init_set():
    _one_line_error(bench("init=r9"), "init=r9", "rall")


@pytest.mark.parametrize("content,needle", [(None, "not found"), ("", "empty"), ("truncate", "truncated")])
@pytest.mark.integration
def test_bad_demonstration_files(tmp_path, content, needle):
    path = tmp_path / "mine.mvnx"
    if content == "truncate":
        path.write_text((ROOT / "bench/data/demos/r1.mvnx").read_text()[:5000])
    elif content is not None:
        path.write_text(content)
    _one_line_error(bench("init=files", f"init.paths=[{path}]", f"hydra.run.dir={tmp_path}/run"), str(path), needle)


@pytest.mark.integration
def test_external_optimizer_runs_from_the_cli(tmp_path):
    """A module on PYTHONPATH and a YAML in a folder added with hydra.searchpath."""
    import os

    example = ROOT / "examples" / "random_search"
    env = dict(os.environ, PYTHONPATH=str(example))
    proc = subprocess.run(
        [sys.executable, "-m", "bench", "optimizer=random_search", "optimizer.budget=2", "init=r1",
         f"hydra.searchpath=[file://{example / 'conf'}]", f"hydra.run.dir={tmp_path}"],
        cwd=ROOT, capture_output=True, text=True, timeout=300, env=env,
    )
    assert proc.returncode == 0, proc.stderr
    result = json.loads((tmp_path / "result.json").read_text())
    assert result["optimizer"] == "random_search" and 1 <= result["n_evaluations"] <= 3
    assert len(pd.read_csv(tmp_path / "history.csv")) == result["n_evaluations"]


@pytest.mark.parametrize("args,needles", [
    (["optimizer=nope"], ["optimizer=nope", "cobyla"]),
    (["optimizer=cobyla", "optimizer.budget=0"], ["optimizer.budget"]),
    (["optimizer=cobyla", "optimizer.budget=ten"], ["optimizer.budget"]),
    (["optimizer=cobyla", "task.bounds.waist_z=[0.9,1.0]"], ["x0 outside the bounds"]),
])
@pytest.mark.integration
def test_bad_optimizer_input(tmp_path, args, needles):
    _one_line_error(bench("init=r1", *args, f"hydra.run.dir={tmp_path}"), *needles)


@pytest.mark.parametrize("args,needles", [
    (["seed=x"], ["seed: expected an integer >= 0, got 'x'"]),
    (["promp.n_basis=1"], ["promp.n_basis: expected an integer >= 2"]),
    (["optimizer=cobyla", "optimizer.budget=-5"], ["optimizer.budget: expected an integer >= 1, got -5"]),
    (["controller.dt=0"], ["controller.dt: expected a number > 0 (s), got 0"]),
    (["task.bounds.waist_z=[1.0,0.0]"], ["task.bounds.waist_z: expected [lower, upper] with lower < upper"]),
])
@pytest.mark.integration
def test_a_bad_value_is_one_line(tmp_path, args, needles):
    _one_line_error(bench("init=r1", *args, f"hydra.run.dir={tmp_path}"), *needles)


@pytest.mark.parametrize("flag", ["--help", "-h"])
@pytest.mark.integration
def test_help_prints_usage_and_the_config_groups(flag, tmp_path):
    proc = bench(flag, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("usage: python -m bench")
    for line in ("optimizer=  ags, ccmaes, cmaes, cobyla, none", "controller= hqp, hqp_s1, hqp_v2, weighted",
                 "examples:"):
        assert line in proc.stdout
    assert not list(tmp_path.iterdir())  # no run directory


@pytest.mark.integration
def test_runs_from_any_directory(tmp_path):
    """The configs ship with the package: no need to be in the checkout."""
    proc = bench("optimizer=none", "init=r1", "hydra.run.dir=run", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "run" / "result.json").read_text())["init"] == "r1"


@pytest.mark.parametrize("script, needle", [("bench", "usage: python -m bench "),
                                            ("bench-table2", "usage: python -m bench.table2")])
@pytest.mark.integration
def test_console_scripts_work_from_any_directory(script, needle, tmp_path):
    path = Path(sys.executable).parent / script
    if not path.exists():
        pytest.skip(f"{script} is not installed in this environment (pip install -e . installs it)")
    proc = subprocess.run([str(path), "--help"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(needle)
    if script == "bench":  # a run: Hydra finds the configs from the package, not from the working directory
        proc = subprocess.run([str(path), "optimizer=none", "init=r1", "hydra.run.dir=run"], cwd=tmp_path,
                              capture_output=True, text=True, timeout=900)
        assert proc.returncode == 0, proc.stderr
        assert (tmp_path / "run" / "result.json").is_file()
    else:
        proc = subprocess.run([str(path), "dry_run=true", "grid.inits=[r1]", "grid.optimizers=[cobyla]", "out=out"],
                              cwd=tmp_path, capture_output=True, text=True, timeout=900)
        assert proc.returncode == 0, proc.stderr
        assert "1 runs" in proc.stdout


@pytest.mark.parametrize("module", ["bench.initial_sets", "bench.render.__main__", "bench.view",
                                    "bench.table2.html", "bench.perf.peers", "bench.perf.benchmark"])
@pytest.mark.unit
def test_every_other_command_answers_help_with_its_usage(module, capsys):
    """--help prints the command's docstring and exits 0, before reading any argument (these
    would otherwise start work, or call --help a bad key)."""
    mod = importlib.import_module(module)
    assert mod.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert out.strip() == mod.__doc__.strip() and "python -m bench." in out
