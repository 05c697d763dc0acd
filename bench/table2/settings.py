"""The grid's own configuration (conf/table2.yaml) and the split of the command line.

Every override whose key starts with a top-level key of ``conf/table2.yaml`` (``grid``,
``parallel``, ``out``, ``quick``, ``store``, ``figures``, ``report``, ...) is *grid-level*; every
other override is *run-level* and is passed to every run's composition (``conf/config.yaml``).
``quick=true`` applies the ``quick_overrides`` preset first, then the command line's grid-level
overrides, so that ``quick=true grid.seeds=2`` runs 2 seeds.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from hydra import compose, initialize_config_dir
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from bench.config import CONF_DIR, PROJECT_DIR, composition_error
from bench.errors import BenchError
from bench.schema import SchemaError, validate_grid, validate_run

GRID_CONFIG = "table2"
RUN_CONFIG = "config"
__all__ = ["GRID_CONFIG", "GRID_OWNED", "PROJECT_DIR", "RUN_CONFIG", "Settings", "grid_keys", "load_settings",
           "run_config_keys", "split_overrides", "usage"]

#: Run-level keys the grid sets itself: naming them on the command line is an error.
GRID_OWNED = {
    "init": "grid.inits=[...]",
    "optimizer": "grid.optimizers=[...]",
    "seed": "grid.seeds=N (stochastic optimizers) or grid.deterministic_seed=N",
    "optimizer.budget": "grid.budgets.<optimizer>=K",
}


@dataclass(frozen=True)
class Settings:
    """The composed grid config and the run-level overrides for every run."""

    grid: DictConfig
    run_overrides: tuple[str, ...]

    @property
    def out(self) -> Path:
        """The results folder."""
        return Path(str(self.grid.out))


def _key_of(override: str) -> str:
    """The dotted key an override sets (``+a.b=1`` -> ``a.b``, ``controller=weighted`` -> ``controller``)."""
    try:
        parsed = OverridesParser.create().parse_overrides([override])[0]
    except HydraException as err:
        raise BenchError(f"override '{override}': {str(err).splitlines()[0]}") from None
    return parsed.key_or_group


def grid_keys() -> set[str]:
    """The top-level keys of conf/table2.yaml."""
    return set(OmegaConf.load(CONF_DIR / f"{GRID_CONFIG}.yaml").keys())


def split_overrides(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """(grid-level, run-level) overrides, in their command-line order.

    Raises:
        BenchError: an override the grid owns (``init=``, ``optimizer=``, ``seed=``,
            ``optimizer.budget=``), or an unparsable override.
    """
    top = grid_keys()
    grid, run = [], []
    for arg in argv:
        key = _key_of(arg)
        if key.split(".")[0] in top:
            grid.append(arg)
            continue
        if key in GRID_OWNED:
            raise BenchError(f"{arg}: the grid sets '{key}' for each run; use {GRID_OWNED[key]}")
        run.append(arg)
    return grid, run


def _compose(overrides: Sequence[str]) -> DictConfig:
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            return compose(config_name=GRID_CONFIG, overrides=list(overrides))
    except (HydraException, OmegaConfBaseException) as err:
        raise composition_error(err, f"conf/{GRID_CONFIG}.yaml") from None


def load_settings(argv: Sequence[str]) -> Settings:
    """Compose the grid config from the command line (quick preset first, then the overrides),
    check it against its schema (`bench.schema.GRID`), and check the run-level overrides on one
    run of the grid (`bench.schema.RUN`), so that a bad value fails here, in one line.

    Raises:
        BenchError: a bad override or value (``<key>: expected <what>, got <value>``).
    """
    grid_args, run_args = split_overrides(argv)
    cfg = _compose(grid_args)
    validate_grid(cfg)  # quick=maybe is an error, not true
    if cfg.quick:
        cfg = _compose([*map(str, cfg.quick_overrides), *grid_args])
        validate_grid(cfg)
    overlap = grid_keys() & run_config_keys()
    if overlap:
        raise BenchError(f"conf/{GRID_CONFIG}.yaml and conf/{RUN_CONFIG}.yaml share top-level keys {sorted(overlap)}")
    _validate(cfg)
    _validate_run_overrides(cfg, run_args)
    return Settings(grid=cfg, run_overrides=tuple(run_args))


def run_config_keys() -> set[str]:
    """The top-level keys of a run's config (its defaults' groups and conf/config.yaml's keys)."""
    raw = OmegaConf.load(CONF_DIR / f"{RUN_CONFIG}.yaml")
    assert isinstance(raw, DictConfig)
    keys = {str(k) for k in raw.keys() if k != "defaults"}
    for item in raw.get("defaults", []):
        if isinstance(item, (dict, DictConfig)):
            keys.update(str(k).removeprefix("override ").split("@")[0] for k in item.keys())
    return keys


def _validate(cfg: DictConfig) -> None:
    """What the schema cannot say: names the grid's lists must not repeat."""
    g = cfg.grid
    for name in ("inits", "optimizers"):
        values = [str(v) for v in g[name]]
        if len(set(values)) != len(values):
            raise BenchError(f"grid.{name}: duplicates in {values}")


def _validate_run_overrides(cfg: DictConfig, run_args: Sequence[str]) -> None:
    """The run-level overrides checked on the grid's first run (its first optimizer and initial
    set): a wrong value (``promp.n_basis=1``) fails before any run. A config that does not
    compose (an unknown choice, a bad key) is left to `bench.table2.grid.plan`, which names it."""
    first = [f"init={cfg.grid.inits[0]}", f"optimizer={cfg.grid.optimizers[0]}", *run_args]
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            run_cfg = compose(config_name=RUN_CONFIG, overrides=first)
    except (HydraException, OmegaConfBaseException):
        return
    run_cfg.seed = int(cfg.grid.deterministic_seed)  # the grid sets the seed and the budget itself
    try:
        validate_run(run_cfg)
    except SchemaError as err:
        if err.key not in GRID_OWNED:
            raise


def _described_keys(text: str) -> list[tuple[str, str, str]]:
    """(dotted key, value, comment) of every key of a YAML file written one key a line, with
    the comment on its line (nested keys by indentation; list items skipped)."""
    out: list[tuple[str, str, str]] = []
    stack: list[tuple[int, str]] = []
    for line in text.splitlines():
        m = re.match(r"^(\s*)([A-Za-z_][\w-]*):(?:\s+(.*))?$", line)
        if not m:
            continue
        indent, name, rest = len(m.group(1)), m.group(2), m.group(3) or ""
        value, _, comment = rest.partition("#") if not rest.startswith("#") else ("", "", rest[1:])
        while stack and stack[-1][0] >= indent:
            stack.pop()
        key = ".".join([*(k for _, k in stack), name])
        stack.append((indent, name))
        out.append((key, value.strip(), comment.strip()))
    return out


def usage() -> str:
    """The text of ``python -m bench.table2 --help``: usage, the grid-level keys (with their
    defaults and comments, read from conf/table2.yaml), how run-level overrides work, examples."""
    path = CONF_DIR / f"{GRID_CONFIG}.yaml"
    rows = [(f"{k}={v}" if v else f"{k}.*", c) for k, v, c in _described_keys(path.read_text()) if v or c]
    width = min(44, max(len(k) for k, _ in rows))
    keys = "\n".join(f"  {k:<{width}}  {c}".rstrip() if len(k) <= width else f"  {k}\n  {'':<{width}}  {c}".rstrip()
                     for k, c in rows)
    owned = "\n".join(f"  {k + '=...':<{width}}  use {hint}" for k, hint in GRID_OWNED.items())
    return f"""usage: python -m bench.table2 [--help] [GRID_KEY=VALUE ...] [RUN_KEY=VALUE ...]
       (or: bench-table2 ..., make table2 ARGS="...")

The paper's benchmark grid (Table II, Figs. 5-9, report.md): every optimizer x initial set x seed,
resumable (finished runs are cached in OUT/runs/<key>/; run the same command again after an
interruption). See docs/table2.md.

Grid-level keys (every key starting with a top-level key of {path}), with their defaults:
{keys}

Run-level overrides: every other KEY=VALUE or GROUP=CHOICE (controller=weighted, task.max_tilt=0.4,
solver=quadprog, ...) is applied to every run, as with python -m bench, and is part of every run's key.
The grid sets these itself (naming them is an error):
{owned}

examples:
  python -m bench.table2 dry_run=true                         # the grid's size, what is cached; run nothing
  python -m bench.table2 quick=true                           # reduced budgets (make table2 QUICK=1)
  python -m bench.table2 'grid.inits=[r1,all]' 'grid.optimizers=[cobyla]' out=outputs/mine
  python -m bench.table2 grid.seeds=5 parallel.n_jobs=2 controller=weighted

Bad input ends with one line on stderr and exit status 2; Ctrl-C or SIGTERM with 130 (finished runs kept).
"""
