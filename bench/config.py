"""Where the configs are, and composing the project's Hydra config outside `python -m bench`
(scripts, tests, workers).

The configs live in the repository's top-level ``conf/`` and ship inside the package as
``bench/conf`` (in a checkout a symbolic link to ``../conf``; in a wheel a copy, as package data),
so that ``bench`` and ``bench-table2`` find them from any working directory, installed or not.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from pathlib import Path
from typing import Any, cast

from hydra import compose, initialize_config_dir
from hydra.errors import ConfigCompositionException, HydraException, InstantiationException, OverrideParseException
from omegaconf import DictConfig, OmegaConf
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
        raise composition_error(err) from None
    if validate:
        from bench.schema import validate_grid, validate_run

        checks = {"config": validate_run, "table2": validate_grid}
        if config_name in checks:
            checks[config_name](cfg)
    return cfg


def load_file(path: Path, overrides: Sequence[str] = ()) -> DictConfig:
    """A plain YAML config of the project (not a Hydra one: conf/render.yaml, conf/reach.yaml)
    with dotted overrides (``render.fps=30``) merged in.

    Raises:
        BenchError: a malformed file or override, in one line naming the file.
    """
    try:
        return cast(DictConfig, OmegaConf.merge(OmegaConf.load(path), OmegaConf.from_dotlist(list(overrides))))
    except OmegaConfBaseException as err:
        raise BenchError(f"{Path(path).name}: {str(err).splitlines()[0]}") from None


def composition_error(err: Exception, config: str = "the config") -> BenchError:
    """One line for an error Hydra or OmegaConf raised while composing `config` (its name in the
    message) from overrides: ``<key>: expected <what>, got <value>`` where the error says which
    key (an override of a key the config does not have, an override Hydra cannot parse), else
    Hydra's first line."""
    from bench.schema import SchemaError, _Text

    cause = err.__cause__
    if isinstance(err, ConfigCompositionException) and isinstance(cause, OmegaConfBaseException) \
            and getattr(cause, "full_key", None) and str(err).startswith("Could not override"):
        key, name = str(cause.full_key), str(getattr(cause, "key", ""))
        parent = getattr(cause, "parent_node", None)
        known = [str(k) for k in parent.keys()] if isinstance(parent, DictConfig) else []
        close = difflib.get_close_matches(name, known, n=1)
        where = key.rpartition(".")[0] or "the config"
        hint = f"did you mean {key[: len(key) - len(name)]}{close[0]}? " if close else ""
        has = f"{where} has {', '.join(known)}; " if known and not close else ""
        return SchemaError(key, f"a key of {config} ({hint}{has}+{key}=... adds a new one)",
                           _Text(f"'{name}', which {where} does not have"))
    if isinstance(err, OverrideParseException):
        return SchemaError("override", "KEY=VALUE or GROUP=CHOICE in Hydra's override syntax",
                           _Text(str(err).splitlines()[0]))
    return BenchError(str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__)


def instantiate_plugin(node: DictConfig, key: str, **kwargs: Any) -> Any:
    """`hydra.utils.instantiate` of the config group `key` (``optimizer``, ``robot``, ...), with
    its ``_target_`` imported first: a target that cannot be imported, or arguments its class
    refuses, are one line naming the key (a `BenchError` the class raises is passed on as is).

    Raises:
        SchemaError: ``<key>._target_: expected an importable class or function, got ...``, or
            ``<key>: expected the arguments <target> takes, got ...``.
    """
    from hydra._internal.utils import _locate  # hydra.utils.get_object is the same, but logs an error line
    from hydra.utils import instantiate

    from bench.schema import SchemaError, _Text

    target = str(node.get("_target_"))
    try:
        _locate(target)
    except Exception as err:  # ImportError, ValueError: what importing the path raised
        reason = str(err.__cause__ if err.__cause__ is not None else err).strip().splitlines()[0]
        module, _, name = target.rpartition(".")
        if "is not a package" in reason:  # the module imports, the name is not in it
            reason = f"module '{module}' has no attribute '{name}'"
        raise SchemaError(f"{key}._target_", "an importable class or function (module.Name)",
                          _Text(f"{target!r} ({reason})")) from None
    try:
        return instantiate(node, **kwargs)
    except InstantiationException as err:
        cause = err.__cause__
        if isinstance(cause, BenchError):
            raise cause from None
        raise SchemaError(key, f"the arguments {target} takes", _Text(_first_line(cause or err))) from None


def _first_line(err: BaseException) -> str:
    text = str(err).strip()
    line = text.splitlines()[0] if text else ""
    return f"{type(err).__name__}: {line}" if line else type(err).__name__
