"""The config schema: every value of a composed config checked right after composition.

Two schemas: `RUN` for one run (``conf/config.yaml`` with its groups: ``python -m bench``,
`bench.config.load_config`, every run of the grid) and `GRID` for the grid's own config
(``conf/table2.yaml``). A wrong type or an out-of-range value is one line,
``<key>: expected <what>, got <value>`` (a `SchemaError`, which is a `BenchError`: the CLIs print
it after ``error:`` and exit with status 2).

What is checked, and what is not:

- the project's own sections (``seed``, ``init``, ``promp``, ``retarget``, ``task``, the grid's
  keys) are checked key by key; cross-field rules where a wrong combination would otherwise run
  silently or fail deep inside (bounds with lower < upper, an optimized reference without
  bounds, a trajectory whose limb is not measured);
- plugin groups (``robot``, ``controller``, ``solver``, ``cost``, ``optimizer``,
  ``diagnostics``) need a ``_target_``; the keys of the project's own targets
  (`bench.robot.model.build_robot`, the controllers of `bench.controller.controller`,
  `bench.cost.EffortCost`) are checked where present; ``optimizer.budget`` must be an integer
  >= 1. A plugin's other parameters are its class's business;
- unknown keys are allowed everywhere (Hydra already refuses a key that is not in the config
  unless it is added with ``+``): a plugin may take any keyword, and a config may grow.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from bench.errors import BenchError

MISSING = "???"


class _Text(str):
    """A value described in words (shown as is, not quoted)."""


ABSENT = _Text("nothing (the key is missing)")

__all__ = ["GRID", "RUN", "SchemaError", "validate", "validate_grid", "validate_run"]


class SchemaError(BenchError):
    """A config value of the wrong type or out of range: ``<key>: expected <what>, got <value>``."""

    def __init__(self, key: str, expected: str, value: Any) -> None:
        self.key, self.expected, self.value = key, expected, value
        super().__init__(f"{key}: expected {expected}, got {show(value)}")


def show(value: Any, limit: int = 80) -> str:
    """A value as a user typed it: YAML's null/true/false, strings quoted, long ones cut."""
    if isinstance(value, _Text):
        return str(value)
    if value is None:
        text = "null"
    elif isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, str):
        text = "??? (a mandatory value, not set)" if value == MISSING else repr(value)
    else:
        text = repr(value)
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _join(key: str, part: str | int) -> str:
    if isinstance(part, int):
        return f"{key}[{part}]"
    return f"{key}.{part}" if key else str(part)


def _bounds_text(ge: float | None, gt: float | None, le: float | None, lt: float | None) -> str:
    parts = []
    if ge is not None:
        parts.append(f">= {ge:g}")
    if gt is not None:
        parts.append(f"> {gt:g}")
    if le is not None:
        parts.append(f"<= {le:g}")
    if lt is not None:
        parts.append(f"< {lt:g}")
    return " and ".join(parts)


class Spec:
    """A rule for one value. `what` is the expectation as the error states it."""

    what: str = "a value"

    def check(self, value: Any, key: str, root: Mapping[str, Any]) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def fail(self, key: str, value: Any) -> SchemaError:
        return SchemaError(key, self.what, value)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


@dataclass
class Int(Spec):
    """An integer (a bool is not one), optionally bounded; `nonzero` refuses 0."""

    ge: int | None = None
    gt: int | None = None
    le: int | None = None
    nonzero: bool = False
    what: str = ""

    def __post_init__(self) -> None:
        if not self.what:
            rng = _bounds_text(self.ge, self.gt, self.le, None)
            self.what = "an integer" + (f" {rng}" if rng else "") + (" other than 0" if self.nonzero else "")

    def check(self, value: Any, key: str, root: Mapping[str, Any]) -> None:
        if not _is_int(value):
            raise self.fail(key, value)
        if ((self.ge is not None and value < self.ge) or (self.gt is not None and value <= self.gt)
                or (self.le is not None and value > self.le) or (self.nonzero and value == 0)):
            raise self.fail(key, value)


@dataclass
class Number(Spec):
    """A finite real number (an int is one, a bool is not), optionally bounded."""

    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None
    unit: str = ""
    what: str = ""

    def __post_init__(self) -> None:
        if not self.what:
            rng = _bounds_text(self.ge, self.gt, self.le, self.lt)
            self.what = "a number" + (f" {rng}" if rng else "") + (f" ({self.unit})" if self.unit else "")

    def check(self, value: Any, key: str, root: Mapping[str, Any]) -> None:
        if not _is_number(value) or not math.isfinite(value):
            raise self.fail(key, value)
        if ((self.ge is not None and value < self.ge) or (self.gt is not None and value <= self.gt)
                or (self.le is not None and value > self.le) or (self.lt is not None and value >= self.lt)):
            raise self.fail(key, value)


@dataclass
class Bool(Spec):
    what: str = "true or false"

    def check(self, value: Any, key: str, root: Mapping[str, Any]) -> None:
        if not isinstance(value, bool):
            raise self.fail(key, value)


@dataclass
class Str(Spec):
    """A non-empty string, optionally one of `choices`."""

    choices: Sequence[str] | None = None
    what: str = ""

    def __post_init__(self) -> None:
        if not self.what:
            self.what = f"one of {', '.join(self.choices)}" if self.choices else "a non-empty string"

    def check(self, value: Any, key: str, root: Mapping[str, Any]) -> None:
        if not isinstance(value, str) or not value or value == MISSING:
            raise self.fail(key, value)
        if self.choices is not None and value not in self.choices:
            raise self.fail(key, value)


@dataclass
class Seq(Spec):
    """A list whose items follow `item`; at least `min_len` items, or exactly `length`."""

    item: Spec | None = None
    min_len: int = 0
    length: int | None = None
    unique: bool = False
    what: str = ""

    def __post_init__(self) -> None:
        if not self.what:
            if self.length is not None:
                self.what = f"a list of {self.length}"
            elif self.min_len:
                self.what = f"a list of at least {self.min_len}"
            else:
                self.what = "a list"
            self.what += f" ({self.item.what} each)" if self.item is not None else ""
            self.what += ", without duplicates" if self.unique else ""

    def check(self, value: Any, key: str, root: Mapping[str, Any]) -> None:
        if not isinstance(value, list) or len(value) < self.min_len or (
                self.length is not None and len(value) != self.length):
            raise self.fail(key, value)
        if self.unique and len({show(v) for v in value}) != len(value):
            raise self.fail(key, value)
        if self.item is not None:
            for i, v in enumerate(value):
                self.item.check(v, _join(key, i), root)


@dataclass
class Interval(Spec):
    """``[lower, upper]``: two finite numbers with lower < upper."""

    unit: str = ""
    what: str = ""

    def __post_init__(self) -> None:
        if not self.what:
            self.what = "[lower, upper] with lower < upper" + (f" ({self.unit})" if self.unit else "")

    def check(self, value: Any, key: str, root: Mapping[str, Any]) -> None:
        if (not isinstance(value, list) or len(value) != 2
                or not all(_is_number(v) and math.isfinite(v) for v in value) or not value[0] < value[1]):
            raise self.fail(key, value)


@dataclass
class Nullable(Spec):
    """`spec`, or null."""

    spec: Spec
    what: str = ""

    def __post_init__(self) -> None:
        self.what = self.what or f"{self.spec.what} or null"

    def check(self, value: Any, key: str, root: Mapping[str, Any]) -> None:
        if value is None:
            return
        try:
            self.spec.check(value, key, root)
        except SchemaError as err:
            if err.key == key:  # the value itself, not one of its items: say null is fine too
                raise self.fail(key, value) from None
            raise


@dataclass
class Map(Spec):
    """A mapping: `fields` (name -> spec) checked where present, the `required` ones must be;
    `values` checks the value of every other key, `keys` every key; unknown keys are allowed.
    `rules`: cross-field checks, each ``rule(mapping, key, root)`` raising a `SchemaError`."""

    fields: Mapping[str, Spec] = field(default_factory=dict)
    required: Sequence[str] = ()
    values: Spec | None = None
    keys: Spec | None = None
    rules: Sequence[Callable[[Mapping[str, Any], str, Mapping[str, Any]], None]] = ()
    what: str = "a mapping (key: value, ...)"

    def check(self, value: Any, key: str, root: Mapping[str, Any]) -> None:
        if not isinstance(value, dict):
            raise self.fail(key, value)
        for name in self.required:
            if name not in value:
                spec = self.fields.get(name)
                raise SchemaError(_join(key, name), spec.what if spec else "a value", ABSENT)
        for name, v in value.items():
            if self.keys is not None:
                self.keys.check(name, _join(key, str(name)), root)
            spec = self.fields.get(name, self.values)
            if spec is not None:
                spec.check(v, _join(key, str(name)), root)
        for rule in self.rules:
            rule(value, key, root)


@dataclass
class Plugin(Map):
    """A config group that instantiates a class: a `_target_` string; `own` (target prefix ->
    fields) checks the keys of the project's own targets where present."""

    own: Mapping[str, Mapping[str, Spec]] = field(default_factory=dict)
    what: str = "a mapping with a _target_ (a class or function to instantiate)"

    def check(self, value: Any, key: str, root: Mapping[str, Any]) -> None:
        if not isinstance(value, dict):
            raise self.fail(key, value)
        target = value.get("_target_", ABSENT)
        if isinstance(target, _Text) or not isinstance(target, str) or not target:
            raise SchemaError(_join(key, "_target_"), "a class or function path (module.Name)", target)
        super().check(value, key, root)
        for prefix, fields in self.own.items():
            if target.startswith(prefix):
                Map(fields=fields).check(value, key, root)


# -- cross-field rules of a run ---------------------------------------------------------------

def _optimized_have_bounds(task: Mapping[str, Any], key: str, root: Mapping[str, Any]) -> None:
    trajectories = (root.get("retarget") or {}).get("trajectories") or {}
    bounds = task.get("bounds") or {}
    for i, name in enumerate(task.get("optimized") or []):
        if trajectories and name not in trajectories:
            raise SchemaError(_join(_join(key, "optimized"), i),
                              f"a reference of retarget.trajectories ({', '.join(map(str, trajectories))})", name)
        if name not in bounds:
            raise SchemaError(_join(_join(key, "bounds"), str(name)), "[lower, upper] with lower < upper (m)",
                              _Text("nothing (every optimized reference needs bounds)"))


def _limbs_are_measured(retarget: Mapping[str, Any], key: str, root: Mapping[str, Any]) -> None:
    human = retarget.get("human_limbs") or {}
    robot_limbs = (root.get("robot") or {}).get("limbs")
    for name, spec in (retarget.get("trajectories") or {}).items():
        limb = spec.get("limb") if isinstance(spec, dict) else None
        where = _join(_join(_join(key, "trajectories"), str(name)), "limb")
        if limb not in human:
            raise SchemaError(where, f"a limb of retarget.human_limbs ({', '.join(map(str, human))})", limb)
        if isinstance(robot_limbs, dict) and limb not in robot_limbs:
            raise SchemaError(where, f"a limb of robot.limbs ({', '.join(map(str, robot_limbs))})", limb)


_NAMES = Seq(Str(), min_len=1)

#: One run: conf/config.yaml composed with its groups.
RUN = Map(
    required=("seed", "init", "promp", "retarget", "task", "robot", "controller", "solver", "cost", "optimizer"),
    fields={
        "seed": Int(ge=0),
        "init": Map(required=("name", "paths"), fields={
            "name": Str(),
            "paths": Seq(Str(), min_len=1, what="a list of at least one demonstration file (init.paths=[a.mvnx,...])"),
        }),
        "promp": Map(required=("n_basis", "width", "ridge"), fields={
            "n_basis": Int(ge=2, what="an integer >= 2 (a ProMP's basis functions: 2 at least, the paper's 5)"),
            "width": Number(gt=0, unit="h of Eq. 7, phase units squared"),
            "ridge": Number(ge=0),
        }),
        "retarget": Map(required=("human_limbs", "trajectories"), rules=(_limbs_are_measured,), fields={
            "human_limbs": Map(values=Seq(Str(), min_len=2, what="a list of at least 2 points (segments or floor)")),
            "trajectories": Map(values=Map(required=("human", "axis", "limb", "robot"), fields={
                "human": Str(), "axis": Str(choices=("x", "y", "z")), "limb": Str(), "robot": Str(),
            })),
        }),
        "task": Map(
            required=("optimized", "bounds", "grasp_region", "min_root_height", "max_tilt", "hold_s",
                      "failure_margin"),
            rules=(_optimized_have_bounds,),
            fields={
                "optimized": Seq(Str(), min_len=1, unique=True),
                "bounds": Map(values=Interval(unit="m")),
                "grasp_region": Map(fields={  # bench.rollout.GraspRegion has defaults
                    "x_min": Number(unit="m"), "z_max": Number(unit="m"), "return_z": Number(unit="m"),
                }),
                "min_root_height": Number(gt=0, unit="m"),
                "max_tilt": Number(gt=0, le=math.pi, unit="rad"),
                "hold_s": Number(ge=0, unit="s"),
                "failure_margin": Number(gt=0),
                "early_stop": Nullable(Map(fields={  # bench.rollout.EarlyStop has defaults
                    "tilt": Number(gt=0, unit="rad"), "root_height": Number(unit="m"),
                })),
                "x0_perturbation": Nullable(Map(required=("index", "scale"), fields={  # grid.perturb_starts
                    "index": Int(ge=-1, what="an integer >= -1 (-1: the plain start)"),
                    "scale": Number(ge=0, what="a number >= 0 "
                                              "(the perturbation's std, a fraction of each bound's range)"),
                })),
            }),
        "robot": Plugin(own={"bench.robot.": {
            "urdf": Str(),
            "timestep": Number(gt=0, unit="s"),
            "integrator": Str(),
            "armature": Number(ge=0, unit="kg m^2"),
            "sole_thickness": Number(gt=0, unit="m"),
            "friction": Seq(Number(ge=0), length=3),
            "base_yaw": Number(unit="rad"),
            "payload_mass": Number(ge=0, unit="kg"),
            "payload_at": Seq(Str(), length=2),
            "joint_limits": Str(choices=("urdf", "hardware")),
            "hardware_limits": Nullable(Map(values=Interval(unit="deg"))),
            "initial_posture": Map(values=Number(unit="rad")),
            "frames": Map(values=Str()),
            "soles": Seq(Str(), min_len=1),
            "servo_law": Str(choices=("pid", "pd")),
            "servos": Seq(Map(required=("pattern", "kp"), fields={
                "pattern": Str(), "kp": Number(gt=0), "ki": Number(ge=0), "kd": Number(ge=0),
                "imax": Nullable(Number(ge=0, unit="N·m")), "damping": Number(ge=0), "kv": Number(ge=0)})),
            "servos_pd": Nullable(Seq(Map(required=("pattern", "kp", "kv"), fields={
                "pattern": Str(), "kp": Number(gt=0), "kv": Number(ge=0)}))),
            "limbs": Map(values=Seq(Str(), min_len=2, what="a list of at least 2 points")),
        }}),
        "controller": Plugin(own={"bench.controller.": {
            "stack": Str(),
            "tasks": Map(),
            "dt": Number(gt=0, unit="s"),
            "velocity_limit": Number(gt=0, unit="rad/s"),
            "velocity_limits": Nullable(Map(values=Number(ge=0, unit="rad/s"))),
            "position_margin": Number(ge=0, unit="rad"),
            "sag_margin": Bool(),
            "limit_gain": Number(gt=0, le=1),
            "damping": Number(ge=0),
            "level_weights": Seq(Number(gt=0), min_len=1),
        }}),
        "solver": Plugin(),
        "cost": Plugin(own={"bench.cost.": {
            "weights": Map(values=Number(ge=0)),
            "default_weight": Number(ge=0),
            "count_limit_torque": Bool(),
        }}),
        "optimizer": Plugin(required=("budget",), fields={"budget": Int(ge=1)}),
        "diagnostics": Nullable(Plugin()),
    },
)

#: The grid: conf/table2.yaml.
GRID = Map(
    fields={
        "grid": Map(required=("inits", "optimizers", "seeds", "stochastic", "deterministic_seed"), fields={
            "inits": Seq(Str(), min_len=1, unique=True, what="a list of at least one initial set, without duplicates"),
            "optimizers": Seq(Str(), min_len=1, unique=True,
                              what="a list of at least one optimizer, without duplicates"),
            "seeds": Int(ge=1),
            "stochastic": Seq(Str()),
            "deterministic_seed": Int(ge=0),
            "budgets": Nullable(Map(values=Nullable(Int(ge=1)))),
            "perturb_starts": Int(ge=0, what="an integer >= 0 (0: the deterministic optimizers' single plain start)"),
        }),
        "parallel": Map(required=("n_jobs",), fields={
            "backend": Str(choices=("loky", "dask", "submitit", "ray", "sequential")),
            "n_jobs": Int(nonzero=True, what="an integer other than 0 (-1 = every core)"),
            "address": Nullable(Str(what="a scheduler's address (tcp://host:port)")),
            "cluster": Str(choices=("slurm", "local")),
            "run_timeout_s": Nullable(Number(gt=0, unit="s")),
            "progress_every": Int(ge=1),
            "refresh_s": Number(gt=0, unit="s"),
            "exit_with_parent": Bool(),
            "numba_cache_dir": Nullable(Str(what="auto or a folder")),
            "stale_s": Number(gt=0, unit="s"),
            "slurm": Map(fields={
                "folder": Nullable(Str(what="a folder")),
                "partition": Nullable(Str()),
                "timeout_min": Int(ge=1),
                "array_parallelism": Int(ge=1),
                "cpus_per_task": Int(ge=1),
                "mem_gb": Nullable(Number(gt=0)),
                "poll_s": Nullable(Number(gt=0, unit="s")),
                "additional": Map(),
            }),
        }),
        "out": Str(what="a folder"),
        "reference": Nullable(Str(what="a grid's results folder (runs.csv, runs/<key>/)")),
        "reference_ignore": Seq(Str(what="a dotted key of the run config")),
        "dry_run": Bool(),
        "quick": Bool(),
        "quick_overrides": Seq(Str()),
        "store": Map(fields={
            "code_version": Str(what="auto or a version name"),
            "code_entry": Str(what="a module (the run executor)"),
            "code_roots": Seq(Str()),
            "packages": Seq(Str()),
        }),
        "table": Map(fields={
            "quantiles": Seq(Number(ge=0, le=1), length=3, what="[q1, median, q3] (numbers in [0, 1])"),
            "decimals": Int(ge=0),
            "names": Map(values=Str()),
        }),
        "figures": Map(fields={
            "dpi": Int(ge=1),
            "convergence_init": Str(),
            "trajectory_init": Str(),
            "trajectory_optimizers": Seq(Str()),
            "references": Seq(Str()),
            "torque_joints": Map(values=Seq(Str())),
        }),
        "report": Map(fields={"paper": Str(what="a file")}),
    },
)


def _plain(cfg: Any) -> Any:
    """The config as plain Python (interpolations resolved, a missing value kept as ``???``)."""
    if isinstance(cfg, (DictConfig, ListConfig)):
        try:
            return OmegaConf.to_container(cfg, resolve=True, throw_on_missing=False)
        except OmegaConfBaseException as err:
            raise BenchError(str(err).splitlines()[0]) from None
    return cfg


def validate(cfg: Any, schema: Spec, key: str = "") -> None:
    """Check `cfg` (a DictConfig or plain mapping) against `schema`; the first violation raises.

    Raises:
        SchemaError: ``<key>: expected <what>, got <value>``.
        BenchError: an interpolation that cannot be resolved.
    """
    plain = _plain(cfg)
    schema.check(plain, key, plain if isinstance(plain, dict) else {})


def validate_run(cfg: Any) -> None:
    """Check a run's composed config (see `RUN`)."""
    validate(cfg, RUN)


def validate_grid(cfg: Any) -> None:
    """Check the grid's composed config (see `GRID`)."""
    validate(cfg, GRID)
