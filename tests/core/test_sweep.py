"""`python -m bench -m ...` through Hydra's launchers, as a user runs a sweep on several cores or
on a cluster: ``hydra/launcher=joblib`` (hydra-joblib-launcher) and ``hydra/launcher=submitit_local``
(hydra-submitit-launcher, the same job path as ``submitit_slurm`` without Slurm). One job per
initial set, each the start only (``optimizer=none``); every job writes its result.json."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("launcher", [("joblib", "hydra.launcher.n_jobs=2"),
                                      ("submitit_local", "hydra.launcher.timeout_min=10")],
                         ids=["joblib", "submitit_local"])
@pytest.mark.integration
def test_a_sweep_through_a_launcher(tmp_path, launcher):
    name, setting = launcher
    pytest.importorskip({"joblib": "hydra_plugins.hydra_joblib_launcher",
                         "submitit_local": "hydra_plugins.hydra_submitit_launcher"}[name])
    sweep = tmp_path / "sweep"
    proc = subprocess.run([sys.executable, "-m", "bench", "-m", f"hydra/launcher={name}", setting, "optimizer=none",
                           "init=r1,r2", f"hydra.sweep.dir={sweep}"], cwd=ROOT, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    results = {json.loads((sweep / str(i) / "result.json").read_text())["init"] for i in (0, 1)}
    assert results == {"r1", "r2"}
    if name == "submitit_local":
        assert (sweep / ".submitit").is_dir()  # submitit's job files


@pytest.mark.unit
def test_the_launchers_keep_hydra_core_below_1_4():
    """The launchers alone would pull a hydra-core 1.4 pre-release (their >=1.1.0.dev7): pyproject
    pins hydra-core<1.4."""
    from importlib import metadata

    major, minor = (int(p) for p in metadata.version("hydra-core").split(".")[:2])
    assert (major, minor) < (1, 4)
