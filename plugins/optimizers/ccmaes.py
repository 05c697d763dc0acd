"""(1+1)-CMA-ES with constrained covariance adaptation (CCMA-ES) as a bench plugin.

D. V. Arnold and N. Hansen, "A (1+1)-CMA-ES for constrained optimisation", GECCO 2012,
on top of the Cholesky (1+1)-CMA-ES (Igel, Suttorp, Hansen 2006) with the active
covariance update of Arnold and Hansen (GECCO 2010). One offspring per iteration::

    y = x + sigma * A z,   z ~ N(0, I)

- y violates the constraints j in V: each violated constraint's vector fades towards the
  step, ``v_j <- (1 - c_c) v_j + c_c A z``, and A shrinks the variance along it,
  ``A <- A - beta/|V| sum_j v_j w_j^T / (w_j^T w_j)`` with ``w_j = A^-1 v_j``;
  x, sigma, s and P_succ are unchanged.
- y feasible: ``P_succ <- (1 - c_p) P_succ + c_p [f(y) <= f(x)]``,
  ``sigma <- sigma exp((P_succ - P_target) / (d (1 - P_target)))``. On success ``x <- y``,
  ``s <- (1 - c) s + sqrt(c (2 - c)) A z``, ``w = A^-1 s``,
  ``A <- sqrt(1 - c+) A + sqrt(1 - c+)/|w|^2 (sqrt(1 + c+ |w|^2/(1 - c+)) - 1) s w^T``.
  If y is worse than its fifth-order ancestor (the parent five successful steps back), the
  active update ``A <- sqrt(1 + c-) A + sqrt(1 + c-)/|z|^2 (sqrt(1 - c- |z|^2/(1 + c-)) - 1)
  A z z^T``.

Constants for n variables: ``d = 1 + n/2, c = 2/(n+2), c_p = 1/12, P_target = 2/11,
c+ = 2/(n^2+6), c- = 0.4/(n^1.6+1), c_c = 1/(n+2), beta = 0.1/(n+2)``. Start state
(as in the authors' lab's C++ version used by Gomes et al.): ``P_succ = P_target, s = 0,
v_j = 0, A = diag(upper - lower)``, so ``sigma`` is in units of each variable's bound range
(sigma = 0.1: a tenth of the range).

Implementation choices:

- Bounds are constraints known for free: a sample outside them is rejected without a
  roll-out, as a violation of one extra constraint per violated bound (lower bound of
  variable k = index ``n_constraints + k``, upper bound = ``n_constraints + n + k``, each with
  its own vector v), so the covariance also learns to avoid the box's faces.
- The active update's ``c-`` is capped at ``1/(2|z|^2 - 1)`` (as DEAP's implementation of
  the same rule does): then ``c- |z|^2/(1 + c-) <= 1/2`` and the square root's argument stays
  ``>= 1/2 > 0``, so A stays non-singular.
- Stopping: after ``budget`` calls of ``problem.evaluate`` (the first one is x0, which bench
  answers from memory); free bound rejections do not count, so the number of samples is
  capped at ``max_samples_factor * budget`` to guarantee the run ends.

``minimize`` returns None (budget used), ``"infeasible_start"`` (x0 violates a constraint:
the algorithm cannot start, the paper's "//"), ``"sample_limit"`` (the sample cap was hit) or
``"numerical_failure"`` (A became singular or sigma non-finite).
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from bench.errors import BenchError


def _feasible(g: np.ndarray) -> bool:
    return bool(np.all(g <= 0.0))  # NaN margins count as violated


class CCMAES:
    """(1+1)-CMA-ES with constrained covariance adaptation (Arnold & Hansen 2012).

    Args:
        budget: maximum number of ``problem.evaluate`` calls, the x0 call included.
        sigma: initial step size in units of the bound range (A starts as
            ``diag(upper - lower)``); the paper uses 0.1.
        max_samples_factor: at most ``max_samples_factor * budget`` samples are drawn,
            bound rejections included.
    """

    def __init__(self, budget: int, sigma: float = 0.1, max_samples_factor: int = 100) -> None:
        if not (isinstance(sigma, (int, float)) and math.isfinite(sigma) and sigma > 0):
            raise BenchError(f"optimizer.sigma: expected a positive number, got {sigma!r}")
        if not (isinstance(max_samples_factor, int) and max_samples_factor >= 1):
            raise BenchError(f"optimizer.max_samples_factor: expected an integer >= 1, got {max_samples_factor!r}")
        self.budget = budget
        self.sigma = float(sigma)
        self.max_samples_factor = max_samples_factor

    def minimize(self, problem: Any, seed: int) -> str | None:
        """Minimize ``problem.evaluate(x).f`` subject to ``.g <= 0`` and the bounds from x0."""
        n, m = int(problem.dim), int(problem.n_constraints)
        lower = np.asarray(problem.lower, dtype=float)
        upper = np.asarray(problem.upper, dtype=float)
        if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
            raise BenchError("optimizer=ccmaes: needs finite problem bounds (A starts as diag(upper - lower))")
        budget = int(self.budget)
        if budget < 1:
            return None

        # Constants (Arnold & Hansen, "A (1+1)-CMA-ES for constrained optimisation", GECCO 2012).
        d = 1.0 + n / 2.0
        c = 2.0 / (n + 2.0)
        c_p = 1.0 / 12.0
        p_target = 2.0 / 11.0
        c_plus = 2.0 / (n**2 + 6.0)
        c_minus = 0.4 / (n**1.6 + 1.0)
        c_c = 1.0 / (n + 2.0)
        beta = 0.1 / (n + 2.0)

        rng = np.random.default_rng(seed)
        x = np.array(problem.x0, dtype=float)
        ev = problem.evaluate(x)  # bench answers x0 from memory: no extra roll-out
        calls = 1
        g0 = np.asarray(ev.g, dtype=float)
        if not _feasible(g0) or np.any(x < lower) or np.any(x > upper):
            return "infeasible_start"
        fx = float(ev.f)

        sigma = self.sigma
        A = np.diag(upper - lower)
        p_succ = p_target
        s = np.zeros(n)
        v = np.zeros((m + 2 * n, n))  # constraint vectors: g_j, then lower bounds, then upper
        lineage = deque([fx], maxlen=5)  # f of the current parent and its 4 predecessors
        max_samples = self.max_samples_factor * budget
        samples = 0

        while calls < budget:
            if samples >= max_samples:
                return "sample_limit"
            samples += 1
            z = rng.standard_normal(n)
            Az = A @ z
            y = x + sigma * Az

            lo, hi = np.flatnonzero(y < lower), np.flatnonzero(y > upper)
            if lo.size or hi.size:
                violated = np.concatenate([m + lo, m + n + hi])  # free: no roll-out
            else:
                ev = problem.evaluate(y)
                calls += 1
                g = np.asarray(ev.g, dtype=float)
                violated = np.flatnonzero(~(g <= 0.0))

            try:
                if violated.size:
                    v[violated] = (1.0 - c_c) * v[violated] + c_c * Az
                    W = np.linalg.solve(A, v[violated].T)  # columns w_j = A^-1 v_j (old A)
                    update = v[violated].T @ (W / np.sum(W * W, axis=0)).T
                    A = A - (beta / violated.size) * update
                    continue

                fy = float(ev.f)
                success = fy <= fx
                p_succ = (1.0 - c_p) * p_succ + c_p * float(success)
                sigma *= math.exp((p_succ - p_target) / (d * (1.0 - p_target)))
                if success:
                    x, fx = y, fy
                    s = (1.0 - c) * s + math.sqrt(c * (2.0 - c)) * Az
                    w = np.linalg.solve(A, s)
                    ww = float(w @ w)
                    a = math.sqrt(1.0 - c_plus)
                    A = a * A + (a / ww) * (math.sqrt(1.0 + c_plus * ww / (1.0 - c_plus)) - 1.0) * np.outer(s, w)
                    lineage.append(fx)
                elif len(lineage) == 5 and fy > lineage[0]:
                    zz = float(z @ z)
                    cm = c_minus if 2.0 * zz <= 1.0 else min(c_minus, 1.0 / (2.0 * zz - 1.0))
                    a = math.sqrt(1.0 + cm)
                    A = a * A + (a / zz) * (math.sqrt(1.0 - cm * zz / (1.0 + cm)) - 1.0) * np.outer(Az, z)
            except np.linalg.LinAlgError:
                return "numerical_failure"
            if not (math.isfinite(sigma) and sigma > 0.0 and np.all(np.isfinite(A))):
                return "numerical_failure"
        return None
