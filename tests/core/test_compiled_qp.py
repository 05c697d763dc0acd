"""The cascade's QPs solved inside its compiled levels through DAQP's C entry point
(`bench.controller.daqp_c`) against the Python path (`DaqpSolver.solve_ranged`, i.e.
`daqp.solve`), on the real iCub stack: the same solution and the same paths, bit for bit."""

import numpy as np
import pytest

from bench.config import load_config
from bench.controller.daqp_c import entry, solve_ranged
from bench.controller.hierarchy import Levels, Rows
from bench.controller.qp import DaqpSolver, QpsolversSolver
from bench.perf.profile import CascadeProfile
from bench.pipeline import build


def record(problem, steps: int) -> tuple[list, list]:
    """The cascade's inputs at each of the first `steps` control steps of the start's roll-out,
    and every QP it handed its backend through Python (compiled QPs off)."""
    ctl = problem.rollout.controller
    cascade, refs = ctl.hierarchy, problem.references(problem.x0)
    prof = CascadeProfile().attach(cascade)
    cascade.compiled_qp = False
    states = []
    try:
        ctl.reset(problem.robot.qpos0)
        for k in range(1, steps + 1):
            ctl.prepare(refs, k)
            A, b, edges = ctl.levels_view
            states.append((Levels(A.copy(), b.copy(), edges.copy()),
                           Rows(*(np.array(a, copy=True) for a in ctl.limit_rows))))
            ctl.integrate(cascade.solve(ctl.levels_view, ctl.limit_rows))
    finally:
        cascade.compiled_qp = True
        prof.detach()
    return states, [args for args, _ in prof.qps]


@pytest.fixture(scope="module")
def squat(problem_r1):
    return record(problem_r1, 250)


@pytest.mark.integration
def test_the_c_entry_point_solves_as_daqp_solve(problem_r1, squat):
    """Each QP of the squat's first 250 steps: x from the C entry point equals daqp.solve's."""
    _, qps = squat
    solver = problem_r1.rollout.controller.hierarchy.solver
    buffers = solver.c_entry()
    assert isinstance(solver, DaqpSolver) and buffers is not None and len(qps) > 20
    for P, q, C, lo, hi in qps:
        x, lam, sense = np.empty(q.size), np.empty(hi.size), np.zeros(hi.size, np.int32)
        flag = solve_ranged(P, q, C, lo, hi, x, lam, sense, *buffers)
        reference = solver.solve_ranged(P, q, C, lo, hi)
        assert flag > 0 and reference is not None
        assert np.array_equal(x, reference)


@pytest.mark.unit
def test_an_infeasible_qp_fails_alike():
    """lo > hi on a row: DAQP's exitflag says infeasible through both calls."""
    solver = DaqpSolver(primal_tol=1e-9)
    P, q, C = np.eye(2), np.zeros(2), np.array([[1.0, 0.0]])
    lo, hi = np.array([1.0]), np.array([0.0])
    x, lam, sense = np.empty(2), np.empty(1), np.zeros(1, np.int32)
    assert solve_ranged(P, q, C, lo, hi, x, lam, sense, *solver.c_entry()) <= 0
    assert solver.solve_ranged(P, q, C, lo, hi) is None


@pytest.mark.integration
def test_compiled_qps_give_the_python_paths_solution(problem_r1, squat):
    """The cascade at each recorded step, QPs compiled and through Python: the same x, the same
    levels' paths, and some steps do need a QP."""
    states, _ = squat
    cascade = problem_r1.rollout.controller.hierarchy
    with_qp = 0
    for levels, rows in states:
        cascade.compiled_qp = True
        x, paths = cascade.solve(levels, rows), cascade.last_paths
        cascade.compiled_qp = False
        assert np.array_equal(cascade.solve(levels, rows), x) and cascade.last_paths == paths
        with_qp += "qp" in paths
    cascade.compiled_qp = True
    assert with_qp > 20


@pytest.mark.integration
def test_a_qp_the_compiled_backend_fails_goes_to_the_fallback():
    """DAQP limited to 2 iterations fails some levels; compiled or not, quadprog (the fallback)
    solves the same levels and the roll-out ends the same."""
    results = []
    for compiled in ("true", "false"):
        problem, _ = build(load_config(["init=r1", "+solver.iter_limit=2",
                                        f"+controller.hierarchy_options.compiled_qp={compiled}"]))
        cascade = problem.rollout.controller.hierarchy
        assert (cascade._qp_entry is not None) and cascade.compiled_qp is (compiled == "true")
        cascade.fallback = (QpsolversSolver("quadprog"),)
        outcome = problem.evaluate(problem.x0)
        results.append((outcome.f, outcome.g.tolist(), cascade.fallbacks))
    assert results[0][2] > 0
    assert results[0] == results[1]


@pytest.mark.unit
def test_options_that_are_not_settings_keep_the_python_path():
    """An option the settings struct does not hold has no C entry: the Python call serves."""
    assert entry({"primal_start": np.zeros(2)}) is None
    assert entry({"primal_tol": 1e-9}) is not None
    assert DaqpSolver(primal_start=np.zeros(2)).c_entry() is None
