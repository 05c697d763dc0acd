"""One run of the grid, in its own process: build, optimize, write, commit.

`execute(task)` builds the problem from the run's resolved config, runs the optimizer with
`bench.optimize.run_optimizer`, writes the run's files into a staging folder and commits it
into the store (`bench.table2.store`). It never raises: a run that fails is kept under
``.failed/`` with its reason and reported as a row with ``status = "failed"``.

Every backend but ``sequential`` runs each run in a process of its own,
``python -m bench.table2.worker TASK ROW`` (`main`), started and watched by a supervisor in the
backend's worker (`bench.table2.backends.supervise`): it reads the pickled `RunTask`, runs
`execute` and writes the row as JSON. It dies with the process that started it (Linux's
``PR_SET_PDEATHSIG``; elsewhere at its next progress note).

Files of a finished run (``out/runs/<key>/``):

- ``result.json``: the same fields as ``python -m bench``'s (`bench.results`, which writes the
  files of both) plus the key and the code version;
- ``history.csv``: every roll-out (`RunResult.history_frame`);
- ``trajectory.csv.gz``, ``trajectory_best.csv.gz``: the roll-outs of x0 and of the best point
  as time series (references, measured waist/CoM/palms, every joint torque, margins; the
  columns of ``python -m bench``'s trajectory.csv). The best point is simulated once more at
  the end of the run (roll-outs are deterministic), so that Figs. 8–9 never re-simulate with
  code that may have changed since;
- ``config.yaml``: the resolved config; ``run.log``: the run's log; ``complete.json``: marker.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import json
import logging
import math
import os
import pickle
import shutil
import signal
import sys
import threading
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

from bench.atomic import atomic_write_text
from bench.results import F_MISMATCH_RTOL, TRAJECTORY_FORMAT  # noqa: F401 (kept importable from here)
from bench.table2.grid import RunSpec
from bench.table2.store import HOST, PROGRESS, RunStore, write_progress

#: The columns of runs.csv that come from result.json, in order.
RUN_FIELDS = (
    "optimizer", "init", "seed", "budget", "n_evaluations", "F_initial", "feasible_initial",
    "F_best", "feasible_best", "improvement", "status", "wall_s",
)
FAILED = "failed"
ORPHAN_EXIT = 3  # exit status of a run's process whose supervisor (or grid process) died
PR_SET_PDEATHSIG = 1  # prctl(2) option: signal this process when its parent dies


@dataclass(frozen=True)
class RunTask:
    """What a worker needs for one run (picklable: it travels to other machines).

    Attributes:
        spec: the run.
        runs_root: the store (``out/runs``), on a filesystem every worker sees.
        token: the grid invocation's token (its staging folders' suffix and its lock's token).
        progress_every: roll-outs between two progress notes (and checks that the run is wanted).
        grid_pid, grid_host: the grid process.
        run_timeout_s: the run's process is killed past this wall time (None: never).
        store: the grid's ``store`` settings (plain data): the worker recomputes the code
            version with them and refuses a run keyed by another (None: no check).
        numba_cache_dir: NUMBA_CACHE_DIR of the run's process (None: numba's default).
        stale_s: a grid on another host without a heartbeat for this long is gone.
        parent_pid: set by the supervisor for the run's process: the process it must outlive
            (0: the run is done in the grid process itself).
    """

    spec: RunSpec
    runs_root: str
    token: str
    progress_every: int
    grid_pid: int = 0
    grid_host: str = HOST
    run_timeout_s: float | None = None
    store: dict | None = None
    numba_cache_dir: str | None = None
    stale_s: float = 300.0
    parent_pid: int = 0

    def orphaned(self) -> bool:
        """The run's own process, whose supervisor died (it was re-parented)."""
        return self.parent_pid != 0 and os.getppid() != self.parent_pid


def row_of(result: dict, key: str, reason: str = "") -> dict:
    """A runs.csv row from a result.json (or a failure's partial one)."""
    row = {name: result.get(name) for name in RUN_FIELDS}
    row["key"] = key
    row["reason"] = reason
    return row


def failed_row(spec: RunSpec, reason: str, wall_s: float) -> dict:
    """The runs.csv row of a run that raised (booleans false, numbers empty)."""
    return row_of({
        "optimizer": spec.optimizer, "init": spec.init, "seed": spec.seed, "budget": spec.budget,
        "n_evaluations": 0, "F_initial": None, "feasible_initial": False, "F_best": None,
        "feasible_best": False, "improvement": None, "status": FAILED, "wall_s": wall_s,
    }, spec.key, reason)


def _logger(path: Path, key: str) -> logging.Logger:
    log = logging.getLogger(f"bench.table2.run.{key}")
    log.setLevel(logging.INFO)
    log.propagate = False
    handler = logging.FileHandler(path)
    handler.setFormatter(logging.Formatter("%(asctime)s %(message)s"))
    log.addHandler(handler)
    return log


def _close(log: logging.Logger) -> None:
    for handler in list(log.handlers):
        handler.close()
        log.removeHandler(handler)


_STOP: list[str] = []  # the signals that asked the grid process to stop (see `stop_on_signal`)


def stop_on_signal(signum: int, frame: Any) -> None:
    """The grid process's SIGINT and SIGTERM handler: note the stop, raise KeyboardInterrupt.

    The note matters for runs done in the grid process itself (n_jobs=1): the interrupt may be
    raised inside an optimizer's C callback, which can turn it into an ordinary end of the run
    or into another exception. `execute` checks the note, so such a run is neither committed
    nor made a failed row, and the grid stops.
    """
    _STOP.append(signal.Signals(signum).name)
    raise KeyboardInterrupt(_STOP[-1])


def handle_stop_signals() -> None:
    """Install `stop_on_signal` for SIGINT and SIGTERM in the grid process (no stop noted yet)."""
    _STOP.clear()
    if threading.current_thread() is not threading.main_thread():
        return  # signal handlers belong to the main thread (a grid run from a thread keeps Python's)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, stop_on_signal)


def die_with_parent() -> bool:
    """Linux: have the kernel kill this process (SIGKILL) when its parent dies (strictly: when
    the thread that started it ends). Returns whether it could be arranged."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        ok = libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False
    return bool(ok)


def _stop_requested() -> None:
    """Raise KeyboardInterrupt if this process was asked to stop during the run."""
    if _STOP:
        raise KeyboardInterrupt(_STOP[-1])


def _abandon(staging: Path, log: logging.Logger, why: str) -> NoReturn:
    """Stop this worker process at once, leaving nothing in the store.

    Never signalled by an exception: an optimizer wrapping C code may turn an exception raised
    in its callback into an ordinary end of the run (NLopt's AGS reports it as a failure status),
    which would then be committed as a finished, truncated run.
    """
    log.error("abandoned: %s", why)
    _close(log)
    shutil.rmtree(staging, ignore_errors=True)
    os._exit(ORPHAN_EXIT)


class _Watch:
    """The run's on_evaluation callback: progress notes, a log line every N roll-outs, and a
    check that the grid process is still alive (an orphaned worker exits, see `_abandon`)."""

    def __init__(self, staging: Path, log: logging.Logger, task: RunTask) -> None:
        self.staging, self.log, self.every = staging, log, max(1, int(task.progress_every))
        self.task = task
        self.n = 0
        self.best = math.inf
        self.t0 = time.perf_counter()

    def __call__(self, record: Any) -> None:
        self.n += 1
        if record.feasible and record.f < self.best:
            self.best = record.f
        if self.n % self.every == 0:
            if self.task.orphaned():
                _abandon(self.staging, self.log, f"the grid process {self.task.grid_pid} is gone")
            write_progress(self.staging, self.n)
            self.log.info("roll-out %d: f=%.4g feasible=%s best_F=%.4g (%.1f s)", self.n, record.f,
                          record.feasible, self.best, time.perf_counter() - self.t0)


def _run(task: RunTask, staging: Path, log: logging.Logger) -> dict:
    """Build, optimize, re-simulate the best point, write the run's files into `staging`
    (`bench.results.write_run`, as ``python -m bench`` does, trajectories compressed)."""
    from hydra.utils import instantiate
    from omegaconf import DictConfig, OmegaConf

    from bench.optimize import run_optimizer
    from bench.pipeline import build
    from bench.results import best_outcome, write_run
    from bench.schema import validate_run

    spec = task.spec

    (staging / "config.yaml").write_text(spec.config_yaml)
    cfg = OmegaConf.create(spec.config_yaml)
    assert isinstance(cfg, DictConfig)  # a run's config is a mapping
    validate_run(cfg)
    problem, facts = build(cfg)
    optimizer = instantiate(cfg.optimizer)
    watch = _Watch(staging, log, task)
    result = run_optimizer(optimizer, problem, seed=spec.seed, budget=spec.budget, on_evaluation=watch)
    initial = problem.initial or problem.simulate(problem.x0)
    best = best_outcome(problem, result, initial, warn=log.warning)
    return write_run(staging, problem, result, facts, optimizer=spec.optimizer, init=spec.init, initial=initial,
                     best=best, extra={"key": spec.key, "code_version": spec.code_version}, compressed=True)


def execute(task: RunTask) -> dict:
    """Do one run and commit it; the runs.csv row (status "failed" with a reason on error)."""
    spec = task.spec
    if task.orphaned():
        os._exit(ORPHAN_EXIT)  # a task queued before the grid process died: nobody waits for it
    if os.getpid() != task.grid_pid and threading.current_thread() is threading.main_thread():
        # Ctrl-C reaches the whole process group. A KeyboardInterrupt raised inside an
        # optimizer's C callback could end the run early and be committed as complete; the grid
        # process handles Ctrl-C instead and terminates its workers (nothing is committed).
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    store = RunStore(Path(task.runs_root))
    staging = store.staging(spec.key, task.token)
    log = _logger(staging / "run.log", spec.key)
    t0 = time.perf_counter()
    log.info("run %s key=%s budget=%d code=%s host=%s pid=%d", spec.label, spec.key, spec.budget, spec.code_version,
             HOST, os.getpid())
    try:
        summary = _run(task, staging, log)
        _stop_requested()  # the run may have been cut short by the interrupt: never commit it
        log.info("done: F_initial=%s F_best=%s feasible_best=%s I=%s status=%s in %d roll-outs, %.1f s",
                 summary["F_initial"], summary["F_best"], summary["feasible_best"], summary["improvement"],
                 summary["status"], summary["n_evaluations"], summary["wall_s"])
        _close(log)
        (staging / PROGRESS).unlink(missing_ok=True)
        store.commit(staging, spec.key, {"key": spec.key, "code_version": spec.code_version,
                                         "finished": time.strftime("%Y-%m-%dT%H:%M:%S")})
        return row_of(store.result(spec.key), spec.key)
    except Exception as err:  # a run that raises is a failed row, never a crash of the grid
        _stop_requested()  # unless the exception is an interrupt in disguise
        reason = f"{type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''}".strip()
        log.error("failed: %s\n%s", reason, traceback.format_exc())
        _close(log)
        wall = time.perf_counter() - t0
        try:
            store.fail(staging, spec.key, {"key": spec.key, "label": spec.label, "reason": reason, "token": task.token,
                                           "host": HOST, "traceback": traceback.format_exc(), "wall_s": wall})
        except OSError:
            pass
        return failed_row(spec, reason, wall)


def main(argv: Sequence[str]) -> int:
    """``python -m bench.table2.worker TASK ROW``: the run's own process. Reads the pickled
    `RunTask` from TASK, does the run (`execute`) and writes its runs.csv row to ROW (JSON).
    Exits at once, writing nothing, if the process that started it is already gone."""
    task_path, row_path = argv
    die_with_parent()
    with open(task_path, "rb") as fh:
        task: RunTask = pickle.load(fh)
    if task.orphaned():
        os._exit(ORPHAN_EXIT)
    row = execute(task)
    atomic_write_text(Path(row_path), json.dumps(row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
