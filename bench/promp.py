"""Probabilistic Movement Primitives, Eqs. 5–9 of the paper.

A trajectory is y(z) = phi(z)^T w with nbf normalized Gaussian bases over the phase z in [0, 1]
(Eq. 7: b_i = exp(-(z - c_i)^2 / (2h)), centres uniform on [-2h, 1 + 2h]; Eq. 8: phi_i = b_i /
sum_j b_j). Because the bases sum to one, each weight is a position in the trajectory's own
units (metres in the world frame here), which is what makes Eq. 14's bounds meaningful.

Written here rather than taken from `movement_primitives`: its ProMP places the centres on
[0, 1] and fits by EM, so it cannot express Eq. 7–8's basis nor the paper's per-demonstration
ridge regression followed by a maximum-likelihood Gaussian over the weights.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


def basis(z: np.ndarray, n_basis: int, width: float) -> np.ndarray:
    """Normalized basis matrix Phi (len(z), n_basis) at phases z (Eqs. 7–8).

    `width` is h of Eq. 7 (a variance in phase units squared: sigma = sqrt(h)).
    """
    z = np.atleast_1d(np.asarray(z, dtype=float))
    centres = np.linspace(-2 * width, 1 + 2 * width, n_basis)
    b = np.exp(-((z[:, None] - centres[None, :]) ** 2) / (2 * width))
    return b / b.sum(axis=1, keepdims=True)


@dataclass(frozen=True)
class ProMP:
    """w ~ N(mean_w, cov_w); y(z) | w ~ N(phi(z)^T w, noise_var) (Eqs. 6 and 9)."""

    n_basis: int
    width: float
    mean_w: np.ndarray  # (n_basis,)
    cov_w: np.ndarray  # (n_basis, n_basis)
    noise_var: float

    def mean(self, z: np.ndarray, w: np.ndarray | None = None) -> np.ndarray:
        """y(z) for weights `w` (default: the mean weights), z clipped to [0, 1]."""
        w = self.mean_w if w is None else np.asarray(w, dtype=float)
        return basis(np.clip(z, 0.0, 1.0), self.n_basis, self.width) @ w

    def variance(self, z: np.ndarray) -> np.ndarray:
        """Marginal variance of y(z), Eq. 9: phi^T Sigma_w phi + sigma_y."""
        phi = basis(np.clip(z, 0.0, 1.0), self.n_basis, self.width)
        return np.einsum("ti,ij,tj->t", phi, self.cov_w, phi) + self.noise_var


def fit_weights(z: np.ndarray, y: np.ndarray, n_basis: int, width: float, ridge: float) -> np.ndarray:
    """Ridge-regression weights of one demonstration: (Phi^T Phi + ridge I)^-1 Phi^T y."""
    phi = basis(z, n_basis, width)
    return np.linalg.solve(phi.T @ phi + ridge * np.eye(n_basis), phi.T @ np.asarray(y, dtype=float))


def fit_promp(
    demos: Sequence[tuple[np.ndarray, np.ndarray]], n_basis: int = 5, width: float = 0.04, ridge: float = 1e-12
) -> ProMP:
    """Fit a ProMP to demonstrations given as (phase z, values y) pairs.

    Each demonstration's weights come from ridge regression; the weight distribution is their
    maximum-likelihood Gaussian (sample mean and biased covariance: zero for one
    demonstration); the observation noise is the mean squared residual.
    """
    if not demos:
        raise ValueError("fit_promp needs at least one demonstration")
    weights = np.array([fit_weights(z, y, n_basis, width, ridge) for z, y in demos])
    mean_w = weights.mean(axis=0)
    centred = weights - mean_w
    cov_w = centred.T @ centred / len(weights)
    residuals = np.concatenate([basis(z, n_basis, width) @ w - y for (z, y), w in zip(demos, weights, strict=True)])
    return ProMP(n_basis, width, mean_w, cov_w, float(np.mean(residuals**2)))
