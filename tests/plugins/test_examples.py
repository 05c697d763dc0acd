"""The plugin examples of docs/plugins.md (examples/<x>/), each run end to end as a user runs it:

    PYTHONPATH=examples/<x> python -m bench optimizer=none init=s1 <group>=<name> \
        hydra.searchpath=[file://examples/<x>/conf]

(s1: a start that stands and completes its 500 control steps at the v3 defaults; r1's falls
~2.5 s in) in a subprocess from the repository root, checking that the run finished with a finite F and
that the plugin was the one used. One roll-out per run (``optimizer=none``); a comparison with
the default run shares one subprocess where it can (``-m`` sweeps). The optimizer example
(examples/random_search) is run by tests/core/test_cli.py.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
TESTED_ELSEWHERE = {"random_search": "tests/core/test_cli.py"}


def bench(example: str | None, *overrides: str, multirun: bool = False) -> subprocess.CompletedProcess:
    """``python -m bench optimizer=none init=s1 OVERRIDES`` with examples/`example` on PYTHONPATH
    and its conf/ on Hydra's search path (none for the default run)."""
    env = dict(os.environ)
    args = [sys.executable, "-m", "bench", *(["-m"] if multirun else []), "optimizer=none", "init=s1", *overrides]
    if example is not None:
        env["PYTHONPATH"] = str(EXAMPLES / example)
        args.append(f"hydra.searchpath=[file://{EXAMPLES / example / 'conf'}]")
    proc = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


def result(folder: Path) -> dict:
    summary = json.loads((folder / "result.json").read_text())
    assert math.isfinite(summary["F_initial"]) and summary["F_initial"] > 0
    return summary


@pytest.fixture(scope="module")
def default(tmp_path_factory) -> dict:
    """result.json of the default run on s1 (no plugin): feasible, the whole episode run."""
    out = tmp_path_factory.mktemp("default")
    bench(None, f"hydra.run.dir={out}")
    summary = result(out)
    assert summary["feasible_initial"], summary
    return summary


@pytest.mark.unit
def test_every_example_is_run_end_to_end():
    here = Path(__file__).read_text()
    for folder in sorted(p for p in EXAMPLES.iterdir() if p.is_dir() and not p.name.startswith((".", "_"))):
        assert (folder / "conf").is_dir(), f"{folder.name}: no conf/ folder for hydra.searchpath"
        assert f'"{folder.name}"' in here or folder.name in TESTED_ELSEWHERE, f"{folder.name} is not run by a test"


@pytest.mark.integration
def test_cost_half_effort(default, tmp_path):
    bench("half_effort_cost", "cost=half_effort", f"hydra.run.dir={tmp_path}")
    mine = result(tmp_path)
    assert mine["F_initial"] == pytest.approx(0.5 * default["F_initial"], rel=1e-12)
    # its optional per_joint and charged feed the start's diagnostics
    assert sum(mine["F_by_group"].values()) == pytest.approx(mine["F_initial"], rel=1e-9)


@pytest.mark.integration
def test_demonstration_set_mine(tmp_path):
    bench("my_demos", "init=mine", f"hydra.run.dir={tmp_path}")
    mine = result(tmp_path)
    assert mine["init"] == "mine"
    assert mine["retarget_ratios"] and all(k.endswith(":my_lift.mvnx") for k in mine["retarget_ratios"])
    # the recording is bench's own writer's output, re-created byte for byte by the example's script
    sys.path.insert(0, str(EXAMPLES / "my_demos"))
    try:
        from make_my_lift import make
    finally:
        sys.path.remove(str(EXAMPLES / "my_demos"))
    assert make(tmp_path / "again.mvnx").read_bytes() == (EXAMPLES / "my_demos" / "my_lift.mvnx").read_bytes()


@pytest.mark.integration
def test_task_hand_orientation(default, tmp_path, robot, monkeypatch):
    bench("hand_orientation_task", "controller=hand_orientation", f"hydra.run.dir={tmp_path}")
    assert result(tmp_path)["F_initial"] != default["F_initial"]  # the added level moved the arms
    # the stack as the run built it: the declared task and the PythonTask in level 3, their rows
    # those of the built-in FrameTask holding the same frame's orientation
    from hydra.utils import instantiate

    from bench.config import load_config
    from bench.controller.tasks import FrameTask, PythonTask

    monkeypatch.syspath_prepend(str(EXAMPLES / "hand_orientation_task"))
    cfg = load_config(["init=s1", "controller=hand_orientation",
                       f"hydra.searchpath=[file://{EXAMPLES / 'hand_orientation_task' / 'conf'}]"])
    controller = instantiate(cfg.controller, solver=instantiate(cfg.solver), _recursive_=False)
    controller.bind(robot.model, robot.sites, robot.joints, robot.static_sag)
    l_palm, r_palm = controller.levels[2]
    assert (l_palm.name, r_palm.name) == ("l_palm", "r_palm")
    assert isinstance(l_palm, PythonTask) and type(r_palm) is FrameTask and r_palm.holds == (0, 1)
    controller.reset(robot.qpos0)
    reference = FrameTask("reference", frame="l_hand", position_cost=0.0, orientation_cost=1.0)
    reference.bind(controller.model, robot.sites)
    reference.reset(controller.configuration)
    q = robot.qpos0.copy()
    q[7:] += np.random.default_rng(0).normal(0.0, 0.05, q.size - 7)  # rad, away from the start
    controller.configuration.update(q)
    jac, err = l_palm.compute_jacobian(controller.configuration), l_palm.compute_error(controller.configuration)
    np.testing.assert_array_equal(jac, reference.compute_jacobian(controller.configuration))
    np.testing.assert_array_equal(err, reference.compute_error(controller.configuration))
    assert np.abs(err).max() > 1e-3
    A, b = controller.level_rows()[2]
    assert A.shape == (6, controller.model.nv)
    jac[:, controller._held] = 0.0  # the held joints' (wrists') columns, as the controller zeroes them
    np.testing.assert_allclose(A[:3], jac, rtol=0, atol=1e-15)
    np.testing.assert_allclose(b[:3], -err, rtol=0, atol=1e-15)  # cost * J dq = -gain * cost * e


@pytest.mark.integration
def test_qp_solver_bounded_daqp(default, tmp_path):
    proc = bench("bounded_daqp_solver", "solver=bounded_daqp", f"hydra.run.dir={tmp_path}")
    # the cascade's level QPs went to it (s1: 575 in all, logged every 500)
    assert "bounded_daqp: 500 QPs, 0 failed" in proc.stdout
    assert result(tmp_path)["F_initial"] == default["F_initial"]  # DAQP's answers, bit for bit


@pytest.mark.integration
def test_hierarchy_counting_cascade(default, tmp_path):
    proc = bench("counting_hierarchy", "controller=counting_cascade", f"hydra.run.dir={tmp_path}")
    assert "counting_cascade: 500 solves" in proc.stdout  # one solve per control step (s1: all 500 run)
    assert result(tmp_path)["F_initial"] == default["F_initial"]  # the default cascade's x, bit for bit


@pytest.mark.integration
def test_controller_damped_weighted(tmp_path):
    bench("damped_weighted_controller", "controller=weighted,damped_weighted", f"hydra.sweep.dir={tmp_path}",
          multirun=True)
    weighted, damped = result(tmp_path / "0"), result(tmp_path / "1")
    assert damped["F_initial"] != weighted["F_initial"]  # the torso's damping changed the motion


@pytest.mark.integration
def test_robot_variants(default, tmp_path):
    bench("icub_variant_robot", "robot=icub_stronger,icub_urdf_limits", f"hydra.sweep.dir={tmp_path}",
          multirun=True)
    stronger, urdf_limits = result(tmp_path / "0"), result(tmp_path / "1")
    # Eq. 13 normalizes by limits twice as large: F / 4, but for the few torques that saturated
    assert stronger["F_initial"] / default["F_initial"] == pytest.approx(0.25, abs=0.01)
    assert urdf_limits["F_initial"] != default["F_initial"]  # other joint ranges, other motion
