"""Fan the grid's runs out to a backend, skipping cached ones, with one progress bar.

`run_grid(specs, store, parallel)` returns one runs.csv row per spec, in grid order: cached
runs are read from the store, the others are submitted, longest first, to the backend
``parallel.backend`` names (`bench.table2.backends`: loky, Dask, submitit, Ray, sequential),
each run committing its own folder. One loop for every backend: submit every run, take the
outcomes as they complete (a row, or what happened to the worker: recorded as the run's
failure), update the bar and the logs, summarize the failures (the next launch retries them).
The bar counts roll-outs (each run weighs its
``budget + 1``, the most it can take; a run that ends early, e.g. CCMA-ES's
``infeasible_start``, completes its weight at once) and refreshes from the progress notes of
the runs in flight, so its ETA is over the whole remaining grid.

Every invocation that has runs to do appends to ``out/sessions.jsonl``: a ``start`` line
(time, runs to do and cached, the code version and package versions it runs with) and, unless
the process is killed, an ``end`` line (runs executed, their roll-outs, the wall time). A grid
resumed over several sessions thus keeps its compute history; report.md summarizes it.
"""

from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from bench import progress
from bench.atomic import atomic_write_text
from bench.errors import BenchError
from bench.table2.grid import RunSpec
from bench.table2.store import HOST, STALE_S, RunStore
from bench.table2.worker import FAILED, RunTask, die_with_parent, failed_row, row_of


class GridInterrupted(BenchError):
    """The grid could not go on (its backend failed); finished runs are kept (run again to resume)."""


SESSIONS = "sessions.jsonl"
FREEZE = "environment-freeze-{code}.txt"  # one per code version: what rebuilds its environment


def exit_with_parent() -> bool:
    """Linux: have the kernel kill this process (SIGKILL) when its parent dies, so that a
    ``kill -9`` of ``make`` ends the grid too (its workers then stop on their own). Returns
    whether it could be arranged."""
    ok = die_with_parent()
    if ok and os.getppid() == 1:  # the parent died before prctl took effect
        os.kill(os.getpid(), signal.SIGKILL)
    return ok


def order_longest_first(specs: Sequence[RunSpec]) -> list[RunSpec]:
    """The runs by decreasing budget (ties in grid order): a shorter makespan on few cores."""
    index = {s.key: i for i, s in enumerate(specs)}
    return sorted(specs, key=lambda s: (-s.max_rollouts, index[s.key]))


class _Bar:
    """The grid's progress bar, owned by one monitor thread (the only one that updates it)."""

    def __init__(self, store: RunStore, token: str, weights: dict[str, int], refresh_s: float, n_cached: int) -> None:
        self.store, self.token, self.weights, self.refresh_s = store, token, weights, refresh_s
        # live on a terminal; elsewhere (a log) a refresh every progress.QUIET_INTERVAL_S and the last line
        self.bar = progress.bar(sum(weights.values()), unit="roll-out", smoothing=0.05,
                                desc=f"table2 ({len(weights)} runs to do, {n_cached} cached)")
        self.live = progress.live(self.bar.fp)
        self.done_weight = 0
        self.n_done = self.n_failed = 0
        self.lock = threading.Lock()
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._loop, daemon=True)
        self.thread.start()

    def finished(self, key: str, failed: bool) -> None:
        with self.lock:
            self.done_weight += self.weights[key]
            self.n_done += 1
            self.n_failed += int(failed)

    def _refresh(self) -> None:
        with self.lock:
            done, n_done, n_failed = self.done_weight, self.n_done, self.n_failed
        in_flight = sum(min(n, self.weights.get(k, 0)) for k, n in self.store.progress(self.token).items())
        target = min(done + in_flight, self.bar.total)
        if target > self.bar.n:
            self.bar.update(target - self.bar.n)
        self.bar.set_postfix_str(f"runs {n_done}/{len(self.weights)}" + (f", {n_failed} failed" if n_failed else ""),
                                 refresh=self.live)  # quiet: drawn with the next update's refresh, or at close

    def _loop(self) -> None:
        while not self.stop.wait(self.refresh_s):
            self._refresh()

    def close(self) -> None:
        self.stop.set()
        self.thread.join()
        self._refresh()
        self.bar.close()


def _grid_log(out: Path) -> logging.Logger:
    """The grid's log (out/table2.log): one line per run started from cache, finished or failed."""
    logger = logging.getLogger("bench.table2.grid")
    logger.setLevel(logging.INFO)
    logger.propagate = False
    for h in list(logger.handlers):
        h.close()
        logger.removeHandler(h)
    out.mkdir(parents=True, exist_ok=True)
    handler = logging.FileHandler(out / "table2.log")
    handler.setFormatter(logging.Formatter("%(asctime)s %(message)s"))
    logger.addHandler(handler)
    return logger


def note_session(out: Path, event: str, **fields) -> None:
    """Append one line to out/sessions.jsonl (one small write, flushed to disk)."""
    line = json.dumps({"event": event, "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "pid": os.getpid(), **fields})
    with open(out / SESSIONS, "a", encoding="utf-8") as f:
        f.write(line + "\n")
        f.flush()
        os.fsync(f.fileno())


def write_freeze(out: Path, code: str) -> None:
    """out/environment-freeze-<code version>.txt: every installed package's version (``pip
    freeze``, bench itself excluded), to rebuild this environment with ``PIP_CONSTRAINT`` and
    resume the grid at the same code version elsewhere. Best effort: without pip, nothing."""
    try:
        frozen = subprocess.run([sys.executable, "-m", "pip", "freeze", "--exclude-editable"], capture_output=True,
                                text=True, timeout=120, check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return
    atomic_write_text(out / FREEZE.format(code=code), frozen)


def read_sessions(out: Path) -> list[dict]:
    """The lines of out/sessions.jsonl (unreadable lines skipped)."""
    path = out / SESSIONS
    if not path.is_file():
        return []
    rows = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            rows.append(json.loads(line))
        except ValueError:
            continue
    return rows


def run_grid(specs: Sequence[RunSpec], store: RunStore, parallel: DictConfig, out: Path,
             environment: dict | None = None, store_settings: DictConfig | dict | None = None) -> list[dict]:
    """Every run's runs.csv row, in the order of `specs`; runs not in the store are done now.
    `environment` (code and package versions) goes into the session's start line;
    `store_settings` (the grid's ``store`` section; default: the one beside `parallel` in its
    config) lets every worker recompute the code version and refuse a mismatch.

    Raises:
        BenchError: another grid holds the results folder's lock (from any machine), or the
            backend cannot start (its optional extra missing).
    """
    glog = _grid_log(out)
    rows: dict[str, dict] = {}
    stale_s = float(parallel.get("stale_s", STALE_S))
    with store.locked(stale_s=stale_s) as token:
        stale = store.clean_staging(stale_s)
        todo = [s for s in specs if not store.is_complete(s.key)]
        for s in specs:
            if store.is_complete(s.key):
                rows[s.key] = row_of(store.result(s.key), s.key)
        glog.info("grid: %d runs, %d cached, %d to do (%d stale attempts removed)",
                  len(specs), len(specs) - len(todo), len(todo), stale)
        # the bar's unit, said once: a run of budget K takes at most K + 1 roll-outs (its start, then K)
        weight = f" (at most {sum(s.max_rollouts for s in todo)} roll-outs: each run's start + K)" if todo else ""
        print(f"table2: {len(specs)} runs, {len(specs) - len(todo)} cached, {len(todo)} to do{weight}; "
              f"logs in {store.root}/<key>/run.log and {out / 'table2.log'}", file=sys.stderr, flush=True)
        if todo:
            note_session(out, "start", runs=len(specs), cached=len(specs) - len(todo), todo=len(todo),
                         n_jobs=int(parallel.n_jobs), backend=str(parallel.backend), **(environment or {}))
            write_freeze(out, str((environment or {}).get("code_version", "unknown")))
            settings = _store_settings(parallel, store_settings)
            _execute(order_longest_first(todo), store, parallel, rows, glog, out, token, settings)
    return [rows[s.key] for s in specs]


def _store_settings(parallel: DictConfig, given: DictConfig | dict | None) -> dict | None:
    """The grid's store settings as plain data (given, or the ``store`` beside ``parallel``)."""
    if given is None:
        parent = parallel._get_parent() if isinstance(parallel, DictConfig) else None
        given = parent.get("store") if isinstance(parent, DictConfig) else None
    if given is None:
        return None
    plain = OmegaConf.to_container(given, resolve=True) if isinstance(given, DictConfig) else dict(given)
    return plain if isinstance(plain, dict) else None


def _task(spec: RunSpec, store: RunStore, parallel: DictConfig, token: str, settings: dict | None) -> RunTask:
    timeout = parallel.get("run_timeout_s")
    return RunTask(spec, str(store.root.resolve()), token, int(parallel.progress_every), grid_pid=os.getpid(),
                   grid_host=HOST, run_timeout_s=None if timeout is None else float(timeout), store=settings,
                   numba_cache_dir=None if parallel.get("numba_cache_dir") is None else str(parallel.numba_cache_dir),
                   stale_s=float(parallel.get("stale_s", STALE_S)))


def _execute(todo: list[RunSpec], store: RunStore, parallel: DictConfig, rows: dict[str, dict],
             glog: logging.Logger, out: Path, token: str, settings: dict | None) -> None:
    from bench.table2.backends import make_backend, record_lost

    bar = _Bar(store, token, {s.key: s.max_rollouts for s in todo}, float(parallel.refresh_s), len(rows))
    tasks = [_task(s, store, parallel, token, settings) for s in todo]
    t0 = time.perf_counter()
    backend = None
    failures: list[tuple[RunSpec, str]] = []
    try:
        backend = make_backend(parallel, out)
        for task in tasks:
            backend.submit(task)
        for outcome in backend.as_completed():
            spec = outcome.task.spec
            row = outcome.row
            if row is None:  # the worker could not say: record it for the run
                row = record_lost(store, outcome.task, str(outcome.error), round(time.perf_counter() - t0, 1))
            rows[spec.key] = row
            failed = row["status"] == FAILED
            bar.finished(spec.key, failed)
            if failed:
                failures.append((spec, str(row["reason"])))
                glog.info("FAILED %s key=%s: %s", spec.label, spec.key, row["reason"])
                bar.bar.write(f"table2: {spec.label} failed: {row['reason']} "
                              f"(log: {store.root}/.failed/{spec.key}/run.log)", file=sys.stderr)  # beside the bar
            else:
                glog.info("done %s key=%s F_best=%s feasible_best=%s status=%s %.1f s", spec.label, spec.key,
                          row["F_best"], row["feasible_best"], row["status"], row["wall_s"])
    except BaseException:
        if backend is not None:
            backend.cancel()
        raise
    finally:
        interrupted = sys.exc_info()[0] is not None  # leaving by an exception (Ctrl-C, SIGTERM, a backend's failure)
        if backend is not None:
            backend.close()
        bar.close()
        done = [rows[s.key] for s in todo if s.key in rows]
        elapsed = time.perf_counter() - t0
        n_roll = sum(int(r["n_evaluations"] or 0) for r in done)
        line = (f"executed {len(done)} runs, {n_roll} roll-outs in {elapsed:.1f} s "
                f"({n_roll / elapsed if elapsed > 0 else 0:.2f} roll-outs/s with n_jobs={parallel.n_jobs}, "
                f"backend {parallel.backend})")
        glog.info(line)
        print(f"table2: {line}", file=sys.stderr, flush=True)
        extra = {**({"failed": len(failures)} if failures else {}), **({"interrupted": True} if interrupted else {})}
        note_session(out, "end", executed=len(done), rollouts=n_roll, wall_s=round(elapsed, 1), **extra)
    missing = [s for s in todo if s.key not in rows]
    for s in missing:  # a backend that lost a run without a word: never let a run vanish silently
        rows[s.key] = failed_row(s, "no result returned by the backend", 0.0)
        failures.append((s, "no result returned by the backend"))
    if failures:
        summary = f"{len(failures)} of {len(todo)} runs failed; the next launch retries only them:"
        glog.info(summary)
        print(f"table2: {summary}", file=sys.stderr)
        for spec, reason in failures:
            glog.info("  %s: %s", spec.label, reason)
            print(f"  {spec.label}: {reason}", file=sys.stderr)
        sys.stderr.flush()


def failed_count(rows: Sequence[dict]) -> int:
    """Runs of the grid whose status is failed (the exit status of ``make table2`` is non-zero
    when there are any)."""
    return sum(1 for r in rows if r.get("status") == FAILED)
