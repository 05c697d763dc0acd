"""The plan holds its contacts: the soles of the controller's kinematic copy never move, whatever
the waist asks, and the plan's metrics (result.json, trajectory.csv) say so."""

from __future__ import annotations

import numpy as np
import pytest

from bench.config import load_config
from bench.diagnostics import plan_series
from bench.errors import BenchError
from bench.pipeline import build
from bench.robot.support import convex_hull, edge_margin


@pytest.fixture(scope="module")
def r2():
    """r2's start: its waist reference goes ~9 cm below the legs' flat-foot reach."""
    problem, facts = build(load_config(["init=r2"]))
    return problem, facts, problem.simulate(problem.x0)


def _series(problem, outcome):
    return plan_series(problem.rollout.controller.model, problem.robot.sites, outcome.record.plan_qpos)


@pytest.mark.integration
def test_the_plan_soles_stay_put_where_the_waist_asks_beyond_the_reach(r2):
    problem, _, outcome = r2
    series = _series(problem, outcome)
    assert np.isfinite(outcome.record.plan_qpos).all()
    assert series["sole_drift"].max() <= 1e-6
    assert series["sole_rotation"].max() <= 1e-6
    # the waist is followed as far as the legs reach, not further: its reference goes lower
    waist_plan = outcome.record.plan_qpos[:, 2]
    assert outcome.record.references["waist_z"].min() < waist_plan.min() - 0.02


@pytest.mark.integration
def test_without_the_projection_the_plan_drifts_to_second_order(r2):
    """The contact rows alone (J dq = 0 at level 1) leave the drift the projection removes."""
    problem, _ = build(load_config(["init=r2", "controller.contacts=null"]))
    series = _series(problem, problem.simulate(problem.x0))
    assert 1e-6 < series["sole_drift"].max() < 1e-3


@pytest.mark.integration
def test_compiled_and_python_steps_hold_the_contacts_alike(r2):
    problem, _, outcome = r2
    assert problem.rollout.controller.compiled_step  # the precondition: the compiled path is on
    python, _ = build(load_config(["init=r2", "+controller.compiled_step=false"]))
    assert not python.rollout.controller.compiled_step
    other = python.simulate(python.x0)
    np.testing.assert_array_equal(other.record.plan_qpos, outcome.record.plan_qpos)
    assert other.evaluation.f == outcome.evaluation.f


@pytest.mark.integration
def test_the_plan_metrics_reach_result_json_and_the_trajectory(r2):
    from bench.results import trajectory_frame

    problem, facts, outcome = r2
    diag = facts["diagnostics"](problem, outcome.record)
    assert 0 <= diag["plan_sole_drift_max"] <= 1e-6
    assert diag["plan_com_support_margin_min"] > 0.01  # it no longer rides to the heel edge
    frame = trajectory_frame(problem, outcome)
    for column in ("plan_sole_drift", "plan_com_support_margin", "plan_r_hand_x", "plan_r_hand_z"):
        assert column in frame.columns
    assert frame["plan_com_support_margin"].min() == pytest.approx(diag["plan_com_support_margin_min"])
    if outcome.record.grasp_step is not None:
        assert diag["palm_sag_max"] >= 0 and diag["torso_sag_max"] >= 0


@pytest.mark.integration
def test_an_unknown_contact_role_is_one_clear_error():
    with pytest.raises(BenchError, match=r"controller\.contacts: unknown site roles \['l_toe'\]"):
        build(load_config(["init=r1", "controller.contacts=[l_toe]"]))


@pytest.mark.unit
def test_support_margin_is_signed_distance_to_the_hull():
    square = convex_hull(np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]]))
    assert len(square) == 4
    assert edge_margin(square, np.array([0.5, 0.5])) == pytest.approx(0.5)
    assert edge_margin(square, np.array([0.9, 0.5])) == pytest.approx(0.1)
    assert edge_margin(square, np.array([1.2, 0.5])) == pytest.approx(-0.2)
