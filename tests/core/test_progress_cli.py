"""`python -m bench`'s progress bar as a log sees it (stderr to a pipe): a few drawings, not one
per roll-out, the last at the roll-outs that ran, and the summary line on stdout."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]


def test_a_run_into_a_pipe_draws_its_bar_a_few_times_and_ends_at_its_count(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "bench", "optimizer=cobyla", "init=s1", "optimizer.budget=20",
                           f"hydra.run.dir={tmp_path}"], cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    draws = [s for s in re.split(r"[\r\n]", proc.stderr) if "roll-out" in s]
    assert 1 <= len(draws) <= 4, draws  # the first line, a refresh every 30 s at most, the last
    n = json.loads((tmp_path / "result.json").read_text())["n_evaluations"]
    assert n <= 21 and f" {n}/{n} " in draws[-1] and "100%" in draws[-1], draws[-1]
    (line,) = proc.stdout.strip().splitlines()
    assert line.startswith("cobyla init=s1 seed=0: F_initial=") and f"in {n} roll-outs" in line
