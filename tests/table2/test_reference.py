"""Bring your optimizer (issue 15): this grid's runs beside a reference grid's, the statistics that
tell them apart, the task check that refuses a reference of another task, and the parquet files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from bench.errors import BenchError
from bench.table2 import reference as reference_mod
from bench.table2 import stats
from bench.table2.__main__ import main, run
from bench.table2.aggregate import write_runs_csv
from bench.table2.grid import plan
from bench.table2.reference import TaskMismatch, first_difference, for_grid
from bench.table2.settings import PROJECT_DIR, load_settings
from bench.table2.version import package_versions

EXAMPLE = PROJECT_DIR / "examples" / "random_search"
INITS = ("s1", "rall")  # a start that stands at the v3 defaults (r1's falls) and one that falls
REF_CODE = "feedfacefeedface"
REF_BUDGET = 10
# the reference's I (fractions) on s1, per optimizer: AGS never beats its start, as in the v1 grid
REF_I = {"ags": [0.0] * 4, "cobyla": [0.20, 0.22, 0.25, 0.21], "ccmaes": [0.30, 0.32, 0.35, 0.31]}
F0 = {"s1": 94.25890886128371, "rall": 3349.5846466186763}  # the starts' F at v3 (rall's start is infeasible)


def _reference_configs(extra=(), inits=INITS, optimizers=tuple(REF_I)):
    """(init, optimizer) -> a resolved run config of the grid's task, as a reference run stores it."""
    s = load_settings([f"grid.inits=[{','.join(inits)}]", f"grid.optimizers=[{','.join(optimizers)}]", "grid.seeds=1",
                       *(f"grid.budgets.{o}={REF_BUDGET}" for o in optimizers), *extra])
    return {(r.init, r.optimizer): r.config_yaml for r in plan(s.grid, s.run_overrides, REF_CODE)}


def make_reference(path: Path, extra=(), mujoco="4.0.1", inits=INITS, optimizers=tuple(REF_I)) -> Path:
    """A reference results folder as `make table2` writes it (runs.csv, runs/<key>/ with
    result.json, config.yaml and history.csv, sessions.jsonl), with known improvements: each run's
    best F falls linearly over its K = 10 roll-outs to F_initial (1 - I)."""
    configs = _reference_configs(extra, inits, optimizers)
    rows = []
    rng = np.random.default_rng(0)
    for init in inits:
        feasible = init == "s1"
        for opt, values in ((o, REF_I[o]) for o in optimizers):
            for n, i in enumerate(values):
                key = f"ref{init}{opt}{n}".ljust(20, "0")
                if not feasible and opt == "ccmaes":
                    status, i, evals = "infeasible_start", None, 1
                else:
                    status, i, evals = "ok", (i if feasible else None), REF_BUDGET + 1
                f_best = F0[init] * (1 - i) if i is not None else F0[init]
                rows.append({"optimizer": opt, "init": init, "seed": n if opt == "ccmaes" else 0, "budget": REF_BUDGET,
                             "n_evaluations": evals, "F_initial": F0[init], "feasible_initial": feasible,
                             "F_best": f_best, "feasible_best": feasible, "improvement": i, "status": status,
                             "wall_s": 1.0, "key": key, "reason": "",
                             "perturbation": -1 if opt == "ccmaes" else n})
                run_dir = path / "runs" / key
                run_dir.mkdir(parents=True)
                (run_dir / "config.yaml").write_text(configs[(init, opt)])
                (run_dir / "result.json").write_text(json.dumps({"key": key, "code_version": REF_CODE}))
                index = np.arange(evals)
                f = F0[init] * (1 - (i or 0.0) * np.minimum(index, REF_BUDGET) / REF_BUDGET)
                hist = {"index": index, **{f"x_{j}": rng.uniform(size=evals) for j in range(10)}, "f": f,
                        "g_standing_height": np.full(evals, -0.1 if feasible else 0.1), "feasible": feasible,
                        "wall_s": 1.0}
                pd.DataFrame(hist).to_csv(run_dir / "history.csv", index=False)
    from bench.table2.aggregate import runs_frame

    write_runs_csv(runs_frame(rows), path / "runs.csv")
    packages = {**package_versions(["numpy", "mujoco"]), "mujoco": mujoco}
    (path / "sessions.jsonl").write_text(json.dumps({"event": "start", "code_version": REF_CODE, "packages": packages,
                                                     "git": {"commit": "c0ffee" * 6 + "c0ff", "dirty": False}}) + "\n")
    return path


def _args(out: Path, ref: Path, *extra: str) -> list[str]:
    """`make table2 QUICK=1 ARGS="grid.optimizers=[random_search] grid.inits=[s1,rall] ..."`, in-process."""
    return ["quick=true", "grid.optimizers=[random_search,cobyla]", f"grid.inits=[{','.join(INITS)}]",
            "+grid.budgets.random_search=3", "grid.budgets.cobyla=3", "grid.stochastic=[random_search]",
            "grid.seeds=2", "grid.perturb_starts=2", f"out={out}", f"reference={ref}", "parallel.backend=sequential",
            f"hydra.searchpath=[file://{EXAMPLE / 'conf'}]", *extra]


@pytest.fixture(scope="module")
def beside_reference(tmp_path_factory):
    """random_search (from outside the tree, 2 seeds) and COBYLA (2 perturbed starts) on s1 and
    rall at K = 3, beside a reference of AGS, COBYLA and CCMA-ES at K = 10."""
    root = tmp_path_factory.mktemp("beside")
    ref = make_reference(root / "reference")
    mp = pytest.MonkeyPatch()
    mp.syspath_prepend(str(EXAMPLE))
    try:
        result = run(load_settings(_args(root / "out", ref)))
    finally:
        mp.undo()
    return root / "out", ref, result


@pytest.mark.integration
def test_an_outside_optimizer_beside_the_reference_with_tests(beside_reference):
    out, ref, _ = beside_reference
    table = pd.read_csv(out / "comparison.csv")
    assert {"init", "optimizer", "source", "budget", "n_runs", "median_improvement", "q1", "q3", "ci_low",
            "ci_high"} <= set(table.columns)
    groups = set(zip(table.init, table.optimizer, table.source, strict=True))
    for init in INITS:
        assert {(init, "random_search", "this"), (init, "cobyla", "this")} <= groups
        assert {(init, o, "reference") for o in ("ags", "cobyla", "ccmaes")} <= groups
    s1 = table[table.init == "s1"].set_index(["optimizer", "source"])
    assert s1.loc[("random_search", "this"), "n_runs"] == 2 and s1.loc[("cobyla", "this"), "n_runs"] == 2
    assert s1.loc[("cobyla", "reference"), "median_improvement"] == pytest.approx(21.5)
    assert s1.loc[("cobyla", "reference"), "ci_low"] <= 21.5 <= s1.loc[("cobyla", "reference"), "ci_high"]
    rall = table[table.init == "rall"].set_index(["optimizer", "source"])
    assert rall.loc[("ccmaes", "reference"), "note"] == "//" and rall.loc[("cobyla", "reference"), "note"] == "/"

    tests = pd.read_csv(out / "comparison_tests.csv")
    assert {"init", "optimizer_a", "optimizer_b", "n_a", "n_b", "p_value", "p_holm", "a12"} <= set(tests.columns)
    mine = tests[(tests.optimizer_a == "random_search") & (tests.source_a == "this") & (tests.init == "s1")]
    assert set(zip(mine.optimizer_b, mine.source_b, strict=True)) >= {(o, "reference") for o in REF_I}
    runs = pd.read_csv(out / "runs.csv")
    own = runs[(runs.optimizer == "random_search") & (runs.init == "s1")]["improvement"].to_numpy() * 100
    for row in mine[mine.source_b == "reference"].itertuples():
        assert row.budget == 3 and row.n_a == 2 and row.n_b == 4  # compared at K = 3, the smaller budget
        at3 = np.array(REF_I[row.optimizer_b]) * 100 * 3 / REF_BUDGET  # the reference's I after 3 roll-outs
        assert row.p_value == pytest.approx(stats.mann_whitney(own, at3).p_value, rel=1e-5)  # %.6g in the csv
        assert row.a12 == pytest.approx(stats.a12(own, at3), rel=1e-5)
        assert 0 <= row.p_value <= row.p_holm <= 1
    assert not tests[tests.init == "rall"].size  # no I from an infeasible start: nothing to test

    report = (out / "report.md").read_text()
    top = report.split("## Table II side by side")[0]
    here = package_versions(["mujoco"])["mujoco"]
    assert f"code version {REF_CODE}" in top and f"mujoco 4.0.1 there, {here} here" in top
    assert "## Beside the reference" in report and "| s1 | random_search | this | 3 | 2 |" in report
    assert "| s1 | COBYLA | reference | 10 | 4 | 21.50 |" in report and "Perturbed starts (COBYLA)" in report
    for name in ("fig10_ecdf.png", "fig11_data_profile.png", "comparison_ranking.csv"):
        assert (out / name).is_file()


@pytest.mark.integration
def test_perturbed_starts_and_the_parquet_files(beside_reference):
    out, _, _ = beside_reference
    runs = pd.read_parquet(out / "runs.parquet")
    csv = pd.read_csv(out / "runs.csv")
    assert len(runs) == len(csv) == 8 and list(runs.columns) == list(csv.columns)
    cobyla = runs[runs.optimizer == "cobyla"]
    assert sorted(cobyla.perturbation) == [0, 0, 1, 1]
    assert (runs[runs.optimizer == "random_search"].perturbation == -1).all()
    assert "COBYLA, 2 runs with K = 3" in (out / "table2.md").read_text()
    history = pd.read_parquet(out / "history.parquet")
    assert {"key", "optimizer", "init", "seed", "index", "f", "feasible", "wall_s",
            *(f"x_{i}" for i in range(10))} <= set(history.columns)
    assert any(c.startswith("g_") for c in history.columns) and history["feasible"].dtype == bool
    assert len(history) == int(runs.n_evaluations.sum())
    first = runs.iloc[0]
    one = history[history.key == first.key].drop(columns=["key", "optimizer", "init", "seed", "perturbation",
                                                           "budget"]).reset_index(drop=True)
    pd.testing.assert_frame_equal(one, pd.read_csv(out / "runs" / first.key / "history.csv"), check_dtype=False)


@pytest.mark.integration  # no roll-out, but seconds composing a grid's run configs: not in the fast set
def test_a_reference_with_another_task_is_refused_in_one_line(tmp_path, capsys):
    ref = make_reference(tmp_path / "reference", extra=["task.max_tilt=0.4"], inits=("s1",), optimizers=("cobyla",))
    args = ["grid.optimizers=[cobyla]", "grid.inits=[s1]", f"out={tmp_path / 'out'}", f"reference={ref}",
            "dry_run=true"]
    settings = load_settings(args)
    specs = plan(settings.grid, settings.run_overrides, "c0")
    with pytest.raises(TaskMismatch) as err:
        for_grid(settings.grid, specs, PROJECT_DIR, tmp_path / "out")
    line = str(err.value)
    assert "\n" not in line and line.startswith(f"reference {ref}: its runs had another task: task.max_tilt is 0.4 "
                                                "there, 0.5236 here (set s1")
    # named on purpose: used anyway; the default reference is only skipped, with a note
    ignoring = load_settings([*args, "reference_ignore=[task.max_tilt]"])
    used, notes = for_grid(ignoring.grid, specs, PROJECT_DIR, tmp_path / "out")
    assert used is not None and len(used.runs) == 4 and "task.max_tilt (reference_ignore)" in notes[-1]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(reference_mod, "default_path", lambda: str(ref))
        used, notes = for_grid(settings.grid, specs, PROJECT_DIR, tmp_path / "out")
    assert used is None and "the default reference is skipped" in notes[-1] and "task.max_tilt" in notes[-1]
    capsys.readouterr()
    assert main(args) == 2  # the command: one line on stderr, exit status 2, before any run
    stderr = capsys.readouterr().err.strip().splitlines()
    assert stderr == [f"error: {line}"]


@pytest.mark.unit
def test_a_reference_that_is_not_there():
    settings = load_settings(["reference=/nonexistent/results", "grid.inits=[r1]", "grid.optimizers=[cobyla]"])
    s_plan = plan(settings.grid, settings.run_overrides, "c0")
    with pytest.raises(BenchError, match=r"^reference /nonexistent/results: no such folder"):
        for_grid(settings.grid, s_plan, PROJECT_DIR, Path("/tmp/out"))
    with pytest.MonkeyPatch.context() as mp:  # the default, missing: a note
        mp.setattr(reference_mod, "default_path", lambda: "/nonexistent/results")
        assert for_grid(settings.grid, s_plan, PROJECT_DIR, Path("/tmp/out"))[0] is None


@pytest.mark.unit
def test_first_difference_skips_what_the_grid_varies():
    here = {"init": {"name": "r1"}, "optimizer": {"budget": 3}, "seed": 0,
            "task": {"max_tilt": 0.5, "x0_perturbation": {"index": 1, "scale": 1e-6}},
            "controller": {"hierarchy": "cascade"}}
    there = {"init": {"name": "r1"}, "optimizer": {"budget": 500, "_target_": "x"}, "seed": 7,
             "task": {"max_tilt": 0.5}, "controller": {}}
    assert first_difference(here, there) == ("controller.hierarchy", "cascade", "absent")
    assert first_difference(here, there, ignore=["controller.hierarchy"]) is None
    assert first_difference(there, {**there, "promp": {"n_basis": 5}})[0] == "promp"


@pytest.mark.integration  # no roll-out, but seconds composing a grid's run configs: not in the fast set
def test_a_reference_with_only_history_parquet(tmp_path):
    """A committed reference keeps its roll-outs in one history.parquet (no runs/<key>/history.csv):
    a run's history reads the same from it."""
    from bench.table2.aggregate import history_frame, write_parquet
    from bench.table2.reference import load

    ref = make_reference(tmp_path / "reference")
    runs = pd.read_csv(ref / "runs.csv")
    runs["perturbation"] = -1
    csvs = {k: pd.read_csv(ref / "runs" / k / "history.csv") for k in runs["key"]}
    write_parquet(history_frame(runs, lambda _source, key: csvs[key]), ref / "history.parquet")
    for key in runs["key"]:
        (ref / "runs" / key / "history.csv").unlink()
    reference, _ = load(str(ref), PROJECT_DIR, list(INITS))
    assert reference is not None
    for key, csv in csvs.items():
        pd.testing.assert_frame_equal(reference.history(key), csv, check_dtype=False)
    assert reference.history("no-such-run") is None
