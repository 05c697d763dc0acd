"""Which modelling choice decides which cell: the 12 starts at v2, with each of v3's changes
alone, and with all of them (the v3 defaults).

    .venv/bin/python tools/ablation_v3.py [--out DIR]      # default docs/results (ablation_v3.md, .csv)

The variants are config overrides of the same code (`make initial` per variant, through
`bench.initial_sets.evaluate_initial`):

- ``v2``: v2's stack (``controller=hqp_v2``: the feet in one level with the head and the waist,
  the hands' X, Y and Z held, no contact projection), v2's PD servos (``robot.servo_law=pd``) and
  v2's demonstrations (generated for the grasp target (0.20, 0.25), ``demos_dir``);
- ``1 contacts``: v2 with the feet alone on top and the contacts projected (v3's stack, hands
  X, Y, Z as in v2);
- ``2 hands X-Z``: v2 with the hands' Y free;
- ``3 PID servos``: v2 with the firmware's PID (docs/servos.md);
- ``4 target``: v2 with the demonstrations of v3's grasp target (docs/results/reach.md);
- ``v3``: the defaults (all four);
- ``v3 - 2``, ``v3 - 3``: v3 without the hands' change, without the servos' change.

v2's demonstrations are regenerated here by the generator (bench/demos/generator.py) from its
own parameters with only the target changed back, so this needs nothing but the code.
"""

from __future__ import annotations

# isort: off
import bench  # noqa: F401  (first: it pins the CPU kernels before NumPy loads, docs/reproducibility.md)
# isort: on
import argparse
import sys
from pathlib import Path

import pandas as pd
from joblib import Parallel, delayed
from omegaconf import OmegaConf

from bench.demos.generator import CONFIG_PATH, generate
from bench.initial_sets import INITS, evaluate_initial

V3_STACK = "controller.stack='(l_foot + r_foot) / (head + waist) / (l_hand + r_hand + com) / posture'"
V2_TARGET = {"x": 0.20, "z": 0.25}  # m, issue 13's target (v2)


def variants(v2_demos: Path) -> dict[str, list[str]]:
    """Variant name -> its overrides."""
    v2 = ["controller=hqp_v2", "robot.servo_law=pd", f"demos_dir={v2_demos}"]
    return {
        "v2": v2,
        "1 contacts": [*v2, V3_STACK, "controller.contacts=[l_sole,r_sole]"],
        "2 hands X-Z": [*v2, "controller.tasks.l_hand.axes=[x,z]", "controller.tasks.r_hand.axes=[x,z]"],
        "3 PID servos": [o for o in v2 if not o.startswith("robot.servo_law")],
        "4 target": [o for o in v2 if not o.startswith("demos_dir")],
        "v3": [],
        # and the other way round: v3 without one change
        "v3 - 2 (hands X, Y, Z)": ["controller.tasks.l_hand.axes=[x,y,z]", "controller.tasks.r_hand.axes=[x,y,z]"],
        "v3 - 3 (PD servos)": ["robot.servo_law=pd"],
    }


def v2_demonstrations(folder: Path) -> Path:
    """The embedded demonstrations as v2 had them: the generator's parameters with v2's target."""
    params = OmegaConf.load(CONFIG_PATH)
    params.grasp.robot_target = V2_TARGET
    folder.mkdir(parents=True, exist_ok=True)
    config = folder / "generator.yaml"
    OmegaConf.save(params, config)
    generate(folder, config)
    return folder


def reason(row: dict) -> str:
    """Why a start is infeasible, in a few words."""
    if row["feasible_initial"]:
        return ""
    if row.get("stopped"):
        return "fell " + row["stopped"].split(" (")[0].removeprefix("fell ")
    if row.get("failure"):
        return row["failure"]
    broken = [k.removeprefix("g_") for k in ("g_standing_height", "g_standing_tilt", "g_grasp", "g_return")
              if row[k] > 0]
    return "misses " + ", ".join(broken)


COLUMNS = {  # column -> header
    "variant": "variant", "init": "set", "feasible_initial": "feasible", "F_initial": "F",
    "reason": "reason", "torso_pitch_max_deg": "torso pitch max (deg)", "knee_flexion_at_grasp_deg":
    "knee at grasp (deg)", "plan_palm_z_min": "palm Z min, plan (m)", "min_palm_z": "palm Z min, physics (m)",
    "palm_sag_max": "palm sag (m)", "torso_sag_max": "torso sag (rad)", "plan_sole_drift_max": "plan sole drift (m)",
    "plan_com_support_margin_min": "plan CoM margin (m)",
}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/results"))
    parser.add_argument("--work", type=Path, default=Path("outputs/ablation_v3"), help="v2's demonstrations go here")
    args = parser.parse_args(argv)
    demos = v2_demonstrations(args.work / "demos_v2")
    jobs = [(name, init, overrides) for name, overrides in variants(demos.resolve()).items() for init in INITS]
    rows = Parallel(n_jobs=-1)(delayed(evaluate_initial)(init, overrides) for _, init, overrides in jobs)
    for (name, _, _), row in zip(jobs, rows, strict=True):
        row["variant"] = name
        row["reason"] = reason(row)
    df = pd.DataFrame(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    df.to_csv(args.out / "ablation_v3.csv", index=False)
    shown = df[list(COLUMNS)].rename(columns=COLUMNS)
    summary = df.groupby("variant", sort=False).agg(
        feasible=("feasible_initial", "sum"), F_median=("F_initial", "median"),
        r_feasible=("feasible_initial", lambda s: int(s[df.loc[s.index, "init"].str.startswith("r")].sum())),
        s_feasible=("feasible_initial", lambda s: int(s[df.loc[s.index, "init"].str.startswith("s")].sum())),
        palm_sag_median=("palm_sag_max", "median"), plan_palm_z_min_median=("plan_palm_z_min", "median"))
    text = ["# Ablation v3: which modelling choice decides which cell\n",
            f"Made by `.venv/bin/python tools/ablation_v3.py` (the variants: its docstring). {len(INITS)} starts "
            "per variant, each the initial point of an initial set (`make initial`). Units: metres, radians, "
            "degrees where named. Palm sag: the largest distance between the plan's and the physics' palm while "
            "the robot holds still with the box at the end (None: the box was never grasped or the robot fell "
            "first; a fallen robot's value is meaningless). Plan CoM margin: to the support polygon's edge.\n",
            "## Per variant\n", summary.to_markdown(floatfmt=".4g"), "",
            "## Per start\n", shown.to_markdown(index=False, floatfmt=".4g"), ""]
    (args.out / "ablation_v3.md").write_text("\n".join(text))
    print(summary.to_string())
    print(f"wrote {args.out / 'ablation_v3.md'} and {args.out / 'ablation_v3.csv'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
