"""The report as a web page: index.html and the per-run pages, self-contained and relative."""

from __future__ import annotations

import re
import shutil

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

from bench.errors import BenchError
from bench.table2.html import Series, build_report, markdown_table, svg_chart
from bench.table2.worker import RUN_FIELDS


@pytest.fixture(scope="module")
def grid_folder(tmp_path_factory, r1_run_dir):
    """A results folder with one run (r1's start as its best point) and its runs.csv."""
    out = tmp_path_factory.mktemp("grid") / "out"
    shutil.copytree(r1_run_dir, out / "runs" / "r1key")
    import json

    result = json.loads((out / "runs" / "r1key" / "result.json").read_text())
    row = {k: result[k] for k in RUN_FIELDS}
    row.update(key="r1key", reason="")
    pd.DataFrame([row]).to_csv(out / "runs.csv", index=False)
    return out


@pytest.mark.integration
def test_pages_are_written_with_relative_links(grid_folder):
    index = build_report(grid_folder, overrides=["html.videos=false"], progress=False)
    text = index.read_text()
    assert "Table II side by side" in text and "188.55" in text  # the paper's F_initial of r1 beside ours
    page = (grid_folder / "html" / "r1key.html").read_text()
    assert 'href="html/r1key.html"' in text and "../report.css" in page
    assert page.count("<svg") >= 1 + 4 + 8  # convergence, 4 margins, 8 joint groups
    for html in (text, page):
        links = re.findall(r'(?:src|href)="([^"]+)"', html)
        assert links and not [u for u in links if re.match(r"[a-z]+://", u) or u.startswith("/")]
    assert (grid_folder / "report.css").is_file()


@pytest.mark.unit
def test_a_folder_without_runs_csv_is_one_line(tmp_path):
    with pytest.raises(BenchError, match="no runs.csv"):
        build_report(tmp_path, overrides=["html.videos=false"])


@pytest.mark.unit
def test_markdown_table_and_chart():
    table = markdown_table("| set | F |\n|---|---:|\n| r1 | 1.00 |\n")
    assert table.count("<tr>") == 2 and "<th>set</th>" in table and "<td>1.00</td>" in table
    x = np.arange(500, dtype=float)
    svg = svg_chart([Series(x, np.sin(x), "#000", "a"), Series(x, np.full(500, np.nan), "#f00", "none")],
                    "t", "x", "y", chart=OmegaConf.create({"width": 300, "height": 150, "margin": [40, 10, 20, 30]}),
                    n_points=50)
    assert svg.startswith("<svg") and svg.count("<polyline") == 1
    assert len(re.search(r'points="([^"]+)"', svg).group(1).split()) <= 50
