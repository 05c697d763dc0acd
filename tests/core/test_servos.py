"""The joint position loop (docs/servos.md): MuJoCo's `mujoco.pid` actuator plugin against the
firmware's law written out by hand, on one hinge; and the iCub's servos built from it."""

import math

import mujoco
import numpy as np
import pytest

from bench.robot.model import Servo, _set_to_pid

KP, KI, KD, IMAX = 40.0, 400.0, 1.0, 5.0
TARGET = 0.3  # rad
LOAD = 1.0 * 9.81 * 0.15  # N·m: a 1 kg, 0.3 m uniform link, horizontal


def _hinge(kind: str, effort: float = 20.0, servo: Servo | None = None) -> mujoco.MjModel:
    """A 1 kg, 0.3 m link on a hinge under gravity (q = 0 horizontal, + lifts it), armature 0.02,
    implicitfast at 1 ms: driven by the PID plugin, a PD position actuator or a bare motor."""
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.001
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    body = spec.worldbody.add_body(name="link")
    joint = body.add_joint(name="hinge", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, -1, 0])
    joint.armature = 0.02
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.01, 0, 0], fromto=[0, 0, 0, 0.3, 0, 0], mass=1.0)
    act = spec.add_actuator(name="hinge", target="hinge", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    if kind == "pid":
        spec.activate_plugin("mujoco.pid")
        _set_to_pid(spec, act, "hinge", servo or Servo("hinge", kp=KP, ki=KI, kd=KD, imax=IMAX))
    elif kind == "pd":
        act.set_to_position(kp=KP, kv=KD)
    else:
        act.set_to_motor()
    act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.forcerange = [-effort, effort]
    return spec.compile()


def _run(kind: str, seconds: float = 5.0, effort: float = 20.0, target: float = TARGET):
    """(q, force) every step; `kind` ``hand``: the firmware's law written out, on a bare motor."""
    m = _hinge("motor" if kind == "hand" else kind, effort)
    d = mujoco.MjData(m)
    integral, qs, fs = 0.0, [], []
    for _ in range(int(seconds / m.opt.timestep)):
        if kind == "hand":  # u = kp e + clamp(ki ∫e dt, ±imax) + kd ė, ė = −q̇, saturated
            e = target - d.qpos[0]
            integral = float(np.clip(integral + e * m.opt.timestep, -IMAX / KI, IMAX / KI))
            d.ctrl[0] = KP * e + KI * integral + KD * (-d.qvel[0])
        else:
            d.ctrl[0] = target
        mujoco.mj_step(m, d)
        qs.append(d.qpos[0])
        fs.append(d.actuator_force[0])
    return np.array(qs), np.array(fs)


@pytest.mark.unit
def test_the_plugin_is_the_firmwares_law():
    """Step by step, the plugin's joint angle and torque are the hand-written PID's."""
    q_plugin, f_plugin = _run("pid")
    q_hand, f_hand = _run("hand")
    np.testing.assert_allclose(q_plugin, q_hand, atol=1e-9)
    np.testing.assert_allclose(f_plugin, f_hand, atol=1e-7)


@pytest.mark.unit
def test_the_pid_holds_its_target_where_a_pd_of_the_same_kp_sags():
    q_pid, f_pid = _run("pid")
    q_pd, _ = _run("pd")
    assert abs(q_pid[-1] - TARGET) < 1e-5
    assert f_pid[-1] == pytest.approx(LOAD * math.cos(TARGET), rel=1e-4)  # the integral carries it
    sag = TARGET - q_pd[-1]
    assert sag == pytest.approx(LOAD * math.cos(q_pd[-1]) / KP, rel=0.02)  # load / kp: 0.035 rad


@pytest.mark.unit
def test_the_integral_clamp_leaves_the_load_beyond_imax_over_kp():
    """imax below the load: the integral stops at imax and kp carries the rest, as Servo.sag says."""
    servo = Servo("hinge", kp=KP, ki=KI, kd=KD, imax=0.5)
    m = _hinge("pid", servo=servo)
    d = mujoco.MjData(m)
    d.ctrl[0] = TARGET
    for _ in range(5000):
        mujoco.mj_step(m, d)
    assert d.act[0] * KI == pytest.approx(0.5)  # the plugin's activation: the error integral
    sag = TARGET - d.qpos[0]
    assert sag == pytest.approx((LOAD * math.cos(d.qpos[0]) - 0.5) / KP, rel=1e-3)
    assert servo.sag(LOAD, 20.0) == pytest.approx((LOAD - 0.5) / KP)


@pytest.mark.unit
def test_the_output_saturates_at_the_effort_limit():
    q, f = _run("pid", seconds=1.0, effort=1.0)  # 1 N·m cannot hold 1.47 N·m: the link falls
    assert np.abs(f).max() <= 1.0 + 1e-12
    assert q[-1] < -1.0


@pytest.mark.unit
def test_servo_sag():
    pid = Servo("j", kp=100.0, ki=1000.0, imax=2.0)
    assert pid.sag(5.0, 10.0) == pytest.approx(0.03)  # (5 - 2) / 100
    assert pid.sag(1.0, 10.0) == pytest.approx(0.01 * math.exp(-50.0))  # held: the integral settles
    assert pid.sag(50.0, 10.0) == pytest.approx(0.08)  # the motor saturates at 10
    slow = Servo("j", kp=600.0, ki=0.025, imax=3.6)  # the ankles': kp/ki ~ 2e4 s, never settles
    assert slow.sag(6.0, 24.0) == pytest.approx(0.01, rel=1e-3)
    assert Servo("j", kp=600.0, kv=8.0, kind="pd").sag(6.0, 24.0) == pytest.approx(0.01)


@pytest.mark.integration
def test_icub_servos_are_pid_plugins_with_the_converted_gains(robot):
    """Every joint: its own mujoco.pid instance, numbered as its actuator (the plugin reads its
    integral at actuator_actadr[instance]), one activation; the torso pitch's gains as converted
    in docs/servos.md (iCubNancy01 kp 1820.44 PWM/deg, ki 4444.43, maxInt 1500; |ktau| 200)."""
    m = robot.model
    np.testing.assert_array_equal(m.actuator_plugin, np.arange(m.nu))
    assert m.na == m.nu
    i = robot.joints.index("torso_pitch")
    attr = bytes(m.plugin_attr[m.plugin_attradr[i]:]).split(b"\0")  # the instance's config, in attribute order
    config = dict(zip(("kp", "ki", "kd", "imax"), (float(v) for v in attr[:4]), strict=True))
    assert robot.servos["torso_pitch"].kp == config["kp"]
    assert config["kp"] == pytest.approx(1820.44 * 180 / math.pi / 200, abs=0.1)
    assert config["ki"] == pytest.approx(4444.43 * 180 / math.pi / 200, abs=1)
    assert config["imax"] == pytest.approx(1500 / 200)


@pytest.mark.integration
def test_the_pd_servos_of_v2_stay_reachable():
    from hydra.utils import instantiate

    from bench.config import load_config

    robot = instantiate(load_config(["robot.servo_law=pd"]).robot, _convert_="all")
    m = robot.model
    assert m.na == 0 and (m.actuator_plugin == -1).all()
    i = robot.joints.index("torso_pitch")
    assert m.actuator_gainprm[i, 0] == 400.0 and m.actuator_biasprm[i, 2] == -6.0
    np.testing.assert_array_equal(m.dof_damping[6:], 1.0)  # the URDF's <dynamics damping="1">, as in v2
