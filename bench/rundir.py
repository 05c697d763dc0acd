"""The run directory of ``python -m bench``: a refused input leaves none behind.

Hydra creates a run's directory (``outputs/<date>/<time>/``, or ``hydra.run.dir``) with its
``.hydra/`` before the task function runs, and the task function is where the input is checked
(`bench.schema`, the demonstrations, the plugins). `RunDir`, a Hydra callback (``hydra.callbacks``
in ``conf/config.yaml``), runs between composition and that moment and records what is not
there yet; when the run refuses its input, `discard` removes exactly what the run created: the
files Hydra wrote and the folders that did not exist before. (A callback cannot refuse the run
itself: Hydra turns its exceptions into warnings.)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hydra.core.hydra_config import HydraConfig
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

HYDRA_FILES = ("config.yaml", "hydra.yaml", "overrides.yaml")  # what Hydra writes in <run dir>/.hydra/

_made: dict[Path, dict[str, Any]] = {}  # run dir -> what did not exist before it (`RunDir.on_run_start`)
_sweeps: dict[Path, list[Path]] = {}  # multirun sweep dir -> its folders that did not exist before
pending: list[Path] = []  # the run dir Hydra is about to create (its mkdir's error names hydra.run.dir)


class RunDir(Callback):
    """Record what the run's directory will add (see the module docstring)."""

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        try:
            # the value run_job creates (${now:...} is cached on the config: the same instant)
            run_dir = Path(str(OmegaConf.select(config, "hydra.run.dir"))).absolute()
            name = str(config.hydra.job.name)
        except Exception:  # a run dir that does not resolve is Hydra's to report
            return
        pending[:] = [run_dir]
        job_log = run_dir / f"{name}.log"
        _made[run_dir] = {"dirs": _missing(run_dir), "hydra_dir": not (run_dir / ".hydra").exists(),
                          "log": None if job_log.exists() else job_log}

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        try:
            sweep_dir = Path(str(OmegaConf.select(config, "hydra.sweep.dir"))).absolute()
        except Exception:
            return
        _sweeps[sweep_dir] = _missing(sweep_dir)


def _missing(folder: Path) -> list[Path]:
    """`folder` and its parents that do not exist, deepest first."""
    return [p for p in (folder, *folder.parents) if not p.exists()]


def discard(output_dir: str | Path) -> None:
    """Remove what this run created in and for `output_dir` (a refused run's): Hydra's
    ``.hydra/`` files and job log, and the folders `RunDir` made, each only if it is then empty.
    A directory `RunDir` did not see (a multirun job's, under the sweep folder) loses Hydra's
    files and, when empty, itself; and its sweep folder, when this process made it and it holds
    no other job (only Hydra's multirun.yaml), goes too."""
    out = Path(output_dir).absolute()
    made = _made.pop(out, None)
    if made is None:
        made = {"dirs": [out], "hydra_dir": True, "log": None}
        try:
            made["log"] = out / f"{HydraConfig.get().job.name}.log"
        except ValueError:  # no Hydra config set
            pass
    if made["hydra_dir"]:
        for name in HYDRA_FILES:
            (out / ".hydra" / name).unlink(missing_ok=True)
        _rmdir(out / ".hydra")
    if made["log"] is not None:
        made["log"].unlink(missing_ok=True)
    for folder in made["dirs"]:  # deepest first
        _rmdir(folder)
    sweep = _sweeps.get(out.parent)
    if sweep is not None and not out.exists() and [p.name for p in out.parent.iterdir()] == ["multirun.yaml"]:
        (out.parent / "multirun.yaml").unlink()
        for folder in sweep:
            _rmdir(folder)


def _rmdir(folder: Path) -> None:
    try:
        folder.rmdir()  # only an empty one
    except OSError:
        pass
