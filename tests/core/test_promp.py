import numpy as np
import pytest

from bench.promp import basis, fit_promp, fit_weights

pytestmark = pytest.mark.unit


def test_basis_is_normalized_with_centres_on_the_extended_interval():
    z = np.linspace(0, 1, 101)
    phi = basis(z, 5, 0.04)
    assert phi.shape == (101, 5)
    np.testing.assert_allclose(phi.sum(axis=1), 1.0, atol=1e-12)
    # the first basis dominates before the second centre, the last one after the fourth
    assert np.argmax(phi[0]) == 0 and np.argmax(phi[-1]) == 4


def test_fit_recovers_known_weights():
    rng = np.random.default_rng(1)
    w_true = rng.uniform(-0.5, 0.5, 5)
    z = np.linspace(0, 1, 300)
    y = basis(z, 5, 0.04) @ w_true
    np.testing.assert_allclose(fit_weights(z, y, 5, 0.04, 1e-12), w_true, atol=1e-6)


def test_promp_mean_and_covariance_over_demonstrations():
    rng = np.random.default_rng(2)
    ws = rng.normal(0.3, 0.05, size=(4, 5))
    demos = []
    for w in ws:
        z = np.linspace(0, 1, int(rng.integers(200, 300)))  # each demo on its own phase grid
        demos.append((z, basis(z, 5, 0.04) @ w))
    p = fit_promp(demos)
    np.testing.assert_allclose(p.mean_w, ws.mean(axis=0), atol=1e-6)
    np.testing.assert_allclose(p.cov_w, np.cov(ws.T, bias=True), atol=1e-8)
    assert p.noise_var < 1e-12
    # the phase is clipped: the final value is held after z = 1
    assert p.mean(np.array([1.0]))[0] == p.mean(np.array([1.5]))[0]
    assert np.all(p.variance(np.linspace(0, 1, 5)) > 0)
