"""A grid's store as a small folder to commit, and back: results that outlive the machine.

    python -m bench.table2.bundle export out=outputs/table2 to=docs/results/table2
    python -m bench.table2.bundle restore from=docs/results/table2 out=outputs/table2 [n_jobs=-1]

A grid's store (``<out>/runs/<key>/``) holds per run its result, config, log, roll-out history
and two trajectories: about 0.3 MB a run, too much to commit for 384 runs. What cannot be
recomputed cheaply is much smaller: the runs' results and configs, and their roll-outs
(hours of optimization). `export` writes exactly that, in the layout a reference is read in
(`bench.table2.reference`): ``runs.csv``, ``runs.parquet``, ``history.parquet`` (every roll-out
of the finished runs), ``runs/<key>/{config.yaml,result.json,complete.json}``, and the grid's
``sessions.jsonl`` and environment freezes. A folder exported from a grid that is not done yet
is a grid in progress: nothing in it is partial but the set of runs.

`restore` turns such a folder back into a store that ``make table2`` resumes (it skips every
restored run) and that the report and the videos read: each run's ``history.csv`` from
history.parquet, and its two trajectories re-simulated from the stored weights, which is also
the check that this machine computes what the run computed: a start or a best point whose
re-simulated F differs from the stored one (relative 1e-9, `bench.results.F_MISMATCH_RTOL`)
is not restored, and the command says how many were refused and exits 1
(docs/reproducibility.md says what changes F). Runs already complete in `out` are kept.
"""

from __future__ import annotations

import json
import math
import shutil
import sys
import uuid
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from bench.config import PROJECT_DIR
from bench.errors import BenchError, asks_for_help
from bench.table2.aggregate import (
    HISTORY_KEYS,
    Histories,
    history_frame,
    read_runs_csv,
    runs_frame,
    write_parquet,
    write_runs_csv,
)
from bench.table2.store import COMPLETE, RunStore

RUN_FILES = ("config.yaml", "result.json", COMPLETE)  # per run, what a bundle keeps
SHARED_GLOBS = ("sessions.jsonl", "environment-freeze-*.txt")  # the grid's environment records


def _perturbation(run_dir: Path) -> int:
    """The run's start index (task.x0_perturbation.index; -1: x0 itself)."""
    from omegaconf import OmegaConf

    value = OmegaConf.select(OmegaConf.load(run_dir / "config.yaml"), "task.x0_perturbation.index", default=-1)
    return -1 if value is None else int(value)


def export(out: Path, dest: Path) -> int:
    """Write the bundle of the grid in `out` into `dest` (see the module doc); the runs it holds."""
    from bench.table2.worker import row_of

    store = RunStore(out / "runs")
    keys = sorted(p.name for p in store.root.iterdir() if store.is_complete(p.name)) if store.root.is_dir() else []
    if not keys:
        raise BenchError(f"out={out}: no finished run under {store.root}")
    df = runs_frame([row_of(store.result(k), k) for k in keys], {k: _perturbation(store.run_dir(k)) for k in keys})
    (dest / "runs").mkdir(parents=True, exist_ok=True)
    for key in keys:
        (dest / "runs" / key).mkdir(exist_ok=True)
        for name in RUN_FILES:
            shutil.copy2(store.run_dir(key) / name, dest / "runs" / key / name)
    write_runs_csv(df, dest / "runs.csv")
    write_parquet(df, dest / "runs.parquet")
    write_parquet(history_frame(df, Histories(store)), dest / "history.parquet")
    for pattern in SHARED_GLOBS:
        for path in out.glob(pattern):
            shutil.copy2(path, dest / path.name)
    return len(keys)


def _restore_run(src: Path, out: Path, key: str, history: pd.DataFrame) -> str:
    """One run of the bundle in `src` into the store in `out`: "restored", "kept" (complete
    there already) or why it was refused."""
    from bench.pipeline import build
    from bench.render.replay import run_config
    from bench.results import F_MISMATCH_RTOL, HISTORY, TRAJECTORY, TRAJECTORY_BEST, TRAJECTORY_FORMAT, trajectory_frame

    store = RunStore(out / "runs")
    if store.is_complete(key):
        return "kept"
    run = src / "runs" / key
    result = json.loads((run / "result.json").read_text())
    problem, _ = build(run_config(run))
    outcomes = {}
    for which, x, stored in (("initial", result["x_initial"], result["F_initial"]),
                             ("best", result["x_best"], result["F_best"])):
        outcome = outcomes[which] = problem.simulate(x)
        if not math.isclose(outcome.evaluation.f, float(stored), rel_tol=F_MISMATCH_RTOL):
            return f"F_{which} re-simulated {outcome.evaluation.f:.10g}, stored {float(stored):.10g}"
    staging = store.staging(key, uuid.uuid4().hex[:8])
    for name in RUN_FILES[:2]:
        shutil.copy2(run / name, staging / name)
    history.to_csv(staging / HISTORY, index=False)
    for name, which in ((TRAJECTORY, "initial"), (TRAJECTORY_BEST, "best")):  # as the grid writes them
        trajectory_frame(problem, outcomes[which]).to_csv(staging / f"{name}.csv.gz", index=False,
                                                          float_format=TRAJECTORY_FORMAT)
    marker = json.loads((run / COMPLETE).read_text())
    store.commit(staging, key, {**marker, "restored_from": _provenance(src)})
    return "restored"


def _provenance(src: Path) -> str:
    """The bundle a run was restored from, as its marker records it: relative to the project
    when it lies inside (a committed bundle names no machine's folders), else as given."""
    try:
        return src.resolve().relative_to(PROJECT_DIR.resolve()).as_posix()
    except ValueError:
        return str(src)


def restore(src: Path, out: Path, n_jobs: int = -1) -> dict[str, int]:
    """Restore the bundle in `src` into the store in `out` (see the module doc): counts of
    "restored", "kept" and "refused" runs (a refused run's reason goes to stderr)."""
    from joblib import Parallel, delayed

    if not (src / "runs.csv").is_file():
        raise BenchError(f"from={src}: no runs.csv (export a grid with `python -m bench.table2.bundle export`)")
    runs = read_runs_csv(src / "runs.csv")
    table = pd.read_parquet(src / "history.parquet")
    columns = [c for c in table.columns if c not in HISTORY_KEYS]
    histories = {str(k): g[columns].reset_index(drop=True) for k, g in table.groupby("key", sort=False)}
    keys = [str(k) for k in runs["key"] if (src / "runs" / str(k) / COMPLETE).is_file() and str(k) in histories]
    (out / "runs").mkdir(parents=True, exist_ok=True)
    for pattern in SHARED_GLOBS:
        for path in src.glob(pattern):
            if not (out / path.name).exists():
                shutil.copy2(path, out / path.name)
    outcomes = Parallel(n_jobs=n_jobs)(delayed(_restore_run)(src, out, k, histories[k]) for k in keys)
    counts = {"restored": 0, "kept": 0, "refused": 0}
    for key, outcome in zip(keys, outcomes, strict=True):
        if outcome in counts:
            counts[outcome] += 1
        else:
            counts["refused"] += 1
            print(f"bundle: refused {key}: {outcome}", file=sys.stderr)
    return counts


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m bench.table2.bundle export|restore key=value ...``; the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if asks_for_help(argv, __doc__):
        return 0
    try:
        if not argv or argv[0] not in ("export", "restore"):
            raise BenchError("expected `export out=DIR to=DIR` or `restore from=DIR out=DIR [n_jobs=N]`")
        opts = dict(arg.partition("=")[::2] for arg in argv[1:])
        needed = ("out", "to") if argv[0] == "export" else ("from", "out")
        unknown = set(opts) - {*needed, "n_jobs"}
        if unknown or any(not opts.get(k) for k in needed):
            raise BenchError(f"{argv[0]}: expected {' '.join(f'{k}=DIR' for k in needed)}, got {' '.join(argv[1:])}")
        if argv[0] == "export":
            n = export(Path(opts["out"]), Path(opts["to"]))
            print(f"bundle: exported {n} runs of {opts['out']} into {opts['to']}", file=sys.stderr)
            return 0
        counts = restore(Path(opts["from"]), Path(opts["out"]), int(opts.get("n_jobs", -1)))
    except (BenchError, ValueError) as err:
        print(f"error: {str(err).splitlines()[0]}", file=sys.stderr)
        return 2
    print("bundle: " + ", ".join(f"{v} {k}" for k, v in counts.items()) + f" into {opts['out']}", file=sys.stderr)
    return 1 if counts["refused"] else 0


if __name__ == "__main__":
    raise SystemExit(main())
