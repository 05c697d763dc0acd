"""report.md: our Table II beside the paper's, claim by claim, with the differences.

The paper's numbers come from ``report.paper`` (bench/table2/paper.yaml). Every statement
about *our* results is computed from the runs; the explanations of differences are the known
modelling differences of this project (see the README and docs/findings.md), stated as likely causes,
never as tuned matches.
"""

from __future__ import annotations

import math
import os
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any, cast

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from bench.atomic import atomic_write_text
from bench.table2.aggregate import DOUBLE_SLASH, FAILED, INFEASIBLE_START, PERCENT, SLASH, runs_per_set
from bench.table2.figures import best_so_far
from bench.table2.grid import RunSpec
from bench.table2.store import FAILED as FAILED_DIR
from bench.table2.store import RunStore

CONVERGED = 0.95  # a run has converged once it holds this fraction of its final improvement
LATE = 0.9  # the improvement a run makes after this fraction of its roll-outs shows whether K cut it short
CLOSE_FRACTION = 0.25  # a mean I within this fraction of the paper's is reported as "close to" it
LOW_FEASIBLE_PCT = 50.0  # below this share of feasible samples, the report explains CCMA-ES's small gains


def _fmt(v, decimals: int = 2, pct: bool = False) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return SLASH
    return f"{v:.{decimals}f}" + (" %" if pct else "")


def _paper_cell(entry, what: str, pct: bool) -> str:
    """A paper value: a number, [median, q1, q3], None ("/") or "//"."""
    if entry is None:
        return ""
    if entry == DOUBLE_SLASH:
        return DOUBLE_SLASH if what == "F" else SLASH
    v = entry[what]
    if v is None:
        return SLASH
    if isinstance(v, list):
        return f"{v[0]:.2f} ({v[1]:.2f} – {v[2]:.2f})" + (" %" if pct else "")
    return _fmt(float(v), pct=pct)


def _our_cell(row: pd.Series, opt: str, what: str, pct: bool) -> str:
    note = row.get(f"{opt}_note", "")
    if f"{opt}_runs" not in row or row[f"{opt}_runs"] == 0:
        return "failed" if note == FAILED else "—"
    if note == DOUBLE_SLASH:
        return DOUBLE_SLASH if what == "F" else SLASH
    if what == "I" and note == SLASH:
        return SLASH
    med = row[f"{opt}_{what}"]
    if isinstance(med, float) and math.isnan(med):
        return "no feasible point" if what == "F" else SLASH
    if row[f"{opt}_runs"] > 1:
        return f"{med:.2f} ({row[f'{opt}_{what}_q1']:.2f} – {row[f'{opt}_{what}_q3']:.2f})" + (" %" if pct else "")
    return _fmt(med, pct=pct)


def side_by_side(table: pd.DataFrame, paper: DictConfig, optimizers: Sequence[str], names: DictConfig) -> str:
    """Markdown: for each set, F_initial and each optimizer's F* and I, ours | paper."""
    cols = ["set", "F_initial ours", "paper"]
    for opt in optimizers:
        n = str(names.get(opt, opt))
        cols += [f"{n} F* ours", "paper", f"{n} I ours", "paper"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join(["---"] + ["---:"] * (len(cols) - 1)) + "|"]
    rows = cast(dict[str, Any], OmegaConf.to_container(paper.rows))
    for _, row in table.iterrows():
        p = rows.get(row["init"], {})
        start = (_fmt(row["F_initial"]) if row["feasible_initial"] else SLASH) if row["start_known"] else FAILED
        cells = [row["init"], start,
                 _fmt(p.get("F_initial")) if p else ""]
        for opt in optimizers:
            pe = p.get(opt) if p else None
            cells += [_our_cell(row, opt, "F", False), _paper_cell(pe, "F", False),
                      _our_cell(row, opt, "I", True), _paper_cell(pe, "I", True)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _feasible_sets(table: pd.DataFrame) -> tuple[list[str], list[str]]:
    """(sets whose start is feasible, sets whose start is infeasible); sets whose every run
    failed are in neither."""
    known = table[table["start_known"]]
    return ([r["init"] for _, r in known.iterrows() if r["feasible_initial"]],
            [r["init"] for _, r in known.iterrows() if not r["feasible_initial"]])


def _unknown_starts(table: pd.DataFrame) -> list[str]:
    """The sets whose start is unknown: no run of theirs finished (every one failed)."""
    return [str(i) for i in table[~table["start_known"]]["init"]] if len(table) else []


def _absent(df: pd.DataFrame, init: str) -> str:
    """Why a set has no finished run: not in the grid, or every run on it failed."""
    if (df["init"] == init).any():
        return f"every run on {init} failed (see Failed runs)"
    return f"{init} is not in this grid"


def claim_feasibility(table: pd.DataFrame, paper: DictConfig, store: RunStore, df: pd.DataFrame) -> list[str]:
    rows = cast(dict[str, Any], OmegaConf.to_container(paper.rows))
    ours_ok, ours_bad = _feasible_sets(table)
    unknown = _unknown_starts(table)
    paper_ok = [i for i in table["init"] if i in rows and rows[i]["F_initial"] is not None]
    paper_bad = [i for i in table["init"] if i in rows and rows[i]["F_initial"] is None]
    known = set(ours_ok) | set(ours_bad)
    agree = [i for i in table["init"] if i in rows and i in known and (i in ours_ok) == (i in paper_ok)]
    differ = [i for i in table["init"] if i in rows and i in known and i not in agree]
    out = ["### 1. Feasibility of the starts", "",
           f"- Paper (the sets of this grid): feasible {', '.join(paper_ok) or 'none'}; "
           f"infeasible {', '.join(paper_bad) or 'none'}.",
           f"- Ours: feasible {', '.join(ours_ok) or 'none'}; infeasible {', '.join(ours_bad) or 'none'}"
           + (f"; unknown (no run of theirs finished): {', '.join(unknown)}." if unknown else "."),
           f"- Agreement on {len(agree)} of {len(agree) + len(differ)} sets"
           + (f"; different: {', '.join(differ)}." if differ else ".")]
    margins = _start_margins(df, store)
    if not margins.empty:
        out += ["", "Margins of each start (g ≤ 0 holds; from the runs' result.json):", "",
                margins.to_markdown(index=False, floatfmt="+.3f"), ""]
    if any(i in ours_ok for i in differ):
        out.append("- Likely cause: in our simulation the bent-back (stoop) references still bring both palms into "
                   "the grasp region (x > 0.15 m, z < 0.30 m), lift them back above 0.40 m and keep the robot "
                   "standing: the torso is free to pitch under the waist task (root orientation and height), so the "
                   "hands reach low enough at every waist depth, as the design's prototypes found (docs/findings.md). "
                   "The paper's s-sets failed Eqs. 15–17 on its robot and controller; we did not bend the task until "
                   "they do. The infeasible-start machinery (AGS/COBYLA climbing out, CCMA-ES \"//\") is tested on "
                   "starts that really are infeasible (tests/optimizers).")
    if any(i in ours_bad for i in differ):
        out.append("- Sets infeasible here but feasible in the paper: see their margins above (which constraint "
                   "fails and by how much).")
    return out + [""]


START_PHYSICS = {"torso_pitch_max_deg": "torso max (deg)", "knee_flexion_at_grasp_deg": "knee at grasp (deg)",
                 "waist_drop_at_grasp": "waist drop (m)", "stop_torque_share": "stop share"}


def _start_margins(df: pd.DataFrame, store: RunStore) -> pd.DataFrame:
    """Per set: the start's feasibility, margins and (where result.json has them) how it reaches
    the box (`bench.diagnostics`). Columns ``set`` and ``feasible`` even without a row (every
    run failed), so that callers can index it."""
    rows = []
    for init, runs in df[df["status"] != FAILED].groupby("init", sort=False):
        res = store.result(runs["key"].iloc[0])
        physics = {label: res[key] for key, label in START_PHYSICS.items() if res.get(key) is not None}
        rows.append({"set": init, "feasible": bool(res["feasible_initial"]), **res.get("constraints_initial", {}),
                     **physics})
    return pd.DataFrame(rows) if rows else pd.DataFrame(columns=["set", "feasible"])


def _span(values: Sequence[float], fmt: str = ".1f", unit: str = "") -> str:
    """'lo–hi' of the values that are numbers ('v' when all are equal, 'none' without any)."""
    v = [float(x) for x in values if not math.isnan(x)]
    if not v:
        return "none"
    lo, hi = min(v), max(v)
    return (f"{lo:{fmt}}" if f"{lo:{fmt}}" == f"{hi:{fmt}}" else f"{lo:{fmt}}–{hi:{fmt}}") + unit


def _range(values: Sequence[float]) -> str:
    return _span(values, unit=" %")


def _paper_i(paper: DictConfig, opt: str, sets: Sequence[str], stat: int = 0) -> list[float]:
    rows = cast(dict[str, Any], OmegaConf.to_container(paper.rows))
    out = []
    for s in sets:
        e = rows.get(s, {}).get(opt)
        if isinstance(e, dict) and e.get("I") is not None:
            out.append(float(e["I"][stat] if isinstance(e["I"], list) else e["I"]))
    return out


def _per_set(sub: pd.DataFrame, col: str) -> str:
    return ", ".join(f"{r['init']} {r[col]:.1f} %" for _, r in sub.iterrows() if not math.isnan(r[col]))


def claim_improvement(table: pd.DataFrame, paper: DictConfig, opt: str, name: str) -> list[str]:
    """COBYLA or CCMA-ES on the feasible starts: on the paper's feasible sets, then on the others."""
    col = f"{opt}_I"
    title = f"### {name} on feasible starts"
    if col not in table:
        return [title, "", f"- Not in this grid (grid.optimizers has no {opt}).", ""]
    rows = cast(dict[str, Any], OmegaConf.to_container(paper.rows))
    ours_ok, _ = _feasible_sets(table)
    sub = table[table["init"].isin(ours_ok) & (table[f"{opt}_runs"] > 0)]
    in_paper = [i for i in sub["init"] if i in rows and rows[i]["F_initial"] is not None]
    common = sub[sub["init"].isin(in_paper)]  # (isin: a boolean Series of no rows would select columns)
    extra = sub[~sub["init"].isin(common["init"])]
    p = _paper_i(paper, opt, list(common["init"]))
    several = bool((sub[f"{opt}_runs"] > 1).any())
    what = "median I" if several else "I"
    out = [title, "",
           f"- Paper ({', '.join(common['init']) or 'none of this grid'}): {what} {_range(p)}.",
           f"- Ours on the same sets: {what} {_range(common[col].tolist())}"
           + (f" ({_per_set(common, col)})" if len(common) else "") + "."]
    if len(extra):
        out.append(f"- Ours on the sets that start feasible only here ({', '.join(extra['init'])}): {what} "
                   f"{_range(extra[col].tolist())} ({_per_set(extra, col)}).")
    if several:
        beats = int((sub[f"{opt}_I_q1"] > 0).sum())
        out.append(f"- Paper: every run inside the IQR beats the start. Ours: the first quartile of I is above 0 on "
                   f"{beats} of {len(sub)} feasible sets.")
    ours = common[col].dropna().tolist()
    if p and ours:
        mean_ours, mean_paper = float(np.mean(ours)), float(np.mean(p))
        close = abs(mean_ours - mean_paper) <= CLOSE_FRACTION * mean_paper
        verdict = "close to" if close else ("below" if mean_ours < mean_paper else "above")
        out.append(f"- Mean over the common sets: ours {mean_ours:.1f} %, paper {mean_paper:.1f} % "
                   f"({verdict} the paper).")
    return out + [""]


def claim_ccmaes_vs_cobyla(table: pd.DataFrame, df: pd.DataFrame) -> list[str]:
    if "ccmaes_F" not in table or "cobyla_F" not in table:
        return []
    ours_ok, _ = _feasible_sets(table)
    better, compared = [], 0
    for s in ours_ok:
        cc = df[(df["init"] == s) & (df["optimizer"] == "ccmaes") & df["feasible_best"]]["F_best"]
        co = df[(df["init"] == s) & (df["optimizer"] == "cobyla") & df["feasible_best"]]["F_best"]
        if len(cc) and len(co):
            compared += 1
            if cc.min() < co.min():
                better.append(s)
    sub = table[table["init"].isin(ours_ok)].dropna(subset=["ccmaes_I", "cobyla_I"])
    median_better = sub[sub["ccmaes_I"] > sub["cobyla_I"]]["init"].tolist()
    return ["### CCMA-ES against COBYLA", "",
            "- Paper: CCMA-ES's best runs are better than COBYLA's; the medians of both are similar (about 40 %).",
            f"- Ours: the best CCMA-ES run beats COBYLA on {len(better)} of {compared} feasible sets"
            + (f" ({', '.join(better)})" if better else "") + ".",
            f"- Ours: the median CCMA-ES run beats COBYLA on {len(median_better)} of {len(sub)} feasible sets"
            + (f" ({', '.join(median_better)})" if median_better else "")
            + f"; mean I over them: CCMA-ES median {sub['ccmaes_I'].mean():.1f} %, "
            f"COBYLA {sub['cobyla_I'].mean():.1f} %."
            if len(sub) else "- Ours: no feasible set has both a CCMA-ES median and a COBYLA result.", ""]


def claim_ags(table: pd.DataFrame, paper: DictConfig) -> list[str]:
    if "ags_I" not in table:
        return ["### AGS", "", "- Not in this grid.", ""]
    ours_ok, ours_bad = _feasible_sets(table)
    sub = table[table["init"].isin(ours_ok)]
    improved = [r["init"] for _, r in sub.iterrows() if not math.isnan(r["ags_I"]) and r["ags_I"] > 0]
    rows = cast(dict[str, Any], OmegaConf.to_container(paper.rows))
    p_ok = [i for i in rows if rows[i]["F_initial"] is not None]
    p_improved = [i for i in p_ok if (rows[i]["ags"]["I"] or 0) > 0]
    out = ["### AGS", "",
           f"- Paper (K = {paper.budgets.ags}): improved {len(p_improved)} of {len(p_ok)} feasible starts "
           f"({', '.join(p_improved)}), I {_range(_paper_i(paper, 'ags', p_ok))}; found feasible points from every "
           "infeasible start.",
           f"- Ours: improved {len(improved)} of {len(sub)} feasible starts"
           + (f" ({', '.join(improved)})" if improved else "") + f", I {_range(sub['ags_I'].tolist())}.",
           "- AGS ignores x0 (NLopt GN_AGS), so its reported best is x0 unless its own search beats it "
           "(Table II's F* = F_initial)."]
    return out + [""]


def ags_own_points(df: pd.DataFrame, store: RunStore) -> pd.DataFrame:
    """Per AGS run: its feasible trial points other than x0, and the best F among them.

    AGS never sees x0 (bench evaluates it apart), so its trial points do not depend on the
    start: the best of them is the F* it reports from an infeasible start, where x0 cannot count.
    """
    rows = []
    for r in df[(df["optimizer"] == "ags") & (df["status"] != FAILED)].itertuples():
        h = pd.read_csv(store.run_dir(r.key) / "history.csv")
        own = h[(h["index"] > 0) & h["feasible"].astype(bool)]
        rows.append({"init": r.init, "trials": len(h) - 1, "feasible": len(own), "F_initial": r.F_initial,
                     "F_best_own": float(own["f"].min()) if len(own) else math.nan})
    return pd.DataFrame(rows, columns=["init", "trials", "feasible", "F_initial", "F_best_own"])


def _ags_from_any_start(df: pd.DataFrame, store: RunStore) -> list[str]:
    """What AGS would report from an infeasible start, read from its runs on feasible ones."""
    own = ags_own_points(df, store)
    own = own[own["F_initial"].notna()]
    if own.empty:
        return []
    found = own.dropna(subset=["F_best_own"])
    line = (f"- AGS ignores x0, so from an infeasible start it would make the same trial points and report the best "
            f"feasible one. Its runs from our feasible starts found such a point on {len(found)} of {len(own)} sets")
    if len(found):
        above = PERCENT * (found["F_best_own"] / found["F_initial"] - 1)
        line += (f" ({_span(found['feasible'], '.0f')} feasible of {_span(own['trials'], '.0f')} trials), best F "
                 f"{_span(found['F_best_own'])}, {_span(above, '.0f', ' %')} above the start's F")
    return [line + "."]


def claim_infeasible(table: pd.DataFrame, df: pd.DataFrame, paper: DictConfig, store: RunStore) -> list[str]:
    ours_ok, ours_bad = _feasible_sets(table)
    out = ["### From infeasible starts", "",
           "- Paper: AGS and COBYLA found feasible points from all six infeasible starts (s1–s5, sall), COBYLA "
           "with a worse F* than AGS on each; CCMA-ES cannot start (\"//\")."]
    if not ours_bad:
        unknown = _unknown_starts(table)
        if not ours_ok:
            return out + ["- Ours: no start of this grid is known (no run finished).", ""]
        out.append("- Ours: no start of this grid is infeasible"
                   + (f" (unknown: {', '.join(unknown)}, no run of theirs finished)" if unknown else "")
                   + ", so the claim cannot be checked on this task (see 1.); CCMA-ES ran from every start.")
        return out + _ags_from_any_start(df, store) + [""]
    found = {}
    for opt in dict.fromkeys(df["optimizer"]):
        runs = df[df["init"].isin(ours_bad) & (df["optimizer"] == opt) & (df["status"] != FAILED)]
        if runs.empty:
            continue
        if (runs["status"] == INFEASIBLE_START).all():
            found[opt] = "cannot start (\"//\") from any of them"
            continue
        sets_ok = sorted(set(runs[runs["feasible_best"]]["init"]), key=list(table["init"]).index)
        found[opt] = f"found a feasible point from {len(sets_ok)} of {len(ours_bad)} ({', '.join(sets_ok) or 'none'})"
    out.append(f"- Ours ({', '.join(ours_bad)}): " + "; ".join(f"{k} {v}" for k, v in found.items()) + ".")
    if "ags_F" in table and "cobyla_F" in table:
        sub = table[table["init"].isin(ours_bad)]
        both = sub.dropna(subset=["ags_F", "cobyla_F"])
        worse = int((both["cobyla_F"] > both["ags_F"]).sum())
        out.append(f"- COBYLA's F* is worse than AGS's on {worse} of {len(both)} sets "
                   "where both found a feasible point.")
    return out + [""]


def claim_convergence(df: pd.DataFrame, store: RunStore, init: str) -> list[str]:
    runs = df[(df["init"] == init) & (df["status"] != FAILED)]
    out = ["### Convergence (Fig. 5)", "", "- Paper: on r2, COBYLA and CCMA-ES converge much earlier than AGS."]
    if runs.empty:
        return out + [f"- Ours: {_absent(df, init)}.", ""]
    parts, lates = [], []
    for opt in dict.fromkeys(runs["optimizer"]):
        counts, late = [], []
        for key in runs[runs["optimizer"] == opt]["key"]:
            h = pd.read_csv(store.run_dir(key) / "history.csv")
            best = best_so_far(h, len(h))
            if np.all(np.isnan(best)):
                continue
            first, last = best[~np.isnan(best)][0], best[-1]
            gain = first - last
            if gain > 0:
                counts.append(int(np.nonzero(best <= first - CONVERGED * gain)[0][0]) + 1)
                # best at the cut; `first` when the run's first feasible point comes after it
                at_cut = np.fmin(best[int(LATE * len(best))], first)
                late.append(PERCENT * (at_cut - last) / gain)
        n = int((runs["optimizer"] == opt).sum())
        if counts:
            parts.append(f"{opt} {int(np.median(counts))}"
                         + (f" ({len(counts)} of {n} runs improved)" if n > 1 else ""))
            lates.append(f"{opt} {np.median(late):.1f} %")
        else:
            parts.append(f"{opt} never improved on its start")
    out.append(f"- Ours on {init}: roll-outs until {CONVERGED:.0%} of the run's final improvement (median over runs): "
               + (", ".join(parts) if parts else "none") + ".")
    if lates:
        out.append(f"- Share of a run's improvement made in the last {1 - LATE:.0%} of its roll-outs (median over the "
                   "runs that improved; a large share means the budget cut the run short): " + ", ".join(lates) + ".")
    return out + [""]


def claim_torques(df: pd.DataFrame, store: RunStore, fig_cfg: DictConfig) -> list[str]:
    init = str(fig_cfg.trajectory_init)
    out = ["### Torques at the v = 5 joints (Fig. 9)", "",
           "- Paper: the optimized movements lower the torques at every high-priority joint (hips, torso, shoulders)."]
    runs = df[(df["init"] == init) & (df["status"] != FAILED)]
    if runs.empty:
        return out + [f"- Ours: {_absent(df, init)}.", ""]
    initial = pd.read_csv(store.run_dir(runs["key"].iloc[0]) / "trajectory.csv.gz")
    joints = [j for names in fig_cfg.torque_joints.values() for j in names]
    rms0 = {j: float(np.sqrt(np.nanmean(initial[f"tau_{j}"] ** 2))) for j in joints}
    for opt in fig_cfg.trajectory_optimizers:
        keys = runs[(runs["optimizer"] == opt) & runs["feasible_best"]]["key"].tolist()
        if not keys:
            continue
        ratios: dict[str, list[float]] = {j: [] for j in joints}
        for key in keys:
            best = pd.read_csv(store.run_dir(key) / "trajectory_best.csv.gz")
            for j in joints:
                ratios[j].append(float(np.sqrt(np.nanmean(best[f"tau_{j}"] ** 2))) / rms0[j] if rms0[j] else math.nan)
        lowered = [j for j in joints if np.nanmedian(ratios[j]) < 1]
        out.append(f"- Ours ({opt}, {len(keys)} run(s), RMS torque optimized/initial, median): "
                   + ", ".join(f"{j} {np.nanmedian(ratios[j]):.2f}" for j in joints)
                   + f" — lowered at {len(lowered)} of {len(joints)} joints.")
    return out + [""]


def rollout_profile(df: pd.DataFrame, store: RunStore) -> pd.DataFrame:
    """Per optimizer: roll-outs, % feasible and % violating each constraint (from the histories)."""
    rows = []
    for opt in dict.fromkeys(df["optimizer"]):
        frames = [pd.read_csv(store.run_dir(k) / "history.csv") for k in df[(df["optimizer"] == opt) &
                                                                          (df["status"] != FAILED)]["key"]]
        if not frames:
            continue
        h = pd.concat(frames, ignore_index=True)
        row = {"optimizer": opt, "roll-outs": len(h), "feasible %": PERCENT * h["feasible"].astype(bool).mean()}
        for col in [c for c in h.columns if c.startswith("g_")]:
            row[f"{col[2:]} violated %"] = PERCENT * (h[col] > 0).mean()
        rows.append(row)
    return pd.DataFrame(rows)


def claim_profile(df: pd.DataFrame, store: RunStore, paper: DictConfig) -> list[str]:
    """What the optimizers' roll-outs looked like: a likely cause of small improvements."""
    prof = rollout_profile(df, store)
    if prof.empty:
        return []
    out = ["### What the optimizers tried", "",
           "Share of every roll-out of the grid (start included) that was feasible, and that violated each "
           "constraint (g > 0):", "", prof.to_markdown(index=False, floatfmt=".1f"), ""]
    ags = prof[prof["optimizer"] == "ags"]
    if len(ags) and float(ags["feasible %"].iloc[0]) < LOW_FEASIBLE_PCT:
        box = ", ".join(f"{name} weights in [{lo:g}, {hi:g}] m"
                        for name, (lo, hi) in _run_config(df, store, "ags").task.bounds.items())
        out.append(f"- AGS: only {float(ags['feasible %'].iloc[0]):.1f} % of its trial points were feasible. "
                   "It ignores "
                   f"x0 and searches the whole box of Eq. 14 ({box}), where almost every point makes the robot fall "
                   "or miss the box: a likely cause of its I ≈ 0 (the paper, too, found AGS barely improving).")
    cc = prof[prof["optimizer"] == "ccmaes"]
    if len(cc) and float(cc["feasible %"].iloc[0]) < LOW_FEASIBLE_PCT:
        cfg = _run_config(df, store, "ccmaes")
        sigma = float(cfg.optimizer.sigma)
        budget = int(df[df["optimizer"] == "ccmaes"]["budget"].min())
        steps = ", ".join(f"{sigma * (hi - lo):.2f} m for {name}" for name, (lo, hi) in cfg.task.bounds.items())
        out.append(f"- CCMA-ES: only {float(cc['feasible %'].iloc[0]):.1f} % of its samples were feasible. Its steps "
                   f"start at σ = {sigma:g} of each weight's range (the paper's setting: {steps}), and "
                   "on our robot most such steps break a constraint (see the standing columns: the robot falls), "
                   "so the run spends part of its budget adapting its covariance away from the constraints (Arnold & "
                   "Hansen's update shrinks it by β = 0.1/(n+2) per violation) before it can improve: a likely "
                   "cause of a part of the gap to the paper, whose landscape we do not know."
                   + (f" This grid's K = {budget} is below the paper's {paper.budgets.ccmaes}: larger budgets give "
                      "it more time." if budget < int(paper.budgets.ccmaes) else ""))
    return out + [""]


def _run_config(df: pd.DataFrame, store: RunStore, opt: str) -> DictConfig:
    """The resolved config of one finished run of `opt` (there is one: its profile exists)."""
    keys = df[(df["optimizer"] == opt) & (df["status"] != FAILED)]["key"]
    return cast(DictConfig, OmegaConf.load(store.run_dir(keys.iloc[0]) / "config.yaml"))


def differences(settings_grid: DictConfig, df: pd.DataFrame, paper: DictConfig, table: pd.DataFrame) -> list[str]:
    out = ["## Differences and their likely causes", ""]
    budgets = {o: sorted(set(df[df["optimizer"] == o]["budget"])) for o in dict.fromkeys(df["optimizer"])}
    short = [f"{o} K = {b[0]} (paper {paper.budgets[o]})" for o, b in budgets.items()
             if o in paper.budgets and b and b[0] < paper.budgets[o]]
    seeds = {o: df[df["optimizer"] == o]["seed"].nunique() for o in budgets}
    if short or ("ccmaes" in seeds and seeds["ccmaes"] < paper.ccmaes_runs):
        extra = f"; CCMA-ES {seeds.get('ccmaes')} runs (paper {paper.ccmaes_runs})" if "ccmaes" in seeds else ""
        out.append(f"- **Reduced budgets**: {', '.join(short) or 'paper budgets'}{extra}. Improvements are lower than "
                   "at the paper's budgets would be, and medians and IQRs over few runs are rough: this is a first "
                   "look (QUICK), not the reproduction.")
    out.append("- **Absolute F**: our F (Eq. 13 on iCubNancy01's URDF effort limits, MuJoCo physics, 100 Hz control, "
               "the roll-out length of our embedded demonstrations, the joint-stop torque counted) is on a different "
               "scale from the paper's (their iCub model, physics engine, OpenSoT controller and recordings), "
               "so compare feasibility and I, not F values.")
    out.append("- **Demonstrations**: our nine lifts are generated from a human biomechanical model (Winter's tables), "
               "not the paper's Xsens recordings, so every initial set differs, and so do its ProMP and start.")
    out.append("- **Controller**: our stack S1 is a QP cascade on MuJoCo's Jacobians (mink tasks), with the waist's "
               "X/Y free so that CoM X keeps its authority; OpenSoT's stack differs in details the paper leaves open "
               "(task gains, regularization, limits), which shape the landscape the optimizers see.")
    return out + [""]


def _set_summary(df: pd.DataFrame) -> pd.DataFrame:
    """Per initial set of a runs.csv: the start's feasibility and F, COBYLA's I (or its F*
    from an infeasible start) and CCMA-ES's median I ("//" when it cannot start)."""
    rows = []
    for init, runs in df[df["status"] != FAILED].groupby("init", sort=False):
        feasible = bool(runs["feasible_initial"].iloc[0])
        row = {"init": init, "feasible": feasible, "F_initial": float(runs["F_initial"].iloc[0])}
        cob = runs[runs["optimizer"] == "cobyla"]
        if len(cob):
            row["cobyla"] = (f"{100 * cob['improvement'].iloc[0]:.1f} %" if feasible
                             else (f"F* {cob['F_best'].iloc[0]:.1f}" if cob["feasible_best"].iloc[0]
                                   else "none feasible"))
        cma = runs[runs["optimizer"] == "ccmaes"]
        if len(cma):
            row["ccmaes"] = f"{100 * cma['improvement'].median():.1f} %" if feasible else SLASH * 2
        rows.append(row)
    return pd.DataFrame(rows).set_index("init") if rows else pd.DataFrame()



def _pair(old: pd.Series | None, new: pd.Series, col: str, fmt: Callable[[Any], str] = str) -> str:
    """``old → new`` for one cell of the v1 → v2 table ("–" where a side lacks it)."""
    left = "–" if old is None or col not in old or pd.isna(old[col]) else fmt(old[col])
    right = "–" if col not in new or pd.isna(new[col]) else fmt(new[col])
    return f"{left} → {right}"

def previous_grid(df: pd.DataFrame, store: RunStore, grid: DictConfig, project: Path) -> list[str]:
    """"v1 → v2": this grid beside an earlier one (``report.previous``), set by set, and what
    changed between them. Nothing when no earlier grid is configured or found."""
    prev_cfg = grid.report.get("previous")
    if not prev_cfg or not prev_cfg.get("runs"):
        return []
    path = project / str(prev_cfg.runs)
    if not path.is_file():
        return []
    from bench.table2.aggregate import runs_frame

    old = _set_summary(runs_frame(pd.read_csv(path).where(lambda f: f.notna(), None).to_dict("records")))
    new = _set_summary(df)
    a, b = str(prev_cfg.label), str(prev_cfg.label_now)
    margins = _start_margins(df, store).set_index("set")
    out = [f"## {a} → {b}", "",
           f"This grid ({b}) beside the earlier one ({a}, `{prev_cfg.runs}`), per initial set. COBYLA: I from a "
           "feasible start, F* from an infeasible one; CCMA-ES: median I, '//' where it cannot start.", ""]
    header = f"| set | feasible {a} → {b} | F_initial {a} → {b} | COBYLA {a} → {b} | CCMA-ES {a} → {b} |"
    out += [header, "|---|---|---|---|---|"] if len(new) else ["- No set of this grid has a finished run (see Failed "
                                                              "runs): nothing to set beside it."]
    for init in [i for i in new.index if i in old.index] + [i for i in new.index if i not in old.index]:
        o = old.loc[init] if init in old.index else None
        n = new.loc[init]
        feasible = _pair(o, n, "feasible", lambda v: "yes" if v else "no")
        cells = [_pair(o, n, "F_initial", lambda v: f"{v:.1f}"), _pair(o, n, "cobyla"), _pair(o, n, "ccmaes")]
        out.append(f"| {init} | {feasible} | {' | '.join(cells)} |")
    flipped = [i for i in new.index if i in old.index and bool(old.loc[i, "feasible"]) != bool(new.loc[i, "feasible"])]
    out += ["", f"What changed between {a} and {b} (the task and the model, not the optimizers):", ""]
    out += [f"- {c}" for c in prev_cfg.get("changes") or []]
    if flipped and not margins.empty:
        out += ["", f"Starts whose feasibility changed, and the margins of the {b} start (g ≤ 0 holds):", ""]
        for init in flipped:
            g = margins.loc[init].drop("feasible", errors="ignore")
            broken = ", ".join(f"{k} {v:+.3f}" for k, v in g.items()
                               if k not in START_PHYSICS.values() and isinstance(v, float) and v > 0) or "none"
            out.append(f"- {init}: {'feasible' if new.loc[init, 'feasible'] else 'infeasible'} in {b}; "
                       f"violated: {broken}.")
    return out + [""]


def write_report(out: Path, df: pd.DataFrame, table: pd.DataFrame, store: RunStore, grid: DictConfig,
                 notes: Sequence[str], project: Path, comparison=None, warning: str | None = None) -> None:
    """report.md in `out`; `comparison` (`bench.table2.aggregate.Comparison`) adds its section
    after Table II, `warning` (`bench.table2.reference.version_warning`) a paragraph at the top."""
    paper = cast(DictConfig, OmegaConf.load(project / str(grid.report.paper)))
    optimizers = [str(o) for o in grid.grid.optimizers]
    names = grid.table.names
    failed = df[df["status"] == FAILED]
    n_roll = int(df["n_evaluations"].sum())
    lines = [
        "# Table II of Gomes et al.: this run beside the paper", "",
        f"Generated {time.strftime('%Y-%m-%d %H:%M')}; {len(df)} runs ({len(failed)} failed), {n_roll} roll-outs, "
        f"{df['wall_s'].sum() / 3600:.2f} CPU-hours of runs; "
        f"code version {', '.join(sorted(set(_codes(df, store)))) or '?'}"
        f"{'; QUICK preset' if bool(grid.quick) else ''}.",
        f"Grid: sets {', '.join(map(str, grid.grid.inits))}; " + ", ".join(
            f"{o} K = {'/'.join(map(str, sorted(set(df[df['optimizer'] == o]['budget'])))) or '?'} × "
            f"{runs_per_set(df, o)} run(s)" for o in optimizers) + ".", "",
        "## Table II side by side", "",
        "F* and I in %; several runs: median (q1 – q3). \"/\": start infeasible; \"//\": the optimizer cannot start. "
        "Our table alone, in the paper's layout: table2.md.", "",
        side_by_side(table, paper, optimizers, names),
    ]
    if len(failed):  # said at the top too: a reader of the tables must know that cells are missing
        lines[5:5] = [f"**{len(failed)} of {len(df)} runs failed**: see [Failed runs](#failed-runs) (the next "
                      "launch of this grid retries only them).", ""]
    if warning:
        lines[2:2] = [warning, ""]
    if comparison is not None:
        perturbed = [o for o in optimizers
                     if "perturbation" in df and (df[df["optimizer"] == o]["perturbation"] >= 0).any()]
        lines += comparison_section(comparison, names, perturbed)
    lines += ["## The paper's claims, point by point", ""]
    lines += claim_feasibility(table, paper, store, df)
    lines += claim_improvement(table, paper, "cobyla", "COBYLA")
    lines += claim_improvement(table, paper, "ccmaes", "CCMA-ES")
    lines += claim_ccmaes_vs_cobyla(table, df)
    lines += claim_ags(table, paper)
    lines += claim_infeasible(table, df, paper, store)
    lines += claim_convergence(df, store, str(grid.figures.convergence_init))
    lines += claim_torques(df, store, grid.figures)
    lines += claim_profile(df, store, paper)
    lines += budget_use(df, store, names)
    lines += differences(grid, df, paper, table)
    lines += previous_grid(df, store, grid, project)
    lines += compute_sessions(out)
    if notes:
        lines += ["## Figures not drawn", ""] + [f"- {n}" for n in notes] + [""]
    lines += failed_section(failed_runs(df, store, out), len(df))
    atomic_write_text(out / "report.md", "\n".join(lines))


@dataclass(frozen=True)
class FailedRun:
    """A failed run as report.md and index.html list it (plain text: each format escapes it).

    Attributes:
        label: ``optimizer/init/s<seed>`` (``/p<index>`` for a perturbed start), as the grid logs it.
        reason: the first line of its reason ("" when none was recorded).
        log: its run.log relative to the results folder, or None when the attempt left none.
        key: the run's key.
    """

    label: str
    reason: str
    log: str | None
    key: str


def first_line(text: Any) -> str:
    """The first line of `text`, stripped ("" for None, NaN or empty)."""
    if text is None or (isinstance(text, float) and math.isnan(text)):
        return ""
    lines = str(text).strip().splitlines()
    return lines[0].strip() if lines else ""


def failed_runs(df: pd.DataFrame, store: RunStore, out: Path) -> list[FailedRun]:
    """The failed runs of a runs frame, in its order, with their reason and log (the one source
    of both pages' "Failed runs" tables)."""
    rows = []
    for r in df[df["status"] == FAILED].itertuples():
        # the label as the grid printed it (RunSpec.label): the fields it does not read are left empty
        label = RunSpec(str(r.optimizer), str(r.init), int(r.seed), int(r.budget), str(r.key), "", "",
                        int(getattr(r, "perturbation", -1))).label
        log = store.root / FAILED_DIR / str(r.key) / "run.log"
        rows.append(FailedRun(label, first_line(r.reason), os.path.relpath(log, out) if log.is_file() else None,
                              str(r.key)))
    return rows


def md_code(text: str) -> str:
    """`text` (one line) as a Markdown code span that is safe in a pipe table: inert however it
    is rendered (no HTML, no emphasis, no link), its ``|`` escaped for the table (GFM unescapes
    it inside the span)."""
    if not text:
        return "—"
    fence = "`" * (max((len(run) for run in re.findall(r"`+", text)), default=0) + 1)
    pad = " " if text[0] in "` " or text[-1] in "` " else ""  # CommonMark strips one space each side
    return f"{fence}{pad}{text.replace('|', chr(92) + '|')}{pad}{fence}"


def failed_section(failed: Sequence[FailedRun], n_runs: int) -> list[str]:
    """report.md's "Failed runs": each run, the first line of its reason as code (a plugin's
    message is shown as text, never rendered), a link to its log; nothing without failures."""
    if not failed:
        return []
    lines = ["## Failed runs", "",
             f"{len(failed)} of {n_runs} runs failed; the next launch of this grid retries only them. A reason is "
             "the first line of what the run raised or what ended its process; its run.log has the rest.", "",
             "| run | reason | log |", "|---|---|---|"]
    lines += [f"| {md_code(f.label)} | {md_code(f.reason)} | " + (f"[run.log]({f.log})" if f.log else "none") + " |"
              for f in failed]
    return lines + [""]


def budget_use(df: pd.DataFrame, store: RunStore, names: DictConfig) -> list[str]:
    """Where each optimizer's roll-outs went (from every run's history.csv): feasible, fell
    (a standing margin > 0: the roll-out ended early, see task.early_stop), or infeasible
    otherwise (the box missed or not lifted), and the mean wall time per roll-out."""
    rows = []
    for opt in dict.fromkeys(df["optimizer"]):
        n = feasible = fell = 0
        wall = 0.0
        for key in df[(df["optimizer"] == opt) & (df["status"] != FAILED)]["key"]:
            h = pd.read_csv(store.run_dir(key) / "history.csv")
            standing = [c for c in ("g_standing_height", "g_standing_tilt") if c in h]
            n += len(h)
            feasible += int(h["feasible"].sum())
            fell += int((h[standing] > 0).any(axis=1).sum()) if standing else 0
            wall += float(h["wall_s"].sum())
        if n:
            rows.append(f"| {names.get(opt, opt)} | {n} | {feasible / n:.1%} | {fell / n:.1%} | "
                        f"{(n - feasible - fell) / n:.1%} | {wall / n:.3f} s |")
    if not rows:
        return []
    return ["### Where the roll-outs went", "",
            "Every roll-out of every run (x0 included): feasible; fell (a standing margin > 0: the root below "
            "task.min_root_height or tilted past task.max_tilt; past task.early_stop's thresholds the roll-out "
            "ends there); or infeasible otherwise (the box not reached or not lifted).", "",
            "| optimizer | roll-outs | feasible | fell | other infeasible | wall per roll-out |",
            "|---|---:|---:|---:|---:|---:|", *rows, ""]


def compute_sessions(out: Path) -> list[str]:
    """The grid's sessions (out/sessions.jsonl): when each started, what it did, how long.

    A session ended by a signal it could catch (Ctrl-C, SIGTERM) has an end line marked
    interrupted; one killed outright (SIGKILL, a machine stop) has none, and what it finished
    is read from out/table2.log instead: the runs logged between its start and the next
    session's, its end the last of them.
    """
    from bench.table2.runner import read_sessions

    sessions, current = [], None
    for row in read_sessions(out):
        if row.get("event") == "start":
            current = {"start": row.get("time", "?"), "todo": row.get("todo"), "cached": row.get("cached"),
                       "code": row.get("code_version", "?"), "commit": _commit(row.get("git")), "end": None}
            sessions.append(current)
        elif row.get("event") == "end" and current is not None and current["end"] is None:
            current.update(end=row.get("time"), executed=row.get("executed"), rollouts=row.get("rollouts"),
                           wall_s=row.get("wall_s"), interrupted=bool(row.get("interrupted")))
    if not sessions:
        return []
    finished = _logged_finishes(out)
    lines = ["## Compute sessions", "",
             "Each invocation that had runs to do (out/sessions.jsonl). An interrupted session keeps its "
             "finished runs; for one killed without an end line, its finished runs and last finish come "
             "from table2.log.", "",
             "| started | cached | to do | executed | roll-outs | wall | code version | git commit |",
             "|---|---:|---:|---:|---:|---:|---|---|"]
    for i, s in enumerate(sessions):
        if s["end"] is None:
            begin = _parse_time(s["start"])
            stop = _parse_time(sessions[i + 1]["start"]) if i + 1 < len(sessions) else None
            mine = [t for t in finished if begin is not None and t >= begin and (stop is None or t < stop)]
            until = ""
            if mine:
                assert begin is not None  # mine is empty without a start time
                until = f", last at {max(mine):%H:%M}; {(max(mine) - begin).total_seconds() / 3600:.2f} h"
            lines.append(f"| {s['start']} | {s['cached']} | {s['todo']} | interrupted (killed): {len(mine)} runs "
                         f"in table2.log{until} | | | {s['code']} | {s['commit']} |")
        else:
            mark = " (interrupted)" if s.get("interrupted") else ""
            lines.append(f"| {s['start']} | {s['cached']} | {s['todo']} | {s['executed']}{mark} | {s['rollouts']} | "
                         f"{float(s['wall_s']) / 3600:.2f} h | {s['code']} | {s['commit']} |")
    return lines + [""]


def _commit(git: dict | None) -> str:
    """A session's git commit, short, "+ changes" if the tree was dirty ("?" if not recorded)."""
    if not git or git.get("commit") in (None, "unknown"):
        return "?"
    return str(git["commit"])[:12] + (" + changes" if git.get("dirty") else "")


def _parse_time(stamp: str) -> datetime | None:
    """A sessions.jsonl time (ISO 8601 with offset) as naive local time, as table2.log writes."""
    try:
        return datetime.strptime(stamp, "%Y-%m-%dT%H:%M:%S%z").astimezone().replace(tzinfo=None)
    except (TypeError, ValueError):
        return None


def _logged_finishes(out: Path) -> list[datetime]:
    """When each run logged in out/table2.log finished or failed (local time)."""
    path = out / "table2.log"
    if not path.is_file():
        return []
    times = []
    for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
        parts = line.split(" ", 3)
        if len(parts) < 3 or parts[2] not in ("done", "FAILED"):
            continue
        try:
            times.append(datetime.strptime(f"{parts[0]} {parts[1]}", "%Y-%m-%d %H:%M:%S,%f"))
        except ValueError:
            continue
    return times


def _codes(df: pd.DataFrame, store: RunStore) -> list[str]:
    out = []
    for key in df[df["status"] != FAILED]["key"]:
        try:
            out.append(str(store.result(key).get("code_version", "?")))
        except (OSError, ValueError):
            continue
    return out


# -- this grid beside the reference: the statistics (issue 15) -------------------------------------

def _name(names: DictConfig, opt: str) -> str:
    return str(names.get(opt, opt)) if names is not None else opt


def _pct(v, decimals: int = 1) -> str:
    return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{decimals}f}"


def _p(v) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    return f"{v:.2g}" if v >= 1e-3 else f"{v:.1e}"


def _reading(row, names: DictConfig) -> str:
    """A test's verdict at ALPHA after Holm, in words."""
    from bench.table2.stats import ALPHA

    a, b = _name(names, row["optimizer_a"]), _name(names, row["optimizer_b"])
    if row["smallest_p"] > ALPHA:
        return f"cannot tell: {row['n_a']} and {row['n_b']} runs allow p ≥ {_p(row['smallest_p'])}"
    if row["p_holm"] < ALPHA:
        return f"**{a if row['a12'] > 0.5 else b} better**"
    return "no difference shown"


def comparison_section(comp, names: DictConfig, perturbed: Sequence[str] = ()) -> list[str]:
    """report.md's section on the comparison (`bench.table2.aggregate.Comparison`): per set the
    median I with its bootstrap CI and IQR, the pairwise tests with Holm's correction and A12,
    the fixed-budget ranking, the across-set summary (Figs. 10-11), and how it is computed."""
    from bench.table2.stats import ALPHA, BOOTSTRAP_SEED, CI_LEVEL, RESAMPLES, TARGETS

    ref = comp.reference
    title = "## Beside the reference: which optimizer improves more, and how sure" if ref is not None else \
        "## Statistics per set"
    out = [title, ""]
    if ref is not None:
        counts = ref.runs.groupby("optimizer", sort=False).size()
        out.append(f"Reference: `{ref.label}`, {len(ref.runs)} runs on this grid's sets ("
                   + ", ".join(f"{_name(names, o)} {n}" for o, n in counts.items()) + "), read as they are "
                   "(not re-run). Sources: *this* grid, *reference*.")
    else:
        out.append("No reference (`reference=null`, or the default one was not used: see the notes): this grid's "
                   "runs alone.")
    out += [f"- {n}" for n in comp.notes]
    out += ["", "I = Eq. 18 in %, one value per run (runs from an infeasible start have none). Files: "
            "comparison.csv, comparison_tests.csv, comparison_ranking.csv; Figs. 10–11.", "",
            f"### Per set: median I, its {CI_LEVEL:.0%} CI, the IQR", "",
            "| set | optimizer | source | K | runs | median I (%) | 95 % CI | q1 – q3 |",
            "|---|---|---|---:|---:|---:|---|---|"]
    for r in comp.summary.itertuples():
        med = r.note if r.note and r.n_runs == 0 else _pct(r.median_improvement, 2)
        ci = "–" if math.isnan(r.ci_low) else f"{r.ci_low:.2f} – {r.ci_high:.2f}"
        iqr = "–" if r.n_runs < 2 else f"{r.q1:.2f} – {r.q3:.2f}"
        out.append(f"| {r.init} | {_name(names, r.optimizer)} | {r.source} | {r.budget} | {r.n_runs} | {med} | {ci} | "
                   f"{iqr} |")
    out += ["", "### Tests: does one improve more than the other?", ""]
    tests = comp.tests
    if tests.empty:
        out.append("- No set has two groups with at least 2 runs each: nothing to test (a deterministic optimizer "
                   "needs `grid.perturb_starts=N`, a stochastic one `grid.seeds=N`).")
    else:
        out += [f"Two-sided Mann–Whitney U per set; p (Holm): Holm's correction over the sets of the same pair; "
                f"A12 = P(a run of a improves more than a run of b); read at α = {ALPHA} after Holm.", "",
                "| set | a | b | at K | runs a / b | median I a / b (%) | p | p (Holm) | A12 | reading |",
                "|---|---|---|---:|---|---|---:|---:|---:|---|"]
        for _, r in tests.iterrows():
            a, b = (f"{_name(names, r[f'optimizer_{s}'])} ({r[f'source_{s}']}"
                    + ("" if r[f"budget_{s}"] == r["budget"] else f", K = {r[f'budget_{s}']}") + ")" for s in "ab")
            at = "own" if math.isnan(r["budget"]) else str(int(r["budget"]))
            out.append(f"| {r['init']} | {a} | {b} | {at} | {r['n_a']} / {r['n_b']} | {_pct(r['median_a'], 2)} / "
                       f"{_pct(r['median_b'], 2)} | {_p(r['p_value'])} | {_p(r['p_holm'])} | {r['a12']:.2f} | "
                       f"{_reading(r, names)} |")
        n_sig = int((tests["p_holm"] < ALPHA).sum())
        out += ["", f"- {n_sig} of {len(tests)} comparisons differ at α = {ALPHA} after Holm's correction."]
    out += ["", "### Fixed-budget ranking per set", "",
            "Median I after the smallest budget any group of the set ran with (the larger budgets' runs read "
            "from their histories at that many roll-outs); 1 = the largest.", ""]
    for init, rows in comp.ranking.groupby("init", sort=False):
        items = ", ".join(f"{r.rank}. {_name(names, r.optimizer)} ({r.source}) {r.median_improvement:.1f} %"
                          for r in rows.itertuples())
        out.append(f"- {init} at {int(rows['budget'].iloc[0])} roll-outs: {items}.")
    if comp.ranking.empty:
        out.append("- No set has a group with an improvement.")
    out += ["", "### Across sets (Figs. 10–11)", ""]
    if comp.hits.empty:
        out.append("- No run with an improvement and a history: Figs. 10–11 hold a note.")
    else:
        cols = " | ".join(f"I ≥ {t:g} %" for t in TARGETS)
        out += ["Per optimizer, over every (set, run) pair with an improvement: the share that reached each target "
                "within its budget (Fig. 11's right end) and the median F*/F_initial (Fig. 10).", "",
                f"| optimizer | source | K | (set, run) pairs | sets | {cols} | median F*/F_initial |",
                "|---|---|---:|---:|---:|" + "---:|" * len(TARGETS) + "---:|"]
        for (opt, source, budget), h in comp.hits.groupby(["optimizer", "source", "budget"], sort=False):
            pairs = h[h["target"] == TARGETS[0]]
            shares = " | ".join(f"{(h[h['target'] == t]['rollouts'] <= budget + 1).mean():.0%}" for t in TARGETS)
            runs = comp.runs[(comp.runs["optimizer"] == opt) & (comp.runs["source"] == source)
                             & (comp.runs["budget"] == budget) & comp.runs["improvement"].notna()
                             & (comp.runs["status"] != FAILED)]
            ratio = float(np.median(1 - runs["improvement"])) if len(runs) else math.nan
            out.append(f"| {_name(names, opt)} | {source} | {budget} | {len(pairs)} | {pairs['init'].nunique()} | "
                       f"{shares} | {_pct(ratio, 3)} |")
    out += ["", "### How these numbers are made", "",
            f"- Median CI: percentile bootstrap, {RESAMPLES:,} resamples of the runs with replacement, "
            f"`numpy.random.default_rng({BOOTSTRAP_SEED})` (reproducible to the bit); none for one run.",
            "- Mann–Whitney U, two-sided (`scipy.stats.mannwhitneyu`): the exact distribution when the pooled runs "
            "have no ties, else the normal approximation with tie and continuity corrections (the `method` column). "
            "The smallest p the exact test can give is 2 / C(m + n, m): 2 runs against 5 can never reach 0.05.",
            "- Holm's step-down correction within each pair of groups, over the sets (the family-wise error rate "
            "of one question: \"does a differ from b anywhere?\").",
            "- A12 (Vargha–Delaney) = P(I_a > I_b) + ½ P(I_a = I_b): 0.5 no effect; 0.56 / 0.64 / 0.71 small / medium "
            "/ large.",
            "- Groups with different budgets are compared at the smaller one: the larger-budget runs' I after that "
            "many roll-outs, from their history.csv."]
    if perturbed:
        out.append(f"- Perturbed starts ({', '.join(_name(names, o) for o in perturbed)}): each run starts from x0 + "
                   "1e-6 (upper − lower) z, z ~ N(0, 1) from `numpy.random.default_rng(p)`, p = 0 … N−1 "
                   "(`grid.perturb_starts`); its I is against its own start's F.")
    return out + [""]
