"""The grasp target inside the robot's reach (issue 24, item 4): bench.reach on the default config.

Run alone: ``.venv/bin/python -m pytest tests/core/test_reach.py`` (a few seconds: one palm X).
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
from omegaconf import OmegaConf

import bench
from bench.reach import Reach, build_reach, load_settings, lowest_palm_z

pytestmark = pytest.mark.integration

GENERATOR = Path(bench.__file__).parent / "data" / "demos" / "generator.yaml"


@pytest.fixture(scope="module")
def reach() -> Reach:
    return build_reach()


@pytest.fixture(scope="module")
def target() -> tuple[float, float]:
    """The robot's grasp target the demonstrations are generated for (m, world X and Z)."""
    t = OmegaConf.load(GENERATOR).grasp.robot_target
    return float(t.x), float(t.z)


@pytest.fixture(scope="module")
def at_target(reach, target):
    return lowest_palm_z(reach, target[0])


def test_grasp_target_reachable(at_target, target):
    """The lowest palm Z the default stack's constraints allow at the target's X lies at least
    reach.spare (1 cm) below the target's Z."""
    spare = float(load_settings().spare)
    assert at_target.verified, f"no verified reach solution at X = {target[0]} m ({at_target.violation:.1e})"
    assert at_target.z <= target[1] - spare, (
        f"grasp.robot_target {target} (bench/data/demos/generator.yaml) is not reachable with {spare} m to spare: "
        f"the lowest palm Z at X = {target[0]} m is {at_target.z:.4f} m (python -m bench.reach)")


def test_reach_solution_holds_the_constraints(reach, at_target, target):
    """Independently of the solver's own check: on a fresh MjData of the robot's model, the
    solution keeps the soles, the root orientation, the held joints, the CoM inside the soles'
    boxes and the joints inside the controller's limits, with both palms at the target's X."""
    robot, controller = reach.robot, reach.controller
    m = robot.model
    d0, d = mujoco.MjData(m), mujoco.MjData(m)
    d0.qpos[:] = robot.qpos0
    d.qpos[:] = at_target.qpos
    mujoco.mj_forward(m, d0)
    mujoco.mj_forward(m, d)
    for role in ("l_sole", "r_sole", "root"):
        site = m.site(robot.sites[role]).id
        assert np.allclose(d.site_xmat[site], d0.site_xmat[site], atol=1e-6), role
        if role != "root":
            assert np.allclose(d.site_xpos[site], d0.site_xpos[site], atol=1e-6), role
    for role in ("l_hand", "r_hand"):
        assert d.site_xpos[m.site(robot.sites[role]).id][0] == pytest.approx(target[0], abs=1e-6)
    q = at_target.qpos[controller.joint_qpos]
    assert np.all(q >= controller._q_low - 1e-9) and np.all(q <= controller._q_high + 1e-9)
    held = np.asarray(controller._dq_max) == 0
    assert held.any() and np.allclose(q[held], robot.qpos0[controller.joint_qpos][held], atol=1e-12)
    # the CoM at least reach.com_margin inside the support polygon, as the roll-outs measure it
    from bench.robot.support import edge_margin, support_polygon

    margin = edge_margin(support_polygon(m, d0), d.subtree_com[1])
    assert margin == pytest.approx(at_target.com_margin, abs=1e-9)
    assert margin >= float(load_settings().com_margin) - 1e-6


def test_grasp_target_rule(reach, at_target):
    """X = reach.grasp_x, Z halfway between task.grasp_region.z_max and the lowest reachable Z;
    no target when the reach leaves less than reach.min_room below the threshold."""
    from bench.config import load_config
    from bench.errors import BenchError
    from bench.reach import grasp_target

    cfg = load_config()
    settings = load_settings()
    z_max = float(cfg.task.grasp_region.z_max)
    if z_max - at_target.z < float(settings.min_room):
        with pytest.raises(BenchError, match="min_room"):
            grasp_target(cfg, settings, reach)
    else:
        assert grasp_target(cfg, settings, reach) == (float(settings.grasp_x), round(0.5 * (z_max + at_target.z), 4))
    low = load_config([f"task.grasp_region.z_max={at_target.z + 0.5 * float(settings.min_room):.4f}"])
    with pytest.raises(BenchError, match="min_room"):
        grasp_target(low, settings, reach)
