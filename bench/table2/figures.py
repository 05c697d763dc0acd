"""Figs. 5–9 of the paper from the grid's runs (matplotlib, Agg backend).

- ``fig5_convergence.png``: best feasible F against roll-outs on ``figures.convergence_init``
  (r2), one curve per optimizer (several runs: median and IQR band).
- ``fig6_infeasible_starts.png``, ``fig7_feasible_starts.png``: F* (and I for feasible starts)
  per initial set and optimizer, box plots over runs (one run: a marker), for the sets whose
  start is infeasible / feasible in *this* grid. A group with no set is drawn as a note.
- ``fig8_trajectories.png``: the references of ``figures.references`` (waist Z, CoM X) on
  ``figures.trajectory_init`` (all): initial and optimized (several runs: median and IQR).
- ``fig9_torques.png``: the torques of ``figures.torque_joints`` (hips, torso, shoulders) on the
  same set, initial vs optimized.

- ``fig10_ecdf.png``: across sets, COCO-style: the ECDF of F*/F_initial over every (set, run) of
  each optimizer, this grid's and the reference's (`fig10_ecdf`);
- ``fig11_data_profile.png``: the data profile: the fraction of (set, run) pairs that reached
  I >= 10, 20, 30 % against the roll-outs spent (`fig11_data_profile`).

Figs. 8–9 read the trajectories each run stored (``trajectory.csv.gz`` for x0,
``trajectory_best.csv.gz`` for its best point), so nothing is re-simulated here. A figure whose
set is not in the grid (no r2, no all) is skipped; `make_figures` returns a note for each.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from omegaconf import DictConfig  # noqa: E402

from bench.atomic import atomic_write_bytes  # noqa: E402
from bench.table2.aggregate import FAILED, INFEASIBLE_START, PERCENT  # noqa: E402
from bench.table2.store import RunStore  # noqa: E402

INITIAL_COLOR = "black"
BAND_ALPHA = 0.25
LINE_WIDTH = 1.3
BOX_WIDTH = 0.8  # of the slot of one initial set, shared by the optimizers


@dataclass
class FigureReport:
    """The figures written and the notes of those skipped or drawn empty."""

    written: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


class _Style:
    """Colours and display names of the optimizers (stable across figures)."""

    def __init__(self, optimizers: Sequence[str], names: DictConfig) -> None:
        cmap = plt.get_cmap("tab10")
        self.color = {o: cmap(i % cmap.N) for i, o in enumerate(optimizers)}
        self.name = {o: str(names.get(o, o)) if names is not None else o for o in optimizers}


def _save(fig: plt.Figure, path: Path, dpi: int) -> None:
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def _band(ax: plt.Axes, x: np.ndarray, curves: np.ndarray, quantiles: Sequence[float], color, label: str) -> None:
    """Median line and IQR band of `curves` (runs x points); one run: its line."""
    if curves.shape[0] == 1:
        ax.plot(x, curves[0], color=color, label=label, lw=LINE_WIDTH)
        return
    with warnings.catch_warnings():  # a point where no run has a value (t = 0 torques) stays NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        q1, med, q3 = np.nanquantile(curves, sorted(quantiles), axis=0)
    ax.plot(x, med, color=color, label=f"{label} (median, IQR; {curves.shape[0]} runs)", lw=LINE_WIDTH)
    ax.fill_between(x, q1, q3, color=color, alpha=BAND_ALPHA, lw=0)


def best_so_far(history: pd.DataFrame, length: int) -> np.ndarray:
    """Best feasible f after each roll-out (NaN before the first feasible one), padded to
    `length` with the final value (a run that stopped early keeps its best)."""
    f = np.where(history["feasible"].astype(bool).to_numpy(), history["f"].to_numpy(dtype=float), np.inf)
    best = np.minimum.accumulate(f) if f.size else np.array([np.inf])
    best = np.where(np.isinf(best), np.nan, best)
    if best.size < length:
        best = np.concatenate([best, np.full(length - best.size, best[-1])])
    return best[:length]


def fig5_convergence(df: pd.DataFrame, store: RunStore, cfg: DictConfig, style: _Style, path: Path,
                     quantiles: Sequence[float]) -> str | None:
    """Fig. 5; returns a note instead when the set is not in the grid."""
    init = str(cfg.convergence_init)
    runs = df[(df["init"] == init) & (df["status"] != FAILED)]
    if runs.empty:
        return f"{path.name} skipped: initial set {init} is not in this grid (figures.convergence_init)"
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for opt in dict.fromkeys(runs["optimizer"]):
        mine = runs[runs["optimizer"] == opt]
        length = int(mine["n_evaluations"].max())
        curves = np.vstack([best_so_far(pd.read_csv(store.run_dir(k) / "history.csv"), length) for k in mine["key"]])
        _band(ax, np.arange(length), curves, quantiles, style.color[opt], style.name[opt])
    f0 = runs["F_initial"].iloc[0]
    if bool(runs["feasible_initial"].iloc[0]) and math.isfinite(f0):
        ax.axhline(f0, color=INITIAL_COLOR, ls="--", lw=1, label=f"F_initial = {f0:.2f}")
    ax.set_xlabel("roll-outs")
    ax.set_ylabel("best feasible F (Eq. 13)")
    ax.set_title(f"Fig. 5 — convergence on {init}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    _save(fig, path, int(cfg.dpi))
    return None


def _note_figure(path: Path, title: str, note: str, dpi: int) -> None:
    fig, ax = plt.subplots(figsize=(7, 2.2))
    ax.axis("off")
    ax.set_title(title)
    ax.text(0.5, 0.5, note, ha="center", va="center", wrap=True, fontsize=10)
    _save(fig, path, dpi)


def _boxes(ax: plt.Axes, df: pd.DataFrame, inits: Sequence[str], optimizers: Sequence[str], column: str,
           scale: float, style: _Style) -> None:
    """Grouped box plots of `column` (runs whose best is feasible) per set and optimizer."""
    slot = BOX_WIDTH / max(1, len(optimizers))
    for j, opt in enumerate(optimizers):
        for i, init in enumerate(inits):
            runs = df[(df["init"] == init) & (df["optimizer"] == opt) & (df["status"] != FAILED)]
            x = i - BOX_WIDTH / 2 + slot * (j + 0.5)
            if len(runs) and (runs["status"] == INFEASIBLE_START).all():
                ax.text(x, 0.02, "//", transform=ax.get_xaxis_transform(), ha="center", color=style.color[opt])
                continue
            v = (runs.loc[runs["feasible_best"], column] * scale).dropna().to_numpy()
            if v.size == 0:
                continue
            if v.size == 1 or np.ptp(v) == 0:  # one run, or runs that all ended at the same F
                ax.plot([x], v[:1], marker="D", ms=6, ls="", color=style.color[opt])
            else:
                bp = ax.boxplot(v, positions=[x], widths=slot * 0.85, patch_artist=True, manage_ticks=False,
                                flierprops={"marker": "o", "markersize": 4, "markerfacecolor": "none",
                                            "markeredgecolor": style.color[opt]})
                for part in bp["boxes"]:
                    part.set(facecolor=style.color[opt], alpha=0.6)
                for part in bp["medians"]:
                    part.set(color="black")
                if np.subtract(*np.quantile(v, [0.75, 0.25])) == 0:  # a flat box: mark its median
                    ax.plot([x], [np.median(v)], marker="D", ms=6, ls="", color=style.color[opt])
    for opt in optimizers:
        ax.plot([], [], marker="s", ls="", color=style.color[opt], label=style.name[opt])
    ax.set_xticks(range(len(inits)), inits)
    ax.grid(axis="y", alpha=0.3)


def fig_starts(df: pd.DataFrame, inits: Sequence[str], optimizers: Sequence[str], feasible: bool,
               cfg: DictConfig, style: _Style, path: Path) -> str | None:
    """Fig. 6 (feasible=False) or Fig. 7 (feasible=True); a note when the group is empty."""
    start = df[df["status"] != FAILED].groupby("init")["feasible_initial"].first().to_dict()
    group = [i for i in inits if i in start and bool(start[i]) == feasible]
    kind = "feasible" if feasible else "infeasible"
    number = 7 if feasible else 6
    title = f"Fig. {number} — optimal F from {kind} starts"
    if not group:
        note = (f"No initial set of this grid starts {kind}, so there is nothing to plot "
                f"(the paper: {'r1–r4, rall, all' if feasible else 's1–s5, sall'} started {kind}).")
        _note_figure(path, title, note, int(cfg.dpi))
        return f"{path.name}: no set starts {kind} in this grid; the figure holds that note"
    panels = [("F_best", 1.0, "F* (Eq. 13)")] + ([("improvement", PERCENT, "I (%)")] if feasible else [])
    fig, axes = plt.subplots(len(panels), 1, figsize=(max(6, 1.1 * len(group) + 2), 3.4 * len(panels)), squeeze=False)
    for ax, (column, scale, label) in zip(axes[:, 0], panels, strict=True):
        _boxes(ax, df, group, optimizers, column, scale, style)
        ax.set_ylabel(label)
    axes[0, 0].set_title(title + (f" ({', '.join(group)})"))
    axes[0, 0].legend(fontsize=8, ncol=len(optimizers))
    axes[-1, 0].set_xlabel("initial set")
    _save(fig, path, int(cfg.dpi))
    return None


def _trajectories(df: pd.DataFrame, store: RunStore, init: str, optimizers: Sequence[str]):
    """(initial trajectory, optimizer -> [best trajectories of its feasible runs])."""
    runs = df[(df["init"] == init) & (df["status"] != FAILED)]
    if runs.empty:
        return None, {}
    initial = pd.read_csv(store.run_dir(runs["key"].iloc[0]) / "trajectory.csv.gz")
    best = {}
    for opt in optimizers:
        keys = runs[(runs["optimizer"] == opt) & runs["feasible_best"]]["key"]
        if len(keys):
            best[opt] = [pd.read_csv(store.run_dir(k) / "trajectory_best.csv.gz") for k in keys]
    return initial, best


def _series_figure(initial: pd.DataFrame, best: dict, columns: Sequence[tuple[str, str]], style: _Style,
                   quantiles: Sequence[float], title: str, ncols: int) -> plt.Figure:
    nrows = math.ceil(len(columns) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(5.2 * ncols, 2.8 * nrows), squeeze=False, sharex=True)
    for ax, (column, label) in zip(axes.flat, columns, strict=False):  # more panels than columns: some stay empty
        t = initial["t"].to_numpy()
        ax.plot(t, initial[column], color=INITIAL_COLOR, lw=1.0, ls="--", label="initial", zorder=3)
        for opt, frames in best.items():
            n = min(len(f) for f in frames)
            curves = np.vstack([f[column].to_numpy()[:n] for f in frames])
            _band(ax, frames[0]["t"].to_numpy()[:n], curves, quantiles, style.color[opt], style.name[opt])
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(columns):]:
        ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def fig8_trajectories(df, store, cfg, optimizers, style, path, quantiles) -> str | None:
    """Fig. 8; a note instead when the set is not in the grid."""
    init = str(cfg.trajectory_init)
    initial, best = _trajectories(df, store, init, [o for o in cfg.trajectory_optimizers if o in optimizers])
    if initial is None:
        return f"{path.name} skipped: initial set {init} is not in this grid (figures.trajectory_init)"
    columns = [(f"{r}_ref", f"{r} reference (m)") for r in cfg.references]
    fig = _series_figure(initial, best, columns, style, quantiles, f"Fig. 8 — reference trajectories on {init}", 1)
    _save(fig, path, int(cfg.dpi))
    return None


def fig9_torques(df, store, cfg, optimizers, style, path, quantiles) -> str | None:
    """Fig. 9; a note instead when the set is not in the grid."""
    init = str(cfg.trajectory_init)
    initial, best = _trajectories(df, store, init, [o for o in cfg.trajectory_optimizers if o in optimizers])
    if initial is None:
        return f"{path.name} skipped: initial set {init} is not in this grid (figures.trajectory_init)"
    joints = [(g, j) for g, names in cfg.torque_joints.items() for j in names]
    columns = [(f"tau_{j}", f"{g}: {j} (N·m)") for g, j in joints]
    ncols = max(len(v) for v in cfg.torque_joints.values())
    fig = _series_figure(initial, best, columns, style, quantiles, f"Fig. 9 — torques at the v = 5 joints on {init}",
                         ncols)
    _save(fig, path, int(cfg.dpi))
    return None


def make_figures(df: pd.DataFrame, store: RunStore, out: Path, inits: Sequence[str], optimizers: Sequence[str],
                 cfg: DictConfig, table_cfg: DictConfig) -> FigureReport:
    """Write Figs. 5–9 into `out`; the report lists those written and the notes."""
    style = _Style(optimizers, table_cfg.names)
    q = list(table_cfg.quantiles)
    jobs = [
        ("fig5_convergence.png", lambda p: fig5_convergence(df, store, cfg, style, p, q)),
        ("fig6_infeasible_starts.png", lambda p: fig_starts(df, inits, optimizers, False, cfg, style, p)),
        ("fig7_feasible_starts.png", lambda p: fig_starts(df, inits, optimizers, True, cfg, style, p)),
        ("fig8_trajectories.png", lambda p: fig8_trajectories(df, store, cfg, optimizers, style, p, q)),
        ("fig9_torques.png", lambda p: fig9_torques(df, store, cfg, optimizers, style, p, q)),
    ]
    return _draw_all(jobs, out)


def _draw_all(jobs: Sequence[tuple[str, Callable[[Path], str | None]]], out: Path) -> FigureReport:
    """Draw each (file name, draw(path) -> note or None) into `out`: what was written, and the notes."""
    report = FigureReport()
    for name, draw in jobs:
        path = out / name
        path.unlink(missing_ok=True)  # never leave a figure of an earlier grid in place
        note = draw(path)
        if note:
            report.notes.append(note)
        if path.is_file():
            report.written.append(name)
    return report


# -- Figs. 10-11: across sets, COCO-style (this grid beside the reference) ----------------------

def _group_styles(groups: Sequence[tuple[str, str, int]], names: DictConfig) -> dict[tuple, dict]:
    """(optimizer, source, budget) -> line colour (by optimizer), style (solid: this grid,
    dashed: the reference) and label."""
    cmap = plt.get_cmap("tab10")
    colors: dict[str, object] = {}
    out = {}
    for opt, source, budget in groups:
        colors.setdefault(opt, cmap(len(colors) % cmap.N))
        name = str(names.get(opt, opt)) if names is not None else opt
        out[(opt, source, budget)] = {"color": colors[opt], "ls": "-" if source == "this" else "--",
                                      "label": f"{name} ({source}, K = {budget})"}
    return out


def _groups_of(runs: pd.DataFrame) -> list[tuple[str, str, int]]:
    ordered = runs.assign(_src=(runs["source"] != "this").astype(int)).sort_values("_src", kind="stable")
    return list(dict.fromkeys((str(o), str(s), int(b)) for o, s, b in
                              ordered[["optimizer", "source", "budget"]].itertuples(index=False)))


def fig10_ecdf(runs: pd.DataFrame, names: DictConfig, path: Path, dpi: int) -> str | None:
    """Fig. 10: the empirical distribution of F*/F_initial over every (set, run) of each
    optimizer, source and budget (the runs with an I: a feasible start); a note when none."""
    from bench.table2.stats import samples

    ok = samples(runs)
    title = "Fig. 10 — ECDF of F*/F_initial over every (set, run)"
    if ok.empty:
        _note_figure(path, title, "No run of this comparison has an improvement (every start infeasible or failed).",
                     dpi)
        return f"{path.name}: no run has an improvement; the figure holds that note"
    groups = _groups_of(ok)
    styles = _group_styles(groups, names)
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for g in groups:
        sel = ok[(ok["optimizer"] == g[0]) & (ok["source"] == g[1]) & (ok["budget"] == g[2])]
        ratio = np.sort(1.0 - sel["I"].to_numpy(dtype=float) / PERCENT)
        y = np.arange(1, ratio.size + 1) / ratio.size
        st = styles[g]
        ax.step(np.concatenate([[ratio[0]], ratio]), np.concatenate([[0.0], y]), where="post", color=st["color"],
                ls=st["ls"], lw=LINE_WIDTH, label=f"{st['label']}: {ratio.size} runs, {sel['init'].nunique()} sets")
    ax.axvline(1.0, color=INITIAL_COLOR, ls=":", lw=1)
    ax.set_xlabel("F* / F_initial (1 − I; lower is better)")
    ax.set_ylabel("fraction of (set, run) pairs ≤ x")
    ax.set_ylim(0, 1.02)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    _save(fig, path, dpi)
    return None


def fig11_data_profile(hits: pd.DataFrame, names: DictConfig, path: Path, dpi: int) -> str | None:
    """Fig. 11: the data profile: for each target I (10, 20, 30 %), the fraction of (set, run)
    pairs of each optimizer, source and budget whose best feasible F had reached it after r
    roll-outs (x0 included), against r (log scale); a note when no run has a history."""
    title = "Fig. 11 — data profile: (set, run) pairs that reached I ≥ target, against roll-outs"
    if hits.empty:
        _note_figure(path, title, "No run of this comparison has both an improvement and a history.csv.", dpi)
        return f"{path.name}: no run has an improvement and a history; the figure holds that note"
    groups = _groups_of(hits)
    styles = _group_styles(groups, names)
    targets = sorted(set(hits["target"]))
    r_max = int(max(b for _, _, b in groups)) + 1
    r = np.unique(np.round(np.geomspace(1, r_max, 200)).astype(int))
    fig, axes = plt.subplots(1, len(targets), figsize=(4.2 * len(targets), 3.8), sharey=True, squeeze=False)
    for ax, target in zip(axes[0], targets, strict=True):
        for g in groups:
            sel = hits[(hits["optimizer"] == g[0]) & (hits["source"] == g[1]) & (hits["budget"] == g[2])
                       & (hits["target"] == target)]["rollouts"].to_numpy(dtype=float)
            if sel.size == 0:
                continue
            st = styles[g]
            x = r[r <= g[2] + 1]
            ax.step(x, (sel[None, :] <= x[:, None]).mean(axis=1), where="post", color=st["color"], ls=st["ls"],
                    lw=LINE_WIDTH, label=f"{st['label']}: {sel.size} pairs")
        ax.set_xscale("log")
        ax.set_title(f"I ≥ {target:g} %", fontsize=10)
        ax.set_xlabel("roll-outs (x0 included)")
        ax.grid(alpha=0.3, which="both")
    axes[0, 0].set_ylabel("fraction of (set, run) pairs")
    axes[0, 0].set_ylim(0, 1.02)
    axes[0, -1].legend(fontsize=6, loc="upper left")
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    _save(fig, path, dpi)
    return None


def comparison_figures(comp, out: Path, cfg: DictConfig, table_cfg: DictConfig) -> FigureReport:
    """Figs. 10-11 of a `bench.table2.aggregate.Comparison` into `out`."""
    dpi = int(cfg.dpi)
    return _draw_all([("fig10_ecdf.png", lambda p: fig10_ecdf(comp.runs, table_cfg.names, p, dpi)),
                      ("fig11_data_profile.png", lambda p: fig11_data_profile(comp.hits, table_cfg.names, p, dpi))],
                     out)
