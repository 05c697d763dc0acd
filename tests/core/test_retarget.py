import numpy as np
import pytest

from bench.errors import BenchError
from bench.retarget import chain_length, ratios, retarget

pytestmark = pytest.mark.unit


def test_retarget_scales_the_displacement_and_starts_at_the_robot():
    t = np.linspace(0, 1, 51)
    y_h = 0.93 - 0.44 * np.sin(np.pi * t)  # a human pelvis dropping 0.44 m and coming back
    y_r = retarget(y_h, 0.5, 0.49)
    assert y_r[0] == pytest.approx(0.49)
    np.testing.assert_allclose(y_r - 0.49, 0.5 * (y_h - y_h[0]), atol=1e-15)
    assert y_r.min() == pytest.approx(0.49 - 0.22)


def test_chain_length_and_floor():
    hip, knee, ankle = np.array([0, 0, 0.9]), np.array([0.1, 0, 0.5]), np.array([0, 0, 0.1])
    expected = np.linalg.norm(hip - knee) + np.linalg.norm(knee - ankle) + 0.1
    assert chain_length([hip, knee, ankle, "floor"]) == pytest.approx(expected)
    assert chain_length(["floor", hip]) == pytest.approx(0.9)


def test_ratios_need_the_same_limbs():
    assert ratios({"leg": 0.5}, {"leg": 1.0}) == {"leg": 0.5}
    with pytest.raises(BenchError, match="arm"):
        ratios({"leg": 0.5, "arm": 0.3}, {"leg": 1.0})
