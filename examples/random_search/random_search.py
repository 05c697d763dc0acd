"""An example optimizer plugin that lives outside bench: uniform random search.

Use it without touching bench::

    PYTHONPATH=examples/random_search python -m bench optimizer=random_search \
        'hydra.searchpath=[file://examples/random_search/conf]'

It follows the optimizer contract of docs/plugins.md: built from its YAML file alone, it calls
``problem.evaluate`` at most ``budget`` times and uses only ``dim``, ``lower``, ``upper`` and
``evaluate``. bench records every point and reports the best feasible one (x0 included).
"""

from __future__ import annotations

from typing import Any

import numpy as np


class RandomSearch:
    """Uniform random search in the bounds.

    Args:
        budget: number of points to evaluate.
    """

    def __init__(self, budget: int) -> None:
        self.budget = budget

    def minimize(self, problem: Any, seed: int) -> None:
        """Evaluate ``budget`` points drawn uniformly in ``[lower, upper]``."""
        rng = np.random.default_rng(seed)
        for _ in range(self.budget):
            problem.evaluate(rng.uniform(problem.lower, problem.upper))
