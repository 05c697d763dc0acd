"""The summary a sweep (``python -m bench -m ...``, Hydra's multirun) prints at its end.

`SweepSummary`, a Hydra callback (``hydra.callbacks`` in ``conf/config.yaml``), prints one line
per job once every job has returned: its number, its overrides, F_initial, F_best, I (the
improvement, as the tables give it) and the run's status. It reads what each job wrote (its
``.hydra/overrides.yaml`` and ``result.json`` under the sweep folder), so it summarizes the
jobs of any launcher, in this process or elsewhere (joblib, submitit); a job without a
``result.json`` is listed as failed. Only the jobs of this sweep are listed (a reused ``hydra.sweep.dir`` may hold older
ones). Hydra calls it only when every job completed: a failed job ends the sweep with its error.
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

RESULT = "result.json"  # bench.results.RESULT (not imported: the callback loads before any run)
OVERRIDES = Path(".hydra") / "overrides.yaml"
HEADER = ("job", "overrides", "F_initial", "F_best", "I", "status")


@dataclass
class Job:
    """One job of the sweep, as its folder shows it."""

    folder: Path
    overrides: list[str]
    result: dict[str, Any] | None

    def row(self) -> tuple[str, ...]:
        name = self.folder.name
        over = " ".join(self.overrides) or "(none)"
        r = self.result
        if r is None:
            return name, over, "-", "-", "-", f"failed (no {RESULT})"
        evaluated_only = r.get("optimizer") == "none"
        imp: Any = r.get("improvement")
        i = f"{100 * imp:.1f} %" if _finite(imp) and not evaluated_only else "-"
        f_best = "-" if evaluated_only else _f(r.get("F_best"), r.get("feasible_best"))
        return name, over, _f(r.get("F_initial"), r.get("feasible_initial")), f_best, i, str(r.get("status", "?"))


def _finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value)


def _f(value: Any, feasible: Any) -> str:
    if not _finite(value):
        return "-"
    return f"{float(value):.2f}" + ("" if feasible else " (infeasible)")


def _order(folder: Path) -> tuple[int, int | str]:
    return (0, int(folder.name)) if folder.name.isdigit() else (1, folder.name)


def collect(sweep_dir: Path, since: float = -math.inf) -> list[Job]:
    """The jobs under `sweep_dir` that started at or after `since` (a ``time.time()``), in job order."""
    jobs = []
    for marker in sweep_dir.rglob(str(OVERRIDES)):
        folder = marker.parent.parent
        if marker.stat().st_mtime < since - 1.0:  # written by an earlier sweep into the same folder
            continue
        overrides = [str(o) for o in OmegaConf.to_container(OmegaConf.load(marker)) or []]
        try:
            result = json.loads((folder / RESULT).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            result = None
        jobs.append(Job(folder, overrides, result))
    return sorted(jobs, key=lambda j: _order(j.folder))


def table(jobs: list[Job]) -> str:
    """The summary's lines: a header and one aligned row per job."""
    rows = [HEADER, *(j.row() for j in jobs)]
    widths = [max(len(r[c]) for r in rows) for c in range(len(HEADER) - 1)]
    return "\n".join("  ".join(cell.ljust(w) for cell, w in zip(r[:-1], widths, strict=True)) + "  " + r[-1]
                     for r in rows)


class SweepSummary(Callback):
    """Print the sweep's summary at its end (see the module docstring)."""

    def __init__(self) -> None:
        self.sweep_dir: Path | None = None
        self.started = -math.inf

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        self.started = time.time()
        # resolved now: ${now:...} is cached on the config, the folder the launcher then uses
        self.sweep_dir = Path(str(OmegaConf.select(config, "hydra.sweep.dir"))).absolute()

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        sweep_dir = self.sweep_dir or Path(str(OmegaConf.select(config, "hydra.sweep.dir"))).absolute()
        jobs = collect(sweep_dir, self.started) if sweep_dir.is_dir() else []
        n_failed = sum(j.result is None for j in jobs)
        head = f"sweep: {len(jobs)} job{'s' * (len(jobs) != 1)} in {sweep_dir}"
        head += f", {n_failed} without a result" if n_failed else ""
        sys.stderr.flush()  # the last progress bar first
        print(head + (":\n" + table(jobs) if jobs else ""), flush=True)
