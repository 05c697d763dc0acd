"""Where the grid's runs execute: one small interface over loky, Dask, submitit (Slurm) and Ray.

The runner (`bench.table2.runner`) has one loop: plan, submit every `RunTask`, collect the
outcomes as they complete (commit, row, progress), summarize. A backend is what it submits to:

    backend = make_backend(parallel, out)   # parallel.backend: loky | dask | submitit | ray | sequential
    backend.submit(task)                    # queue one run
    for outcome in backend.as_completed():  # Outcome(task, row) or Outcome(task, error=...)
        ...
    backend.cancel()                        # Ctrl-C: drop what has not ended
    backend.close()                         # release pools, clusters, connections

Each engine is used through its own futures API: loky's ``ProcessPoolExecutor``,
``dask.distributed``'s ``Client.submit`` and ``as_completed``, submitit's job arrays
(``map_array``, ``job.result``), ``ray.remote`` and ``ray.wait``. None schedules anything
itself; the submitit backend on ``cluster=local`` only keeps ``n_jobs`` jobs at a time, since
submitit's local executor would start them all at once.

Every backend but ``sequential`` executes `supervise(task)` in its worker (a loky process, a Dask
worker thread, a submitit job, a Ray task). The supervisor:

1. recomputes the code version on its machine and refuses a run keyed by another one;
2. starts the run in a process of its own, ``python -m bench.table2.worker``, with the same
   environment on every backend (one BLAS/OpenMP/numba thread, a node-local ``NUMBA_CACHE_DIR``);
3. watches it: past ``parallel.run_timeout_s`` it kills it; when the grid that launched it is
   gone it kills it and drops its staging folder; it touches the run's heartbeat;
4. returns the run's row, or a failed row naming what happened (killed by a signal, timed
   out, preempted), the attempt kept under ``runs/.failed/<key>/``.

One process per run is what contains every fault to its run whatever the engine: a thread
(Dask) cannot be stopped, C code (MuJoCo, NLopt) cannot be interrupted, and a process pool that
loses a worker (loky) fails every task in flight. It costs the start of a Python process per run
(imports, numba's cache), measured by ``python -m bench.perf scaling=1`` (docs/distributed.md).
A backend's own failure (a Dask worker or a Ray worker that died, a Slurm job that ended without
a result) is an `Outcome` with an ``error``; the runner records it as the run's failure.
"""

from __future__ import annotations

import importlib
import json
import logging
import math
import os
import pickle
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from bench.errors import BenchError
from bench.table2.store import HOST, RunStore, heartbeat, pid_alive
from bench.table2.worker import ORPHAN_EXIT, RunTask, execute, failed_row

BACKENDS = ("loky", "dask", "submitit", "ray", "sequential")
#: The environment of every run's process, on every backend: one thread for BLAS, OpenMP, numba
#: (one run = one core; and a thread count never changes a result from one backend to another).
THREADS_ENV = {name: "1" for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                                      "BLIS_NUM_THREADS", "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS",
                                      "NUMBA_NUM_THREADS")}
POLL_S = 1.0  # the supervisor's look at its run: timeout, grid alive, heartbeat
AUTO = "auto"


@dataclass
class Outcome:
    """A run that ended: its row (a failed row included) when its supervisor returned one, or
    else `error`, what happened to the worker that had it (the runner records it as a failure)."""

    task: RunTask
    row: dict | None = None
    error: str | None = None


# -- the supervisor: in a backend's worker, on any machine --------------------------------------

NETWORK_FS = {"nfs", "nfs4", "cifs", "smb3", "smbfs", "lustre", "gpfs", "beegfs", "ceph", "cephfs", "glusterfs",
              "fuse.glusterfs", "fuse.sshfs", "fuse.cephfs", "panfs", "afs", "9p", "fuse.juicefs", "wekafs"}


def filesystem_type(path: Path) -> str:
    """The type of the filesystem holding `path` (Linux: /proc/mounts; "" elsewhere)."""
    try:
        mounts = Path("/proc/mounts").read_text().splitlines()
    except OSError:
        return ""
    target, best, kind = str(Path(path).resolve()), -1, ""
    for line in mounts:
        fields = line.split()
        if len(fields) < 3:
            continue
        point = fields[1].replace("\\040", " ")
        if (target == point or target.startswith(point.rstrip("/") + "/")) and len(point) > best:
            best, kind = len(point), fields[2]
    return kind


def numba_cache_dir(setting: str | None) -> str | None:
    """NUMBA_CACHE_DIR for the runs of this machine. ``auto``: numba's default (beside the
    sources) when they are on a local disk, a node-local ``<tmp>/bench-numba-<uid>`` when they
    are on a network filesystem (numba's cache is not safe to share between machines, which may
    compile for different CPUs); None: numba's default; else the folder given."""
    if setting is None:
        return None
    if str(setting) != AUTO:
        return str(setting)
    from bench.config import PROJECT_DIR

    if filesystem_type(PROJECT_DIR) not in NETWORK_FS:
        return None
    return str(Path(tempfile.gettempdir()) / f"bench-numba-{os.getuid() if hasattr(os, 'getuid') else 'user'}")


def run_environment(task: RunTask) -> dict[str, str]:
    """The environment of a run's process: this worker's, with `THREADS_ENV`, the node-local
    numba cache (unless NUMBA_CACHE_DIR is set already) and this process's extra import paths
    (``PYTHONPATH``, a plugin's folder) first on ``PYTHONPATH``."""
    env = dict(os.environ)
    env.update(THREADS_ENV)
    cache = numba_cache_dir(task.numba_cache_dir)
    if cache and "NUMBA_CACHE_DIR" not in os.environ:
        env["NUMBA_CACHE_DIR"] = cache
    installed = tuple(str(Path(p).resolve()) for p in {sys.prefix, sys.base_prefix, sys.exec_prefix})
    extra = []
    for entry in sys.path:
        path = str(Path(entry or os.getcwd()).resolve())
        if path not in extra and not path.startswith(installed):
            extra.append(path)
    if env.get("PYTHONPATH"):
        extra.append(env["PYTHONPATH"])
    if extra:
        env["PYTHONPATH"] = os.pathsep.join(extra)
    return env


_VERSIONS: dict[str, tuple[tuple, str]] = {}


def _signature(root: Path, store: dict) -> tuple:
    """What the code version depends on, cheaply: every file's size and mtime under the project's
    code and configs, and the package versions (the version is recomputed when it changes)."""
    from bench.table2.version import package_versions

    tops = [root / "bench", root / "plugins", root / "conf", *(root / str(r) for r in store.get("code_roots", []))]
    stats = []
    for top in tops:
        if not top.exists():
            continue
        for path in sorted(top.rglob("*")) if top.is_dir() else [top]:
            if "__pycache__" in path.parts or path.suffix in (".pyc", ".nbi", ".nbc"):
                continue
            st = path.stat()
            stats.append((str(path), st.st_size, st.st_mtime_ns))
    return tuple(stats), tuple(sorted(package_versions(store.get("packages", [])).items()))


def local_code_version(store: dict) -> str:
    """This machine's code version for the grid's ``store`` settings (`bench.table2.version`),
    recomputed only when a file or a package version changed since the last run here."""
    from bench.config import PROJECT_DIR
    from bench.table2.version import code_version

    key = json.dumps(store, sort_keys=True)
    signature = _signature(PROJECT_DIR, store)
    cached = _VERSIONS.get(key)
    if cached is not None and cached[0] == signature:
        return cached[1]
    version = code_version(PROJECT_DIR, OmegaConf.create(store))
    _VERSIONS[key] = (signature, version)
    return version


def code_mismatch(task: RunTask) -> str | None:
    """Why this worker must refuse the run (its code version differs from the run's), or None."""
    if not task.store or str(task.store.get("code_version", AUTO)) != AUTO:
        return None  # pinned (store.code_version=NAME): the user vouches for the code
    from bench.config import PROJECT_DIR

    mine = local_code_version(task.store)
    if mine == task.spec.code_version:
        return None
    return (f"code version mismatch: the worker on {HOST} ({PROJECT_DIR}) has code version {mine}, the run is keyed by "
            f"{task.spec.code_version}: every worker must run the grid's checkout and package versions "
            "(docs/distributed.md)")


class _GridWatch:
    """Is the grid that launched a run still there? On its host: its pid exists. Elsewhere: the
    store's lock still carries the grid's token and its heartbeat changed within ``stale_s``
    (timed here, so that clocks of different machines never matter)."""

    def __init__(self, task: RunTask, store: RunStore) -> None:
        self.task, self.store = task, store
        self.last: Any = None
        self.since = time.monotonic()

    def gone(self) -> bool:
        if self.task.grid_host == HOST:
            return not pid_alive(self.task.grid_pid)
        owner = self.store.lock_owner()
        if owner is None or owner.get("token") != self.task.token:
            return True
        if owner.get("heartbeat") != self.last:
            self.last, self.since = owner.get("heartbeat"), time.monotonic()
            return False
        return time.monotonic() - self.since > self.task.stale_s


_PREEMPTED = threading.Event()


def describe_exit(returncode: int) -> str:
    """Why a run's process ended without a row."""
    if returncode < 0:
        try:
            name = signal.Signals(-returncode).name
        except ValueError:
            name = f"signal {-returncode}"
        hint = " (out of memory, or killed by hand)" if -returncode == signal.SIGKILL else ""
        return f"killed: the run's process was ended by {name} mid-run{hint}"
    if returncode == ORPHAN_EXIT:
        return "abandoned: the run's process lost its supervisor"
    return f"the run's process exited with status {returncode} without a result"


def record_lost(store: RunStore, task: RunTask, reason: str, wall_s: float) -> dict:
    """Keep the attempt of a run that could not report its own failure under .failed/<key> (its
    run.log included) with `reason`; its failed row."""
    spec = task.spec
    store.lost(spec.key, task.token, {"key": spec.key, "label": spec.label, "reason": reason, "token": task.token,
                                      "host": HOST, "wall_s": wall_s})
    return failed_row(spec, reason, wall_s)


def _kill(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
    proc.wait()


def _orphaned_worker_exits(parent: int) -> None:
    """A worker that was the dead grid's child (a loky worker, a LocalCluster's worker: its
    parent changed) ends too, so that nothing of the grid survives it."""
    if os.getppid() != parent:
        os._exit(ORPHAN_EXIT)


def exit_with_grid(grid_pid: int) -> None:
    """A loky worker's initializer: a thread that ends the worker once its parent, the grid
    process, is gone. An idle worker waits on its call queue, whose pipe it holds both ends of,
    so it would never see the grid die (`supervise` covers a worker that is running a run)."""

    def watch() -> None:
        while True:
            _orphaned_worker_exits(grid_pid)
            time.sleep(POLL_S)

    threading.Thread(target=watch, name="bench-exit-with-grid", daemon=True).start()


def supervise(task: RunTask) -> dict:
    """Do one run in a process of its own and watch it (see the module doc); its runs.csv row.
    Safe in any thread (no signal handler is installed) and on any machine sharing the store."""
    spec = task.spec
    store = RunStore(Path(task.runs_root))
    t0 = time.monotonic()
    _PREEMPTED.clear()
    refused = code_mismatch(task)
    if refused:
        return record_lost(store, task, refused, 0.0)
    grid = _GridWatch(task, store)
    parent = os.getppid()
    if grid.gone():  # queued before its grid died: nobody waits for it
        _orphaned_worker_exits(parent)
        return failed_row(spec, "abandoned: the grid that launched it is gone", 0.0)
    tmp = Path(tempfile.mkdtemp(prefix=f"bench-run-{spec.key}-"))
    proc: subprocess.Popen | None = None
    try:
        task_path, row_path = tmp / "task.pkl", tmp / "row.json"
        with open(task_path, "wb") as fh:
            pickle.dump(replace(task, parent_pid=os.getpid()), fh)
        proc = subprocess.Popen([sys.executable, "-m", "bench.table2.worker", str(task_path), str(row_path)],
                                env=run_environment(task), stdin=subprocess.DEVNULL)
        reason = None
        try:
            while True:
                try:
                    returncode = proc.wait(timeout=POLL_S)
                    break
                except subprocess.TimeoutExpired:
                    pass
                elapsed = time.monotonic() - t0
                if task.run_timeout_s is not None and elapsed > task.run_timeout_s:
                    _kill(proc)
                    reason = (f"timeout: the run took longer than parallel.run_timeout_s = {task.run_timeout_s:g} s "
                              "and was killed")
                    break
                if grid.gone():
                    _kill(proc)
                    shutil.rmtree(store.staging_path(spec.key, task.token), ignore_errors=True)
                    _orphaned_worker_exits(parent)
                    return failed_row(spec, "abandoned: the grid that launched it is gone", elapsed)
                heartbeat(store.staging_path(spec.key, task.token))
        except Exception:  # raised into this thread by the engine: submitit's preemption handler
            _kill(proc)
            if not _PREEMPTED.is_set():
                raise
            reason = (f"preempted: the cluster stopped the job after {time.monotonic() - t0:.0f} s (SIGUSR2: a "
                      "preemption, or the job's time limit parallel.slurm.timeout_min); not requeued")
        if reason is None:
            if returncode == 0 and row_path.is_file():
                return json.loads(row_path.read_text())
            reason = describe_exit(returncode)
        return record_lost(store, task, reason, time.monotonic() - t0)
    finally:
        if proc is not None:
            _kill(proc)
        shutil.rmtree(tmp, ignore_errors=True)
        # A run that ended on its own after its grid died (it was about to finish): nobody reads
        # its row, and an idle loky worker would then wait for the next task for ever (it holds
        # both ends of its own call queue's pipe, so the grid's death never reaches it).
        if grid.gone():
            _orphaned_worker_exits(parent)


class Supervisor:
    """`supervise` as the callable of a submitit job, with submitit's ``checkpoint`` hook: on
    SIGUSR2 (Slurm's preemption or time-limit notice) submitit calls it; it returns None (no
    requeue), submitit then raises in the job and `supervise` turns that into a failed row
    whose reason says the job was preempted."""

    def __call__(self, task: RunTask) -> dict:
        return supervise(task)

    def checkpoint(self, *args: Any, **kwargs: Any) -> None:
        _PREEMPTED.set()
        return None


# -- the backends ----------------------------------------------------------------------------

def _first_line(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    return f"{type(err).__name__}: {text[0]}" if text else type(err).__name__


def started(task: RunTask) -> bool:
    """Whether a run that a dead worker took with it had started (its staging folder, its
    failure or its result exist for this invocation): if not, it is submitted again."""
    store = RunStore(Path(task.runs_root))
    failure = store.failure(task.spec.key) or {}
    return (store.staging_path(task.spec.key, task.token).exists() or store.is_complete(task.spec.key)
            or failure.get("token") == task.token)


class Backend:
    """The interface the runner drives (see the module doc)."""

    name = ""

    def __init__(self, parallel: DictConfig, out: Path) -> None:
        self.parallel, self.out = parallel, Path(out)
        self.n_workers = workers(parallel)

    def submit(self, task: RunTask) -> None:
        raise NotImplementedError

    def as_completed(self) -> Iterator[Outcome]:
        raise NotImplementedError

    def cancel(self) -> None:
        """Drop every run that has not ended (their processes are killed)."""

    def close(self) -> None:
        """Release the engine."""


def workers(parallel: DictConfig) -> int:
    """Runs at a time on this machine's backends: ``n_jobs`` as joblib counts it (-1 = every core)."""
    from joblib import effective_n_jobs

    return max(1, int(effective_n_jobs(int(parallel.n_jobs))))


class SequentialBackend(Backend):
    """Every run in the grid process itself, one after the other (debugging; no timeout)."""

    name = "sequential"

    def __init__(self, parallel: DictConfig, out: Path) -> None:
        super().__init__(parallel, out)
        self.todo: deque[RunTask] = deque()

    def submit(self, task: RunTask) -> None:
        self.todo.append(task)

    def as_completed(self) -> Iterator[Outcome]:
        while self.todo:
            task = self.todo.popleft()
            yield Outcome(task, execute(task))

    def cancel(self) -> None:
        self.todo.clear()


class LokyBackend(Backend):
    """A loky process pool on this machine (``n_jobs`` workers). A worker that dies breaks a
    loky pool and fails every run in flight with it: those that had started are failures
    (their reason says so), the others are submitted again to a new pool."""

    name = "loky"

    def __init__(self, parallel: DictConfig, out: Path) -> None:
        super().__init__(parallel, out)
        self.executor: Any = None
        self.futures: dict[Any, RunTask] = {}
        self.pools: dict[Any, Any] = {}  # future -> the pool it was submitted to

    def _pool(self) -> Any:
        if self.executor is None:
            from joblib.externals.loky import ProcessPoolExecutor

            self.executor = ProcessPoolExecutor(max_workers=self.n_workers, initializer=exit_with_grid,
                                                initargs=(os.getpid(),))
        return self.executor

    def submit(self, task: RunTask) -> None:
        pool = self._pool()
        future = pool.submit(supervise, task)
        self.futures[future] = task
        self.pools[future] = pool

    def as_completed(self) -> Iterator[Outcome]:
        from concurrent.futures import FIRST_COMPLETED, wait
        from concurrent.futures.process import BrokenProcessPool

        from joblib.externals.loky.process_executor import ShutdownExecutorError, TerminatedWorkerError

        # A broken pool fails its runs in flight with TerminatedWorkerError or BrokenProcessPool, and
        # the runs still queued with ShutdownExecutorError once it is shut down: a run of either kind
        # that had not started goes to the next pool, not into runs.csv as failed.
        pool_gone = (TerminatedWorkerError, BrokenProcessPool, ShutdownExecutorError)
        while self.futures:
            done, _ = wait(list(self.futures), return_when=FIRST_COMPLETED)
            for future in done:
                task = self.futures.pop(future)
                pool = self.pools.pop(future, None)
                try:
                    row = future.result()
                except pool_gone as err:
                    if pool is not None and pool is self.executor:  # not the new pool its queued runs went to
                        self.executor.shutdown(wait=False, kill_workers=True)
                        self.executor = None
                    if started(task):
                        yield Outcome(task, error=f"its loky worker process died, and the runs in flight on this "
                                                  f"machine with it ({_first_line(err)})")
                    else:
                        self.submit(task)
                except Exception as err:
                    yield Outcome(task, error=_first_line(err))
                else:
                    yield Outcome(task, row)

    def cancel(self) -> None:
        self.futures.clear()
        self.pools.clear()
        self.close()

    def close(self) -> None:
        if self.executor is not None:
            self.executor.shutdown(wait=False, kill_workers=True)
            self.executor = None


def _engine(backend: str, module: str, extra: str) -> Any:
    """A backend's engine, imported; one line saying how to install it when it is missing."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise BenchError(f"parallel.backend={backend} needs {module}: pip install -e '.[{extra}]'") from None


class DaskBackend(Backend):
    """``dask.distributed``: a ``LocalCluster(n_workers=n_jobs, threads_per_worker=1)``, or the
    scheduler at ``parallel.address``. A worker that dies surfaces as ``KilledWorker``; our
    LocalCluster's scheduler retries a task on no other worker (``allowed-failures: 0``), so
    that the run is a failure at once, as on every backend. Runs only queued on a worker that
    died (Dask assigns several to a worker ahead) had not started: they are submitted again."""

    name = "dask"

    def __init__(self, parallel: DictConfig, out: Path) -> None:
        super().__init__(parallel, out)
        dask = _engine("dask", "dask", "dask")
        distributed = _engine("dask", "distributed", "dask")
        self.cluster: Any = None
        address = parallel.get("address")
        if address:
            self.client = distributed.Client(str(address), timeout="60s")
        else:
            # allowed-failures 0: a task whose worker died fails at once (no retry elsewhere)
            with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
                self.cluster = distributed.LocalCluster(n_workers=self.n_workers, threads_per_worker=1, processes=True,
                                                        host="127.0.0.1", dashboard_address=None,
                                                        silence_logs=logging.ERROR)
            self.client = distributed.Client(self.cluster)
        self.pending = distributed.as_completed()
        self.attempts: dict[str, int] = {}
        self.futures: dict[str, Any] = {}
        self.tasks: dict[str, RunTask] = {}

    def submit(self, task: RunTask) -> None:
        self.attempts[task.spec.key] = attempt = self.attempts.get(task.spec.key, 0) + 1
        future = self.client.submit(supervise, task, key=f"bench-run-{task.spec.key}-{task.token}-{attempt}",
                                    pure=False)
        self.futures[str(future.key)], self.tasks[str(future.key)] = future, task
        self.pending.add(future)

    def as_completed(self) -> Iterator[Outcome]:
        from distributed.scheduler import KilledWorker

        for future in self.pending:
            key = str(future.key)
            task = self.tasks.pop(key)
            self.futures.pop(key, None)
            if future.status == "finished":
                yield Outcome(task, future.result())
                continue
            err = future.exception()
            if isinstance(err, KilledWorker) and not started(task):
                self.submit(task)  # only queued on the worker that died: nothing of it ran
            elif isinstance(err, KilledWorker):
                yield Outcome(task, error=f"its Dask worker died mid-run (KilledWorker: the worker process was "
                                          f"killed or ran out of memory; {str(err).splitlines()[0][:200]})")
            else:
                yield Outcome(task, error=f"Dask: {_first_line(err)}" if err else f"Dask: the task {future.status}")

    def cancel(self) -> None:
        if self.futures:
            self.client.cancel(list(self.futures.values()), force=True)
        self.futures.clear()

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


class SubmititBackend(Backend):
    """submitit: one job per run, submitted as a job array (``map_array``, at most
    ``parallel.slurm.array_parallelism`` running at once) on ``parallel.cluster=slurm``; on
    ``cluster=local`` the same jobs on this machine without Slurm, ``n_jobs`` at a time. Job
    folders (pickles, logs) in ``parallel.slurm.folder`` (default ``<out>/submitit``)."""

    name = "submitit"

    def __init__(self, parallel: DictConfig, out: Path) -> None:
        super().__init__(parallel, out)
        submitit = _engine("submitit", "submitit", "slurm")
        slurm: Any = parallel.get("slurm") or OmegaConf.create({})
        self.cluster = str(parallel.get("cluster") or "slurm")
        folder = Path(str(slurm.get("folder") or (self.out / "submitit")))
        self.executor = submitit.AutoExecutor(folder=folder / "%j", cluster=self.cluster)
        timeout_min = int(slurm.get("timeout_min") or 60)
        if parallel.get("run_timeout_s") is not None:  # the job outlives its run's own timeout
            timeout_min = max(timeout_min, math.ceil(float(parallel.run_timeout_s) / 60) + 2)
        params: dict[str, Any] = {"name": "bench-table2", "timeout_min": timeout_min,
                                  "cpus_per_task": int(slurm.get("cpus_per_task") or 1),
                                  "slurm_array_parallelism": int(slurm.get("array_parallelism") or 64)}
        if slurm.get("mem_gb") is not None:
            params["mem_gb"] = float(slurm.mem_gb)
        if slurm.get("partition"):
            params["slurm_partition"] = str(slurm.partition)
        if slurm.get("additional"):
            params["slurm_additional_parameters"] = OmegaConf.to_container(slurm.additional, resolve=True)
        self.executor.update_parameters(**params)
        self.poll_s = float(slurm.get("poll_s") or (0.5 if self.cluster == "local" else 10.0))
        self.queue: deque[RunTask] = deque()
        self.jobs: dict[Any, RunTask] = {}

    def submit(self, task: RunTask) -> None:
        self.queue.append(task)

    def _launch(self) -> None:
        if self.cluster != "local":  # Slurm: the whole queue as one job array
            tasks = list(self.queue)
            self.queue.clear()
            if tasks:
                self.jobs.update(zip(self.executor.map_array(Supervisor(), tasks), tasks, strict=True))
            return
        while self.queue and len(self.jobs) < self.n_workers:
            task = self.queue.popleft()
            self.jobs[self.executor.submit(Supervisor(), task)] = task

    def _failure(self, job: Any, err: BaseException) -> str:
        try:
            state = job.state
        except Exception:  # sacct unreachable
            state = "UNKNOWN"
        what = "preempted: " if "PREEMPT" in str(state).upper() else ""
        return f"{what}its {self.cluster} job {job.job_id} ended {state} without a result ({_first_line(err)[:300]})"

    def as_completed(self) -> Iterator[Outcome]:
        self._launch()
        while self.jobs:
            finished = [job for job in self.jobs if job.done()]
            for job in finished:
                task = self.jobs.pop(job)
                try:
                    yield Outcome(task, job.result())
                except Exception as err:
                    yield Outcome(task, error=self._failure(job, err))
            self._launch()
            if not finished:
                time.sleep(self.poll_s)

    def cancel(self) -> None:
        self.queue.clear()
        for job in list(self.jobs):
            try:
                job.cancel(check=False)
            except Exception:  # scancel unreachable: the jobs see the grid gone and stop
                pass
        self.jobs.clear()


class RayBackend(Backend):
    """Ray: ``ray.remote(num_cpus=1)`` tasks collected with ``ray.wait``, on a local Ray of
    ``n_jobs`` CPUs or the cluster at ``parallel.address`` (``auto``: the one this machine is
    part of). Tasks are never retried (``max_retries=0``): a dead worker is the run's failure."""

    name = "ray"

    def __init__(self, parallel: DictConfig, out: Path) -> None:
        super().__init__(parallel, out)
        ray = _engine("ray", "ray", "ray")
        self.ray = ray
        address = parallel.get("address")
        self.started = not ray.is_initialized()
        if self.started:
            kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
            if address:
                ray.init(address=str(address), **kwargs)
            else:
                ray.init(num_cpus=self.n_workers, object_store_memory=100 * 2**20, **kwargs)
        self.remote = ray.remote(num_cpus=1, max_retries=0)(supervise)
        self.refs: dict[Any, RunTask] = {}

    def submit(self, task: RunTask) -> None:
        self.refs[self.remote.remote(task)] = task

    def as_completed(self) -> Iterator[Outcome]:
        ray = self.ray
        while self.refs:
            done, _ = ray.wait(list(self.refs), num_returns=1)
            task = self.refs.pop(done[0])
            try:
                yield Outcome(task, ray.get(done[0]))
            except ray.exceptions.RayError as err:
                yield Outcome(task, error=f"its Ray worker failed ({_first_line(err)[:300]})")

    def cancel(self) -> None:
        for ref in list(self.refs):
            try:
                self.ray.cancel(ref, force=True)
            except Exception:  # already ended
                pass
        self.refs.clear()

    def close(self) -> None:
        if self.started:
            self.ray.shutdown()


_REGISTRY: dict[str, type[Backend]] = {
    "sequential": SequentialBackend, "loky": LokyBackend, "dask": DaskBackend, "submitit": SubmititBackend,
    "ray": RayBackend,
}


def make_backend(parallel: DictConfig, out: Path) -> Backend:
    """The backend ``parallel.backend`` names, started.

    Raises:
        BenchError: an unknown backend, or one whose optional extra is not installed.
    """
    name = str(parallel.backend)
    if name not in _REGISTRY:
        raise BenchError(f"parallel.backend: expected one of {', '.join(BACKENDS)}, got {name!r}")
    return _REGISTRY[name](parallel, out)
