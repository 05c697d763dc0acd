"""A reference grid's runs beside this grid's (``reference=PATH``, default docs/results/table2).

A researcher who adds an optimizer runs only its cells (``grid.optimizers=[mine]``); the
baselines come from the reference: an earlier grid's results folder, read as it is
(``runs.csv``, and per run ``runs/<key>/`` with ``result.json``, ``config.yaml`` and
``history.csv``; ``sessions.jsonl`` or ``environment-freeze-<code version>.txt`` for its package
versions). Only its runs on this grid's initial sets are used, and none that is one of this
grid's own runs (the same key).

- **Same task or refused.** For every initial set both grids have, this grid's resolved run
  config is compared with a reference run's ``config.yaml`` on every key but ``optimizer``,
  ``seed``, ``hydra`` and ``task.x0_perturbation`` (what the grid varies) and the keys of
  ``reference_ignore``: robot, controller, solver, cost, task, demonstrations, ProMPs,
  retargeting must all be equal. The first difference ends the command in one line (exit
  status 2) naming the key, both values and the set: `TaskMismatch`. The default reference is
  only used when it fits: if it is missing or has another task, a note says so and the grid
  goes on without it; a folder named on the command line must fit.
- **Other code or package versions are used**, and report.md says so at its top with both
  versions (`version_warning`): the reference's code versions (its runs' result.json) and
  package versions (its sessions) against this grid's.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from bench.config import CONF_DIR
from bench.errors import BenchError
from bench.schema import show
from bench.table2.aggregate import HISTORY_KEYS

RUNS_CSV = "runs.csv"
HISTORY_PARQUET = "history.parquet"
SESSIONS = "sessions.jsonl"
FREEZE_GLOB = "environment-freeze-*.txt"
VARIED_TOP = ("optimizer", "seed", "hydra")  # what the grid varies per run: never part of "the task"
VARIED_ANYWHERE = ("x0_perturbation",)  # a perturbed start (grid.perturb_starts) is a run's, not the task's
ABSENT = "absent"


class TaskMismatch(BenchError):
    """The reference's runs had another task (one line: the first differing key)."""


@dataclass
class Reference:
    """A reference grid's runs on this grid's sets.

    Attributes:
        path: its folder (resolved).
        label: the folder as given (``reference=``).
        runs: its runs.csv rows on this grid's sets (the types of
            `bench.table2.aggregate.runs_frame`), with ``source = "reference"``, each run's
            ``code_version`` (from its result.json, "" if unknown) and ``perturbation``.
        environments: code version -> what its sessions recorded (``packages``, ``git``,
            ``python``), where known.
        notes: what was left out and why.
    """

    path: Path
    label: str
    runs: pd.DataFrame
    environments: dict[str, dict] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    _parquet: dict[str, pd.DataFrame] | None = field(default=None, repr=False)  # history.parquet by run key

    def run_dir(self, key: str) -> Path:
        """A reference run's folder."""
        return self.path / "runs" / key

    def config(self, key: str) -> dict | None:
        """A reference run's resolved config (its config.yaml), or None."""
        path = self.run_dir(key) / "config.yaml"
        if not path.is_file():
            return None
        loaded = OmegaConf.to_container(OmegaConf.load(path), resolve=False)
        return loaded if isinstance(loaded, dict) else None

    def history(self, key: str) -> pd.DataFrame | None:
        """A reference run's roll-outs: its runs/<key>/history.csv, else its rows of the folder's
        history.parquet (a committed reference keeps only that: the grid's every roll-out in one
        compressed file), or None."""
        path = self.run_dir(key) / "history.csv"
        if path.is_file():
            return pd.read_csv(path)
        if self._parquet is None:  # read once, split by run
            file = self.path / HISTORY_PARQUET
            table = pd.read_parquet(file) if file.is_file() else pd.DataFrame(columns=list(HISTORY_KEYS))
            columns = [c for c in table.columns if c not in HISTORY_KEYS]
            self._parquet = {str(k): g[columns].reset_index(drop=True) for k, g in table.groupby("key", sort=False)}
        return self._parquet.get(key)

    @property
    def code_versions(self) -> list[str]:
        """The code versions of its runs used here (sorted; "" dropped)."""
        return sorted({str(c) for c in self.runs["code_version"] if c})


def default_path() -> str | None:
    """The shipped default of ``reference`` (conf/table2.yaml)."""
    raw = OmegaConf.load(CONF_DIR / "table2.yaml")
    value = raw.get("reference") if isinstance(raw, DictConfig) else None
    return None if value is None else str(value)


def _read_json(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _perturbation(row: dict, config: dict | None) -> int:
    value = row.get("perturbation")
    if value is not None and not (isinstance(value, float) and math.isnan(value)):
        return int(value)
    pert = ((config or {}).get("task") or {}).get("x0_perturbation") if config else None
    return int(pert.get("index", -1)) if isinstance(pert, dict) else -1


def environments(path: Path) -> dict[str, dict]:
    """code version -> {packages, git, python} from a results folder's sessions.jsonl (the
    last start line of each version), else its environment-freeze-<version>.txt files (pip
    freeze: every package's version)."""
    out: dict[str, dict] = {}
    sessions = path / SESSIONS
    if sessions.is_file():
        for line in sessions.read_text(encoding="utf-8", errors="replace").splitlines():
            try:
                row = json.loads(line)
            except ValueError:
                continue
            if row.get("event") == "start" and row.get("code_version"):
                out[str(row["code_version"])] = {k: row.get(k) for k in ("packages", "git", "python")}
    for freeze in sorted(path.glob(FREEZE_GLOB)):
        code = freeze.stem.removeprefix("environment-freeze-")
        env = out.setdefault(code, {})
        if not env.get("packages"):
            pins = {}
            for line in freeze.read_text(errors="replace").splitlines():
                name, sep, version = line.partition("==")
                if sep:
                    pins[name.strip().lower().replace("_", "-")] = version.strip()
            env["packages"] = pins
    return out


def resolve(value: str, project: Path) -> Path:
    """A reference folder: absolute, or relative to the project."""
    p = Path(value).expanduser()
    return p if p.is_absolute() else project / p


def load(value: str | None, project: Path, inits: Sequence[str], own_keys: Sequence[str] = (),
         out: Path | None = None) -> tuple[Reference | None, list[str]]:
    """The reference named by ``reference=`` (`value`), its runs on `inits` (none of
    `own_keys`); (None, notes) when there is none to use.

    Raises:
        BenchError: a folder named on the command line (not the default) that is missing or
            has no runs.csv.
    """
    from bench.table2.aggregate import read_runs_csv

    if value is None or str(value).strip() in ("", "null", "none"):
        return None, []
    strict = str(value) != default_path()
    path = resolve(str(value), project)
    if out is not None and path.resolve() == Path(out).resolve():
        return None, [f"reference {value}: this grid's own folder, not a reference"]
    if not (path / RUNS_CSV).is_file():
        why = f"reference {value}: no {RUNS_CSV} there" if path.is_dir() else f"reference {value}: no such folder"
        if strict:
            raise BenchError(f"{why} (expected a grid's results folder: runs.csv, runs/<key>/)")
        return None, [f"{why}; the comparison has this grid's runs only"]
    all_runs = read_runs_csv(path / RUNS_CSV)
    mine = set(own_keys)
    runs = all_runs[all_runs["init"].isin(list(inits)) & ~all_runs["key"].isin(mine)].copy()
    notes = []
    dropped = int(all_runs["init"].isin(list(inits)).sum() - len(runs))
    if dropped:
        notes.append(f"{dropped} of the reference's runs are this grid's own runs (the same key): counted once, "
                     "as this grid's")
    codes, perts = [], []
    for row in runs.to_dict("records"):
        result = _read_json(path / "runs" / str(row["key"]) / "result.json")
        codes.append(str(result.get("code_version") or ""))
        cfg_path = path / "runs" / str(row["key"]) / "config.yaml"
        cfg = OmegaConf.to_container(OmegaConf.load(cfg_path)) if cfg_path.is_file() else None
        perts.append(_perturbation(row, cfg if isinstance(cfg, dict) else None))
    runs["code_version"] = codes
    runs["perturbation"] = perts
    runs["source"] = "reference"
    return Reference(path=path, label=str(value), runs=runs.reset_index(drop=True), environments=environments(path),
                     notes=notes), notes


def _ignored(key: str, ignore: Sequence[str]) -> bool:
    parts = key.split(".")
    if parts[0] in VARIED_TOP or any(p in VARIED_ANYWHERE for p in parts):
        return True
    return any(key == i or key.startswith(i + ".") for i in ignore)


def _walk(a: Any, b: Any, prefix: str, ignore: Sequence[str]):
    """(dotted key, value here, value there) of every difference, in `a`'s key order, then the
    keys only `b` has."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in [*a.keys(), *(k for k in b.keys() if k not in a)]:
            key = f"{prefix}.{k}" if prefix else str(k)
            if _ignored(key, ignore):
                continue
            yield from _walk(a.get(k, ABSENT) if k in a else ABSENT, b.get(k, ABSENT) if k in b else ABSENT, key,
                             ignore)
        return
    if a != b:
        yield prefix, a, b


def first_difference(here: dict, there: dict, ignore: Sequence[str] = ()) -> tuple[str, Any, Any] | None:
    """The first key (dotted) whose value differs between two resolved run configs, with the
    value here and there (``"absent"`` for a missing key), skipping what the grid varies and
    the keys (or key prefixes) of `ignore`; None when they describe the same task."""
    return next(_walk(here, there, "", ignore), None)


def _value(v: Any) -> str:
    return ABSENT if isinstance(v, str) and v == ABSENT else show(v, limit=60)


def check_task(reference: Reference, specs: Sequence[Any], ignore: Sequence[str] = ()) -> None:
    """Refuse a reference whose runs had another task than this grid's (see the module doc).

    Raises:
        TaskMismatch: the first differing key, both values and the set, in one line.
    """
    here: dict[str, dict] = {}
    for spec in specs:
        if spec.init not in here:
            loaded = OmegaConf.to_container(OmegaConf.create(spec.config_yaml), resolve=True)
            here[spec.init] = loaded if isinstance(loaded, dict) else {}
    checked = 0
    for init, mine in here.items():
        rows = reference.runs[reference.runs["init"] == init]
        for key in rows["key"]:
            there = reference.config(str(key))
            if there is None:
                continue
            checked += 1
            diff = first_difference(mine, there, ignore)
            if diff is not None:
                name, a, b = diff
                raise TaskMismatch(
                    f"reference {reference.label}: its runs had another task: {name} is {_value(b)} there, "
                    f"{_value(a)} here (set {init}, run {key}); reference_ignore=[{name}] uses it anyway")
            break
    if not checked and len(reference.runs):
        raise TaskMismatch(f"reference {reference.label}: no runs/<key>/config.yaml to check its task against")


def version_warning(reference: Reference, code: str, packages: dict[str, str], git: dict | None = None) -> str | None:
    """One paragraph for the top of report.md when the reference was made at another code
    version or with other package versions (both versions named); None when they agree."""
    codes = reference.code_versions
    theirs: dict[str, str] = {}
    commits = []
    for c in codes:
        env = reference.environments.get(c) or {}
        for name, version in (env.get("packages") or {}).items():
            theirs.setdefault(str(name).lower().replace("_", "-"), str(version))
        g = env.get("git") or {}
        if g.get("commit"):
            commits.append(str(g["commit"])[:12] + (" + changes" if g.get("dirty") else ""))
    ours = {str(k).lower().replace("_", "-"): str(v) for k, v in packages.items()}
    differ = [f"{n} {theirs[n]} there, {v} here" for n, v in ours.items() if n in theirs and theirs[n] != v]
    unknown = [n for n in ours if n not in theirs]
    other_code = bool(codes) and codes != [code]
    if not other_code and not differ:
        return None
    here_commit = ""
    if git and git.get("commit") not in (None, "unknown"):
        here_commit = f", git {str(git['commit'])[:12]}" + (" + changes" if git.get("dirty") else "")
    other = " and with other package versions" if differ else ""
    text = (f"> **The reference was made at another code version{other}.** "
            f"Reference `{reference.label}`: code version {', '.join(codes) or 'unknown'}"
            + (f" (git {', '.join(dict.fromkeys(commits))})" if commits else "")
            + f"; this grid: code version {code}{here_commit}. ")
    if differ:
        text += "Package versions that differ: " + "; ".join(differ) + ". "
    elif theirs:
        text += "Package versions: the same (" + ", ".join(f"{n} {v}" for n, v in ours.items() if n in theirs) + "). "
    if unknown and theirs:
        text += f"Not recorded there: {', '.join(unknown)}. "
    elif not theirs:
        text += "The reference's package versions are not recorded (no sessions.jsonl or environment-freeze file). "
    text += ("Its runs are used as they are: a difference between the two sources may come from the code or the "
             "packages as well as from the optimizers (docs/reproducibility.md).")
    return text


def for_grid(grid_cfg: DictConfig, specs: Sequence[Any], project: Path,
             out: Path) -> tuple[Reference | None, list[str]]:
    """The grid's reference (``reference``, ``reference_ignore``), its task checked against the
    grid's runs (`specs`) before any run starts; (None, notes) when there is none to use.

    Raises:
        BenchError: a reference named on the command line that is missing, has no runs.csv or
            had another task (`TaskMismatch`). The default reference is only skipped, with a note.
    """
    value = grid_cfg.get("reference")
    inits = list(dict.fromkeys(s.init for s in specs))
    reference, notes = load(None if value is None else str(value), project, inits, [s.key for s in specs], out)
    if reference is None:
        return None, notes
    ignore = [str(k) for k in grid_cfg.get("reference_ignore") or []]
    try:
        check_task(reference, specs, ignore)
    except TaskMismatch as err:
        if str(value) != default_path():
            raise
        return None, [*notes, f"{err}; the default reference is skipped"]
    if ignore:
        notes.append(f"the task check skipped {', '.join(ignore)} (reference_ignore)")
    reference.notes = notes
    return reference, notes
