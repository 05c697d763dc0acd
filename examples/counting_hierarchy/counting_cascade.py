"""An example hierarchy solver that lives outside bench: the damped cascade, counting its work.

Use it without touching bench (from the repository root)::

    PYTHONPATH=examples/counting_hierarchy python -m bench controller=counting_cascade \
        'hydra.searchpath=[file://examples/counting_hierarchy/conf]'

The hierarchy contract (`bench.controller.hierarchy.Hierarchy`, docs/plugins.md): a class built
with ``n`` (the velocity's size) and ``regularization`` (the controller's damping) plus its own
keys, with ``solve(levels, rows) -> x`` (n,) — the strict hierarchy's solution, or a `QPError`
naming the level — and an integer ``fallbacks`` (levels its QP backend failed and a fallback
solved; the roll-out reports it as ``qp_fallbacks``).

This one delegates to bench's `Cascade` (so x is the default's, bit for bit) and counts the
control steps it solved and the levels that needed a QP; every ``log_every`` solves it logs them
(INFO, in the run's log and on the console).
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from bench.controller.cascade import CLOSED_FORM, SKIPPED, Cascade
from bench.controller.hierarchy import Levels, Rows

log = logging.getLogger(__name__)


class CountingCascade:
    """`Cascade` with counters: ``calls`` (solves) and ``qp_levels`` (levels solved by a QP).

    Args:
        n, regularization: from the controller (velocity size; damping ε of every level).
        solver: the QP backend of the levels (any object of the QP-solver seam).
        fallback: the solver for the levels `solver` fails (None: none).
        log_every: log the counters every this many solves (0: never).
        options: other `Cascade` keywords (``rank_tol``, ``feasibility_tol``, ...).
    """

    def __init__(self, n: int, regularization: float, solver: Any, fallback: Any = None, log_every: int = 0,
                 **options: Any) -> None:
        self.cascade = Cascade(n, solver, regularization=regularization, fallback=fallback, **options)
        self.log_every = int(log_every)
        self.calls = 0
        self.qp_levels = 0

    @property
    def fallbacks(self) -> int:
        return self.cascade.fallbacks

    def solve(self, levels: Levels, rows: Rows) -> np.ndarray:
        x = self.cascade.solve(levels, rows)
        self.calls += 1
        self.qp_levels += sum(path not in (CLOSED_FORM, SKIPPED) for path in self.cascade.last_paths)
        if self.log_every and self.calls % self.log_every == 0:
            log.info("counting_cascade: %d solves, %d levels by QP, %d fell back", self.calls, self.qp_levels,
                     self.fallbacks)
        return x
