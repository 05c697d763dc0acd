"""runs.csv and Table II (csv and markdown) from the grid's rows.

- ``runs.csv``: one row per run of the current grid (`bench.table2.worker.RUN_FIELDS`, then
  ``key`` -- the run's folder under runs/ -- and ``reason`` for a failed run). Booleans are
  ``true``/``false``; ``improvement`` is a fraction, empty where the start is infeasible.
- ``table2.csv``: one row per initial set: ``init, F_initial, feasible_initial, start_known``
  (false when every run of the set failed), then for each
  optimizer ``<opt>_runs, <opt>_feasible_runs, <opt>_F, <opt>_F_q1, <opt>_F_q3, <opt>_I,
  <opt>_I_q1, <opt>_I_q3, <opt>_note``: F* and I (%) as median and quartiles over the runs
  whose best point is feasible (one run: all three equal), the note "/" (start infeasible, no
  I), "//" (the optimizer could not start: every run ``infeasible_start``) or "failed".
- ``table2.md``: the paper's layout (F_initial; F* and I per optimizer; several runs as
  "median (q1 – q3)"; "/" and "//" as in the paper).
- ``runs.parquet``: runs.csv's rows with their types; ``history.parquet``: every roll-out of
  every run of the grid (``key, optimizer, init, seed, perturbation, budget``, then the columns of
  history.csv), so that ``pd.read_parquet`` gives the whole grid in one line.
- ``comparison.csv``, ``comparison_tests.csv``, ``comparison_ranking.csv``: this grid's groups
  and the reference's (`bench.table2.reference`) on the same sets, their statistics
  (`bench.table2.stats`; `compare`, `write_comparison`).
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from bench.atomic import atomic_write_bytes, atomic_write_text
from bench.table2.worker import FAILED, RUN_FIELDS

INFEASIBLE_START = "infeasible_start"
SLASH, DOUBLE_SLASH = "/", "//"
PERCENT = 100.0
BOOL_COLUMNS = ("feasible_initial", "feasible_best")


PLAIN = -1  # the perturbation index of a run from x0 itself (bench.table2.grid.PLAIN)


def runs_frame(rows: Iterable[dict], perturbations: Mapping[str, int] | None = None) -> pd.DataFrame:
    """The grid's rows as a typed DataFrame (booleans bool, numbers float, NaN for null), with a
    last column ``perturbation``: the run's start index (`bench.table2.grid.RunSpec`; -1 for x0
    itself), from the row, else from `perturbations` (key -> index), else -1."""
    rows = list(rows)
    pert = perturbations or {}
    given = [r.get("perturbation") for r in rows]
    df = pd.DataFrame(rows, columns=[*RUN_FIELDS, "key", "reason"])
    df["perturbation"] = [int(g) if g is not None and not (isinstance(g, float) and math.isnan(g))
                          else int(pert.get(str(k), PLAIN)) for g, k in zip(given, df["key"], strict=True)]
    for col in BOOL_COLUMNS:
        df[col] = df[col].map(
            lambda v: bool(v) if v is not None and not (isinstance(v, float) and math.isnan(v)) else False
        ).astype(bool)  # bool even without a row: an empty object mask would select columns, not rows
    for col in ("F_initial", "F_best", "improvement", "wall_s"):
        df[col] = pd.to_numeric(df[col], errors="coerce").astype(float)
    for col in ("seed", "budget", "n_evaluations"):
        df[col] = pd.to_numeric(df[col], errors="coerce").fillna(0).astype(int)
    df["reason"] = df["reason"].astype(object).where(df["reason"].notna(), "").astype(str)
    return df


def write_runs_csv(df: pd.DataFrame, path: Path) -> None:
    """runs.csv (atomic), booleans as true/false."""
    out = df.copy()
    for col in BOOL_COLUMNS:
        out[col] = out[col].map({True: "true", False: "false"})
    atomic_write_text(path, out.to_csv(index=False, float_format="%.10g"))


def read_runs_csv(path: Path) -> pd.DataFrame:
    """runs.csv back as `runs_frame` types."""
    df = pd.read_csv(path, keep_default_na=True, dtype={"reason": str, "key": str})
    for col in BOOL_COLUMNS:
        df[col] = df[col].astype(str).str.lower().map({"true": True, "false": False})
    return runs_frame(df.to_dict("records"))


def _stats(values: pd.Series, quantiles: Sequence[float]) -> tuple[float, float, float]:
    """(median, q1, q3) of the finite values; NaNs when none."""
    v = values.dropna().to_numpy(dtype=float)
    if v.size == 0:
        return (math.nan, math.nan, math.nan)
    q1, med, q3 = np.quantile(v, sorted(quantiles))
    return (float(med), float(q1), float(q3))


def table2_frame(
    df: pd.DataFrame, inits: Sequence[str], optimizers: Sequence[str], quantiles: Sequence[float]
) -> pd.DataFrame:
    """Table II as numbers: one row per initial set (see the module doc for the columns)."""
    records = []
    for init in inits:
        runs = df[df["init"] == init]
        ok = runs[runs["status"] != FAILED]
        rec: dict = {"init": init, "F_initial": math.nan, "feasible_initial": False, "start_known": bool(len(ok))}
        if len(ok):
            if "perturbation" in ok and (ok["perturbation"] == PLAIN).any():
                ok = ok[ok["perturbation"] == PLAIN]  # the set's start is x0 itself, not a perturbed one
            rec["feasible_initial"] = bool(ok["feasible_initial"].iloc[0])
            rec["F_initial"] = float(ok["F_initial"].iloc[0]) if rec["feasible_initial"] else math.nan
        for opt in optimizers:
            mine = runs[runs["optimizer"] == opt]
            done = mine[mine["status"] != FAILED]
            best = done[done["feasible_best"]]
            f = _stats(best["F_best"], quantiles)
            i = _stats(best["improvement"] * PERCENT, quantiles)
            if len(mine) and not len(done):
                note = FAILED
            elif len(done) and (done["status"] == INFEASIBLE_START).all():
                note = DOUBLE_SLASH
            elif len(done) and not bool(done["feasible_initial"].iloc[0]):
                note = SLASH
            else:
                note = ""
            rec.update({
                f"{opt}_runs": int(len(done)), f"{opt}_feasible_runs": int(len(best)),
                f"{opt}_F": f[0], f"{opt}_F_q1": f[1], f"{opt}_F_q3": f[2],
                f"{opt}_I": i[0], f"{opt}_I_q1": i[1], f"{opt}_I_q3": i[2],
                f"{opt}_failed": int(len(mine) - len(done)), f"{opt}_note": note,
            })
        records.append(rec)
    return pd.DataFrame(records)


def _num(v: float, decimals: int) -> str:
    return f"{v:.{decimals}f}"


def _cell_f(row: pd.Series, opt: str, decimals: int) -> str:
    note, n, n_ok = row[f"{opt}_note"], row[f"{opt}_runs"], row[f"{opt}_feasible_runs"]
    if note == FAILED:
        return "failed"
    if note == DOUBLE_SLASH:
        return DOUBLE_SLASH
    if n == 0:
        return ""
    if n_ok == 0:
        return "no feasible point"
    text = _num(row[f"{opt}_F"], decimals)
    if n > 1:
        text += f" ({_num(row[f'{opt}_F_q1'], decimals)} – {_num(row[f'{opt}_F_q3'], decimals)})"
    if n_ok < n:
        text += f" [{n_ok}/{n} feasible]"
    if row[f"{opt}_failed"]:
        text += f" [{row[f'{opt}_failed']} failed]"
    return text


def _cell_i(row: pd.Series, opt: str, decimals: int) -> str:
    note, n = row[f"{opt}_note"], row[f"{opt}_runs"]
    if note in (SLASH, DOUBLE_SLASH):
        return SLASH
    if note == FAILED or n == 0 or math.isnan(row[f"{opt}_I"]):
        return ""
    text = f"{_num(row[f'{opt}_I'], decimals)} %"
    if n > 1:
        text = (f"{_num(row[f'{opt}_I'], decimals)} "
                f"({_num(row[f'{opt}_I_q1'], decimals)} – {_num(row[f'{opt}_I_q3'], decimals)}) %")
    return text


def runs_per_set(df_runs: pd.DataFrame, opt: str) -> int:
    """The most runs `opt` has on one set (its seeds, or its perturbed starts)."""
    mine = df_runs[df_runs["optimizer"] == opt]
    return int(mine.groupby("init").size().max()) if len(mine) else 0


def _header(df_runs: pd.DataFrame, opt: str, names: DictConfig) -> str:
    mine = df_runs[df_runs["optimizer"] == opt]
    budgets = sorted(set(mine["budget"].tolist()))
    k = "/".join(str(b) for b in budgets) if budgets else "?"
    n = runs_per_set(df_runs, opt)
    name = str(names.get(opt, opt)) if names is not None else opt
    return f"{name}, {n} runs with K = {k}" if n > 1 else f"{name}, K = {k}"


def table2_markdown(table: pd.DataFrame, df_runs: pd.DataFrame, optimizers: Sequence[str], names: DictConfig,
                    decimals: int) -> str:
    """Table II in the paper's layout, as a markdown table with its legend."""
    cols = ["Initial set", "Initial F"]
    for opt in optimizers:
        head = _header(df_runs, opt, names)
        several = runs_per_set(df_runs, opt) > 1
        cols += [f"{head}: F*" + (" median (IQR)" if several else ""), "I" + (" median (IQR)" if several else "")]
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join(["---"] + ["---:"] * (len(cols) - 1)) + "|"]
    for _, row in table.iterrows():
        start = _num(row["F_initial"], decimals) if row["feasible_initial"] else SLASH
        cells = [str(row["init"]), start if row["start_known"] else FAILED]
        for opt in optimizers:
            cells += [_cell_f(row, opt, decimals), _cell_i(row, opt, decimals)]
        lines.append("| " + " | ".join(cells) + " |")
    legend = (
        "\nF: Eq. 13 (dimensionless), F*: the best feasible F found (the start included), "
        "I = 1 − F*/F_initial (Eq. 18) in %. Several runs: median (q1 – q3) over the runs. "
        "\"/\": the start is infeasible, so F_initial and I do not exist; \"//\": the optimizer "
        "cannot start from an infeasible point (CCMA-ES, status infeasible_start); "
        "\"no feasible point\": no roll-out of the run was feasible; [k/n feasible]: only k of "
        "the n runs found a feasible point (the statistics are over those k).\n"
    )
    return "\n".join(lines) + "\n" + legend


def write_tables(df_runs: pd.DataFrame, out: Path, inits: Sequence[str], optimizers: Sequence[str],
                 table_cfg: DictConfig) -> pd.DataFrame:
    """runs.csv, table2.csv and table2.md in `out`; returns Table II as numbers."""
    write_runs_csv(df_runs, out / "runs.csv")
    table = table2_frame(df_runs, inits, optimizers, list(table_cfg.quantiles))
    atomic_write_text(out / "table2.csv", table.to_csv(index=False, float_format="%.6g"))
    md = table2_markdown(table, df_runs, optimizers, table_cfg.names, int(table_cfg.decimals))
    atomic_write_text(out / "table2.md", "# Table II (this run)\n\n" + md)
    return table


# -- parquet -----------------------------------------------------------------------------------

def write_parquet(df: pd.DataFrame, path: Path) -> None:
    """`df` as a parquet file (pyarrow), written atomically."""
    buf = io.BytesIO()
    df.to_parquet(buf, index=False)
    atomic_write_bytes(path, buf.getvalue())


class Histories:
    """Every run's history.csv, read once: ``(source, key) -> DataFrame or None`` (this grid's
    from `store`, the reference's from its folder)."""

    def __init__(self, store, reference=None) -> None:
        self.store, self.reference = store, reference
        self._cache: dict[tuple[str, str], pd.DataFrame | None] = {}

    def __call__(self, source: str, key: str) -> pd.DataFrame | None:
        k = (str(source), str(key))
        if k not in self._cache:
            if source == THIS:
                path = self.store.run_dir(key) / "history.csv"
                self._cache[k] = pd.read_csv(path) if path.is_file() else None
            else:
                self._cache[k] = self.reference.history(key) if self.reference is not None else None
        return self._cache[k]


HISTORY_KEYS = ("key", "optimizer", "init", "seed", "perturbation", "budget")


def history_frame(df_runs: pd.DataFrame, histories: Callable[[str, str], pd.DataFrame | None]) -> pd.DataFrame:
    """Every roll-out of the grid's finished runs: ``key, optimizer, init, seed, perturbation,
    budget``, then history.csv's columns (``index, x_0.., f, g_<constraint>.., feasible, wall_s``)."""
    parts = []
    for r in df_runs[df_runs["status"] != FAILED].itertuples():
        h = histories(THIS, r.key)
        if h is None:
            continue
        ids = pd.DataFrame({"key": r.key, "optimizer": r.optimizer, "init": r.init, "seed": int(r.seed),
                            "perturbation": int(getattr(r, "perturbation", PLAIN)), "budget": int(r.budget)},
                           index=h.index)
        parts.append(pd.concat([ids, h], axis=1))
    if not parts:
        return pd.DataFrame(columns=list(HISTORY_KEYS))
    out = pd.concat(parts, ignore_index=True)
    return out.astype({"feasible": bool}) if "feasible" in out else out


def write_parquets(df_runs: pd.DataFrame, out: Path, histories: Callable[[str, str], pd.DataFrame | None]) -> None:
    """runs.parquet and history.parquet in `out`."""
    write_parquet(df_runs, out / "runs.parquet")
    write_parquet(history_frame(df_runs, histories), out / "history.parquet")


# -- the comparison with a reference -----------------------------------------------------------

THIS = "this"


@dataclass
class Comparison:
    """This grid's runs and the reference's on the same sets, and their statistics.

    Attributes:
        runs: both sources' runs (runs.csv's columns, ``source``, ``code_version``).
        summary, tests, ranking: comparison.csv, comparison_tests.csv, comparison_ranking.csv
            (`bench.table2.stats`).
        hits: per run with an I and a history, the roll-outs at which it first reached each
            target I (`bench.table2.stats.first_hits`): ``source, optimizer, budget, init, key,
            target, rollouts`` (inf: never), for Fig. 11.
        reference: the reference (None: this grid alone).
        notes: what the comparison left out.
    """

    runs: pd.DataFrame
    summary: pd.DataFrame
    tests: pd.DataFrame
    ranking: pd.DataFrame
    hits: pd.DataFrame
    reference: object = None
    notes: list[str] = field(default_factory=list)


def compare(df_runs: pd.DataFrame, code_version: str, histories: Callable[[str, str], pd.DataFrame | None],
            inits: Sequence[str], reference=None) -> Comparison:
    """The comparison of this grid's runs (and the reference's, when given) per set."""
    from bench.table2 import stats

    this = df_runs.assign(source=THIS, code_version=code_version)
    parts = [this]
    if reference is not None and len(reference.runs):
        parts.append(reference.runs)
    runs = pd.concat(parts, ignore_index=True) if len(parts) > 1 else this.reset_index(drop=True)
    runs = runs[runs["init"].isin(list(inits))].reset_index(drop=True)

    def at_budget(rows: pd.DataFrame, budget: int) -> np.ndarray:
        out = []
        for r in rows.itertuples():
            h = histories(r.source, r.key)
            out.append(math.nan if h is None else stats.improvement_at(h, float(r.F_initial), budget))
        return np.array(out, dtype=float)

    notes = list(getattr(reference, "notes", []) or [])
    hits = []
    missing = 0
    for r in stats.samples(runs).itertuples():
        h = histories(r.source, r.key)
        if h is None:
            missing += 1
            continue
        for target, n in zip(stats.TARGETS, stats.first_hits(h, float(r.F_initial)), strict=True):
            hits.append({"source": r.source, "optimizer": r.optimizer, "budget": int(r.budget), "init": r.init,
                         "key": r.key, "target": target, "rollouts": n})
    if missing:
        notes.append(f"{missing} runs have no history.csv: they are left out of Fig. 11 and of comparisons at a "
                     "smaller budget than their own")
    return Comparison(
        runs=runs, summary=stats.summary(runs, inits), tests=stats.pairwise_tests(runs, at_budget, inits=inits),
        ranking=stats.fixed_budget_ranking(runs, at_budget, inits=inits),
        hits=pd.DataFrame(hits, columns=["source", "optimizer", "budget", "init", "key", "target", "rollouts"]),
        reference=reference, notes=notes)


def write_comparison(comp: Comparison, out: Path) -> None:
    """comparison.csv, comparison_tests.csv and comparison_ranking.csv in `out` (I in %)."""
    atomic_write_text(out / "comparison.csv", comp.summary.to_csv(index=False, float_format="%.6g"))
    atomic_write_text(out / "comparison_tests.csv", comp.tests.to_csv(index=False, float_format="%.6g"))
    atomic_write_text(out / "comparison_ranking.csv", comp.ranking.to_csv(index=False, float_format="%.6g"))
