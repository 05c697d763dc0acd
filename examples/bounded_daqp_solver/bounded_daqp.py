"""An example QP-solver plugin that lives outside bench: DAQP with a bound on its iterations.

Use it without touching bench (from the repository root)::

    PYTHONPATH=examples/bounded_daqp_solver python -m bench solver=bounded_daqp \
        'hydra.searchpath=[file://examples/bounded_daqp_solver/conf]'

The QP-solver contract (docs/plugins.md): ``solve(P, q, G, h, A, b, lb, ub, initvals=None)``
returns the minimizer of ½ xᵀP x + qᵀx s.t. G x ≤ h, A x = b, lb ≤ x ≤ ub (any block None), or
None when it fails; ``solve_ranged(P, q, C, lo, hi)`` (lo ≤ C x ≤ hi) is optional, and the
cascade prefers it. A QP this solver fails (here: DAQP ran out of iterations) goes to the
controller's fallback solver (``controller.fallback``) and counts in the roll-out's
``qp_fallbacks``.

It wraps bench's `DaqpSolver` and counts its calls and failures (``calls``, ``failures``);
every ``log_every`` calls it logs them (INFO, in the run's log and on the console).
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from bench.controller.qp import DaqpSolver

log = logging.getLogger(__name__)


class BoundedDaqpSolver:
    """DAQP stopped after `iter_limit` active-set iterations (DAQP's own setting).

    Args:
        iter_limit: DAQP's iteration bound per QP.
        log_every: log the counts every this many calls (0: never).
        options: other DAQP settings (e.g. ``primal_tol``).
    """

    name = "bounded_daqp"

    def __init__(self, iter_limit: int = 100, log_every: int = 100, **options: Any) -> None:
        self.daqp = DaqpSolver(iter_limit=int(iter_limit), **options)
        self.log_every = int(log_every)
        self.calls = 0
        self.failures = 0

    def solve(self, P: np.ndarray, q: np.ndarray, G: np.ndarray | None = None, h: np.ndarray | None = None,
              A: np.ndarray | None = None, b: np.ndarray | None = None, lb: np.ndarray | None = None,
              ub: np.ndarray | None = None, initvals: np.ndarray | None = None) -> np.ndarray | None:
        return self._count(self.daqp.solve(P, q, G, h, A, b, lb, ub, initvals))

    def solve_ranged(self, P: np.ndarray, q: np.ndarray, C: np.ndarray, lo: np.ndarray,
                     hi: np.ndarray) -> np.ndarray | None:
        return self._count(self.daqp.solve_ranged(P, q, C, lo, hi))

    def _count(self, x: np.ndarray | None) -> np.ndarray | None:
        self.calls += 1
        self.failures += x is None
        if self.log_every and self.calls % self.log_every == 0:
            log.info("%s: %d QPs, %d failed", self.name, self.calls, self.failures)
        return x
