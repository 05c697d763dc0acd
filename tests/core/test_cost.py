import numpy as np
import pytest

from bench.config import load_config
from hydra.utils import instantiate


@pytest.mark.unit
def test_eq13_on_a_hand_computed_series():
    cost = instantiate(load_config().cost, _convert_="all")
    joints = ["l_hip_pitch", "l_knee", "neck_yaw", "torso_roll"]
    v = cost.joint_weights(joints)
    np.testing.assert_array_equal(v, [5.0, 0.1, 1.0, 5.0])
    tau_max = np.array([84.0, 30.0, 20.0, 80.0])
    tau = np.array([[8.4, 3.0, 2.0, 0.0], [0.0, 30.0, 20.0, 16.0]])
    # by hand: step 1: (5*0.1)^2 + (0.1*0.1)^2 + (1*0.1)^2 + 0 = 0.25 + 0.0001 + 0.01
    #          step 2: 0 + (0.1*1)^2 + (1*1)^2 + (5*0.2)^2 = 0.01 + 1 + 1
    expected = (0.2601 + 2.01) / 4
    assert cost(tau, tau_max, joints) == pytest.approx(expected, rel=1e-12)


@pytest.mark.integration
def test_paper_joint_groups_on_icub(robot):
    cost = instantiate(load_config().cost, _convert_="all")
    v = dict(zip(robot.joints, cost.joint_weights(robot.joints)))
    assert len(robot.joints) == 32
    assert sum(1 for w in v.values() if w == 5.0) == 6 + 3 + 6  # hips, torso, shoulders
    assert sum(1 for w in v.values() if w == 0.1) == 2 + 4  # knees, ankles
    assert v["l_elbow"] == 1.0 and v["r_wrist_pitch"] == 1.0
