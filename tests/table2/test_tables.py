"""Table II and Figs. 6–7 from a synthetic set of runs (infeasible starts, "//", failures)."""

from __future__ import annotations

import pandas as pd
import pytest
from omegaconf import OmegaConf

from bench.table2.aggregate import read_runs_csv, runs_frame, table2_frame, table2_markdown, write_runs_csv
from bench.table2.figures import _Style, fig_starts
from bench.table2.settings import load_settings

pytestmark = pytest.mark.unit

Q = [0.25, 0.5, 0.75]


def _row(opt, init, seed, F0, ok0, F, ok, status="ok", reason=""):
    return {"optimizer": opt, "init": init, "seed": seed, "budget": 10, "n_evaluations": 11, "F_initial": F0,
            "feasible_initial": ok0, "F_best": F, "feasible_best": ok,
            "improvement": (F0 - F) / F0 if ok0 else None, "status": status, "wall_s": 1.0,
            "key": f"{opt}-{init}-{seed}", "reason": reason}


def _runs():
    rows = [_row("cobyla", "r1", 0, 200.0, True, 120.0, True),
            _row("cobyla", "s1", 0, 300.0, False, 250.0, True),
            _row("cobyla", "s2", 0, 300.0, False, 310.0, False)]
    rows += [_row("ccmaes", "r1", s, 200.0, True, F, True) for s, F in enumerate((100.0, 110.0, 130.0, 140.0))]
    rows += [_row("ccmaes", "s1", s, 300.0, False, 300.0, False, "infeasible_start") for s in range(4)]
    rows += [{**_row("ccmaes", "s2", s, None, False, None, False, "failed", "boom")} for s in range(4)]
    return runs_frame(rows)


def test_table_cells_follow_the_paper_conventions():
    df = _runs()
    table = table2_frame(df, ["r1", "s1", "s2"], ["cobyla", "ccmaes"], Q)
    r1 = table.set_index("init").loc["r1"]
    assert r1.cobyla_I == 40.0 and r1.ccmaes_F == 120.0 and r1.ccmaes_F_q1 == 107.5 and r1.ccmaes_runs == 4
    names = load_settings([]).grid.table.names
    md = table2_markdown(table, df, ["cobyla", "ccmaes"], names, 2).splitlines()
    by_set = {line.split("|")[1].strip(): [c.strip() for c in line.split("|")[2:-1]] for line in md if line.startswith("| ")}
    assert by_set["r1"] == ["200.00", "120.00", "40.00 %", "120.00 (107.50 – 132.50)", "40.00 (33.75 – 46.25) %"]
    assert by_set["s1"] == ["/", "250.00", "/", "//", "/"]
    assert by_set["s2"] == ["/", "no feasible point", "/", "failed", ""]
    assert "CCMA-ES, 4 runs with K = 10" in md[0]


def test_runs_csv_booleans_and_round_trip(tmp_path):
    df = _runs()
    write_runs_csv(df, tmp_path / "runs.csv")
    raw = pd.read_csv(tmp_path / "runs.csv", dtype=str, keep_default_na=False)
    assert set(raw.feasible_best) == {"true", "false"} and set(raw.feasible_initial) == {"true", "false"}
    assert raw[raw.status == "infeasible_start"].feasible_best.eq("false").all()
    back = read_runs_csv(tmp_path / "runs.csv")
    assert back.feasible_best.tolist() == df.feasible_best.tolist()
    assert back.improvement.isna().tolist() == df.improvement.isna().tolist()


def test_start_figures_with_and_without_a_group(tmp_path):
    df = _runs()
    cfg = load_settings([]).grid
    style = _Style(["cobyla", "ccmaes"], cfg.table.names)
    assert fig_starts(df, ["r1", "s1", "s2"], ["cobyla", "ccmaes"], False, cfg.figures, style, tmp_path / "f6.png") is None
    assert fig_starts(df, ["r1", "s1", "s2"], ["cobyla", "ccmaes"], True, cfg.figures, style, tmp_path / "f7.png") is None
    note = fig_starts(df[df.init == "r1"], ["r1"], ["cobyla"], False, cfg.figures, style, tmp_path / "e.png")
    assert "no set starts infeasible" in note and (tmp_path / "e.png").is_file()
    assert OmegaConf.is_config(cfg)


def test_report_claims_from_infeasible_starts(tmp_path):
    from bench.table2.report import claim_improvement, claim_infeasible
    from bench.table2.settings import PROJECT_DIR
    from bench.table2.store import RunStore

    df = _runs()
    table = table2_frame(df, ["r1", "s1", "s2"], ["cobyla", "ccmaes"], Q)
    paper = OmegaConf.load(PROJECT_DIR / load_settings([]).grid.report.paper)
    text = "\n".join(claim_infeasible(table, df, paper, RunStore(tmp_path)))
    assert "Ours (s1, s2)" in text and "cobyla found a feasible point from 1 of 2 (s1)" in text
    assert "ccmaes cannot start" in text
    text = "\n".join(claim_improvement(table, paper, "cobyla", "COBYLA"))
    assert "Ours on the same sets: I 40.0 % (r1 40.0 %)" in text and "Paper (r1): I 35.6 %." in text


def test_report_compares_ccmaes_with_cobyla_by_best_and_by_median():
    from bench.table2.report import claim_ccmaes_vs_cobyla

    df = _runs()
    table = table2_frame(df, ["r1", "s1", "s2"], ["cobyla", "ccmaes"], Q)
    text = "\n".join(claim_ccmaes_vs_cobyla(table, df))
    # r1: CCMA-ES's best F 100 < COBYLA's 120; its median I 40 % ties COBYLA's 40 %, so does not beat it.
    assert "the best CCMA-ES run beats COBYLA on 1 of 1 feasible sets (r1)" in text
    assert "the median CCMA-ES run beats COBYLA on 0 of 1 feasible sets;" in text
    assert "CCMA-ES median 40.0 %, COBYLA 40.0 %" in text


def test_report_reads_what_ags_would_report_from_an_infeasible_start(tmp_path):
    from bench.table2.report import claim_infeasible
    from bench.table2.settings import PROJECT_DIR
    from bench.table2.store import RunStore

    df = runs_frame([_row("ags", "r1", 0, 200.0, True, 200.0, True)])
    history = tmp_path / "ags-r1-0" / "history.csv"
    history.parent.mkdir()
    # x0 (index 0, feasible, F 200) must not count; of AGS's own trials, two are feasible: best F 250.
    pd.DataFrame({"index": [0, 1, 2, 3, 4], "f": [200.0, 150.0, 300.0, 250.0, 90.0],
                  "feasible": [True, False, True, True, False]}).to_csv(history, index=False)
    table = table2_frame(df, ["r1"], ["ags"], Q)
    paper = OmegaConf.load(PROJECT_DIR / load_settings([]).grid.report.paper)
    text = "\n".join(claim_infeasible(table, df, paper, RunStore(tmp_path)))
    assert "no start of this grid is infeasible" in text
    assert "found such a point on 1 of 1 sets (2 feasible of 4 trials), best F 250.0, 25 % above" in text


def test_the_report_compares_this_grid_with_an_earlier_one(tmp_path):
    """report.md's "v1 → v2" section, set by set: feasibility, F_initial, COBYLA's I (F* from an
    infeasible start), CCMA-ES's median I ("//" where it cannot start), and the margins that
    broke where a start's feasibility changed."""
    from bench.table2.report import previous_grid

    old = _runs()
    old.loc[old["init"] == "s1", "feasible_initial"] = True  # s1 was feasible before
    old.loc[old["init"] == "s1", "improvement"] = 1 - old.loc[old["init"] == "s1", "F_best"] / 300.0
    previous = tmp_path / "old_runs.csv"
    write_runs_csv(old, previous)
    grid = load_settings([f"report.previous.runs={previous}", "report.previous.changes=[a new box]"]).grid

    class Store:
        def result(self, key):
            return {"feasible_initial": not key.startswith("cobyla-s") and "-s" not in key,
                    "constraints_initial": {"grasp": 0.05 if "-s1" in key else -0.1, "return": -0.2},
                    "knee_flexion_at_grasp_deg": 80.0}

    text = "\n".join(previous_grid(_runs(), Store(), grid, tmp_path))
    rows = {line.split("|")[1].strip(): [c.strip() for c in line.split("|")[2:-1]]
            for line in text.splitlines() if line.startswith("| ") and not line.startswith("| set")}
    assert rows["r1"] == ["yes → yes", "200.0 → 200.0", "40.0 % → 40.0 %", "40.0 % → 40.0 %"]
    assert rows["s1"] == ["yes → no", "300.0 → 300.0", "16.7 % → F* 250.0", "0.0 % → //"]
    assert "- a new box" in text and "- s1: infeasible in v2; violated: grasp +0.050." in text
    missing = load_settings(["report.previous.runs=nowhere.csv"]).grid
    assert previous_grid(_runs(), Store(), missing, tmp_path) == []
