"""Where the configs are, and composing the project's Hydra config outside `python -m bench`
(scripts, tests, workers).

The configs live in the repository's top-level ``conf/`` and ship inside the package as
``bench/conf`` (in a checkout a symbolic link to ``../conf``; in a wheel a copy, as package data),
so that ``bench`` and ``bench-table2`` find them from any working directory, installed or not.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from hydra import compose, initialize_config_dir
from hydra.errors import HydraException
from omegaconf import DictConfig
from omegaconf.errors import OmegaConfBaseException

from bench.errors import BenchError

PACKAGE_DIR = Path(__file__).resolve().parent
PROJECT_DIR = PACKAGE_DIR.parent  # the checkout (site-packages for a plain install)


def find_conf_dir(package_dir: Path) -> Path:
    """The config folder of the package at `package_dir`: its ``conf`` (shipped with the package,
    a link to the checkout's ``conf/``), else the checkout's ``conf/`` next to it (a checkout
    made without symbolic links)."""
    shipped = package_dir / "conf"
    return shipped.resolve() if shipped.is_dir() else package_dir.parent / "conf"


CONF_DIR = find_conf_dir(PACKAGE_DIR)


def load_config(overrides: Sequence[str] = (), config_name: str = "config", validate: bool = True) -> DictConfig:
    """The composed config for `overrides` (Hydra override syntax, e.g. ``init=r1``), checked
    against its schema (`bench.schema`: the run's for ``config``, the grid's for ``table2``).

    Raises:
        BenchError: a Hydra error, or a value of the wrong type or out of range (one line).
    """
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            cfg = compose(config_name=config_name, overrides=list(overrides))
    except (HydraException, OmegaConfBaseException) as err:
        raise BenchError(str(err).splitlines()[0]) from None
    if validate:
        from bench.schema import validate_grid, validate_run

        checks = {"config": validate_run, "table2": validate_grid}
        if config_name in checks:
            checks[config_name](cfg)
    return cfg
