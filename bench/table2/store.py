"""The run cache: one folder per run key, written atomically, resumable.

Layout under ``out/runs/``::

    <key>/               a finished run (never partial): result.json, history.csv, config.yaml,
                         run.log, trajectory.csv.gz, trajectory_best.csv.gz, complete.json
    .staging/<key>.<token>/   a run in progress (token = one grid invocation), with owner.json
                         (host, pid, token of the process writing it); renamed to <key>/ when
                         complete. The next invocation deletes it only if its owner is on the
                         same host and dead, or on another host and silent for ``stale_s``
    .failed/<key>/       the last failed attempt of a run (reason.json, run.log); retried by the
                         next invocation, removed once the run succeeds

A run folder counts only with its ``complete.json`` marker, which is written last; the folder
is renamed into place in one ``os.rename`` (atomic on POSIX), so a kill at any instant leaves
either no folder or a complete one. Files written outside the run folders (runs.csv, tables,
figures) go through `bench.atomic` (temporary file and rename).

Several machines may share the store (a shared filesystem): commits and failures are renames
within ``runs/``; the grid's lock (``runs/.lock``) is a file created exclusively, holding its
owner's host, pid and token and a heartbeat the owner rewrites every few seconds, so that a
second grid is refused from any machine while the owner lives (on its host: its pid exists;
elsewhere: its heartbeat is younger than ``stale_s``).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import socket
import tempfile
import threading
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

from bench.atomic import atomic_write_text
from bench.errors import BenchError

COMPLETE = "complete.json"
RESULT = "result.json"
REASON = "reason.json"
PROGRESS = "progress"
STAGING = ".staging"
FAILED = ".failed"
LOCK = ".lock"
OWNER = "owner.json"
STALE_S = 300.0  # a lock or staging folder of another host without a heartbeat for this long is abandoned


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class RunStore:
    """The cache of runs under ``root`` (``out/runs``), keyed by `bench.table2.grid.RunSpec.key`."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)

    # -- finished runs -------------------------------------------------------------------
    def run_dir(self, key: str) -> Path:
        """The folder of a finished run."""
        return self.root / key

    def is_complete(self, key: str) -> bool:
        """A finished run (its folder has the completion marker)."""
        return (self.run_dir(key) / COMPLETE).is_file()

    def result(self, key: str) -> dict:
        """A finished run's result.json."""
        return json.loads((self.run_dir(key) / RESULT).read_text())

    # -- runs in progress ----------------------------------------------------------------
    def staging_root(self) -> Path:
        """Where runs in progress are written."""
        return self.root / STAGING

    def staging_path(self, key: str, token: str) -> Path:
        """The staging folder of invocation `token`'s attempt at run `key` (it may not exist)."""
        return self.staging_root() / f"{key}.{token}"

    def staging(self, key: str, token: str, pid: int | None = None) -> Path:
        """A fresh staging folder for one attempt at a run, holding only its owner.json (this
        host, `pid` (default: this process), `token`): created under a temporary name and
        renamed, so that a staging folder never lacks its owner."""
        path = self.staging_path(key, token)
        if path.exists():
            shutil.rmtree(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".new-{key}."))
        (tmp / OWNER).write_text(json.dumps(this_owner(token, pid)) + "\n")
        os.rename(tmp, path)
        return path

    def commit(self, staging: Path, key: str, marker: dict) -> bool:
        """Mark `staging` complete and move it into place as the run's folder.

        Returns False (and discards `staging`) when a complete folder for `key` already exists
        (another worker finished the same run first): a run is never stored twice.
        """
        marker_path = staging / COMPLETE
        marker_path.write_text(json.dumps(marker, indent=2) + "\n")
        for f in staging.iterdir():
            with open(f, "rb") as fh:
                os.fsync(fh.fileno())
        _fsync_dir(staging)
        target = self.run_dir(key)
        if target.exists() and not self.is_complete(key):
            shutil.rmtree(target)  # an incomplete folder (not written by this module): redo
        try:
            os.rename(staging, target)
        except OSError:
            if self.is_complete(key):
                shutil.rmtree(staging, ignore_errors=True)
                return False
            raise
        _fsync_dir(self.root)
        shutil.rmtree(self.root / FAILED / key, ignore_errors=True)
        return True

    def fail(self, staging: Path, key: str, reason: dict) -> None:
        """Keep a failed attempt (its log and reason) under .failed/<key>, replacing an older one."""
        (staging / REASON).write_text(json.dumps(reason, indent=2) + "\n")
        (staging / PROGRESS).unlink(missing_ok=True)
        target = self.root / FAILED / key
        target.parent.mkdir(parents=True, exist_ok=True)
        if target.exists():
            shutil.rmtree(target)
        os.rename(staging, target)

    def lost(self, key: str, token: str, reason: dict) -> None:
        """Record a failed attempt whose process could not do it (killed, timed out, its
        machine gone): its staging folder (if any) is moved to .failed/<key> with `reason`; a
        reason this attempt already left there (its supervisor's, more precise) is kept."""
        staging = self.staging_path(key, token)
        if staging.is_dir():
            with contextlib.suppress(OSError):
                self.fail(staging, key, reason)
            return
        earlier = self.failure(key)
        if earlier is not None and earlier.get("token") == token:
            return
        path = self.staging(key, token)
        with contextlib.suppress(OSError):
            self.fail(path, key, reason)

    def failure(self, key: str) -> dict | None:
        """The reason of a run's last failed attempt, or None."""
        path = self.root / FAILED / key / REASON
        return json.loads(path.read_text()) if path.is_file() else None

    def clean_staging(self, stale_s: float = STALE_S) -> int:
        """Delete the staging folders of attempts whose process died; the count. A folder is
        stale when it has no owner.json (not written by this module, or a half-made one), when
        its owner is on this host and its process is gone, or when its owner is on another
        host and the folder has had no heartbeat (owner.json or progress touched) for
        `stale_s`: a run in flight on another machine keeps its folder."""
        root = self.staging_root()
        if not root.is_dir():
            return 0
        stale = [p for p in root.iterdir() if p.is_dir() and not staging_alive(p, stale_s)]
        for path in stale:
            shutil.rmtree(path, ignore_errors=True)
        return len(stale)

    def progress(self, token: str) -> dict[str, int]:
        """key -> roll-outs so far, for the runs of invocation `token` in progress."""
        out: dict[str, int] = {}
        root = self.staging_root()
        if not root.is_dir():
            return out
        for path in root.glob(f"*.{token}/{PROGRESS}"):
            with contextlib.suppress(OSError, ValueError):
                out[path.parent.name.rsplit(".", 1)[0]] = int(path.read_text() or 0)
        return out

    def lock_path(self) -> Path:
        """The grid's lock file."""
        return self.root / LOCK

    def lock_owner(self) -> dict | None:
        """The lock's content (host, pid, token, heartbeat), or None when nobody holds it."""
        try:
            data = json.loads(self.lock_path().read_text())
        except (OSError, ValueError):
            return None
        return data if isinstance(data, dict) else None

    @contextlib.contextmanager
    def locked(self, token: str | None = None, stale_s: float = STALE_S,
               heartbeat_s: float | None = None) -> Iterator[str]:
        """Hold the folder's lock: one grid at a time per results folder, from any machine
        sharing it. Yields the lock's token (the grid's workers check it to know their grid
        is alive). A thread rewrites the heartbeat every `heartbeat_s` (default stale_s / 10).

        Raises:
            BenchError: a live owner holds the lock (on this host: its process exists; on
                another: its heartbeat is younger than `stale_s`).
        """
        self.root.mkdir(parents=True, exist_ok=True)
        token = token or f"{os.getpid()}-{uuid.uuid4().hex[:8]}"
        path = self.lock_path()
        owner = this_owner(token)
        for _ in range(5):
            tmp = path.with_name(f"{path.name}.new-{token}")
            tmp.write_text(json.dumps({**owner, "heartbeat": time.time()}) + "\n")
            try:
                os.link(tmp, path)  # an exclusive create with its content (atomic, NFS included)
            except FileExistsError:
                held = self.lock_owner()
                if _lock_held(path, held, stale_s):
                    raise BenchError(f"{self.root}: another table2 grid is running on this folder ({path} is locked "
                                     f"by {_who(path, held)}; remove the file if you are sure it is not)") from None
                _take_over(path, held)
                continue
            finally:
                tmp.unlink(missing_ok=True)
            break
        else:
            raise BenchError(f"{self.root}: could not take the lock {path}")
        stop = threading.Event()
        period = heartbeat_s if heartbeat_s is not None else max(0.5, min(10.0, stale_s / 10))

        def beat() -> None:
            while not stop.wait(period):
                if (self.lock_owner() or {}).get("token") != token:
                    return  # taken from us (removed by hand): nothing to refresh
                with contextlib.suppress(OSError):
                    atomic_write_text(path, json.dumps({**owner, "heartbeat": time.time()}) + "\n")

        thread = threading.Thread(target=beat, name="table2-lock-heartbeat", daemon=True)
        thread.start()
        try:
            yield token
        finally:
            stop.set()
            thread.join()
            if (self.lock_owner() or {}).get("token") == token:
                with contextlib.suppress(FileNotFoundError):
                    path.unlink()


HOST = socket.gethostname()


def this_owner(token: str, pid: int | None = None) -> dict:
    """Who holds a lock or writes a staging folder: host, pid (default: this process), the
    process's start time (to tell a reused pid), token."""
    pid = os.getpid() if pid is None else int(pid)
    return {"host": HOST, "pid": pid, "start": process_start(pid), "token": token}


def process_start(pid: int) -> str:
    """The start time of process `pid` in clock ticks since boot (Linux /proc; "" elsewhere)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return ""
    return stat.rpartition(")")[2].split()[19]


def pid_alive(pid: int, start: str = "") -> bool:
    """Process `pid` exists on this host (and, if `start` is known, is the same process)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # another user's process: it exists
    if start:
        now = process_start(pid)
        return now == "" or now == start
    return True


def owner_alive(owner: dict, age_s: float, stale_s: float = STALE_S) -> bool:
    """An owner holds on: on this host, its process exists; on another host, the heartbeat
    (a file's age, `age_s`) is younger than `stale_s`."""
    if owner.get("host") == HOST:
        return pid_alive(int(owner.get("pid") or 0), str(owner.get("start") or ""))
    return age_s < stale_s


def _age(path: Path) -> float:
    try:
        return max(0.0, time.time() - path.stat().st_mtime)
    except OSError:
        return float("inf")


def staging_alive(path: Path, stale_s: float = STALE_S) -> bool:
    """A staging folder of a run still in flight (see `RunStore.clean_staging`)."""
    try:
        owner = json.loads((path / OWNER).read_text())
    except (OSError, ValueError):
        return False
    age = min(_age(path / OWNER), _age(path / PROGRESS), _age(path))
    return isinstance(owner, dict) and owner_alive(owner, age, stale_s)


def heartbeat(staging: Path) -> None:
    """Show that a staging folder's run is alive (its owner.json touched)."""
    with contextlib.suppress(OSError):
        os.utime(staging / OWNER)


def _lock_held(path: Path, held: dict | None, stale_s: float) -> bool:
    """A lock file whose owner is alive. A file that is not this module's (an older grid's
    bare pid) holds while that pid lives on this host, or while it is younger than a few seconds."""
    if held is not None:
        return owner_alive(held, _age(path), stale_s)
    try:
        text = path.read_text().strip()
    except OSError:
        return False
    if text.isdigit():
        return pid_alive(int(text))
    return _age(path) < 10.0


def _who(path: Path, held: dict | None) -> str:
    if held is None:
        return f"'{path.read_text().strip()[:40]}'" if path.exists() else "another process"
    return f"pid {held.get('pid')} on {held.get('host')}"


def _take_over(path: Path, judged: dict | None) -> None:
    """Remove the lock judged stale (`judged`), unless another process replaced it meanwhile:
    it is renamed away first (one process wins), checked, and put back if it changed."""
    aside = path.with_name(f"{path.name}.stale-{uuid.uuid4().hex[:8]}")
    try:
        os.rename(path, aside)
    except FileNotFoundError:
        return
    try:
        moved = json.loads(aside.read_text())
    except (OSError, ValueError):
        moved = None
    if judged is not None and moved is not None and moved.get("token") != judged.get("token"):
        with contextlib.suppress(OSError):
            os.link(aside, path)  # a new owner took it meanwhile: give it back (fails if yet another did)
    with contextlib.suppress(OSError):
        aside.unlink()


def write_progress(staging: Path, n: int) -> None:
    """Note a run's roll-out count for the grid's progress bar (a tiny atomic write)."""
    tmp = staging / f".{PROGRESS}.tmp"
    tmp.write_text(str(int(n)))
    os.replace(tmp, staging / PROGRESS)
