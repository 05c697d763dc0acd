"""The summary a sweep prints at its end (bench.sweep.SweepSummary, a Hydra callback): one line
per job, its overrides, F_initial, F_best, I and status."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from bench.sweep import SweepSummary, collect, table

ROOT = Path(__file__).resolve().parents[2]
TARGET = "bench.sweep.SweepSummary"


def _job(sweep: Path, num: int | str, overrides: list[str], result: dict | None) -> Path:
    folder = sweep / str(num)
    (folder / ".hydra").mkdir(parents=True)
    (folder / ".hydra" / "overrides.yaml").write_text(OmegaConf.to_yaml(OmegaConf.create(overrides)))
    if result is not None:
        (folder / "result.json").write_text(json.dumps(result))
    return folder


COBYLA = {"optimizer": "cobyla", "init": "s1", "F_initial": 89.8, "feasible_initial": True, "F_best": 57.56,
          "feasible_best": True, "improvement": 0.359, "status": "budget_exhausted"}
NONE = {"optimizer": "none", "init": "r1", "F_initial": 70.1234, "feasible_initial": False, "F_best": 70.1234,
        "feasible_best": False, "improvement": None, "status": "ok"}


@pytest.mark.unit
def test_one_line_per_job_in_job_order(tmp_path, capsys):
    sweep = tmp_path / "multirun"
    callback = SweepSummary()
    callback.on_multirun_start(OmegaConf.create({"hydra": {"sweep": {"dir": str(sweep)}}}))
    for num in (10, 2):  # 10 after 2: job order, not the folders' names in text order
        _job(sweep, num, ["optimizer=cobyla", f"seed={num}"], COBYLA)
    _job(sweep, 0, ["optimizer=none", "init=r1"], NONE)
    _job(sweep, 1, ["optimizer=cobyla", "init=r9"], None)  # a job that left no result.json
    callback.on_multirun_end(OmegaConf.create({"hydra": {"sweep": {"dir": str(sweep)}}}))
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0] == f"sweep: 4 jobs in {sweep}, 1 without a result:"
    assert lines[1].split() == ["job", "overrides", "F_initial", "F_best", "I", "status"]
    rows = lines[2:]
    assert [r.split()[0] for r in rows] == ["0", "1", "2", "10"]
    assert rows[0].split() == ["0", "optimizer=none", "init=r1", "70.12", "(infeasible)", "-", "-", "ok"]
    assert rows[1].split()[-3:] == ["failed", "(no", "result.json)"]
    assert rows[2].split() == ["2", "optimizer=cobyla", "seed=2", "89.80", "57.56", "35.9", "%", "budget_exhausted"]
    assert len({len(r) - len(r.split()[-1]) for r in rows[2:]}) == 1  # aligned columns


@pytest.mark.unit
def test_only_this_sweeps_jobs(tmp_path):
    """A reused hydra.sweep.dir holds an earlier sweep's jobs: they are not listed."""
    old = _job(tmp_path, 0, ["seed=0"], COBYLA)
    stamp = time.time() - 3600
    os.utime(old / ".hydra" / "overrides.yaml", (stamp, stamp))
    _job(tmp_path, 1, ["seed=1"], COBYLA)
    assert [j.folder.name for j in collect(tmp_path, since=time.time() - 60)] == ["1"]
    assert [j.folder.name for j in collect(tmp_path)] == ["0", "1"]


@pytest.mark.unit
def test_no_job_no_table(tmp_path, capsys):
    callback = SweepSummary()
    config = OmegaConf.create({"hydra": {"sweep": {"dir": str(tmp_path / "absent")}}})
    callback.on_multirun_start(config)
    callback.on_multirun_end(config)
    assert capsys.readouterr().out.strip() == f"sweep: 0 jobs in {tmp_path / 'absent'}"
    assert table([]).split() == ["job", "overrides", "F_initial", "F_best", "I", "status"]


def _configured() -> bool:
    """Whether conf/config.yaml's hydra.callbacks already has the summary."""
    callbacks = OmegaConf.select(OmegaConf.load(ROOT / "conf" / "config.yaml"), "hydra.callbacks") or {}
    return any(str(c.get("_target_", "")) == TARGET for c in callbacks.values())


@pytest.mark.integration
def test_a_sweep_prints_its_summary(tmp_path):
    """python -m bench -m optimizer=none init=s1,r1: the start of two sets, one line each."""
    sweep = tmp_path / "sweep"
    extra = [] if _configured() else [f"+hydra.callbacks.sweep_summary._target_={TARGET}"]
    proc = subprocess.run([sys.executable, "-m", "bench", "-m", "optimizer=none", "init=s1,r1",
                           f"hydra.sweep.dir={sweep}", *extra], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout.strip().splitlines()
    start = out.index(f"sweep: 2 jobs in {sweep}:")
    header, *rows = out[start + 1:]
    assert header.split() == ["job", "overrides", "F_initial", "F_best", "I", "status"]
    assert [r.split()[:3] for r in rows] == [["0", "optimizer=none", "init=s1"], ["1", "optimizer=none", "init=r1"]]
    for num, row in enumerate(rows):
        result = json.loads((sweep / str(num) / "result.json").read_text())
        assert f"{result['F_initial']:.2f}" == row.split()[3] and row.split()[-1] == result["status"]
