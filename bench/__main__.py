"""`python -m bench` (the `bench` command): compose the config with Hydra, run one optimizer on
one initial set, and write `result.json`, `history.csv` and `trajectory.csv` in the run
directory (`bench.results`).

    python -m bench optimizer=none init=rall
    python -m bench -m optimizer=cobyla,ags init=r1,rall
    python -m bench --help

Bad input ends with one line on stderr naming the key or file, and exit status 2.
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.errors import HydraException, InstantiationException
from omegaconf import DictConfig
from omegaconf.errors import OmegaConfBaseException

from bench.config import CONF_DIR, composition_error, instantiate_plugin
from bench.errors import BenchError, print_text
from bench.progress import RunProgress
from bench.results import best_outcome, trajectory_frame, write_run

__all__ = ["check_choices", "main", "run", "trajectory_frame", "usage"]  # trajectory_frame: bench.results'


def _warn(message: str) -> None:
    logging.getLogger("bench").warning(message)


def run(cfg: DictConfig) -> dict:
    from bench.optimize import run_optimizer
    from bench.pipeline import build
    from bench.schema import validate_run

    validate_run(cfg)
    out = Path(HydraConfig.get().runtime.output_dir)
    problem, facts = build(cfg)
    optimizer = instantiate_plugin(cfg.optimizer, "optimizer")
    name = HydraConfig.get().runtime.choices.get("optimizer", "optimizer")
    budget = int(cfg.optimizer.budget)  # validated by the schema (and run_optimizer)
    # at most budget + 1 roll-outs (the start and one per call); the bar ends at those that ran
    progress = RunProgress(budget + 1, enabled=name != "none")
    result = run_optimizer(optimizer, problem, seed=int(cfg.seed), budget=cfg.optimizer.budget,
                           on_evaluation=progress)
    progress.close()
    initial = problem.initial or problem.simulate(problem.x0)
    best = best_outcome(problem, result, initial, warn=_warn) if name != "none" and result.feasible_best else None
    summary = write_run(out, problem, result, facts, optimizer=name, init=str(cfg.init.name), initial=initial,
                        best=best)
    margins = ", ".join(f"{k} {v:+.3f}" for k, v in summary["constraints_initial"].items())
    line = (f"{name} init={summary['init']} seed={summary['seed']}: F_initial={summary['F_initial']:.2f} "
            f"({'feasible' if summary['feasible_initial'] else 'infeasible'}; {margins})")
    if name != "none":
        imp = summary["improvement"]
        line += (f" -> F_best={summary['F_best']:.2f} ({'feasible' if summary['feasible_best'] else 'infeasible'}"
                 f"{'' if imp is None else f', I={100 * imp:.1f}%'}) in {summary['n_evaluations']} roll-outs,"
                 f" {summary['wall_s']:.1f} s, status {summary['status']}")
    print(line, flush=True)
    return summary


GROUPS = ("init", "robot", "controller", "solver", "cost", "optimizer")


def check_choices(argv: list[str], conf_dir: Path = CONF_DIR) -> None:
    """Fail in one line on an unknown config-group choice (``optimizer=nope``), looking in the
    project's conf/ and in every ``hydra.searchpath`` folder, before Hydra prints its
    multi-line report."""
    dirs = [conf_dir]
    for arg in argv:
        if arg.startswith("hydra.searchpath="):
            for item in arg.split("=", 1)[1].strip("[]").split(","):
                item = item.strip().strip("'\"")
                if item.startswith("file://"):
                    dirs.append(Path(item[len("file://"):]))
    for arg in argv:
        key, sep, value = arg.lstrip("+~").partition("=")
        if not sep or key not in GROUPS:
            continue
        for choice in value.split(","):
            if not any((d / key / f"{choice}.yaml").is_file() for d in dirs):
                known = sorted({p.stem for d in dirs for p in (d / key).glob("*.yaml") if not p.stem.startswith("_")})
                raise BenchError(f"{key}={choice}: unknown choice (known: {', '.join(known)})")


def usage(conf_dir: Path = CONF_DIR) -> str:
    """The text of ``python -m bench --help``: usage, the config groups and their choices, the
    main keys, examples and what a run writes."""
    choices = {group: sorted(p.stem for p in (conf_dir / group).glob("*.yaml") if not p.stem.startswith("_"))
               for group in GROUPS}
    groups = "\n".join(f"  {group + '=':<12}{', '.join(names)}" for group, names in choices.items())
    return f"""usage: python -m bench [--help] [-m] [KEY=VALUE | GROUP=CHOICE ...]   (or: bench ...)

Run one optimizer on one initial set of the iCub lift and write result.json, history.csv and
trajectory.csv (trajectory_best.csv for the best point) in the run directory
(outputs/<date>/<time>/, or hydra.run.dir=DIR). Arguments are Hydra overrides of
{conf_dir / "config.yaml"}; -m sweeps comma-separated choices (multirun).

config groups (GROUP=CHOICE; configs in {conf_dir}):
{groups}

main keys (KEY=VALUE; every value is checked, see bench/schema.py):
  seed=0                     the optimizer's seed (an integer >= 0)
  optimizer.budget=K         roll-outs the optimizer may ask for (an integer >= 1)
  init.paths=[a.mvnx,...]    with init=files: your own Xsens MVNX recordings
  promp.n_basis=5            ProMP basis functions per reference (>= 2); promp.width, promp.ridge
  task.bounds.waist_z=[0,1]  bounds of the optimized weights (m, lower < upper); task.max_tilt, ...
  controller.dt=0.01         control period (s); robot.timestep=0.001 physics step (s)
  hydra.searchpath=[file://DIR]  add DIR/<group>/<name>.yaml choices (your own plugins)

examples:
  python -m bench optimizer=none init=rall                        # evaluate the initial point only
  python -m bench optimizer=cobyla init=rall optimizer.budget=100 seed=0
  python -m bench -m optimizer=cobyla,ags init=r1,rall             # a sweep
  python -m bench init=files 'init.paths=[a.mvnx,b.mvnx]'          # your own recordings

--cfg job prints the composed config, --hydra-help Hydra's own options. Bad input ends with one
line on stderr ("error: <key>: expected <what>, got <value>") and exit status 2.
"""


def config_file(key: str) -> Path | None:
    """The YAML file that set `key` of a config group (``optimizer._target_`` with
    ``optimizer=ghost`` -> ``<a config folder>/optimizer/ghost.yaml``), searched in Hydra's
    config sources; None for a key of no group, or one the command line set."""
    group = key.split(".")[0].split("[")[0]
    try:
        hydra_cfg = HydraConfig.get()
    except ValueError:
        return None
    overridden = {str(o).lstrip("+~").partition("=")[0] for o in hydra_cfg.overrides.task}
    if group not in GROUPS or key in overridden:
        return None
    choice = hydra_cfg.runtime.choices.get(group)
    for source in hydra_cfg.runtime.config_sources:
        if str(source.schema) == "file":
            path = Path(str(source.path)) / group / f"{choice}.yaml"
            if path.is_file():
                return path
    return None


def _refuse(err: BaseException) -> None:
    """The one line of a refused input, naming the config file of a plugin group's key."""
    line = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
    path = config_file(str(getattr(err, "key", "")))
    print(f"error: {line}" + (f" (set in {path})" if path else ""), file=sys.stderr)


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")
def _hydra_main(cfg: DictConfig) -> None:
    from bench import rundir

    rundir.pending.clear()  # the run directory exists
    try:
        run(cfg)
    except (BenchError, OmegaConfBaseException, InstantiationException) as err:
        rundir.discard(HydraConfig.get().runtime.output_dir)  # a refused run leaves no folder behind
        _refuse(err)
        sys.exit(2)


def main() -> None:
    """The `bench` command (``python -m bench``)."""
    argv = sys.argv[1:]
    if "--help" in argv or "-h" in argv:
        print_text(usage())
        sys.exit(0)
    from bench import rundir

    # Hydra's errors before the task function (an override it cannot apply, a run directory it
    # cannot create) raised to here, rather than printed by Hydra as its multi-line report
    os.environ["HYDRA_FULL_ERROR"] = "1"
    try:
        check_choices(argv)
        _hydra_main()
    except BenchError as err:
        _refuse(err)
        sys.exit(2)
    except (HydraException, OmegaConfBaseException) as err:
        _refuse(composition_error(err))
        sys.exit(2)
    except OSError as err:
        if not rundir.pending:  # not Hydra's mkdir of the run directory: not an input error
            raise
        from bench.schema import SchemaError, _Text

        _refuse(SchemaError("hydra.run.dir", "a folder that can be created",
                            _Text(f"'{err.filename or rundir.pending[0]}' ({err.strerror or err})")))
        sys.exit(2)


if __name__ == "__main__":
    # Run the importable module `bench.__main__`, not this `__main__` copy of it: a Hydra launcher
    # (joblib's loky, submitit) pickles the task function, and cloudpickle pickles a function of
    # `__main__` by value, without the globals its nested class uses (NameError: np in a worker);
    # a function of an importable module is pickled by reference.
    from bench.__main__ import main as _main

    _main()
