"""How the starts and the optima of a grid lift: does the optimized motion bend the back more?

    .venv/bin/python tools/posture.py [GRID_DIR] [--out FILE.csv]

For every initial set of the grid in GRID_DIR (default outputs/table2): its start, and for each
optimizer the best and the median run by F* among the runs whose best is feasible (the runs the
report's videos show, `bench.table2.html.chosen_runs`), re-simulated from their stored weights
(`bench.render.replay`, which refuses an F that differs from the stored one). Per point:

- ``pitch_max_deg``: the deepest torso pitch (deg, + bends forward);
- ``pitch_over_45_s``: how long the torso is pitched beyond 45° (s): how long the back is bent;
- ``knee_at_grasp_deg``: the knees' mean flexion at the grasp instant (deg; a squat bends them);
- ``waist_drop_at_grasp_m``: how far the waist went down from the start by then (m).

Prints a markdown table and writes the CSV (default GRID_DIR/posture.csv).
"""

from __future__ import annotations

# isort: off
import bench  # noqa: F401  (first: it pins the CPU kernels before NumPy loads, docs/reproducibility.md)
# isort: on
import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from bench.render.replay import load_run, replay, torso_pitch_deg
from bench.table2.html import START, chosen_runs

BENT_DEG = 45.0  # a back pitched this far forward counts as bent (pitch_over_45_s)


def posture(run_dir: Path, which: str) -> dict[str, float | None]:
    """The posture measures of one point (``initial`` or ``best``) of the run in `run_dir`."""
    run = load_run(run_dir)
    rp = replay(run, which)
    pitch = torso_pitch_deg(run, rp)
    rec, joints = rp.record, list(run.problem.robot.joints)
    knees = [joints.index(str(j)) for j in OmegaConf.select(run.config, "diagnostics.knees", default=[])]
    sign = float(OmegaConf.select(run.config, "diagnostics.knee_flexion_sign", default=1.0))
    k = rec.grasp_step
    return {
        "pitch_max_deg": None if pitch is None else float(pitch.max()),
        "pitch_over_45_s": None if pitch is None else float((pitch > BENT_DEG).sum() * rp.dt),
        "knee_at_grasp_deg": (None if k is None or not knees
                              else float(np.degrees(sign * rec.joint_pos[k, knees].mean()))),
        "waist_drop_at_grasp_m": None if k is None else float(rec.root_pos[0, 2] - rec.root_pos[k, 2]),
        "F": rp.f,
    }


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("grid", nargs="?", default="outputs/table2")
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    grid = Path(args.grid)
    runs = pd.read_csv(grid / "runs.csv")
    rows = []
    for init, mine in runs.groupby("init", sort=False):
        first = mine.iloc[0]
        start = posture(grid / "runs" / first["key"], "initial")
        rows.append({"init": init, "point": START, "run": first["key"], **start})
        for opt, of_opt in mine.groupby("optimizer", sort=False):
            for label, row in chosen_runs(of_opt).items():
                rows.append({"init": init, "point": f"{opt} {label}", "run": row["key"],
                             **posture(grid / "runs" / row["key"], "best")})
        print(f"posture: {init} done", file=sys.stderr)
    df = pd.DataFrame(rows)
    out = Path(args.out) if args.out else grid / "posture.csv"
    df.to_csv(out, index=False)
    print(df.drop(columns="run").to_markdown(index=False, floatfmt=".3g"))
    print(f"wrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
