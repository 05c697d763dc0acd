"""A control step in one compiled call (`bench.controller.controller.control_step`) against the
same step in its parts (`prepare`, the cascade's `solve`, mink's `integrate_inplace`), on the
real iCub stack: the same kinematic copy and the same joint references, bit for bit."""

import mink
import numpy as np
import pytest

from bench.config import load_config
from bench.controller import mujoco_c
from bench.pipeline import build

pytestmark = pytest.mark.integration

STATE = ("qpos", "xpos", "xquat", "xmat", "xipos", "site_xpos", "site_xmat", "cdof", "subtree_com")


def test_mujoco_c_integrate_is_minks_update(problem_r1):
    """Along r1's first 150 steps, MuJoCo's C functions called from compiled code move a second
    copy exactly as mink's `integrate_inplace` moves the controller's."""
    ctl = problem_r1.rollout.controller
    refs = problem_r1.references(problem_r1.x0)
    twin = mink.Configuration(ctl.model)
    ctl.compiled_step = False
    try:
        ctl.reset(problem_r1.robot.qpos0)
        twin.update(problem_r1.robot.qpos0)
        velocity = np.zeros(ctl.model.nv)
        assert mujoco_c.available(twin.model, twin.data)
        for k in range(1, 151):
            ctl.prepare(refs, k)
            dq = ctl.hierarchy.solve(ctl.levels_view, ctl.limit_rows)
            ctl.configuration.integrate_inplace(dq / ctl.dt, ctl.dt)  # mink's update alone (no contacts held)
            mujoco_c.integrate(twin.model._address, twin.data._address, twin.data.qpos, dq, ctl.dt, velocity)
            for name in STATE:
                assert np.array_equal(getattr(ctl.configuration.data, name), getattr(twin.data, name)), (k, name)
    finally:
        ctl.compiled_step = True


def _steps(problem, compiled: bool, steps: int) -> tuple[np.ndarray, list]:
    ctl = problem.rollout.controller
    refs = problem.references(problem.x0)
    ctl.compiled_step = compiled
    try:
        ctl.reset(problem.robot.qpos0)
        q, paths = [], []
        for k in range(1, steps + 1):
            q.append(ctl.step(refs, k))
            paths.append(ctl.hierarchy.last_paths)
        return np.array(q), paths
    finally:
        ctl.compiled_step = True


@pytest.mark.parametrize("overrides", [[], ["solver=quadprog"]], ids=["daqp", "quadprog"])
def test_the_compiled_step_is_the_step_in_its_parts(overrides):
    """r1's first 300 steps both ways: the same joint references and the same levels' paths.
    With daqp every QP is solved inside the compiled call; with quadprog (no C entry point)
    each QP returns to Python, which finishes the cascade and moves the copy."""
    problem = build(load_config(["init=r1", *overrides]))[0]
    assert problem.rollout.controller.compiled_step
    q_parts, paths_parts = _steps(problem, False, 300)
    q_fused, paths_fused = _steps(problem, True, 300)
    assert np.array_equal(q_fused, q_parts) and paths_fused == paths_parts
    assert sum("qp" in p for p in paths_fused) > 20  # some steps do need a QP


def test_a_roll_out_is_the_same_with_the_compiled_step(problem_r1):
    ctl = problem_r1.rollout.controller
    ctl.compiled_step = False
    try:
        parts = problem_r1.simulate(problem_r1.x0)
    finally:
        ctl.compiled_step = True
    fused = problem_r1.simulate(problem_r1.x0)
    assert repr(fused.evaluation) == repr(parts.evaluation)
    assert np.array_equal(fused.record.torque, parts.record.torque)


def test_where_the_step_cannot_be_compiled_it_runs_in_parts():
    """A PythonTask (its rows come from Python) or DAQP's native hierarchy (not a cascade): the
    step in its parts, and the roll-out runs."""
    task = "{_target_: tests.core.test_controller_icub.HandPositionInPython, frame: r_hand}"
    stack = "controller.stack='(l_foot + r_foot + head + waist) / (l_hand + r_hand + com) / mine'"
    for extra in (["controller.hierarchy=daqp"], [f"+controller.tasks.mine={task}", stack]):
        problem = build(load_config(["init=r1", *extra]))[0]
        assert not problem.rollout.controller.compiled_step
        assert np.isfinite(problem.simulate(problem.x0).evaluation.f)
