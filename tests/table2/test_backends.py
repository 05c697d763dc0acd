"""The grid on every backend (loky, a real Dask LocalCluster, submitit's local cluster, Ray when
installed): the same runs.csv value for value, faults contained (a plugin that raises, a run's
process killed with SIGKILL, a dead Dask worker, a run over its timeout, a preempted job), each
failure recorded with its reason, a non-zero exit status, a second launch that redoes only the
failed runs; the lock refused on a busy folder; the store shared by machines (owners, heartbeats)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from omegaconf import OmegaConf

from bench.errors import BenchError
from bench.table2.__main__ import EXIT_GRID, main, run
from bench.table2.aggregate import read_runs_csv
from bench.table2.settings import PROJECT_DIR, load_settings
from bench.table2.store import COMPLETE, OWNER, PROGRESS, RunStore, process_start

DEADLINE_S = 240
#: runs.csv's columns that must be identical wherever a run ran (wall_s is a measurement)
SAME = ["optimizer", "init", "seed", "budget", "n_evaluations", "F_initial", "feasible_initial", "F_best",
        "feasible_best", "improvement", "status", "key", "reason"]
#: result.json's fields compared bit for bit
RESULT_SAME = ["F_initial", "F_best", "x_best", "x_initial", "constraints_initial", "constraints_best", "n_evaluations",
               "n_calls", "status", "improvement", "F_by_group"]

FAULTY = '''
"""An optimizer that misbehaves on purpose, by seed (tests/table2/test_backends.py)."""
import os, signal, time
import numpy as np


class Faulty:
    def __init__(self, budget, faults, switch):
        self.budget, self.faults, self.switch = budget, list(faults), str(switch)

    def minimize(self, problem, seed):
        on = os.path.exists(self.switch)
        action = self.faults[seed] if on and seed < len(self.faults) else "none"
        rng = np.random.default_rng(seed)
        for i in range(self.budget):
            problem.evaluate(rng.uniform(problem.lower, problem.upper))
            if i == 0 and action == "raise":
                raise RuntimeError("injected fault")
            if i == 0 and action == "kill":
                os.kill(os.getpid(), signal.SIGKILL)        # the run's process, mid-run
            if i == 0 and action == "kill_worker":
                os.kill(os.getppid(), signal.SIGKILL)       # the backend's worker that supervises it
            if i == 0 and action in ("hang", "wait"):
                t0 = time.time()
                while time.time() - t0 < 600 and (action == "hang" or os.path.exists(self.switch)):
                    time.sleep(0.2)
'''


@pytest.fixture()
def faulty(tmp_path, monkeypatch):
    """The Faulty optimizer on the import path and Hydra's search path; its switch file (faults on
    while it exists)."""
    root = tmp_path / "plugin"
    (root / "conf" / "optimizer").mkdir(parents=True)
    (root / "faulty.py").write_text(FAULTY)
    switch = tmp_path / "faults_on"
    switch.write_text("")
    (root / "conf" / "optimizer" / "faulty.yaml").write_text(
        f"_target_: faulty.Faulty\nbudget: 2\nfaults: []\nswitch: {switch}\n")
    monkeypatch.syspath_prepend(str(root))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep))
    return root, switch


def faulty_args(out: Path, root: Path, faults: list[str], *extra: str) -> list[str]:
    """A grid of Faulty runs on r1, one per seed, fault `faults[seed]`."""
    return ["grid.inits=[r1]", "grid.optimizers=[faulty]", "grid.stochastic=[faulty]", f"grid.seeds={len(faults)}",
            "+grid.budgets.faulty=2", f"out={out}", "parallel.refresh_s=0.5", "parallel.progress_every=1",
            f"hydra.searchpath=[file://{root / 'conf'}]", f"optimizer.faults=[{','.join(faults)}]", *extra]


def quiet_main(argv: list[str], monkeypatch) -> int:
    """`python -m bench.table2`'s main in this process, without its signal handlers and web page."""
    import bench.table2.html
    import bench.table2.worker

    monkeypatch.setattr(bench.table2.worker, "handle_stop_signals", lambda: None)
    monkeypatch.setattr(bench.table2.html, "after_grid", lambda settings: None)
    return main(argv)


def identity_args(out: Path, backend: str, *extra: str) -> list[str]:
    return ["quick=true", "grid.inits=[r1,rall]", "grid.optimizers=[cobyla]", "grid.budgets.cobyla=3", f"out={out}",
            f"parallel.backend={backend}", "parallel.n_jobs=2", "parallel.refresh_s=0.5", *extra]


def _results(out: Path) -> dict:
    df = read_runs_csv(out / "runs.csv")
    return {key: {f: json.loads((out / "runs" / key / "result.json").read_text())[f] for f in RESULT_SAME}
            for key in df.key}


@pytest.mark.integration
def test_every_backend_gives_the_same_runs_csv(tmp_path):
    """The issue's grid (r1, rall x COBYLA, QUICK) on loky, a real Dask LocalCluster of 2 workers
    and submitit's local cluster (and Ray if installed): runs.csv value for value, result.json's
    numbers bit for bit."""
    backends = {"loky": (), "dask": (), "submitit": ("parallel.cluster=local",)}
    try:
        import ray  # noqa: F401

        backends["ray"] = ()
    except ImportError:
        pass
    frames, results = {}, {}
    for name, extra in backends.items():
        out = tmp_path / name
        run(load_settings(identity_args(out, name, *extra)))
        frames[name] = pd.read_csv(out / "runs.csv", dtype=str, keep_default_na=False)
        results[name] = _results(out)
        assert (frames[name].status != "failed").all(), frames[name].to_string()
        assert json.loads((out / "sessions.jsonl").read_text().splitlines()[0])["backend"] == name
        assert not any(p for p in (out / "runs" / ".staging").iterdir())  # nothing left in flight
    for name in backends:
        pd.testing.assert_frame_equal(frames[name][SAME], frames["loky"][SAME], obj=f"runs.csv of {name}")
        assert results[name] == results["loky"], name
    assert (tmp_path / "submitit" / "submitit").is_dir()  # the jobs' own files and logs


@pytest.mark.integration
def test_faults_are_contained_and_retried(tmp_path, faulty, monkeypatch):
    """loky, 2 workers: a plugin that raises, a run's process killed with SIGKILL mid-run and a run
    over parallel.run_timeout_s fail with their reasons; the other run finishes; the exit status is
    non-zero; the next launch (faults off) redoes only the failed runs."""
    root, switch = faulty
    out = tmp_path / "out"
    args = faulty_args(out, root, ["none", "raise", "kill", "hang"], "parallel.n_jobs=2", "parallel.run_timeout_s=60")
    t0 = time.time()
    rc = quiet_main(args, monkeypatch)
    assert time.time() - t0 < DEADLINE_S
    df = read_runs_csv(out / "runs.csv").set_index("seed")
    assert df.loc[0].status != "failed"
    assert df.loc[1].status == "failed" and "RuntimeError: injected fault" in df.loc[1].reason
    assert df.loc[2].status == "failed" and "SIGKILL" in df.loc[2].reason
    assert df.loc[3].status == "failed" and "timeout" in df.loc[3].reason and "run_timeout_s = 60" in df.loc[3].reason
    store = RunStore(out / "runs")
    for seed in (1, 2, 3):
        failure = store.failure(df.loc[seed].key)
        assert failure is not None and failure["reason"] == df.loc[seed].reason
        assert (out / "runs" / ".failed" / df.loc[seed].key / "run.log").is_file()  # the run's own log, kept
    log = (out / "table2.log").read_text()
    assert "3 of 4 runs failed; the next launch retries only them" in log
    assert json.loads((out / "sessions.jsonl").read_text().splitlines()[-1])["failed"] == 3
    assert not list((out / "runs" / ".staging").iterdir())
    assert rc == EXIT_GRID, ("bench/table2/__main__.py must return EXIT_GRID when runs failed "
                             "(runner.failed_count)")
    done = (out / "runs" / df.loc[0].key / COMPLETE).stat().st_mtime_ns
    switch.unlink()  # the faults are gone: the next launch redoes the three failed runs only
    assert quiet_main(args, monkeypatch) == 0
    again = read_runs_csv(out / "runs.csv")
    assert (again.status != "failed").all()
    assert (out / "runs" / df.loc[0].key / COMPLETE).stat().st_mtime_ns == done
    assert "1 cached, 3 to do" in [ln for ln in (out / "table2.log").read_text().splitlines() if "grid:" in ln][-1]
    assert not any(store.failure(k) for k in again.key)


@pytest.mark.integration
def test_a_dead_loky_worker_fails_only_its_own_run(tmp_path, faulty, monkeypatch):
    """loky, 1 worker: the worker dies under seed 0 while seeds 1-4 wait in the pool's queue. The
    broken pool fails the queued runs too (ShutdownExecutorError, none of them started): they go to
    a new pool and finish; only seed 0 is a failed run, with its reason."""
    root, _ = faulty
    out = tmp_path / "out"
    rc = quiet_main(faulty_args(out, root, ["kill_worker", "none", "none", "none", "none"], "parallel.n_jobs=1"),
                    monkeypatch)
    df = read_runs_csv(out / "runs.csv").set_index("seed")
    assert df.loc[0].status == "failed" and "loky worker process died" in df.loc[0].reason, df.loc[0].reason
    assert (df.drop(index=0).status != "failed").all(), df.reason.to_string()
    assert rc == EXIT_GRID


@pytest.mark.integration
def test_faults_on_dask(tmp_path, faulty):
    """A real LocalCluster of 2 workers: a plugin that raises, a run's process killed with SIGKILL,
    the Dask worker itself killed (KilledWorker): each a failed run with its reason; the others
    finish."""
    root, _ = faulty
    out = tmp_path / "out"
    run(load_settings(faulty_args(out, root, ["none", "kill_worker", "raise", "kill", "none"],
                                  "parallel.backend=dask", "parallel.n_jobs=2")))
    df = read_runs_csv(out / "runs.csv").set_index("seed")
    assert df.loc[0].status != "failed" and df.loc[4].status != "failed"
    assert df.loc[1].status == "failed" and "Dask worker died" in df.loc[1].reason
    assert "KilledWorker" in df.loc[1].reason
    assert df.loc[2].status == "failed" and "injected fault" in df.loc[2].reason
    assert df.loc[3].status == "failed" and "SIGKILL" in df.loc[3].reason
    assert RunStore(out / "runs").failure(df.loc[1].key)["reason"] == df.loc[1].reason
    assert not list((out / "runs" / ".staging").iterdir())


GRID_SCRIPT = """
import sys
from bench.table2.__main__ import run
from bench.table2.settings import load_settings
from bench.table2.worker import handle_stop_signals
if __name__ == "__main__":
    handle_stop_signals()
    try:
        run(load_settings(sys.argv[1:]))
    except KeyboardInterrupt:
        sys.exit(130)
"""


def _start_grid(tmp_path: Path, args: list[str]) -> tuple[subprocess.Popen, Path]:
    """A grid in another process (its page not drawn): the second `make table2` is this one."""
    script = tmp_path / "grid.py"
    script.write_text(GRID_SCRIPT)
    log = tmp_path / "grid.stderr"
    proc = subprocess.Popen([sys.executable, str(script), *args], cwd=PROJECT_DIR, stdout=subprocess.DEVNULL,
                            stderr=open(log, "w"), start_new_session=True)
    return proc, log


def _wait_in_flight(store: RunStore, proc: subprocess.Popen, log: Path) -> dict:
    """The owner of the first run in flight (a staging folder with roll-outs noted)."""
    deadline = time.time() + DEADLINE_S
    while time.time() < deadline:
        for progress in store.staging_root().glob(f"*/{PROGRESS}") if store.staging_root().is_dir() else []:
            return json.loads((progress.parent / OWNER).read_text())
        assert proc.poll() is None, log.read_text()[-3000:]
        time.sleep(0.3)
    pytest.fail("no run in flight within the deadline")


def _ppid(pid: int) -> int:
    return int(Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[1])


def _gone(pid: int, start: str, timeout: float = 60) -> bool:
    deadline = time.time() + timeout
    while time.time() < deadline:
        if process_start(pid) in ("", None) or process_start(pid) != start:
            return True
        time.sleep(0.2)
    return False


@pytest.mark.parametrize("backend", ["dask", "submitit"])
@pytest.mark.integration
def test_a_second_grid_is_refused_on_a_busy_folder(tmp_path, faulty, backend):
    """A grid on Dask (a LocalCluster) or submitit (local jobs) with a run in flight: a second grid
    on the same folder is refused, whatever its backend. Then, on submitit, the job is preempted
    (SIGUSR2, as Slurm sends it): the run fails with reason "preempted" and the grid ends; on Dask
    the grid is stopped (SIGTERM): its workers and the run's process end with it."""
    root, switch = faulty
    out = tmp_path / "out"
    extra = (("parallel.backend=submitit", "parallel.cluster=local") if backend == "submitit"
             else ("parallel.backend=dask",))
    args = faulty_args(out, root, ["wait", "none"], "parallel.n_jobs=1", *extra)
    proc, log = _start_grid(tmp_path, args)
    store = RunStore(out / "runs")
    try:
        owner = _wait_in_flight(store, proc, log)
        for other in ("loky", "dask", "submitit"):
            with pytest.raises(BenchError, match="another table2 grid is running on this folder"):
                run(load_settings([*faulty_args(out, root, ["wait"]), f"parallel.backend={other}"]))
        run_pid, run_start = int(owner["pid"]), owner["start"]
        if backend == "submitit":
            os.kill(_ppid(run_pid), signal.SIGUSR2)  # the job's process: submitit's preemption handler
            assert proc.wait(timeout=DEADLINE_S) == 0, log.read_text()[-3000:]
            df = read_runs_csv(out / "runs.csv").set_index("seed")
            assert df.status.tolist()[0] == "failed" and df.reason[0].startswith("preempted"), df.reason[0]
            assert store.failure(df.key[0])["reason"] == df.reason[0]
            assert df.status[1] != "failed"  # the next job ran
        else:
            os.kill(proc.pid, signal.SIGTERM)
            assert proc.wait(timeout=DEADLINE_S) == 130, log.read_text()[-3000:]
        assert _gone(run_pid, run_start), "the run's process outlived its grid"
        assert not store.lock_path().exists()
    finally:
        switch.unlink(missing_ok=True)
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)


# -- the store shared by machines ----------------------------------------------------------------

def _staging(store: RunStore, name: str, owner: dict | None, age_s: float = 0) -> Path:
    path = store.staging_root() / name
    path.mkdir(parents=True)
    if owner is not None:
        (path / OWNER).write_text(json.dumps(owner))
    if age_s:
        for p in (path / OWNER, path):
            if p.exists():
                os.utime(p, (time.time() - age_s, time.time() - age_s))
    return path


@pytest.mark.unit
def test_clean_staging_keeps_runs_in_flight_elsewhere(tmp_path):
    from bench.table2.store import HOST

    store = RunStore(tmp_path / "runs")
    dead = subprocess.Popen(["true"])
    dead.wait()
    me = {"host": HOST, "pid": os.getpid(), "start": process_start(os.getpid()), "token": "t"}
    keep = [_staging(store, "a.live", me),                                                   # alive here
            _staging(store, "b.remote", {"host": "node-17", "pid": 1, "token": "t"})]          # fresh heartbeat
    gone = [_staging(store, "c.dead", {**me, "pid": dead.pid, "start": ""}),                # dead here
            _staging(store, "d.reused", {**me, "start": "1"}),                                 # our pid, reused
            _staging(store, "e.remote", {"host": "node-17", "pid": 1, "token": "t"}, age_s=400),  # silent
            _staging(store, "f.legacy", None)]                                                 # no owner
    assert store.clean_staging(stale_s=300) == len(gone)
    assert all(p.exists() for p in keep) and not any(p.exists() for p in gone)


@pytest.mark.unit
def test_the_lock_across_machines(tmp_path):
    store = RunStore(tmp_path / "runs")
    store.root.mkdir(parents=True)
    lock = store.lock_path()
    # a grid on another machine with a fresh heartbeat: refused
    lock.write_text(json.dumps({"host": "node-17", "pid": 1, "token": "x", "heartbeat": time.time()}))
    with pytest.raises(BenchError, match="locked by pid 1 on node-17"):
        with store.locked(stale_s=300):
            pass
    # the same, silent for longer than stale_s: taken over, and released at the end
    os.utime(lock, (time.time() - 400, time.time() - 400))
    with store.locked(stale_s=300, heartbeat_s=0.1) as token:
        assert store.lock_owner()["token"] == token
        first = store.lock_owner()["heartbeat"]
        time.sleep(0.5)
        assert store.lock_owner()["heartbeat"] > first  # the heartbeat goes on
        with pytest.raises(BenchError, match="another table2 grid"):  # a second grid here
            with RunStore(tmp_path / "runs").locked():
                pass
    assert not lock.exists()
    # an older grid's lock (its bare pid): held while that pid lives
    lock.write_text(f"{os.getpid()}\n")
    with pytest.raises(BenchError, match="another table2 grid"):
        with store.locked():
            pass
    dead = subprocess.Popen(["true"])
    dead.wait()
    lock.write_text(f"{dead.pid}\n")
    with store.locked():
        pass


@pytest.mark.unit
def test_a_worker_refuses_another_code_version(tmp_path):
    """The supervisor recomputes the code version on its machine: a run keyed by another one is
    refused with a clear reason, before anything runs."""
    from dataclasses import replace

    from bench.table2.backends import supervise
    from bench.table2.grid import plan
    from bench.table2.version import code_version
    from bench.table2.worker import RunTask

    settings = load_settings(["grid.inits=[r1]", "grid.optimizers=[cobyla]", f"out={tmp_path}"])
    store_cfg = OmegaConf.to_container(settings.grid.store, resolve=True)
    spec = plan(settings.grid, settings.run_overrides, code_version(PROJECT_DIR, settings.grid.store))[0]
    task = RunTask(replace(spec, code_version="0123456789abcdef"), str(tmp_path / "runs"), "tok", 10,
                   grid_pid=os.getpid(), store=store_cfg)
    row = supervise(task)
    assert row["status"] == "failed" and row["reason"].startswith("code version mismatch")
    assert "0123456789abcdef" in row["reason"] and spec.code_version in row["reason"]
    assert RunStore(tmp_path / "runs").failure(spec.key)["reason"] == row["reason"]


IDLE_POOL = """
import os, sys, time
from joblib.externals.loky import ProcessPoolExecutor
from bench.table2.backends import exit_with_grid
pool = ProcessPoolExecutor(max_workers=1, initializer=exit_with_grid, initargs=(os.getpid(),))
print(pool.submit(os.getpid).result(), flush=True)  # the worker, now idle on its call queue
time.sleep(600)
"""


@pytest.mark.integration
def test_an_idle_loky_worker_ends_with_its_grid():
    """kill -9 of the grid process while its loky worker waits for the next run: the worker ends
    by itself (`exit_with_grid`); it would otherwise wait on its own call queue for ever."""
    proc = subprocess.Popen([sys.executable, "-c", IDLE_POOL], cwd=PROJECT_DIR, stdout=subprocess.PIPE, text=True)
    try:
        worker = int(proc.stdout.readline())
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        deadline = time.time() + 30
        while time.time() < deadline and Path(f"/proc/{worker}").exists() and "Z" not in _state(worker):
            time.sleep(0.2)
        assert not Path(f"/proc/{worker}").exists() or "Z" in _state(worker), "the idle worker outlived its grid"
    finally:
        if proc.poll() is None:
            proc.kill()


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "Z"
