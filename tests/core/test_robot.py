"""The iCub scene on real MuJoCo: what sanitation did, and that it stands."""

import mujoco
import numpy as np
import pytest

pytestmark = pytest.mark.integration


def test_model_facts(robot):
    m = robot.model
    assert m.nv == 38 and m.nu == 32 and len(robot.joints) == 32
    # effort limits are the URDF's (iCubNancy01): hips 84, knees 30, wrists below 1 N·m
    lim = dict(zip(robot.joints, robot.effort_limit))
    assert lim["l_hip_pitch"] == 84.0 and lim["r_knee"] == 30.0 and lim["l_wrist_prosup"] == 0.45
    np.testing.assert_allclose(m.actuator_forcerange[:, 1], robot.effort_limit)
    assert any("l_ankle_1" in c and "override" in c for c in robot.changes)
    assert any(c.startswith("root_link") for c in robot.changes)
    # every moving body has a positive-definite, triangle-respecting inertia
    for b in range(1, m.nbody):
        if m.body_mass[b] > 0:
            i = np.sort(m.body_inertia[b])
            assert i[0] > 0 and i[2] <= i[0] + i[1] + 1e-12


def test_soles_flat_on_the_floor_facing_forward(robot):
    d = mujoco.MjData(robot.model)
    d.qpos[:] = robot.qpos0
    mujoco.mj_forward(robot.model, d)
    for role in ("l_sole", "r_sole"):
        assert abs(d.site(robot.sites[role]).xpos[2]) < 1e-6
        np.testing.assert_allclose(np.abs(d.site(robot.sites[role]).xmat.reshape(3, 3)[2, 2]), 1.0, atol=1e-4)  # sole plane horizontal (URDF angles are rounded to 1e-5)
    mid = (d.site(robot.sites["l_sole"]).xpos + d.site(robot.sites["r_sole"]).xpos) / 2
    np.testing.assert_allclose(mid[:2], 0, atol=1e-9)
    # the arms hang beside the body, the palms in front of the hips: it faces +X
    assert d.site(robot.sites["r_hand"]).xpos[0] > d.joint("r_hip_pitch").xanchor[0] + 0.05


def test_stands_five_seconds_holding_its_pose(robot):
    m = robot.model
    d = mujoco.MjData(m)
    d.qpos[:] = robot.qpos0
    d.ctrl[:] = robot.qpos0[robot.qpos_adr]
    root = m.body(robot.root).id
    z0 = robot.qpos0[2]
    for _ in range(int(5.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    tilt = np.degrees(np.arccos(d.xmat[root, 8]))
    assert abs(d.xpos[root, 2] - z0) < 0.005, "root sank more than 5 mm"
    assert tilt < 1.0
    assert np.abs(d.qpos[robot.qpos_adr] - robot.qpos0[robot.qpos_adr])[:15].max() < 0.05  # legs and torso held


def test_hardware_joint_ranges_replace_the_urdfs(robot):
    """joint_limits: hardware (the default) puts iCubNancy01's firmware ranges on the physics'
    stops; urdf keeps the URDF's. Each changed range is listed."""
    from bench.config import load_config
    from hydra.utils import instantiate

    cfg = load_config()
    m = robot.model
    for joint, (lo, hi) in cfg.robot.hardware_limits.items():
        np.testing.assert_allclose(np.degrees(m.jnt_range[m.joint(joint).id]), [lo, hi], atol=1e-9)
    assert any(c.startswith("torso_pitch: range [-22.0, 84.0] deg (URDF) -> [-20, 70]") for c in robot.changes)
    urdf = instantiate(load_config(["robot.joint_limits=urdf"]).robot, _convert_="all")
    np.testing.assert_allclose(np.degrees(urdf.model.jnt_range[urdf.model.joint("torso_pitch").id]), [-22, 84], atol=0.01)
    assert not any("(hardware)" in c for c in urdf.changes)


def test_static_sag_is_what_the_loop_leaves_of_the_load(robot):
    """What each joint's PID leaves of the load it can carry: beyond the integral's clamp, over
    kp (docs/servos.md). The torso carries the upper body and the box (more than 20 N·m, far
    beyond its 7.5 N·m clamp); a wrist's slow integral (kp/ki 100 s) leaves its hand's weight
    over kp; a saturating motor bounds every sag."""
    import math

    gains = {j: {"kp": s.kp, "ki": s.ki, "imax": s.imax} for j, s in robot.servos.items()}
    sag = robot.static_sag
    torso = gains["torso_pitch"]
    assert sag["torso_pitch"] * torso["kp"] + torso["imax"] > 20.0
    assert sag["l_wrist_pitch"] * gains["l_wrist_pitch"]["kp"] < 0.65 / 2  # the hand's own weight
    lim = dict(zip(robot.joints, robot.effort_limit))
    for joint, value in sag.items():
        assert 0 < value
    knee = gains["r_knee"]
    assert sag["r_knee"] == pytest.approx((lim["r_knee"] - knee["imax"]) / knee["kp"])  # capped at the effort limit
    ankle = gains["r_ankle_pitch"]  # ki 0.02: its integral never settles, all of the load over kp
    assert sag["r_ankle_pitch"] * ankle["kp"] == pytest.approx(
        min(lim["r_ankle_pitch"], sag["r_ankle_pitch"] * ankle["kp"]), rel=1e-9)
    assert math.exp(-5.0 * ankle["ki"] / ankle["kp"]) > 0.999


def test_box_hangs_on_the_forearms(robot):
    m = robot.model
    for body, forearm in zip(robot.payload_bodies, ("l_forearm", "r_forearm")):
        assert m.body(m.body_parentid[m.body(body).id]).name == forearm
        d = mujoco.MjData(m)
        d.qpos[:] = robot.qpos0
        mujoco.mj_kinematics(m, d)
        wrist = "l_wrist_pitch" if forearm.startswith("l") else "r_wrist_pitch"
        np.testing.assert_allclose(d.xpos[m.body(body).id], d.joint(wrist).xanchor, atol=1e-9)
