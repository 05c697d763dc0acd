"""The grid's report as a web page: ``<out>/index.html``, a page per run, and their videos.

    python -m bench.table2.html [out=DIR] [html.videos=false] [render.KEY=VALUE ...]   # make report

What it writes into ``out`` (every link relative, nothing fetched from a network):

- ``index.html``: our Table II beside the paper's (`bench.table2.report.side_by_side`), the
  videos (per initial set: the start, and for each optimizer the optimum of its best and of its
  median run, by F* among the runs whose best is feasible; the upper median for an even count), the
  figures of the grid (fig5–fig9, as `bench.table2.figures` drew them), every run, linked to
  its page, and the failed runs (`failed_table`: the first line of each reason, escaped, and a
  link to its run.log);
- ``html/<key>.html``: one run: its result, its convergence (every roll-out's F and the best
  feasible F so far, from ``history.csv``), its margins over time and its torques by joint group
  (the root mean square over the group's joints of τ(t), N·m; groups of the run's
  ``diagnostics.joint_groups``), start and best point, from its stored trajectories
  (nothing re-simulated); charts are inline SVG;
- ``videos/<set>_start.mp4``, ``videos/<set>_<optimizer>_{best,median}.mp4``: single panels
  made by `bench.render` in spawned processes, re-simulated from the stored weights (a video
  whose F does not reproduce is not made, and the page says why). ``videos/manifest.json``
  remembers which run and which render settings made each file: an unchanged video is kept
  (``html.force=true`` renders them all again, e.g. after the renderer's code changed).
- ``report.css``: the pages' style.

The runs are those of ``runs.csv`` (the last grid on this folder); figures and report.md are
linked as the grid wrote them.
"""

from __future__ import annotations

import hashlib
import html
import json
import math
import re
import sys
import time
import urllib.parse
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from bench.atomic import atomic_write_text
from bench.errors import BenchError, asks_for_help
from bench.table2.aggregate import FAILED, PERCENT, read_runs_csv, table2_frame
from bench.table2.store import RunStore

if TYPE_CHECKING:  # the annotation only: index_page imports report where it needs it, as before
    from bench.table2.report import FailedRun

INDEX = "index.html"
PAGES = "html"
VIDEOS = "videos"
MANIFEST = "manifest.json"
CSS = "report.css"
FIGURES = ("fig5_convergence.png", "fig6_infeasible_starts.png", "fig7_feasible_starts.png",
           "fig8_trajectories.png", "fig9_torques.png")
LINKS = ("report.md", "table2.md", "table2.csv", "runs.csv")
START, BEST, MEDIAN = "start", "best", "median"
INITIAL_STYLE = ("#555555", "5,3")  # colour and dash of the start's curves
BEST_COLOUR = "#d62728"
FEASIBLE_COLOUR, INFEASIBLE_COLOUR = "#2ca02c", "#bbbbbb"
DOT_PX = 3  # px, diameter of a roll-out's dot
LEGEND_LINE_PX = 11  # px between two lines of a chart's legend (font size 10)

STYLE = """
body { font-family: sans-serif; margin: 1.2em auto; max-width: 1500px; padding: 0 1em; color: #222; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.85em; }
th, td { border: 1px solid #ccc; padding: 2px 6px; text-align: right; vertical-align: top; }
th:first-child, td:first-child { text-align: left; }
table.videos { width: 100%; table-layout: fixed; }
table.videos td { text-align: center; font-size: 0.8em; }
table.videos td:first-child, table.videos th:first-child { width: 4em; }
table.videos video { width: 100%; height: auto; }
figure { display: inline-block; margin: 0.4em; vertical-align: top; }
figcaption { font-size: 0.8em; max-width: 640px; }
img.fig { max-width: 760px; width: 100%; }
svg { background: #fff; }
.note { color: #777; }
.charts { display: flex; flex-wrap: wrap; gap: 6px; }
"""

#: Plays the videos of a row (the start beside the optima), or all of them, together from t = 0.
SCRIPT = """
function playFromStart(videos) { videos.forEach(v => { v.currentTime = 0; v.play().catch(() => {}); }); }
function playRow(button) { playFromStart(button.closest('tr').querySelectorAll('video')); }
function playAll() { playFromStart(document.querySelectorAll('video')); }
"""


# -- configuration ------------------------------------------------------------------------------
@dataclass
class Context:
    """What the pages are made from."""

    out: Path
    runs: pd.DataFrame
    inits: list[str]
    optimizers: list[str]
    grid: DictConfig  # conf/table2.yaml composed (names, quantiles, report.paper)
    render: DictConfig  # conf/render.yaml with overrides
    overrides: list[str]
    store: RunStore = field(init=False)

    def __post_init__(self) -> None:
        self.store = RunStore(self.out / "runs")

    def name(self, opt: str) -> str:
        return str(self.grid.table.names.get(opt, opt))


def _esc(v: Any) -> str:
    return html.escape(str(v))


def _num(v: Any, fmt: str = ".2f") -> str:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return "—"
    return "—" if math.isnan(f) else format(f, fmt)


# -- videos -------------------------------------------------------------------------------------
@dataclass
class Video:
    """One cell of the video table: a file (relative to out) or why there is none."""

    file: str | None
    caption: str
    key: str | None = None
    note: str = ""


def chosen_runs(runs: pd.DataFrame) -> dict[str, pd.Series]:
    """The best and the median run by F* among the runs whose best is feasible (the upper
    median for an even count: with two runs, the other one)."""
    ok = runs[(runs["status"] != FAILED) & runs["feasible_best"]].sort_values(["F_best", "seed"], kind="stable")
    if ok.empty:
        return {}
    return {BEST: ok.iloc[0], MEDIAN: ok.iloc[len(ok) // 2]}


def plan_videos(ctx: Context) -> tuple[dict[tuple[str, str], Video], dict[str, tuple[str, str, str]]]:
    """(cells: (set, column) -> Video, clips: file -> (run key, which, label)); columns are
    ``start`` and ``<optimizer>:best`` / ``<optimizer>:median``."""
    cells: dict[tuple[str, str], Video] = {}
    clips: dict[str, tuple[str, str, str]] = {}
    df = ctx.runs
    for init in ctx.inits:
        mine = df[(df["init"] == init) & (df["status"] != FAILED)]
        if mine.empty:
            cells[(init, START)] = Video(None, "start", note="every run failed")
            continue
        first = mine.iloc[0]
        start = f"{VIDEOS}/{init}_start.mp4"
        clips[start] = (str(first["key"]), "initial", "")
        cells[(init, START)] = Video(start, f"start · F = {_num(first['F_initial'])}"
                                     + ("" if first["feasible_initial"] else " (infeasible)"), str(first["key"]))
        x0 = ctx.store.result(str(first["key"])).get("x_initial")
        for opt in ctx.optimizers:
            chosen = chosen_runs(mine[mine["optimizer"] == opt])
            if not chosen:
                for which in (BEST, MEDIAN):
                    cells[(init, f"{opt}:{which}")] = Video(None, f"{ctx.name(opt)} {which}",
                                                            note="no feasible optimum")
                continue
            for which, row in chosen.items():
                key = str(row["key"])
                gain = "" if pd.isna(row["improvement"]) else f" · I = {_num(row['improvement'] * PERCENT, '.1f')} %"
                caption = f"{ctx.name(opt)} {which} run (seed {int(row['seed'])}) · F* = {_num(row['F_best'])}{gain}"
                if ctx.store.result(key).get("x_best") == x0:
                    cells[(init, f"{opt}:{which}")] = Video(start, caption, key, note="its best point is the start")
                    continue
                if which == MEDIAN and key == str(chosen[BEST]["key"]):
                    cells[(init, f"{opt}:{which}")] = Video(cells[(init, f"{opt}:{BEST}")].file, caption, key,
                                                            note="the only run")
                    continue
                file = f"{VIDEOS}/{init}_{opt}_{which}.mp4"
                clips[file] = (key, "best", f"{ctx.name(opt)} {which} run (seed {int(row['seed'])})")
                cells[(init, f"{opt}:{which}")] = Video(file, caption, key)
    return cells, clips


def _render_hash(cfg: DictConfig) -> str:
    """What a video depends on besides its run: the render and mesh settings."""
    text = OmegaConf.to_yaml(OmegaConf.masked_copy(cfg, ["render", "meshes"]), resolve=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def make_videos(ctx: Context, cells: dict[tuple[str, str], Video], clips: dict[str, tuple[str, str, str]],
                progress: bool = True) -> list[str]:
    """Render the clips not yet on disk with these settings; notes for those that failed."""
    from bench.render.video import Clip, film_many

    overrides = [*ctx.overrides, f"render.size=[{ctx.render.html.size[0]},{ctx.render.html.size[1]}]"]
    from bench.render.config import load

    cfg = load(overrides)
    digest = _render_hash(cfg)
    folder = ctx.out / VIDEOS
    folder.mkdir(parents=True, exist_ok=True)
    manifest_path = folder / MANIFEST
    manifest = json.loads(manifest_path.read_text()) if manifest_path.is_file() else {}
    todo = []
    for file, (key, which, label) in clips.items():
        entry = {"key": key, "which": which, "render": digest}
        kept = {k: manifest.get(file, {}).get(k) for k in entry}
        if (ctx.out / file).is_file() and kept == entry and not bool(ctx.render.html.force):
            continue
        clip = Clip(str(ctx.store.run_dir(key)), (which,), str(ctx.out / file), poster=False, label=label or None)
        todo.append((file, entry, clip))
    notes = []
    results = film_many([c for _, _, c in todo], overrides, int(ctx.render.html.n_jobs), progress=progress)
    failed = set()
    for (file, entry, _), result in zip(todo, results, strict=True):
        if isinstance(result, str):
            notes.append(result)
            failed.add(file)
            manifest.pop(file, None)
        else:
            manifest[file] = {**entry, "torso_pitch_max_deg": next(iter(result.torso_pitch_max_deg.values()), None),
                              "bytes": result.bytes}
    atomic_write_text(manifest_path, json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    for cell in cells.values():
        pitch = manifest.get(cell.file, {}).get("torso_pitch_max_deg") if cell.file else None
        if pitch is not None and "torso pitch" not in cell.caption:  # how far the motion bends the back
            cell.caption += f" · torso pitch ≤ {pitch:.0f}°"
        if cell.file in failed or (cell.file and not (ctx.out / cell.file).is_file()):
            cell.note = next((n for n in notes if cell.file and cell.file in n), "not rendered")
            cell.file = None
    return notes


# -- SVG charts ---------------------------------------------------------------------------------
def _ticks(lo: float, hi: float, n: int = 4) -> list[float]:
    """Round tick values covering [lo, hi]."""
    span = hi - lo
    if not span > 0:
        return [lo]
    raw = span / n
    step = 10 ** math.floor(math.log10(raw))
    step *= next(m for m in (1, 2, 5, 10) if m * step >= raw)
    return [v for v in np.arange(math.ceil(lo / step) * step, hi + step * 1e-9, step)]


def _decimate(x: np.ndarray, y: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """At most n evenly spaced points (the first and last kept)."""
    if len(x) <= n:
        return x, y
    idx = np.unique(np.linspace(0, len(x) - 1, n).round().astype(int))
    return x[idx], y[idx]


@dataclass
class Series:
    """One curve (or dots) of a chart."""

    x: np.ndarray
    y: np.ndarray
    colour: str
    label: str
    dash: str = ""
    dots: bool = False


def svg_chart(series: Sequence[Series], title: str, xlabel: str, ylabel: str, chart: DictConfig, n_points: int,
              hlines: Sequence[tuple[float, str]] = (), ylim: tuple[float, float] | None = None) -> str:
    """A small line chart as inline SVG (px from ``html.chart``); non-finite points are skipped."""
    width, height = int(chart.width), int(chart.height)
    ml, mr, mt, mb = (int(v) for v in chart.margin)
    finite = [s for s in series if np.isfinite(s.y).any()]
    if not finite:
        return f'<p class="note">{_esc(title)}: no data</p>'
    xs = np.concatenate([s.x[np.isfinite(s.y)] for s in finite])
    ys = np.concatenate([s.y[np.isfinite(s.y)] for s in finite] + [np.array([v for v, _ in hlines])])
    x0, x1 = float(xs.min()), float(xs.max())
    y0, y1 = ylim if ylim is not None else (float(ys.min()), float(ys.max()))
    if x1 <= x0:
        x1 = x0 + 1.0
    if y1 <= y0:
        y0, y1 = y0 - 0.5, y1 + 0.5
    pad = 0.05 * (y1 - y0)
    y0, y1 = y0 - pad, y1 + pad
    pw, ph = width - ml - mr, height - mt - mb

    def px(v):
        return ml + (v - x0) / (x1 - x0) * pw

    def py(v):
        return mt + (y1 - v) / (y1 - y0) * ph

    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" font-size="10">',
             f'<text x="{ml}" y="{mt - 8}" font-size="11" font-weight="bold">{_esc(title)}</text>',
             f'<rect x="{ml}" y="{mt}" width="{pw}" height="{ph}" fill="none" stroke="#999"/>']
    for v in _ticks(y0, y1):
        parts.append(f'<line x1="{ml}" x2="{ml + pw}" y1="{py(v):.1f}" y2="{py(v):.1f}" stroke="#eee"/>'
                     f'<text x="{ml - 3}" y="{py(v) + 3:.1f}" text-anchor="end">{v:.4g}</text>')
    for v in _ticks(x0, x1):
        parts.append(f'<text x="{px(v):.1f}" y="{mt + ph + 11}" text-anchor="middle">{v:.4g}</text>')
    mid = f"{mt + ph / 2:.0f}"
    parts.append(f'<text x="{ml + pw / 2:.0f}" y="{height - 2}" text-anchor="middle">{_esc(xlabel)}</text>'
                 f'<text x="10" y="{mid}" text-anchor="middle" transform="rotate(-90 10 {mid})">{_esc(ylabel)}</text>')
    for v, colour in hlines:
        if y0 <= v <= y1:
            parts.append(f'<line x1="{ml}" x2="{ml + pw}" y1="{py(v):.1f}" y2="{py(v):.1f}" stroke="{colour}" '
                         'stroke-dasharray="2,2"/>')
    for s in finite:
        keep = np.isfinite(s.y) & (s.y >= y0) & (s.y <= y1) if s.dots else np.isfinite(s.y)
        # every dot is kept (each is a roll-out); curves are decimated to n_points
        x, y = (s.x[keep], s.y[keep]) if s.dots else _decimate(s.x[keep], np.clip(s.y[keep], y0, y1), n_points)
        if s.dots and len(x):  # one path of zero-length round-capped strokes: a third of the size of circles
            d = "".join(f"M{px(a):.0f} {py(b):.0f}h0" for a, b in zip(x, y, strict=True))
            parts.append(f'<path d="{d}" stroke="{s.colour}" stroke-width="{DOT_PX}" stroke-linecap="round"/>')
        elif len(x):  # whole pixels: finer steps cannot be seen and double the page's size
            pts = " ".join(f"{px(a):.0f},{py(b):.0f}" for a, b in zip(x, y, strict=True))
            dash = f' stroke-dasharray="{s.dash}"' if s.dash else ""
            parts.append(f'<polyline fill="none" stroke="{s.colour}" stroke-width="1.3"{dash} points="{pts}"/>')
    for i, s in enumerate(finite):  # legend, top right, one line per series
        line_y = mt + LEGEND_LINE_PX * (i + 1)
        parts.append(f'<text x="{ml + pw - 4}" y="{line_y}" text-anchor="end" fill="{s.colour}">{_esc(s.label)}</text>')
    parts.append("</svg>")
    return "".join(parts)


# -- per-run pages -------------------------------------------------------------------------------
def _trajectory(folder: Path, name: str) -> pd.DataFrame | None:
    for candidate in (folder / f"{name}.csv.gz", folder / f"{name}.csv"):
        if candidate.is_file():
            return pd.read_csv(candidate)
    return None


def _groups(config: DictConfig | None, joints: Sequence[str]) -> dict[str, list[str]]:
    """Joint group -> joints, from the run's ``diagnostics.joint_groups`` (regexes); joints
    of no group go to "other"."""
    diagnostics = config.get("diagnostics") if config is not None else None
    groups = diagnostics.get("joint_groups") if diagnostics is not None else None
    spec = cast(dict[str, str], OmegaConf.to_container(groups)) if groups is not None else {}
    out: dict[str, list[str]] = {}
    for joint in joints:
        group = next((g for g, pattern in spec.items() if re.fullmatch(pattern, joint)), "other")
        out.setdefault(group, []).append(joint)
    return out


def run_page(ctx: Context, row: pd.Series, videos: Sequence[Video]) -> str:
    """The HTML of one run's page (see the module docstring)."""
    key = str(row["key"])
    folder = ctx.store.run_dir(key)
    result = ctx.store.result(key)
    chart = ctx.render.html.chart
    n_points = int(ctx.render.html.series_points)
    config = cast(DictConfig, OmegaConf.load(folder / "config.yaml")) if (folder / "config.yaml").is_file() else None
    title = f"{ctx.name(str(row['optimizer']))} on {row['init']}, seed {int(row['seed'])}"
    body = [f'<p><a href="../{INDEX}">← the grid</a></p><h1>{_esc(title)}</h1>']
    facts = [("budget K", result.get("budget")), ("roll-outs", result.get("n_evaluations")),
             ("F_initial", _num(result.get("F_initial"))), ("feasible start", result.get("feasible_initial")),
             ("F*", _num(result.get("F_best"))), ("feasible best", result.get("feasible_best")),
             ("I (%)", _num((result.get("improvement") or math.nan) * PERCENT, ".1f")),
             ("status", result.get("status")), ("wall (s)", _num(result.get("wall_s"), ".1f")),
             ("code version", result.get("code_version")), ("key", key)]
    body.append("<table>" + "".join(f"<tr><th>{_esc(k)}</th><td>{_esc(v)}</td></tr>" for k, v in facts) + "</table>")
    margins0, margins1 = result.get("constraints_initial") or {}, result.get("constraints_best") or {}
    if margins0:
        body.append("<table><tr><th>margin (≤ 0 holds)</th><th>start</th><th>best</th></tr>" + "".join(
            f"<tr><td>{_esc(n)}</td><td>{_num(v, '.4f')}</td><td>{_num(margins1.get(n), '.4f')}</td></tr>"
            for n, v in margins0.items()) + "</table>")
    shown = [v for v in videos if v.file]
    if shown:
        body.append("<div>" + "".join(
            f'<figure><video src="../{_esc(v.file)}" controls muted loop playsinline preload="metadata" '
            f'width="{ctx.render.html.size[0]}"></video>'
            f"<figcaption>{_esc(v.caption)}</figcaption></figure>" for v in shown) + "</div>")
    # convergence
    history = folder / "history.csv"
    if history.is_file():
        h = pd.read_csv(history)
        f = h["f"].to_numpy(dtype=float)
        feasible = h["feasible"].astype(bool).to_numpy()
        n = np.arange(1, len(f) + 1, dtype=float)
        best = np.minimum.accumulate(np.where(feasible, f, np.inf))
        best = np.where(np.isfinite(best), best, np.nan)
        good = f[feasible]
        ylim = None  # the feasible range, and the start's F: infeasible roll-outs (falls) cost far more
        if good.size:
            ylim = (float(good.min()), float(np.nanmax([good.max(), result.get("F_initial") or np.nan])))
        series = [Series(n, np.where(feasible, f, np.nan), FEASIBLE_COLOUR,
                         f"feasible roll-out ({int(feasible.sum())})", dots=True),
                  Series(n, np.where(~feasible, f, np.nan), INFEASIBLE_COLOUR,
                         f"infeasible ({int((~feasible).sum())}, in range)", dots=True),
                  Series(n, best, BEST_COLOUR, "best feasible F so far")]
        body.append("<h2>Convergence</h2>" + svg_chart(series, "F of each roll-out (Eq. 13)", "roll-out", "F", chart,
                                                        n_points, ylim=ylim))
    start, best_t = _trajectory(folder, "trajectory"), _trajectory(folder, "trajectory_best")
    if start is not None:
        pairs = [(start, "start", *INITIAL_STYLE)] + ([(best_t, "best", BEST_COLOUR, "")] if best_t is not None else [])
        margin_cols = [c for c in start.columns if c.startswith("margin_")]
        charts = []
        for col in margin_cols:
            series = [Series(t["t"].to_numpy(float), t[col].to_numpy(float), colour, label, dash)
                      for t, label, colour, dash in pairs if col in t]
            charts.append(svg_chart(series, col.removeprefix("margin_"), "t (s)", "margin", chart, n_points,
                                    hlines=[(0.0, "#000")]))
        body.append("<h2>Margins over time (≤ 0 holds)</h2><div class=charts>" + "".join(charts) + "</div>")
        joints = [c.removeprefix("tau_") for c in start.columns if c.startswith("tau_")]
        charts = []
        for group, members in _groups(config, joints).items():
            series = []
            for t, label, colour, dash in pairs:
                tau = t[[f"tau_{j}" for j in members]].to_numpy(float)
                series.append(Series(t["t"].to_numpy(float), np.sqrt(np.mean(tau ** 2, axis=1)), colour, label, dash))
            title = f"{group} ({len(members)} joints)"
            charts.append(svg_chart(series, title, "t (s)", "RMS τ (N·m)", chart, n_points))
        body.append("<h2>Torques by joint group</h2><p class=note>Root mean square over the group's joints of the "
                    "mean torque in each control period (motor and joint stop), start and best point.</p>"
                    "<div class=charts>" + "".join(charts) + "</div>")
    return _page(title, "".join(body), f"../{CSS}")


def _page(title: str, body: str, css: str, script: str = "") -> str:
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{_esc(title)}</title>'
            f'<link rel="stylesheet" href="{css}">' + (f"<script>{script}</script>" if script else "")
            + f"</head><body>\n{body}\n</body></html>\n")


# -- index --------------------------------------------------------------------------------------
def markdown_table(text: str) -> str:
    """A markdown pipe table (`bench.table2.report.side_by_side`) as an HTML table."""
    rows = [ln.strip().strip("|").split(" | ") for ln in text.strip().splitlines() if ln.strip().startswith("|")]
    if len(rows) < 2:
        return ""
    head, body = rows[0], rows[2:]
    return ("<table><tr>" + "".join(f"<th>{_esc(c.strip())}</th>" for c in head) + "</tr>"
            + "".join("<tr>" + "".join(f"<td>{_esc(c.strip())}</td>" for c in r) + "</tr>" for r in body) + "</table>")


def _video_cell(v: Video | None, size: Sequence[int]) -> str:
    if v is None:
        return "<td></td>"
    if v.file is None:
        return f'<td><span class="note">{_esc(v.caption)}: {_esc(v.note)}</span></td>'
    link = f' · <a href="{PAGES}/{v.key}.html">run</a>' if v.key else ""
    note = f'<br><span class="note">{_esc(v.note)}</span>' if v.note else ""
    return (f'<td><video src="{_esc(v.file)}" controls muted loop playsinline preload="metadata" style="max-width: '
            f'{size[0]}px"></video><br>{_esc(v.caption)}{link}{note}</td>')


def failed_table(failed: Sequence[FailedRun], n_runs: int) -> str:
    """index.html's "Failed runs" (`bench.table2.report.failed_runs`): each run, the first line
    of its reason escaped (a plugin's message is shown as text, never as markup), a link to its
    run.log; "" without failures."""
    if not failed:
        return ""
    rows = "".join(
        f"<tr><td>{_esc(f.label)}</td><td><code>{_esc(f.reason) or '—'}</code></td><td>"
        + (f'<a href="{_esc(urllib.parse.quote(f.log))}">run.log</a>' if f.log else "none") + "</td></tr>"
        for f in failed)
    return (f'<h2 id="failed">Failed runs</h2><p>{len(failed)} of {n_runs} runs failed; the next launch of this grid '
            "retries only them. A reason is the first line of what the run raised or what ended its process; its "
            "run.log has the rest.</p><table><tr><th>run</th><th>reason</th><th>log</th></tr>" + rows + "</table>")


def index_page(ctx: Context, cells: dict[tuple[str, str], Video], notes: Sequence[str], pages: set[str]) -> str:
    """The HTML of index.html."""
    from bench.table2.report import failed_runs, side_by_side
    from bench.table2.settings import PROJECT_DIR

    df = ctx.runs
    size = list(ctx.render.html.size)
    table = table2_frame(df, ctx.inits, ctx.optimizers, list(ctx.grid.table.quantiles))
    paper = cast(DictConfig, OmegaConf.load(PROJECT_DIR / str(ctx.grid.report.paper)))
    failed = failed_runs(df, ctx.store, ctx.out)
    n_failed = f'<a href="#failed">{len(failed)} failed</a>' if failed else "0 failed"
    body = ["<h1>Table II of Gomes et al.: this grid beside the paper</h1>",
            f"<p>Generated {time.strftime('%Y-%m-%d %H:%M')} from {_esc(ctx.out.name)}/runs.csv: {len(df)} runs "
            f"({n_failed}), {int(df['n_evaluations'].sum())} roll-outs; sets {_esc(', '.join(ctx.inits))}; "
            f"optimizers {_esc(', '.join(ctx.name(o) for o in ctx.optimizers))}. "
            + " · ".join(f'<a href="{n}">{n}</a>' for n in LINKS if (ctx.out / n).is_file()) + "</p>",
            "<h2>Table II side by side</h2><p>F* and I in %; several runs: median (q1 – q3). \"/\": start infeasible; "
            "\"//\": the optimizer cannot start.</p>",
            markdown_table(side_by_side(table, paper, ctx.optimizers, ctx.grid.table.names))]
    if failed:
        body.append(failed_table(failed, len(df)))
    columns = [START] + [f"{o}:{w}" for o in ctx.optimizers for w in (BEST, MEDIAN)]
    body.append("<h2>Videos</h2><p>Each video re-simulates stored weights (its F equals the run's) and films the "
                "iCub from the robot's right. Phases: reach, grasp (from both palms in the grasp region, the blue "
                "slab, until the palms start rising), return; the box is a ghost until the grasp, then held between "
                "the forearms; the red sheet is the return height. "
                '<button onclick="playAll()">play all</button></p>')
    if any(c.file for c in cells.values()):
        names = ["start" if c == START else f"{ctx.name(c.split(':')[0])} {c.split(':')[1]}" for c in columns]
        head = "<tr><th>set</th>" + "".join(f"<th>{_esc(n)}</th>" for n in names) + "</tr>"
        rows = [f'<tr><td>{_esc(init)}<br><button onclick="playRow(this)">play row</button></td>'
                + "".join(_video_cell(cells.get((init, c)), size) for c in columns) + "</tr>" for init in ctx.inits]
        body.append(f'<table class="videos">{head}{"".join(rows)}</table>')
    else:
        body.append('<p class="note">No video in this report (html.videos=false, or none could be rendered).</p>')
    if notes:
        items = "".join(f"<li class=note>{_esc(n)}</li>" for n in notes)
        body.append(f"<p class=note>Not rendered:</p><ul>{items}</ul>")
    figs = [f for f in FIGURES if (ctx.out / f).is_file()]
    shown = "".join(f'<figure><img class="fig" src="{f}" alt="{f}"><figcaption>{f}</figcaption></figure>' for f in figs)
    body.append("<h2>Figures</h2>" + (shown or '<p class="note">No figure in this folder.</p>'))
    body.append("<h2>Runs</h2><table><tr><th>optimizer</th><th>set</th><th>seed</th><th>K</th><th>roll-outs</th>"
                "<th>F_initial</th><th>F*</th><th>feasible</th><th>I (%)</th><th>status</th><th>wall (s)</th></tr>")
    for _, r in df.iterrows():
        key = str(r["key"])
        name = ctx.name(str(r["optimizer"]))
        cell = f'<a href="{PAGES}/{key}.html">{_esc(name)}</a>' if key in pages else _esc(name)
        body.append(f"<tr><td>{cell}</td><td>{_esc(r['init'])}</td><td>{int(r['seed'])}</td><td>{int(r['budget'])}</td>"
                    f"<td>{int(r['n_evaluations'])}</td><td>{_num(r['F_initial'])}</td><td>{_num(r['F_best'])}</td>"
                    f"<td>{_esc(r['feasible_best'])}</td><td>{_num(r['improvement'] * PERCENT, '.1f')}</td>"
                    f"<td>{_esc(r['status'])}</td><td>{_num(r['wall_s'], '.0f')}</td></tr>")
    body.append("</table>")
    return _page("Table II: this grid beside the paper", "\n".join(body), CSS, SCRIPT)


# -- entry points -------------------------------------------------------------------------------
def _order(values: Sequence[str], preferred: Sequence[str]) -> list[str]:
    present = list(dict.fromkeys(values))
    return [v for v in preferred if v in present] + [v for v in present if v not in preferred]


def build_report(out: Path | str, grid: DictConfig | None = None, overrides: Sequence[str] = (),
                 progress: bool = True) -> Path:
    """Write index.html, the run pages and the videos into `out` (see the module docstring).

    Args:
        out: a grid's results folder (with runs.csv and runs/).
        grid: the grid's composed config (conf/table2.yaml); default: composed anew.
        overrides: conf/render.yaml overrides (``html.videos=false``, ``render.camera=front`` ...).

    Raises:
        BenchError: no runs.csv in `out`, or a bad override.
    """
    from bench.render.config import load
    from bench.table2.settings import load_settings

    out = Path(out)
    if not (out / "runs.csv").is_file():
        raise BenchError(f"out={out}: no runs.csv (run the grid first: make table2, or point out= at a grid's folder)")
    if grid is None:
        grid = load_settings([f"out={out}"]).grid
    render = load(overrides)
    runs = read_runs_csv(out / "runs.csv")
    inits = _order(runs["init"].astype(str), [str(i) for i in grid.grid.inits])
    optimizers = _order(runs["optimizer"].astype(str), [str(o) for o in grid.grid.optimizers])
    ctx = Context(out, runs, inits, optimizers, grid, render, list(overrides))
    cells, clips = plan_videos(ctx)
    notes: list[str] = []
    if bool(render.html.videos):
        notes = make_videos(ctx, cells, clips, progress)
    else:
        for cell in cells.values():
            cell.file = None
            cell.note = cell.note or "html.videos=false"
    atomic_write_text(out / CSS, STYLE.lstrip())
    by_key: dict[str, list[Video]] = {}
    for cell in cells.values():
        if cell.key and cell.file and cell.file not in [v.file for v in by_key.get(cell.key, [])]:
            by_key.setdefault(cell.key, []).append(cell)
    which = str(render.html.run_pages)
    if which not in ("all", "videos"):
        raise BenchError(f"html.run_pages: expected all or videos, got {which!r}")
    pages = set()
    (out / PAGES).mkdir(exist_ok=True)
    for _, row in runs[runs["status"] != FAILED].iterrows():
        key = str(row["key"])
        if which == "videos" and key not in by_key:
            continue
        atomic_write_text(out / PAGES / f"{key}.html", run_page(ctx, row, by_key.get(key, [])))
        pages.add(key)
    atomic_write_text(out / INDEX, index_page(ctx, cells, notes, pages))
    return out / INDEX


def after_grid(settings: Any) -> None:
    """`build_report` at the end of ``python -m bench.table2`` (not after a dry run); a failure
    is printed as a note and never fails the grid, whose results are already written."""
    if bool(settings.grid.dry_run):
        return
    try:
        path = build_report(settings.out, settings.grid)
        print(f"table2: wrote {path} (make report redraws it; docs/rendering.md)", file=sys.stderr)
    except Exception as err:  # noqa: BLE001 - the web page is a by-product of the grid
        why = str(err).splitlines()[0] if str(err) else ""
        print(f"table2: note: index.html not written: {type(err).__name__}: {why}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m bench.table2.html [out=DIR] [render overrides]``; the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if asks_for_help(argv, __doc__):
        return 0
    out, overrides = None, []
    try:
        for arg in argv:
            key, sep, value = arg.partition("=")
            if key == "out" and sep:
                out = value
            elif sep and key.split(".")[0] in ("render", "meshes", "html"):
                overrides.append(arg)
            else:
                raise BenchError(f"{arg}: expected out=DIR or a conf/render.yaml key "
                                 "(html.videos=false, render.fps=30, ...)")
        from bench.table2.settings import load_settings

        grid = load_settings([f"out={out}"] if out else []).grid
        path = build_report(Path(str(grid.out)), grid, overrides)
    except BenchError as err:
        print(f"error: {str(err).splitlines()[0]}", file=sys.stderr)
        return 2
    size = sum(p.stat().st_size for p in (path.parent / VIDEOS).glob("*.mp4")) if (path.parent / VIDEOS).is_dir() else 0
    print(f"bench.table2.html: wrote {path} (videos: {size / 1e6:.1f} MB in {path.parent / VIDEOS})", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
