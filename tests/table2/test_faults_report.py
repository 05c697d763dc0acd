"""Faults reach the report (issue 27): every grid writes report.md and index.html whatever failed
-- every run, every run of one set, an optimizer that never saw a feasible point, no run at all --
and lists each failed run with the first line of its reason as inert text (a Markdown code span,
escaped HTML) and a link to its run.log; the progress bar counts each run's start + K roll-outs.

Real grids on the real stack with tiny budgets; the faults come from this file's own optimizer
plugin, whose message carries markup.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pandas as pd
import pytest

from bench.table2.__main__ import EXIT_INPUT, main, run, write_outputs
from bench.table2.aggregate import read_runs_csv, runs_frame
from bench.table2.html import SCRIPT, build_report
from bench.table2.report import md_code
from bench.table2.settings import PROJECT_DIR, load_settings
from bench.table2.store import RunStore

#: The issue's message, and one that also tries to break out of a Markdown code span and a table cell.
ISSUE_MESSAGE = '<img src=x onerror="alert(1)"><script>alert(2)</script>'
TRICKY_MESSAGE = ISSUE_MESSAGE + " | `tick` *em* [link](http://x)"

PLUGIN = '''
"""An optimizer that raises its message on some sets (tests/table2/test_faults_report.py)."""
import numpy as np


class Faulty:
    """Raises RuntimeError(message) on the sets in `fail_on` (every set when null); elsewhere
    spends one evaluation outside the bounds, which bench never counts as feasible."""

    def __init__(self, budget, init, message, fail_on=None):
        self.budget, self.init, self.message = budget, str(init), str(message)
        self.fail_on = None if fail_on is None else [str(s) for s in fail_on]

    def minimize(self, problem, seed):
        if self.fail_on is None or self.init in self.fail_on:
            raise RuntimeError(self.message)
        problem.evaluate(np.asarray(problem.upper) + 0.01)
'''


def _yaml_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


@pytest.fixture()
def plugin(tmp_path, monkeypatch) -> Path:
    """The plugin's folder, on the import path of this process and of the runs' processes:
    ``boom`` raises the issue's message on every set, ``probe`` the tricky one on r1 only."""
    root = tmp_path / "plugin"
    (root / "conf" / "optimizer").mkdir(parents=True)
    (root / "faulty_report.py").write_text(PLUGIN)
    for name, message, fail_on in (("boom", ISSUE_MESSAGE, "null"), ("probe", TRICKY_MESSAGE, "[r1]")):
        (root / "conf" / "optimizer" / f"{name}.yaml").write_text(
            f"_target_: faulty_report.Faulty\nbudget: 5\ninit: ${{init.name}}\nmessage: {_yaml_string(message)}\n"
            f"fail_on: {fail_on}\n")
    monkeypatch.syspath_prepend(str(root))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep))
    return root


def _grid_args(out: Path, root: Path, inits: str, optimizers: str, *budgets: str) -> list[str]:
    return [f"grid.inits=[{inits}]", f"grid.optimizers=[{optimizers}]", *budgets,
            f"hydra.searchpath=[file://{root / 'conf'}]", "reference=null", f"out={out}", "parallel.refresh_s=0.2"]


# -- what the pages say about a failed run -------------------------------------------------------
CELL_SPLIT = re.compile(r"(?<!\\)\|")


def _failed_rows_md(report: str) -> dict[str, list[str]]:
    """report.md's "Failed runs" table: the run's label -> its cells, each checked to be one inert
    code span (run, reason) or a link to a run.log."""
    section = report.split("## Failed runs", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in section.splitlines():
        if not line.startswith("| `"):
            continue
        cells = [c.strip() for c in CELL_SPLIT.split(line.strip())[1:-1]]
        assert len(cells) == 3, line
        texts = []
        for cell in cells[:2]:
            m = re.fullmatch(r"(`+)( ?)(.*?)\2\1", cell)
            assert m, f"not one code span: {cell}"
            assert not re.search(rf"(?<!`){m.group(1)}(?!`)", m.group(3)), f"the span ends early: {cell}"
            texts.append(m.group(3).replace("\\|", "|"))
        assert re.fullmatch(r"\[run\.log\]\(runs/\.failed/[0-9a-f]+/run\.log\)", cells[2]), cells[2]
        rows[texts[0]] = [*texts, cells[2][len("[run.log]("):-1]]
    return rows


class _Page(HTMLParser):
    """Every element of a page, the text of its <code> elements and of its <script> elements."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict]] = []
        self.code: list[str] = []
        self.scripts: list[str] = []
        self._open: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))
        self._open.append(tag)
        if tag in ("code", "script"):
            (self.code if tag == "code" else self.scripts).append("")

    def handle_endtag(self, tag):
        if tag in self._open:
            del self._open[len(self._open) - 1 - self._open[::-1].index(tag):]

    def handle_data(self, data):
        if self._open and self._open[-1] in ("code", "script"):
            target = self.code if self._open[-1] == "code" else self.scripts
            target[-1] += data


def _check_page(out: Path, failed: dict[str, str]) -> _Page:
    """index.html lists each failed run (label -> reason) in its "Failed runs" table, the reason
    as text; no element or attribute of the page came from a message."""
    text = (out / "index.html").read_text()
    page = _Page()
    page.feed(text)
    assert page.scripts == [SCRIPT], "a <script> other than the page's own"
    handlers = {(t, k, v) for t, a in page.tags for k, v in a.items() if k.startswith("on")}
    assert handlers <= {("button", "onclick", "playAll()"), ("button", "onclick", "playRow(this)")}, handlers
    assert not [a for t, a in page.tags if t == "img" and a.get("src") == "x"]
    for reason in failed.values():
        assert reason in page.code, f"{reason!r} is not a <code> text of index.html"
    table = text.split('<h2 id="failed">Failed runs</h2>', 1)[1].split("</table>", 1)[0]
    for label in failed:
        assert f"<td>{label}</td>" in table
    for link in re.findall(r'<a href="([^"]+)">run\.log</a>', table):
        assert (out / link).is_file(), link
    assert len(re.findall(r'<a href="[^"]+">run\.log</a>', table)) == len(failed)
    assert f'<a href="#failed">{len(failed)} failed</a>' in text
    return page


def _check_report(out: Path, failed: dict[str, str]) -> None:
    """report.md lists each failed run (label -> reason) as code, with a link to its run.log."""
    report = (out / "report.md").read_text()
    rows = _failed_rows_md(report)
    assert {label: cells[1] for label, cells in rows.items()} == failed
    for cells in rows.values():
        assert (out / cells[2]).is_file()
    assert f"**{len(failed)} of " in report and "[Failed runs](#failed-runs)" in report
    outside = re.sub(r"(`+).*?\1", "", report)  # the report's text outside code spans
    assert "<script" not in outside and "<img" not in outside


def _bar_totals(stderr: str) -> set[int]:
    """The totals the grid's progress bar showed (its ``n/total [... roll-out/s`` counters)."""
    return {int(t) for t in re.findall(r"\b\d+/(\d+) \[[^\]\n\r]*roll-out", stderr)}


# -- the tests -----------------------------------------------------------------------------------
@pytest.mark.integration
def test_a_grid_whose_every_run_failed_exits_1_and_writes_both_pages(plugin, tmp_path):
    """The issue's first command, as a user runs it: exit status 1, one summary block, no
    traceback; report.md and index.html list the failed run, its message as text; the bar counts
    the run's start + K = 6 roll-outs."""
    out = tmp_path / "out"
    args = [sys.executable, "-m", "bench.table2", "grid.inits=[r1]", "grid.optimizers=[boom]", "+grid.budgets.boom=5",
            f"hydra.searchpath=[file://{plugin / 'conf'}]", "reference=null", f"out={out}"]
    proc = subprocess.run(args, cwd=PROJECT_DIR, capture_output=True, text=True, timeout=600, env=dict(os.environ))
    assert proc.returncode == 1, proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr + proc.stdout
    assert proc.stderr.count("runs failed; the next launch retries only them") == 1
    assert "1 of 1 runs failed" in proc.stderr and f"boom/r1/s0: RuntimeError: {ISSUE_MESSAGE}" in proc.stderr
    assert ISSUE_MESSAGE not in proc.stdout  # the live line is beside the bar, on stderr
    assert "(at most 6 roll-outs: each run's start + K)" in proc.stderr
    assert _bar_totals(proc.stderr) == {6}
    failed = {"boom/r1/s0": f"RuntimeError: {ISSUE_MESSAGE}"}
    _check_report(out, failed)
    _check_page(out, failed)
    assert "| r1 | failed |" in (out / "table2.md").read_text()
    assert "table2: wrote" in proc.stderr and "index.html not written" not in proc.stderr


@pytest.mark.integration
def test_a_failed_run_beside_a_finished_one(plugin, tmp_path, capfd):
    """The issue's second case: boom fails, COBYLA finishes; both pages list the failure, the
    runs table lists both runs; the bar's total is (5 + 1) + (2 + 1) roll-outs, the most these
    runs can take, and COBYLA's run took at most its start + K."""
    out = tmp_path / "out"
    settings = load_settings(_grid_args(out, plugin, "r1", "boom,cobyla", "+grid.budgets.boom=5",
                                        "grid.budgets.cobyla=2"))
    written = run(settings)
    build_report(out, settings.grid, ["html.videos=false"])
    err = capfd.readouterr().err
    assert written["failed"] == 1
    assert _bar_totals(err) == {9} and "(at most 9 roll-outs: each run's start + K)" in err
    df = read_runs_csv(out / "runs.csv").set_index("optimizer")
    cobyla = df.loc["cobyla"]
    assert cobyla.status != "failed" and 1 <= cobyla.n_evaluations <= cobyla.budget + 1
    history = pd.read_csv(RunStore(out / "runs").run_dir(cobyla.key) / "history.csv")
    assert history["index"].tolist() == list(range(cobyla.n_evaluations))  # every roll-out, the start (0) first
    failed = {"boom/r1/s0": f"RuntimeError: {ISSUE_MESSAGE}"}
    _check_report(out, failed)
    page = _check_page(out, failed)
    runs_table = (out / "index.html").read_text().split("<h2>Runs</h2>", 1)[1]
    assert runs_table.count("<tr><td>") == 2 and "<td>failed</td>" in runs_table
    assert ("a", {"href": f"html/{cobyla.key}.html"}) in page.tags


@pytest.mark.integration
def test_a_set_with_no_start_and_an_optimizer_with_no_feasible_point(plugin, tmp_path):
    """probe fails on r1 (so r1's start is unknown) with a message that tries to leave its code
    span and its table cell, and on r2 (an infeasible start) evaluates only a point outside the
    bounds: no feasible point. Both pages are written; the claims name r1 as unknown."""
    out = tmp_path / "out"
    settings = load_settings(_grid_args(out, plugin, "r1,r2", "probe", "+grid.budgets.probe=2"))
    written = run(settings)
    build_report(out, settings.grid, ["html.videos=false"])
    assert written["failed"] == 1
    df = read_runs_csv(out / "runs.csv").set_index("init")
    assert df.loc["r2"].status != "failed" and not df.loc["r2"].feasible_best and df.loc["r2"].n_evaluations == 2
    table2 = (out / "table2.md").read_text()
    assert "| r1 | failed | failed |" in table2 and "| r2 | / | no feasible point | / |" in table2
    report = (out / "report.md").read_text()
    assert "unknown (no run of theirs finished): r1." in report
    failed = {"probe/r1/s0": f"RuntimeError: {TRICKY_MESSAGE}"}
    _check_report(out, failed)
    _check_page(out, failed)
    assert (out / "html" / f"{df.loc['r2'].key}.html").is_file()


@pytest.mark.unit
def test_a_grid_with_no_run(tmp_path, capsys, monkeypatch):
    """The command line refuses an empty grid in one line (exit 2); the writers given no row at
    all (a runs.csv with its header only) still write every table, report.md and index.html."""
    import bench.table2.worker

    monkeypatch.setattr(bench.table2.worker, "handle_stop_signals", lambda: None)  # pytest keeps its own
    out = tmp_path / "out"
    assert main(["grid.inits=[]", f"out={out}"]) == EXIT_INPUT
    assert capsys.readouterr().err.strip().splitlines() == [
        "error: grid.inits: expected a list of at least one initial set, without duplicates, got []"]
    settings = load_settings(["grid.inits=[r1,r2]", "grid.optimizers=[cobyla]", f"out={out}", "reference=null"])
    written = write_outputs(settings, runs_frame([]), RunStore(out / "runs"), "no-code")
    build_report(out, settings.grid, ["html.videos=false"])
    assert written["failed"] == 0 and read_runs_csv(out / "runs.csv").empty
    report = (out / "report.md").read_text()
    assert "0 runs (0 failed)" in report and "## Failed runs" not in report
    assert "no start of this grid is known (no run finished)" in report
    assert "- Ours: every run on r2 failed" not in report and "No set of this grid has a finished run" in report
    assert "0 failed" in (out / "index.html").read_text()


@pytest.mark.parametrize("text, span", [
    ("plain", "`plain`"),
    ("a | b", r"`a \| b`"),
    ("one ` tick", "``one ` tick``"),
    ("`starts and ends`", "`` `starts and ends` ``"),
    ("two `` ticks", "```two `` ticks```"),
    ("", "—"),
])
@pytest.mark.unit
def test_md_code_is_one_inert_span(text, span):
    assert md_code(text) == span
