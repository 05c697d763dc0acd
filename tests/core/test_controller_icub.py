"""The stack of tasks on the real iCub model, through every QP solver."""

import numpy as np
import pytest
from hydra.utils import instantiate

from bench.config import load_config
from bench.controller.cascade import Cascade
from bench.pipeline import build

SOLVERS = ["daqp", "quadprog", "proxqp", "clarabel", "osqp"]


def controller_at(problem, k: int):
    """The problem's controller after k - 1 control steps of its start, tracking instant k."""
    ctl = problem.rollout.controller
    refs = problem.references(problem.x0)
    ctl.reset(problem.robot.qpos0)
    for i in range(1, k):
        ctl.step(refs, i)
    for task in ctl.tasks:
        task.track(refs, k)
    return ctl


def mink_levels(ctl) -> list[tuple[np.ndarray, np.ndarray]]:
    """Each level's (A, b) stacked from mink's own residual of its tasks."""
    levels = []
    for level in ctl.levels:
        rows = [t.compute_qp_residual(ctl.configuration) for t in level]
        levels.append((np.vstack([a for a, _, _ in rows]), np.concatenate([b for _, b, _ in rows])))
    return levels


@pytest.fixture(scope="module")
def mid_squat(problem_r1):
    """The controller part-way down the r1 squat (limits and both levels active)."""
    ctl = controller_at(problem_r1, 150)
    G, h = ctl.inequalities()
    return mink_levels(ctl), G, h, ctl.model.nv


@pytest.mark.parametrize("name", SOLVERS)
def test_level_two_never_degrades_level_one(mid_squat, name):
    levels, G, h, nv = mid_squat
    solver = instantiate(load_config([f"solver={name}"]).solver)
    cascade = Cascade(nv, solver, regularization=1e-6, closed_form=False)
    x1 = cascade.solve(levels[:1], G=G, h=h)
    x12 = cascade.solve(levels[:2], G=G, h=h)
    (A1, b1), (A2, b2) = levels[:2]
    r1_alone = np.linalg.norm(A1 @ x1 - b1)
    r1_both = np.linalg.norm(A1 @ x12 - b1)
    assert r1_both == pytest.approx(r1_alone, abs=1e-6)
    assert np.all(G @ x12 <= h + 1e-6)
    # level 2 is better served by the two-level solution than by level 1's alone
    assert np.linalg.norm(A2 @ x12 - b2) <= np.linalg.norm(A2 @ x1 - b2) + 1e-9
    # and the posture level below S1 leaves both S1 levels where they were
    x123 = cascade.solve(levels, G=G, h=h)
    assert np.linalg.norm(A1 @ x123 - b1) == pytest.approx(r1_alone, abs=1e-6)
    assert np.linalg.norm(A2 @ x123 - b2) == pytest.approx(np.linalg.norm(A2 @ x12 - b2), abs=1e-6)


def test_hqp_and_weighted_run_the_same_roll_out():
    strict = build(load_config(["init=s1"]))[0]
    soft = build(load_config(["init=s1", "controller=weighted"]))[0]
    a, b = strict.simulate(strict.x0), soft.simulate(soft.x0)
    assert a.record.failure is None and b.record.failure is None
    assert np.isfinite(a.evaluation.f) and np.isfinite(b.evaluation.f)
    # same references, different priority schemes: close, not identical, motions
    assert a.evaluation.f != b.evaluation.f
    assert np.abs(a.record.root_pos[:, 2] - b.record.root_pos[:, 2]).max() < 0.05


def test_level_rows_are_each_tasks_mink_residual(problem_r1):
    """The stack's rows, filled by each task and weighted in one compiled call, are exactly
    what mink's own residual (cost ⊙ J, −gain · cost ⊙ e) gives task by task."""
    ctl = controller_at(problem_r1, 60)
    levels = [(A.copy(), b.copy()) for A, b in ctl.level_rows()]
    reference = mink_levels(ctl)
    for A_ref, _ in reference:  # the held joints' columns (speed bound 0) are zeroed on top
        A_ref[:, ctl._held] = 0.0
    assert len(levels) == len(reference) == len(ctl.levels)
    for (A, b), (A_ref, b_ref) in zip(levels, reference):
        np.testing.assert_allclose(A, A_ref, rtol=1e-15, atol=0)
        np.testing.assert_allclose(b, b_ref, rtol=1e-15, atol=0)
        assert np.abs(b).max() > 0  # the tracked references pull: not a trivially zero level



def test_compiled_task_rows_are_the_tasks_own_fills():
    """The built-in tasks' rows from the compiled kernel (MuJoCo's C functions called from
    numba) are the Python fills' bit for bit, at every 25th control step of a roll-out whose
    targets move (hands, CoM, waist) and whose limits bind; a stack with a task the kernel does
    not know keeps the Python path."""
    from bench.controller import task_kernels

    problem = build(load_config(["init=r1"]))[0]
    ctl = problem.rollout.controller
    compiled = ctl._task_rows
    assert compiled is not None and task_kernels.supported(ctl.tasks)
    refs = problem.references(problem.x0)
    ctl.reset(problem.robot.qpos0)
    n = len(next(iter(refs.values()))) - 1
    for k in range(1, n + 1):
        if k % 25 == 0:
            for task in ctl.tasks:
                task.track(refs, k)
            rows = {}
            for name, table in (("compiled", compiled), ("python", None)):
                ctl._task_rows = table
                rows[name] = [(A.copy(), b.copy()) for A, b in ctl.level_rows()]
            ctl._task_rows = compiled
            for (A, b), (A_py, b_py) in zip(rows["compiled"], rows["python"]):
                assert np.array_equal(A, A_py) and np.array_equal(b, b_py), k
        ctl.step(refs, k)

    class Foreign:  # a user's task, without a compiled kind
        kind = None

    assert not task_kernels.supported([*ctl.tasks, Foreign()])


def test_compiled_integration_is_minks(problem_r1):
    """The compiled integrate-and-update (mj_integratePos, mj_kinematics, mj_comPos from numba)
    gives mink's integrate_inplace bit for bit: configuration, frames and centres of mass."""
    from bench.controller import mujoco_c

    ctl = controller_at(problem_r1, 80)
    assert ctl._compiled_integrate
    dq = ctl.solve()
    data = ctl.configuration.data
    start = data.qpos.copy()
    results = []
    for compiled in (True, False):
        data.qpos[:] = start
        ctl.configuration.update()
        if compiled:
            mujoco_c.integrate_and_update(*ctl._addresses, ctl._qpos, dq / ctl.dt, ctl.dt)
        else:
            ctl.configuration.integrate_inplace(dq / ctl.dt, ctl.dt)
        results.append((data.qpos.copy(), data.site_xpos.copy(), data.subtree_com.copy()))
    for a, b in zip(*results):
        assert np.array_equal(a, b)
    assert not np.array_equal(results[0][0], start)  # it moved


def test_a_fragile_backend_finishes_the_roll_out_through_the_fallback():
    """clarabel fails on degenerate lower levels of r1 (at its second control step): with the
    controller's default fallback (DAQP) the roll-out finishes, says how many levels fell
    back, and lands near daqp's F; without a fallback it ends at a controller failure."""
    outcomes = {}
    for name, extra in (("daqp", []), ("clarabel", ["solver=clarabel"]),
                        ("bare", ["solver=clarabel", "controller.fallback=null"])):
        problem = build(load_config(["init=r1", *extra]))[0]
        outcomes[name] = problem.simulate(problem.x0)
    fell_back = outcomes["clarabel"].record.info.get("qp_fallbacks", 0)
    assert outcomes["clarabel"].record.failure is None and fell_back > 0
    assert outcomes["clarabel"].evaluation.info["qp_fallbacks"] == fell_back
    assert "qp_fallbacks" not in outcomes["daqp"].record.info
    assert abs(outcomes["clarabel"].evaluation.f - outcomes["daqp"].evaluation.f) < 0.01 * outcomes["daqp"].evaluation.f
    assert "controller failed" in outcomes["bare"].record.failure


def test_limits_keep_each_joint_its_servo_sag_from_the_stops(problem_r1):
    """The controller's joint limits: the physical range less position_margin and the joint's
    static sag under load (sag_margin); without it, position_margin alone."""
    ctl, robot = problem_r1.rollout.controller, problem_r1.robot
    joints = list(robot.joints)
    for joint, sag in robot.static_sag.items():
        lo, hi = robot.model.jnt_range[robot.model.joint(joint).id]
        i = joints.index(joint)
        assert ctl._q_low[i] == pytest.approx(lo + ctl.position_margin + sag, abs=1e-12)
        assert ctl._q_high[i] == pytest.approx(hi - ctl.position_margin - sag, abs=1e-12)
    plain = build(load_config(["init=r1", "controller.sag_margin=false"]))[0].rollout.controller
    torso = joints.index("torso_pitch")
    assert plain._q_high[torso] == pytest.approx(np.radians(70.0) - plain.position_margin)


def test_a_start_outside_the_controllers_limits_is_refused():
    from bench.errors import BenchError

    with pytest.raises(BenchError, match=r"robot.initial_posture.l_elbow: .* outside the controller's joint limits"):
        build(load_config(["init=r1", "robot.initial_posture.l_elbow=0.27"]))
