"""pycma's constrained CMA-ES (augmented Lagrangian) as an extra bench baseline.

The (mu/mu_w, lambda)-CMA-ES of Hansen (pycma, https://github.com/CMA-ES/pycma) minimizing
``cma.ConstrainedFitnessAL``: ``f(x) + sum_i (lam_i g_i + mu_i g_i^2 / 2)`` with the
multipliers adapted after every generation (Atamna, Auger, Hansen, "Augmented Lagrangian
constraint handling for CMA-ES -- case of a single linear constraint", PPSN 2016; Dufosse and
Hansen, GECCO 2021). Unlike CCMA-ES it can start from an infeasible x0. The bounds go to
pycma's own bound handling (``BoundTransform``: every evaluated point is inside them).

Units: ``sigma0`` is, like CCMA-ES's sigma, a fraction of each variable's bound range
(pycma's ``CMA_stds`` is set to ``upper - lower`` unless given in the options).
"""

from __future__ import annotations

import contextlib
import os
import warnings
from collections.abc import Iterator
from typing import Any

import numpy as np

from bench.errors import BenchError


class _OutOfBudget(Exception):
    """Internal: the next evaluation would exceed the budget."""


@contextlib.contextmanager
def _no_stray_output_folder() -> Iterator[None]:
    """Undo pycma's one side effect on the working directory.

    pycma's augmented Lagrangian builds its loggers (when it first sees the dimension)
    before ``logging=False`` applies, which creates an empty ``outcmaes/`` folder in the
    current directory. Remove it afterwards if this run created it and it is still empty;
    never touch a folder that holds files.
    """
    folder = os.path.abspath("outcmaes")
    existed = os.path.isdir(folder)
    with warnings.catch_warnings():
        # pycma warns once that the optional `moarchiving` package (convergence tracking of
        # the constraint archive) is missing; it is not needed here.
        warnings.filterwarnings("ignore", message=".*moarchiving.*")
        try:
            yield
        finally:
            if not existed and os.path.isdir(folder):
                try:
                    os.rmdir(folder)  # fails, harmlessly, if anything was written into it
                except OSError:
                    pass


class PyCMA:
    """CMA-ES with augmented-Lagrangian constraint handling (pycma).

    Args:
        budget: maximum number of ``problem.evaluate`` calls.
        sigma0: initial step size as a fraction of each variable's bound range.
        **options: pycma options (``cma.CMAOptions``), e.g. ``popsize: 12``, ``tolfun: 1e-9``;
            ``bounds``, ``seed`` and ``maxfevals`` are set by the plugin.

    ``minimize`` returns None when the budget is used or one of pycma's termination
    criteria fires (no restarts); the generation that would cross the budget is evaluated
    only up to the budget. The seed goes to pycma's ``seed`` option as ``seed + 1`` (pycma
    reads 0 as "seed from the clock"); pycma reseeds numpy's global generator with it.
    """

    _RESERVED = ("bounds", "seed", "maxfevals")

    def __init__(self, budget: int, sigma0: float = 0.1, **options: Any) -> None:
        import cma

        if not (isinstance(sigma0, (int, float)) and np.isfinite(sigma0) and sigma0 > 0):
            raise BenchError(f"optimizer.sigma0: expected a positive number, got {sigma0!r}")
        known = set(cma.CMAOptions().keys())
        for key in options:
            if key in self._RESERVED:
                raise BenchError(f"optimizer.{key}: set by the plugin from the problem, the seed and optimizer.budget")
            if key not in known:
                raise BenchError(f"optimizer.{key}: not a pycma option (see cma.CMAOptions())")
        self.budget = budget
        self.sigma0 = float(sigma0)
        self.options = dict(options)

    def minimize(self, problem: Any, seed: int) -> str | None:
        """Run CMA-ES from ``problem.x0`` on the augmented Lagrangian of ``problem``."""
        import cma

        m = int(problem.n_constraints)
        lower = np.asarray(problem.lower, dtype=float)
        upper = np.asarray(problem.upper, dtype=float)
        x0 = np.asarray(problem.x0, dtype=float)
        budget = int(self.budget)

        opts: dict[str, Any] = {
            "bounds": [[None if not np.isfinite(v) else float(v) for v in lower],
                       [None if not np.isfinite(v) else float(v) for v in upper]],
            "seed": int(seed) % (2**32 - 2) + 1,
            "maxfevals": budget,
            "verbose": -9,
            "verb_log": 0,  # no outcmaes/ files
            "verb_disp": 0,
        }
        span = upper - lower
        if np.all(np.isfinite(span)) and np.all(span > 0):
            opts["CMA_stds"] = span.tolist()
        opts.update(self.options)

        # pycma's constrained fitness asks for f and for g separately at the same x: cache the
        # last point so that both cost one problem.evaluate.
        last: dict[str, Any] = {"key": None, "ev": None}
        calls = [0]

        def at(x: np.ndarray):
            xa = np.asarray(x, dtype=float)
            key = xa.tobytes()
            if key != last["key"]:
                if calls[0] >= budget:
                    raise _OutOfBudget
                calls[0] += 1
                last["ev"] = problem.evaluate(xa.copy())
                last["key"] = key
            return last["ev"]

        def f(x: np.ndarray) -> float:
            val = float(at(x).f)
            return val if np.isfinite(val) else float(np.finfo(float).max) ** 0.5

        def g(x: np.ndarray) -> list[float]:
            gv = np.asarray(at(x).g, dtype=float)
            return np.where(np.isnan(gv), 1e150, gv).tolist()  # NaN margin = violated

        with _no_stray_output_folder():
            # cma is untyped: an augmented-Lagrangian fitness (with .update) or the plain f
            fitness: Any = cma.ConstrainedFitnessAL(f, g, logging=False) if m else f
            es = cma.CMAEvolutionStrategy(x0.tolist(), self.sigma0, opts)
            try:
                while not es.stop():
                    X = es.ask()
                    values = [fitness(xi) for xi in X]
                    es.tell(X, values)
                    if m:
                        fitness.update(es)
            except _OutOfBudget:
                pass  # the last generation was evaluated up to the budget
        return None
