"""The stack of tasks on the real iCub model, through every QP solver."""

import numpy as np
import pytest
from hydra.utils import instantiate

from bench.config import load_config
from bench.controller.cascade import Cascade
from bench.controller.controller import fallback_solvers
from bench.controller.rows import COM, FRAME, POSITION, PYTHON
from bench.controller.tasks import FrameTask, PythonTask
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
@pytest.mark.integration
def test_level_two_never_degrades_level_one(mid_squat, name):
    levels, G, h, nv = mid_squat
    solver = instantiate(load_config([f"solver={name}"]).solver)
    cascade = Cascade(nv, solver, regularization=1e-6, closed_form=False)
    x1 = cascade.solve_arrays(levels[:1], G=G, h=h)
    x12 = cascade.solve_arrays(levels[:2], G=G, h=h)
    (A1, b1), (A2, b2) = levels[:2]
    r1_alone = np.linalg.norm(A1 @ x1 - b1)
    r1_both = np.linalg.norm(A1 @ x12 - b1)
    assert r1_both == pytest.approx(r1_alone, abs=1e-6)
    assert np.all(G @ x12 <= h + 1e-6)
    # level 2 is better served by the two-level solution than by level 1's alone
    assert np.linalg.norm(A2 @ x12 - b2) <= np.linalg.norm(A2 @ x1 - b2) + 1e-9
    # and the levels below (the hands and CoM of S1, the posture) leave both where they were;
    # the posture's level is near-degenerate here, so it may need the controller's fallbacks
    fallback = fallback_solvers(load_config().controller.fallback)
    x_all = Cascade(nv, solver, regularization=1e-6, closed_form=False, fallback=fallback).solve_arrays(
        levels, G=G, h=h)
    assert len(levels) == 4
    assert np.linalg.norm(A1 @ x_all - b1) == pytest.approx(r1_alone, abs=1e-6)
    assert np.linalg.norm(A2 @ x_all - b2) == pytest.approx(np.linalg.norm(A2 @ x12 - b2), abs=1e-6)


@pytest.mark.integration
def test_hqp_and_weighted_run_the_same_roll_out():
    strict = build(load_config(["init=s1"]))[0]
    soft = build(load_config(["init=s1", "controller=weighted"]))[0]
    a, b = strict.simulate(strict.x0), soft.simulate(soft.x0)
    assert a.record.failure is None and b.record.failure is None
    assert np.isfinite(a.evaluation.f) and np.isfinite(b.evaluation.f)
    # same references, different priority schemes: close, not identical, motions
    assert a.evaluation.f != b.evaluation.f
    assert np.abs(a.record.root_pos[:, 2] - b.record.root_pos[:, 2]).max() < 0.05


@pytest.mark.integration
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



def _mujoco_rows(ctl, task):
    """One task's source rows from MuJoCo's own functions (the Python bindings)."""
    import mujoco

    m, d = ctl.model, ctl.configuration.data
    jac, err = np.zeros((task.n_source, m.nv)), np.zeros(task.n_source)
    if task.kind == POSITION:
        mujoco.mj_jacSite(m, d, jac, None, task.site_id)
        err[:] = d.site_xpos[task.site_id] - task.target
    elif task.kind == COM:
        mujoco.mj_jacSubtreeCom(m, d, jac, 1)
        err[:] = d.subtree_com[1] - task.target
    elif task.kind == FRAME:
        pos, ori = task.holds
        mujoco.mj_jacSite(m, d, jac[:3] if pos else None, jac[3 * pos:] if ori else None, task.site_id)
        if pos:
            err[:3] = d.site_xpos[task.site_id] - task.target_pos
        if ori:
            quat, qerr = np.zeros(4), np.zeros(4)
            mujoco.mju_mat2Quat(quat, d.site_xmat[task.site_id])
            mujoco.mju_mulQuat(qerr, quat, task._target_inv)
            mujoco.mju_quat2Vel(err[3 * pos:], qerr, 1.0)
    else:
        jac[:] = task.selection
        err[:] = d.qpos[task.joint_qpos] - task.target_q
    return jac, err


@pytest.mark.integration
def test_task_rows_are_mujocos_own_bit_for_bit():
    """The evaluator's rows (its numba port of mj_jac, mj_jacSubtreeCom and the quaternion
    functions, over MjData's public arrays) equal MuJoCo's own functions bit for bit, for every
    task of the stack at every 5th control step of a roll-out whose targets move (hands, CoM,
    waist) and whose limits bind."""
    problem = build(load_config(["init=r1"]))[0]
    ctl = problem.rollout.controller
    refs = problem.references(problem.x0)
    ctl.reset(problem.robot.qpos0)
    n = len(next(iter(refs.values()))) - 1
    starts = np.cumsum([0] + [t.n_source for t in ctl.tasks])
    for k in range(1, n + 1):
        if k % 5 == 0:
            for task in ctl.tasks:
                task.track(refs, k)
            ctl.level_rows()
            for task, s in zip(ctl.tasks, starts):
                jac, err = _mujoco_rows(ctl, task)
                assert np.array_equal(ctl._src_jac[s:s + task.n_source], jac), (k, task.name)
                assert np.array_equal(ctl._src_err[s:s + task.n_source], err), (k, task.name)
        ctl.step(refs, k)


@pytest.mark.unit
def test_frame_error_is_mujocos_on_any_rotation():
    """The orientation error (mju_mat2Quat, mju_mulQuat, mju_quat2Vel, ported) equals MuJoCo's
    on random rotations, exactly orthonormal and off by rounding (MuJoCo renormalizes a
    quaternion off unit norm by more than 1e-15: its norm must be summed as MuJoCo sums it)."""
    import mujoco

    from bench.controller.rows import frame_error

    rng = np.random.default_rng(0)
    for i in range(4000):
        q, t = rng.normal(size=4), rng.normal(size=4)
        q, t = q / np.linalg.norm(q), t / np.linalg.norm(t)
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, q)
        mat += (i % 2) * 1e-15 * rng.normal(size=9)
        quat, err, ref, ours = np.zeros(4), np.zeros(4), np.zeros(3), np.zeros(3)
        mujoco.mju_mat2Quat(quat, mat)
        mujoco.mju_mulQuat(err, quat, t)
        mujoco.mju_quat2Vel(ref, err, 1.0)
        frame_error(mat, t, ours)
        assert np.array_equal(ours, ref), i


_ROWS_AT_STATES = """
import sys, numpy as np
from bench.config import load_config
from bench.pipeline import build
problem = build(load_config(["init=r1"]))[0]
ctl = problem.rollout.controller
states, out = sys.argv[1], sys.argv[2]
if states == "-":  # along a roll-out: keep the states (configuration, targets) and the rows
    refs = problem.references(problem.x0)
    ctl.reset(problem.robot.qpos0)
    saved = {}
    for k in range(1, 201):
        if k % 50 == 0:
            for task in ctl.tasks:
                task.track(refs, k)
            ctl.level_rows()
            saved.update({f"q{k}": ctl.configuration.data.qpos.copy(), f"A{k}": ctl._A.copy(), f"b{k}": ctl._b.copy(),
                          **{f"t{k}_{i}": a.copy() for i, a in enumerate(ctl._rows[5:11])}})
        ctl.step(refs, k)
else:  # the rows at those states
    ctl.reset(problem.robot.qpos0)
    given, saved = np.load(states), {}
    for k in (50, 100, 150, 200):
        ctl.configuration.update(given[f"q{k}"])
        for i, a in enumerate(ctl._rows[5:11]):
            a[...] = given[f"t{k}_{i}"]
        ctl.level_rows()
        saved.update({f"A{k}": ctl._A.copy(), f"b{k}": ctl._b.copy()})
np.savez(out, **saved)
"""


@pytest.mark.integration
def test_compiled_rows_are_their_plain_python_form(tmp_path):
    """The same source run as Python (NUMBA_DISABLE_JIT=1, a fresh process) gives the compiled
    evaluator's rows bit for bit, at four states of a roll-out (configuration and targets)."""
    import os
    import subprocess
    import sys

    compiled, python = tmp_path / "compiled.npz", tmp_path / "python.npz"
    for states, out, jit_off in (("-", compiled, "0"), (str(compiled), python, "1")):
        proc = subprocess.run([sys.executable, "-c", _ROWS_AT_STATES, states, str(out)],
                              env=dict(os.environ, NUMBA_DISABLE_JIT=jit_off), capture_output=True, text=True,
                              timeout=600)
        assert proc.returncode == 0, proc.stderr
    a, b = np.load(compiled), np.load(python)
    assert sorted(b.files) == [f"{x}{k}" for x in "Ab" for k in (100, 150, 200, 50)]
    for key in b.files:
        assert np.array_equal(a[key], b[key]), key


class HandPositionInPython(PythonTask):
    """A user's task: the right palm's position, written with MuJoCo's Python functions."""

    def __init__(self, name: str, frame: str, cost: float = 1.0, gain: float = 1.0):
        self.frame = frame
        super().__init__(name, np.full(3, cost), gain)

    def bind(self, model, sites):
        self.site_id = self._bind_site(model, sites)
        self._declare(model, 3, np.arange(3))
        self.target = np.zeros(3)

    def reset(self, configuration):
        self.target[:] = configuration.data.site_xpos[self.site_id]

    def fill(self, configuration, jac, err):
        import mujoco

        mujoco.mj_jacSite(configuration.model, configuration.data, jac, None, self.site_id)
        err[:] = configuration.data.site_xpos[self.site_id] - self.target


@pytest.mark.integration
def test_a_python_task_runs_beside_the_compiled_rows():
    """A PythonTask (the adapter for a user's own task) fills its rows in Python while the
    built-in tasks stay compiled: its rows equal the built-in position task's on the same frame."""
    task = {"_target_": f"{__name__}.HandPositionInPython", "frame": "r_hand"}
    problem = build(load_config(["init=r1", f"+controller.tasks.mine={task}".replace("'", ""),
                                 "controller.stack='(l_foot + r_foot + head + waist) / (l_hand + r_hand + com) / mine'"]))[0]
    ctl = controller_at(problem, 40)
    levels = [(A.copy(), b.copy()) for A, b in ctl.level_rows()]
    mine = ctl.levels[2][0]
    assert mine.kind == PYTHON and all(t.kind != PYTHON for t in ctl.tasks if t is not mine)
    r_hand = next(t for t in ctl.levels[1] if t.name == "r_hand")
    start = sum(t.n_source for t in ctl.tasks[:ctl.tasks.index(r_hand)])
    A3, b3 = levels[2]
    expected = ctl._src_jac[start:start + 3].copy()
    expected[:, ctl._held] = 0.0  # the wrists are held: their columns are zero in every level
    np.testing.assert_array_equal(A3, expected)  # cost 1, the same palm
    assert np.isfinite(problem.simulate(problem.x0).evaluation.f)


class HandOrientation(FrameTask):
    """A new task, one class: the right palm's orientation held (a frame's orientation rows)."""

    def __init__(self, name: str, frame: str = "r_hand", cost: float = 1.0, gain: float = 1.0):
        super().__init__(name, frame, cost=cost, position_cost=0.0, orientation_cost=cost, gain=gain)


@pytest.mark.integration
def test_a_new_task_is_one_class_and_one_yaml_line_and_runs_compiled():
    task = {"_target_": f"{__name__}.HandOrientation"}
    problem = build(load_config(["init=r1", f"+controller.tasks.r_hand_orientation={task}".replace("'", ""),
                                 "controller.stack='(l_foot + r_foot + head + waist) / (l_hand + r_hand + com) / "
                                 "r_hand_orientation / posture'"]))[0]
    ctl = controller_at(problem, 60)
    task = ctl.levels[2][0]
    assert task.kind == FRAME and task.holds == (0, 1) and not any(t.kind == PYTHON for t in ctl.tasks)
    ctl.level_rows()
    start = sum(t.n_source for t in ctl.tasks[:ctl.tasks.index(task)])
    jac, err = _mujoco_rows(ctl, task)
    assert np.array_equal(ctl._src_jac[start:start + 3], jac) and np.array_equal(ctl._src_err[start:start + 3], err)
    outcome = problem.simulate(problem.x0)
    assert outcome.record.failure is None and np.isfinite(outcome.evaluation.f)


@pytest.mark.integration
def test_a_fragile_backend_finishes_the_roll_out_through_the_fallback():
    """clarabel fails on degenerate lower levels of r1 (at its second control step), and so
    does quadprog, the first default fallback: DAQP, the second, solves them; the roll-out
    finishes, says how many levels fell back, and lands near daqp's F. Without a fallback it
    ends at a controller failure."""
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


@pytest.fixture(scope="module")
def v2_demos(tmp_path_factory):
    """v2's demonstrations: the generator's own parameters with v2's grasp target (0.20, 0.25)
    (as tools/ablation_v3.py regenerates them; the embedded set is v3's target)."""
    from omegaconf import OmegaConf

    from bench.demos.generator import CONFIG_PATH, generate

    folder = tmp_path_factory.mktemp("demos_v2")
    params = OmegaConf.load(CONFIG_PATH)
    params.grasp.robot_target = {"x": 0.20, "z": 0.25}
    config = folder / "generator.yaml"
    OmegaConf.save(params, config)
    generate(folder, config)
    return folder


@pytest.mark.integration
def test_a_level_daqp_stalls_on_goes_to_quadprog(v2_demos):
    """At s2's start under v2's configuration (stack, servos and demonstrations; the default
    stack has no such level at the starts) DAQP (primal_tol 1e-9) finds no solution for a
    near-degenerate level 3 at t = 3.06 s, and neither does DAQP again nor the active-set
    re-solve: with the default fallbacks quadprog solves it and the roll-out finishes; with DAQP
    alone it fails there."""
    daqp_only = "controller.fallback=[{_target_: bench.controller.qp.DaqpSolver, primal_tol: 1.0e-09}]"
    v2 = ["controller=hqp_v2", "robot.servo_law=pd", f"demos_dir={v2_demos}"]
    outcomes = {}
    for name, extra in (("default", []), ("daqp_only", [daqp_only])):
        problem = build(load_config(["init=s2", *v2, *extra]))[0]
        outcomes[name] = problem.simulate(problem.x0)
    assert outcomes["default"].record.failure is None
    assert outcomes["default"].record.info.get("qp_fallbacks", 0) > 0
    assert "no solution at level 3" in outcomes["daqp_only"].record.failure


@pytest.mark.integration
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


@pytest.mark.integration
def test_a_start_outside_the_controllers_limits_is_refused():
    from bench.errors import BenchError

    with pytest.raises(BenchError, match=r"robot.initial_posture.l_elbow: .* outside the controller's joint limits"):
        build(load_config(["init=r1", "robot.initial_posture.l_elbow=0.27"]))
