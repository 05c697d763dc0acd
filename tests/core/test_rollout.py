"""One roll-out on the real stack: determinism, the box, and the margins' signs."""

import mujoco
import numpy as np
import pytest

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def start(problem_s1):
    """s1's start: feasible and complete at the v3 defaults (r1's falls ~2.5 s in)."""
    return problem_s1.simulate(problem_s1.x0)


def test_same_point_same_result_bit_for_bit(problem_s1, start):
    again = problem_s1.simulate(problem_s1.x0)
    assert again.evaluation.f == start.evaluation.f
    np.testing.assert_array_equal(again.evaluation.g, start.evaluation.g)
    np.testing.assert_array_equal(again.record.torque, start.record.torque)


def test_box_attached_once_at_the_first_grasp_instant(problem_s1, start):
    rec = start.record
    k = rec.grasp_step
    assert k is not None
    assert np.all(rec.payload[:k] == 0.0) and np.all(rec.payload[k:] == pytest.approx(1.0))
    region = problem_s1.constraints.region
    inside = (rec.palms[..., 0] > region.x_min).all(axis=1) & (rec.palms[..., 2] < region.z_max).all(axis=1)
    assert inside[k] and not inside[:k].any()


def test_feasible_start_has_every_margin_negative(start):
    assert start.evaluation.feasible and start.record.stopped is None and start.record.failure is None
    assert all(v < 0 for v in start.margins.values())
    assert np.isfinite(start.evaluation.f) and start.evaluation.f > 0


def test_margins_grow_with_the_violation(problem_r1):
    """Waist kept high: the palms never reach the box (grasp > 0, return measured from the
    closest approach). Waist far too low: the robot falls (standing > 0)."""
    p = problem_r1
    high = p.x0.copy()
    high[:5] = p.x0[0]  # waist reference held at its start height
    shallow = p.simulate(high)
    assert shallow.margins["grasp"] > 0 and not shallow.evaluation.feasible
    assert shallow.record.grasp_step is None
    # continuous: a millimetre on the weights moves the margins by millimetres, not by jumps.
    # This start also falls; its standing margins are running maxima sampled every control
    # period and ended at the stop threshold, so they move by up to one period's worth of a
    # fall (the trunk tilts ~0.03 rad per 10 ms there; measured over nudges of 0-2 mm: spreads
    # of 0.014-0.026 rad) rather than by millimetres.
    nudged = p.simulate(high + 1e-3)
    for name in p.constraint_names:
        bound = 0.05 if name.startswith("standing") else 0.02
        assert abs(nudged.margins[name] - shallow.margins[name]) < bound, name

    low = p.x0.copy()
    low[1:4] = 0.05  # the waist reference dives to 5 cm above the floor
    fall = p.simulate(low)
    assert not fall.evaluation.feasible
    assert fall.margins["standing_height"] > 0 or fall.margins["standing_tilt"] > 0


def test_return_margin_alone_when_the_return_height_is_out_of_reach():
    from bench.config import load_config
    from bench.pipeline import build

    p = build(load_config(["init=s1", "task.grasp_region.return_z=0.9"]))[0]  # s1: feasible at v3
    out = p.simulate(p.x0)
    assert out.margins["return"] > 0.3  # the palms end near 0.5 m: ~0.4 m short
    assert out.margins["grasp"] < 0 and out.margins["standing_height"] < 0 and out.margins["standing_tilt"] < 0
    assert not out.evaluation.feasible


@pytest.fixture(scope="module")
def dive(problem_r1):
    """A waist reference that dives to 5 cm above the floor: the robot falls."""
    x = problem_r1.x0.copy()
    x[1:4] = 0.05
    return x


def test_a_fall_is_ended_early_and_stays_infeasible(problem_r1, dive, start):
    from bench.config import load_config
    from bench.pipeline import build

    full_problem = build(load_config(["init=r1", "task.early_stop=null"]))[0]
    full = full_problem.simulate(dive)
    cut = problem_r1.simulate(dive)
    rec, n = cut.record, cut.record.n_simulated
    steps = len(rec.torque)
    assert full.record.stopped is None and full.record.n_simulated == steps
    assert rec.stopped is not None and "fell at t =" in rec.stopped and cut.evaluation.info["stopped"] == rec.stopped
    assert n < 0.6 * steps  # most of the episode is not simulated
    stop = problem_r1.rollout.early_stop
    assert rec.root_tilt[n] > stop.tilt or rec.root_pos[n, 2] < stop.root_height
    # up to the stop, the very same motion as the full roll-out
    np.testing.assert_array_equal(rec.torque[:n], full.record.torque[:n])
    np.testing.assert_array_equal(rec.root_tilt[:n + 1], full.record.root_tilt[:n + 1])
    # the same verdict; the standing margins violated, capped by the full ones
    assert not cut.evaluation.feasible and not full.evaluation.feasible
    for name in ("standing_height", "standing_tilt"):
        assert cut.margins[name] <= full.margins[name] + 1e-12
    assert max(cut.margins["standing_height"], cut.margins["standing_tilt"]) > 0
    # the rest of the episode is charged at the effort limits: a fall never looks cheap
    limits = problem_r1.robot.effort_limit
    np.testing.assert_array_equal(rec.torque[n:], np.broadcast_to(limits, (steps - n, len(limits))))
    np.testing.assert_array_equal(rec.limit_torque[n:], 0.0)
    assert cut.evaluation.f == pytest.approx(problem_r1.cost.of(rec, limits, problem_r1.robot.joints))
    motor_only = full.record.torque  # the full fall's motor effort never exceeds the limits
    assert cut.evaluation.f >= problem_r1.cost(np.vstack([rec.torque[:n] + rec.limit_torque[:n], motor_only[n:]]),
                                               limits, problem_r1.robot.joints)
    assert start.evaluation.feasible and cut.evaluation.f > start.evaluation.f  # dearer than a feasible lift (s1's)


@pytest.mark.parametrize("override, key", [("task.early_stop.tilt=0.3", "task.early_stop.tilt"),
                                           ("task.early_stop.root_height=0.4", "task.early_stop.root_height")])
def test_early_stop_only_where_the_start_is_already_infeasible(override, key):
    from bench.config import load_config
    from bench.errors import BenchError
    from bench.pipeline import build

    with pytest.raises(BenchError, match=key) as err:
        build(load_config(["init=r1", override]))
    assert "\n" not in str(err.value)


def test_diverging_physics_is_a_failure_not_a_restart(tmp_path, monkeypatch):
    """A gravity of 1e12 m/s² makes the accelerations blow up: MuJoCo resets its data and
    counts a warning, and the roll-out ends there as a failure (infeasible, with a reason)
    instead of carrying on from the reset state."""
    from bench.config import load_config
    from bench.pipeline import build

    monkeypatch.chdir(tmp_path)  # MuJoCo logs its warning to ./MUJOCO_LOG.TXT
    problem = build(load_config(["init=r1"]))[0]
    m = problem.rollout.model
    m.opt.gravity[2] = -1e12
    outcome = problem.simulate(problem.x0)
    assert outcome.record.failure is not None and "physics diverged" in outcome.record.failure
    assert outcome.margins["standing_height"] > 0


def test_a_stops_torque_is_charged_with_its_sign(problem_r1):
    """MuJoCo's jointlimitfrc sensor is unsigned. With the left elbow driven into its lower stop
    and the right elbow into its upper one, the sensor reads + on both, MuJoCo's signed
    constraint force reads + and −, and the roll-out's stop torque carries that sign."""
    ro = problem_r1.rollout
    m, d = ro.model, ro.data
    robot = problem_r1.robot
    mujoco.mj_resetData(m, d)
    d.qpos[:] = robot.qpos0
    ctrl = robot.qpos0[robot.qpos_adr].copy()
    joints = list(robot.joints)
    left, right = joints.index("l_elbow"), joints.index("r_elbow")
    lo = m.jnt_range[m.joint("l_elbow").id][0]
    hi = m.jnt_range[m.joint("r_elbow").id][1]
    ctrl[left], ctrl[right] = lo - 0.2, hi + 0.2  # the servos push 0.2 rad past the stops
    d.qpos[robot.qpos_adr[left]], d.qpos[robot.qpos_adr[right]] = lo, hi
    d.ctrl[:] = ctrl
    for _ in range(300):
        mujoco.mj_step(m, d)
    sensor = d.sensordata[ro.limit_sensor_adr]
    assert sensor[left] > 1.0 and sensor[right] > 1.0  # unsigned: both positive
    dofs = robot.dof_adr
    assert d.qfrc_constraint[dofs[left]] == pytest.approx(sensor[left], rel=1e-6)
    assert d.qfrc_constraint[dofs[right]] == pytest.approx(-sensor[right], rel=1e-6)
    q = d.qpos[robot.qpos_adr]
    sign = ro._stop_sign(np.vstack([q, q]))[0]
    assert sign[left] == 1.0 and sign[right] == -1.0
    # the motor pushes into the stop, the stop pushes back: their signed sum is what the joint
    # bears on top of gravity, far below either alone
    motor = d.actuator_force[[m.actuator(j).id for j in ("l_elbow", "r_elbow")]]
    net = motor + sign[[left, right]] * sensor[[left, right]]
    assert np.all(np.abs(net) < 0.2 * np.abs(motor))


def test_held_joints_never_move_in_the_controller(problem_s1, start):
    """controller.velocity_limits holds the wrists (speed 0): their references stay where they
    began, over a whole episode (s1's start: it completes)."""
    assert start.record.stopped is None and start.record.n_simulated == len(start.record.torque)
    joints = list(problem_s1.robot.joints)
    wrists = [joints.index(j) for j in joints if "wrist" in j]
    np.testing.assert_array_equal(start.record.ctrl[:, wrists], start.record.ctrl[:1, wrists].repeat(len(start.record.ctrl), 0))


def _same_record(a, b) -> None:
    from dataclasses import fields

    for f in fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=f.name)
        elif isinstance(x, dict) and f.name == "references":
            assert x.keys() == y.keys() and all(np.array_equal(x[k], y[k]) for k in x)
        else:
            assert x == y, f.name


@pytest.mark.parametrize("case", ["complete", "fall", "controller failure", "fallbacks", "fallbacks, fall",
                                  "physics diverged"])
def test_the_record_does_not_depend_on_how_far_the_controller_runs_ahead(case, dive, tmp_path, monkeypatch):
    """The controller's references are computed a block of control periods ahead of the physics
    (it never reads the physics): block sizes 1 (period by period), 4 and the whole episode give
    the same record and evaluation, bit for bit, also where the roll-out stops early (a fall,
    a controller failure, diverged physics), where planned steps are never played, and with
    levels re-solved by the fallback (counted up to the step the episode stopped at)."""
    from bench.config import load_config
    from bench.pipeline import build

    monkeypatch.chdir(tmp_path)  # MuJoCo logs a divergence's warning to ./MUJOCO_LOG.TXT
    extra = {"controller failure": ["solver=clarabel", "controller.fallback=null"],
             "fallbacks": ["solver=clarabel"], "fallbacks, fall": ["solver=clarabel"]}.get(case, [])
    init = "s1" if case == "complete" else "r1"  # r1's start falls at v3; s1's completes
    problem = build(load_config([f"init={init}", *extra]))[0]
    if case == "physics diverged":
        problem.rollout.model.opt.gravity[2] = -1e12
    x = dive if case.endswith("fall") else problem.x0
    outcomes = []
    for block in (1, 4, 10_000):
        problem.rollout.controller_block = block
        outcomes.append(problem.simulate(x))
    rec = outcomes[0].record
    expect = {"complete": rec.failure is None and rec.stopped is None and rec.n_simulated == len(rec.torque),
              "fall": rec.stopped is not None and rec.n_simulated < len(rec.torque),
              "controller failure": rec.failure is not None and "controller failed" in rec.failure,
              "fallbacks": rec.failure is None and rec.info.get("qp_fallbacks", 0) > 0,
              "fallbacks, fall": rec.stopped is not None and rec.info.get("qp_fallbacks", 0) > 0,
              "physics diverged": rec.failure is not None and "physics diverged" in rec.failure}
    assert expect[case], (rec.failure, rec.stopped, rec.n_simulated, rec.info)
    for other in outcomes[1:]:
        _same_record(rec, other.record)
        assert repr(other.evaluation) == repr(outcomes[0].evaluation)


def test_a_controller_block_below_one_is_refused(problem_r1):
    from bench.errors import BenchError
    from bench.rollout import Rollout

    ro = problem_r1.rollout
    with pytest.raises(BenchError, match="controller_block must be >= 1"):
        Rollout(ro.robot, ro.controller, ro.region, ro.early_stop, controller_block=0)
