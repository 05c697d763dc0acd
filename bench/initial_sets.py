"""Evaluate the initial point of every initial set of Table I (Table II's "Initial F" column).

    python -m bench.initial_sets [init=...] [out=DIR] [other Hydra overrides]

Writes `initial_sets.csv` and `initial_sets.md` in `out` (default outputs/table2): F_initial,
feasibility and every constraint margin per set. Runs the sets in parallel with joblib.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pandas as pd
from joblib import Parallel, delayed

from bench.config import load_config
from bench.errors import BenchError, asks_for_help

INITS = ("r1", "r2", "r3", "r4", "rall", "s1", "s2", "s3", "s4", "s5", "sall", "all")


def evaluate_initial(init: str, overrides: list[str]) -> dict:
    """One set's start: F_initial, feasibility, margins (m, rad), grasp time (s)."""
    from bench.pipeline import build

    t0 = time.perf_counter()
    problem, facts = build(load_config([f"init={init}", *overrides]))
    outcome = problem.simulate(problem.x0)
    ev, rec = outcome.evaluation, outcome.record
    row = {"init": init, "F_initial": ev.f, "feasible_initial": bool(ev.feasible)}
    row.update({f"g_{k}": v for k, v in outcome.margins.items()})
    row["grasp_time_s"] = None if rec.grasp_step is None else float(rec.time[rec.grasp_step])
    row["min_palm_z"] = float(rec.palms[..., 2].min())
    row["min_waist_z"] = float(rec.root_pos[:, 2].min())
    row["max_tilt_deg"] = float(rec.root_tilt.max() * 180 / 3.141592653589793)
    if facts["diagnostics"] is not None:  # the start's physics (bench/diagnostics.py)
        diag = facts["diagnostics"](problem, rec)
        row["stop_torque_share"] = diag["stop_torque_share"]
        row["joints_at_stop"] = ";".join(f"{j}:{t:g}s" for j, t in diag["joints_at_stop"].items())
        row["torso_pitch_max_deg"] = diag["torso_pitch_max_deg"]
        row["knee_flexion_at_grasp_deg"] = diag["knee_flexion_at_grasp_deg"]
        row["waist_drop_at_grasp"], row["palm_drop_at_grasp"] = diag["waist_drop_at_grasp"], diag["palm_drop_at_grasp"]
        row["palm_z_below_threshold"] = diag["palm_z_below_threshold"]
        row.update({f"F_{group}": f for group, f in diag["F_by_group"].items()})
        row.update({key: diag[key] for key in PLAN if key in diag})
    row["failure"] = rec.failure or ""
    row["stopped"] = rec.stopped or ""
    row["wall_s"] = time.perf_counter() - t0
    return row


MARGINS = ("g_standing_height", "g_standing_tilt", "g_grasp", "g_return")
# the plan (the controller's kinematic copy) and the servos' sag against it (bench/diagnostics.py)
PLAN = ("plan_sole_drift_max", "plan_com_support_margin_min", "plan_palm_z_min", "palm_sag_max", "torso_sag_max")


def markdown(df: pd.DataFrame) -> str:
    """initial_sets.md: feasibility and margins (m, rad; <= 0 holds), then how each start
    reaches the box (degrees, metres) and where its effort goes (F by joint group, % of F)."""
    first = [c for c in ("init", "F_initial", "feasible_initial", *MARGINS, "grasp_time_s", "min_palm_z",
                         "min_waist_z", "max_tilt_deg", "failure", "stopped") if c in df]
    parts = ["## Feasibility and margins\n", df[first].to_markdown(index=False, floatfmt=".3f"), ""]
    physics = [c for c in ("init", "torso_pitch_max_deg", "knee_flexion_at_grasp_deg", "waist_drop_at_grasp",
                           "palm_drop_at_grasp",
                           "palm_z_below_threshold", "stop_torque_share", "joints_at_stop") if c in df]
    plan = [c for c in ("init", "min_palm_z", *PLAN) if c in df]
    if len(physics) > 1:
        groups = df[[c for c in df if c.startswith("F_") and c != "F_initial"]]
        share = (100 * groups.div(df["F_initial"], axis=0)).round(1)
        share.columns = [f"{c[2:]} %" for c in groups]
        parts += ["## How each start reaches the box, and where its effort goes\n",
                  pd.concat([df[physics], share], axis=1).to_markdown(index=False, floatfmt=".3f"), ""]
    if len(plan) > 2:
        parts += ["## The plan and the servos' sag (m, rad; sag while holding the box at the end)\n",
                  df[plan].to_markdown(index=False, floatfmt=".4g"), ""]
    return "\n".join(parts)


def main(argv: list[str]) -> int:
    if asks_for_help(argv, __doc__):
        return 0
    out = Path("outputs/table2")
    inits = list(INITS)
    overrides = []
    for arg in argv:
        if arg.startswith("out="):
            out = Path(arg.split("=", 1)[1])
        elif arg.startswith("init="):
            inits = [s for s in arg.split("=", 1)[1].strip("[]").split(",") if s]
        else:
            overrides.append(arg)
    try:
        load_config(overrides)  # fail fast, once, on a bad override
        rows = Parallel(n_jobs=-1)(delayed(evaluate_initial)(i, overrides) for i in inits)
    except BenchError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    df = pd.DataFrame(rows)
    df.to_csv(out / "initial_sets.csv", index=False)
    (out / "initial_sets.md").write_text(markdown(df))
    shown = [c for c in ("init", "F_initial", "feasible_initial", *MARGINS, "torso_pitch_max_deg",
                         "knee_flexion_at_grasp_deg", "waist_drop_at_grasp", "palm_drop_at_grasp", "stop_torque_share")
             if c in df]
    print(df[shown].to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    print(f"wrote {out / 'initial_sets.csv'} and {out / 'initial_sets.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
