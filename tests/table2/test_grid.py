"""The grid end to end on the real stack: files, resumption, no double counting, failures."""

from __future__ import annotations

import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from bench.table2.__main__ import run
from bench.table2.aggregate import read_runs_csv
from bench.table2.settings import PROJECT_DIR, load_settings
from bench.table2.runner import read_sessions
from bench.table2.store import COMPLETE, RunStore

from .conftest import tiny_args

KILL_DEADLINE_S = 120
KILL_BUDGET = 60  # roll-outs: the second run must outlast the kill by more than the workers take to notice it (<= 1 s)
RUN_COLUMNS = ["optimizer", "init", "seed", "budget", "n_evaluations", "F_initial", "feasible_initial", "F_best",
               "feasible_best", "improvement", "status", "wall_s"]
FILES = ["runs.csv", "table2.csv", "table2.md", "report.md", "fig5_convergence.png", "fig6_infeasible_starts.png",
         "fig7_feasible_starts.png", "fig8_trajectories.png", "fig9_torques.png"]
RUN_FILES = ["result.json", "history.csv", "config.yaml", "run.log", "trajectory.csv.gz", "trajectory_best.csv.gz",
             COMPLETE]


def _stamps(out):
    return {p.name: p.stat().st_mtime_ns for p in (out / "runs").iterdir() if not p.name.startswith(".")}


@pytest.mark.integration
def test_every_file_and_one_row_per_run(tiny_grid):
    out, _, _ = tiny_grid
    for name in FILES:
        assert (out / name).is_file(), name
    raw = pd.read_csv(out / "runs.csv", dtype=str, keep_default_na=False)
    assert list(raw.columns[:len(RUN_COLUMNS)]) == RUN_COLUMNS
    assert set(raw["feasible_initial"]) | set(raw["feasible_best"]) <= {"true", "false"}
    df = read_runs_csv(out / "runs.csv")
    assert len(df) == 6 and not df.duplicated(["optimizer", "init", "seed"]).any()
    assert sorted(df[df.optimizer == "ccmaes"].seed.unique()) == [0, 1]
    assert (df.budget == 3).all() and (df.status != "failed").all()
    for key in df.key:
        for name in RUN_FILES:
            assert (out / "runs" / key / name).is_file()
        result = json.loads((out / "runs" / key / "result.json").read_text())
        assert result["key"] == key
    table = pd.read_csv(out / "table2.csv")
    assert table.columns[0] == "init" and list(table.init) == ["r2", "all"]
    md = (out / "table2.md").read_text()
    assert "COBYLA, K = 3" in md and "CCMA-ES, 2 runs with K = 3" in md
    report = (out / "report.md").read_text()
    assert "229.72" in report and "223.52" in report and "Feasibility" in report and "COBYLA" in report
    # the compute history: one session that did the 6 runs, with the versions it ran with
    sessions = [json.loads(line) for line in (out / "sessions.jsonl").read_text().splitlines()]
    start, end = sessions[0], sessions[1]
    assert start["event"] == "start" and start["todo"] == 6 and start["cached"] == 0
    assert start["code_version"] == result["code_version"] and "mujoco" in start["packages"]
    freeze = (out / f"environment-freeze-{start['code_version']}.txt").read_text()
    assert "mujoco==" in freeze and "numpy==" in freeze  # what rebuilds this environment
    if start["git"]["commit"] != "unknown":  # a git checkout (CI's clean clone is one): the commit to check out
        assert len(start["git"]["commit"]) == 40 and isinstance(start["git"]["dirty"], bool)
        assert start["git"]["commit"][:12] in report
    assert end["event"] == "end" and end["executed"] == 6 and end["rollouts"] == int(df.n_evaluations.sum())
    assert "## Compute sessions" in report and start["code_version"] in report
    assert "### Where the roll-outs went" in report and "| COBYLA | " in report


@pytest.mark.integration
def test_second_run_recomputes_nothing(tiny_grid):
    out, args, _ = tiny_grid
    before = _stamps(out)
    rows = (out / "runs.csv").read_text()
    run(load_settings(args))
    # Nothing was recomputed: no run's files were touched, and the log says so. (No wall-time
    # bound: the report and figures are redrawn, which takes 10-30 s on a loaded machine.)
    assert _stamps(out) == before
    assert (out / "runs.csv").read_text() == rows
    assert "6 cached, 0 to do" in (out / "table2.log").read_text().splitlines()[-1]


@pytest.mark.integration
def test_killed_worker_output_is_not_counted(tiny_grid, tmp_path):
    out0, _, _ = tiny_grid
    out = tmp_path / "out"
    shutil.copytree(out0, out)
    df = read_runs_csv(out / "runs.csv")
    done, broken = df.key.iloc[0], df.key.iloc[1]
    # a worker killed mid-way: a staging folder with partial files, and a run folder without its marker
    stale = out / "runs" / ".staging" / f"{df.key.iloc[2]}.dead-token"
    stale.mkdir(parents=True)
    (stale / "history.csv").write_text("index,f\n0,1\n")
    (out / "runs" / broken / COMPLETE).unlink()
    before = _stamps(out)
    run(load_settings(tiny_args(out)))
    after = read_runs_csv(out / "runs.csv")
    assert len(after) == 6 and not after.duplicated(["optimizer", "init", "seed"]).any()
    assert _stamps(out)[done] == before[done]  # not recomputed
    assert RunStore(out / "runs").is_complete(broken)  # redone
    assert not stale.exists()


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def _wait_for_one_done_one_running(store: RunStore, proc: subprocess.Popen, deadline: float) -> None:
    """Wait until the grid has committed a run and has another in progress."""
    while time.time() < deadline:
        complete = list(store.root.glob("*/" + COMPLETE)) if store.root.is_dir() else []
        staging = list(store.staging_root().glob("*/progress")) if store.staging_root().is_dir() else []
        if complete and staging:
            return
        assert proc.poll() is None, "the grid ended before it could be stopped"
        time.sleep(0.2)
    pytest.fail("no finished run and run in progress within the deadline")


@pytest.mark.integration
def test_kill_9_mid_grid_then_resume(tmp_path):
    """``kill -9`` of the process that launched the grid (as of ``make``) mid-way: the grid dies
    with it (parallel.exit_with_parent) and its workers stop by themselves. Then the same
    command: every run once, the runs finished before the kill not recomputed."""
    out = tmp_path / "out"
    # AGS: NLopt's C++ AGS turns an exception raised in its callback into a normal end of the
    # run, so an orphaned worker must stop without one (it would commit a truncated run)
    inits = ("r1", "r2")
    args = tiny_args(out, inits=inits, optimizers=("ags",), budget=KILL_BUDGET,
                     extra=("parallel.n_jobs=1", "parallel.progress_every=1"))
    command = " ".join(shlex.quote(a) for a in [sys.executable, "-m", "bench.table2", "parallel.exit_with_parent=true", *args])
    proc = subprocess.Popen(["bash", "-c", f"{command}; true"], cwd=PROJECT_DIR, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    store = RunStore(out / "runs")
    deadline = time.time() + KILL_DEADLINE_S
    try:
        _wait_for_one_done_one_running(store, proc, deadline)
        os.kill(proc.pid, signal.SIGKILL)  # the launcher only (make), not its process group
        proc.wait()
        while _group_alive(proc.pid) and time.time() < deadline:
            time.sleep(0.2)
        assert not _group_alive(proc.pid), "the grid or its workers kept running"
    finally:
        if _group_alive(proc.pid):
            os.killpg(proc.pid, signal.SIGKILL)
    finished = {p.parent.name: p.parent.stat().st_mtime_ns for p in store.root.glob("*/" + COMPLETE)}
    assert 1 <= len(finished) < len(inits)
    assert [r["event"] for r in read_sessions(out)] == ["start"]  # killed: no end line
    run(load_settings(args))
    events = [r["event"] for r in read_sessions(out)]
    assert events == ["start", "start", "end"] and read_sessions(out)[1]["cached"] == len(finished)
    # the killed session's finished runs are read back from table2.log
    assert f"interrupted (killed): {len(finished)} runs in table2.log" in (out / "report.md").read_text()
    df = read_runs_csv(out / "runs.csv")
    assert sorted(df.init) == sorted(inits) and (df.status != "failed").all()
    assert (df.n_evaluations == KILL_BUDGET + 1).all()  # no run truncated by the kill
    for key, stamp in finished.items():
        assert (store.root / key).stat().st_mtime_ns == stamp  # finished before the kill: not recomputed
    assert not any(store.staging_root().iterdir())


@pytest.mark.integration
def test_sigterm_ends_the_session_like_ctrl_c(tmp_path):
    """SIGTERM (a scheduler's stop) mid-grid: exit status 130, the finished runs kept, the
    session's end line written and marked interrupted; the same command then does the rest."""
    out = tmp_path / "out"
    inits = ("r1", "r2")
    args = tiny_args(out, inits=inits, optimizers=("cobyla",), budget=KILL_BUDGET,
                     extra=("parallel.n_jobs=1", "parallel.progress_every=1"))
    log = open(tmp_path / "stderr.txt", "w")
    proc = subprocess.Popen([sys.executable, "-m", "bench.table2", *args], cwd=PROJECT_DIR,
                            stdout=subprocess.DEVNULL, stderr=log)
    store = RunStore(out / "runs")
    deadline = time.time() + KILL_DEADLINE_S
    try:
        _wait_for_one_done_one_running(store, proc, deadline)
        proc.send_signal(signal.SIGTERM)
        rc = proc.wait(timeout=KILL_DEADLINE_S)
        assert rc == 130, (tmp_path / "stderr.txt").read_text()[-3000:]
    finally:
        log.close()
        if proc.poll() is None:
            proc.kill()
    finished = {p.parent.name for p in store.root.glob("*/" + COMPLETE)}
    sessions = read_sessions(out)
    assert [r["event"] for r in sessions] == ["start", "end"]
    assert sessions[1]["interrupted"] is True and 1 <= sessions[1]["executed"] <= len(finished) < len(inits)
    run(load_settings(args))
    assert read_runs_csv(out / "runs.csv").init.tolist().count("r1") == 1
    assert f"{sessions[1]['executed']} (interrupted)" in (out / "report.md").read_text()


@pytest.mark.integration
def test_a_run_that_raises_is_a_failed_row(tmp_path, monkeypatch):
    import bench.pipeline

    real = bench.pipeline.build

    def build(cfg):
        if cfg.init.name == "all":
            raise RuntimeError("simulated failure")
        return real(cfg)

    monkeypatch.setattr(bench.pipeline, "build", build)
    out = tmp_path / "out"
    args = tiny_args(out, inits=("r1", "all"), optimizers=("cobyla",), extra=("parallel.backend=sequential",))
    run(load_settings(args))
    df = read_runs_csv(out / "runs.csv")
    bad = df[df.init == "all"].iloc[0]
    assert bad.status == "failed" and "simulated failure" in bad.reason
    assert not bad.feasible_best and not bad.feasible_initial
    assert df[df.init == "r1"].iloc[0].status != "failed"
    assert (out / "runs" / ".failed" / bad.key / "run.log").is_file()
    assert "Failed runs" in (out / "report.md").read_text()
    monkeypatch.setattr(bench.pipeline, "build", real)  # the next launch retries it
    run(load_settings(args))
    df = read_runs_csv(out / "runs.csv")
    assert (df.status != "failed").all()
    assert not (out / "runs" / ".failed" / bad.key).exists()


@pytest.mark.integration
def test_a_grid_without_r2_or_all_skips_those_figures(tiny_grid, tmp_path):
    out0, _, _ = tiny_grid
    out = tmp_path / "out"
    shutil.copytree(out0, out)
    run(load_settings(tiny_args(out, inits=("all",), optimizers=("cobyla",))))  # cached: nothing runs
    df = read_runs_csv(out / "runs.csv")
    assert list(df.init) == ["all"] and list(df.optimizer) == ["cobyla"]
    assert len([p for p in (out / "runs").iterdir() if not p.name.startswith(".")]) == 6  # others kept
    assert not (out / "fig5_convergence.png").exists()
    assert (out / "fig8_trajectories.png").is_file() and (out / "fig9_torques.png").is_file()
    assert "fig5_convergence.png skipped: initial set r2" in (out / "report.md").read_text()


@pytest.mark.unit
def test_lock_one_grid_per_folder(tmp_path):
    from bench.errors import BenchError

    store = RunStore(tmp_path / "runs")
    with store.locked():
        with pytest.raises(BenchError, match="another table2 grid"):
            with RunStore(tmp_path / "runs").locked():
                pass


@pytest.mark.integration
def test_dry_run_counts_cached_and_runs_nothing(tiny_grid, tmp_path):
    out, args, _ = tiny_grid
    assert run(load_settings([*args, "dry_run=true"]))["todo"] == []
    fresh = run(load_settings([*tiny_args(tmp_path / "new"), "dry_run=true"]))
    assert len(fresh["todo"]) == 6 and not (tmp_path / "new" / "runs").exists()
