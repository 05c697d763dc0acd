"""NLopt's derivative-free constrained optimizers (COBYLA, AGS) as a bench plugin.

- ``LN_COBYLA``: Powell's Constrained Optimization BY Linear Approximations (local,
  deterministic); inequality constraints ``g <= 0`` and bounds. NLopt's default initial step
  (about a quarter of the bound range, by NLopt's heuristic) is kept.
- ``GN_AGS``: Sovrasov's adaptive global search along a Hilbert-curve evolvent (global,
  deterministic; Lipschitz-based). At most 10 variables and 10 inequality constraints,
  finite bounds required, **x0 is not used** (the search starts from the curve), and each
  trial checks the constraints one by one before the objective. bench has already simulated
  x0, so the run's best point includes it even when AGS never beats it (Table II's AGS rows).

The paper (Gomes et al., Sec. IV-B) uses NLopt's default settings, i.e. no stopping rule but
``maxeval`` (= ``budget``). Reference: S. G. Johnson, The NLopt nonlinear-optimization
package, https://github.com/stevengj/nlopt ; Powell (1994); Sovrasov, Gergel (2017).
"""

from __future__ import annotations

from typing import Any

import nlopt
import numpy as np

from bench.errors import BenchError

_ALGORITHMS = {"LN_COBYLA": nlopt.LN_COBYLA, "GN_AGS": nlopt.GN_AGS}


class _OutOfBudget(Exception):
    """Internal: NLopt asked for a point beyond the budget (AGS may overshoot maxeval by 2)."""


class _NonFinitePoint(Exception):
    """Internal: NLopt proposed a NaN/inf point (COBYLA does so once its trust region has
    shrunk to nothing with NLopt's default zero tolerances): treated as a round-off stop."""


class NLopt:
    """COBYLA or AGS from NLopt, with NLopt's default settings.

    Args:
        algorithm: ``"LN_COBYLA"`` or ``"GN_AGS"``.
        budget: maximum number of ``problem.evaluate`` calls (NLopt's ``maxeval``).
        **options: extra NLopt settings, each applied as ``opt.set_<name>(value)`` (e.g.
            ``xtol_rel: 1e-6``, ``initial_step: 0.05``, ``stopval: 0``); a name NLopt has no
            setter for is an error (``set_param`` would silently accept a typo).

    ``minimize`` returns None after a normal NLopt stop (maxeval, xtol, ftol, ...), or one of
    ``"roundoff_limited"`` (NLopt's RoundoffLimited, or a NaN point proposed by COBYLA after
    convergence -- it is not passed to the problem), ``"forced_stop"``, ``"nlopt_failure"``
    (AGS found no feasible point, or NLopt failed internally); bench's best point is valid
    in every case.
    """

    def __init__(self, algorithm: str, budget: int, **options: Any) -> None:
        if algorithm not in _ALGORITHMS:
            raise BenchError(
                f"optimizer.algorithm: expected one of {sorted(_ALGORITHMS)}, got {algorithm!r}"
            )
        self.algorithm = algorithm
        self.budget = budget
        self.options = dict(options)

    def _build(self, problem: Any, lower: np.ndarray, upper: np.ndarray) -> nlopt.opt:
        n, m = int(problem.dim), int(problem.n_constraints)
        if self.algorithm == "GN_AGS":
            if n > 10 or m > 10:
                raise BenchError(
                    f"optimizer.algorithm=GN_AGS: at most 10 variables and 10 constraints, got {n} and {m}"
                )
            if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
                raise BenchError("optimizer.algorithm=GN_AGS: needs finite problem bounds")
        opt = nlopt.opt(_ALGORITHMS[self.algorithm], n)
        opt.set_lower_bounds(lower)
        opt.set_upper_bounds(upper)
        opt.set_maxeval(int(self.budget))
        for name, value in self.options.items():
            setter = getattr(opt, f"set_{name}", None)
            if name in ("maxeval", "lower_bounds", "upper_bounds"):
                raise BenchError(f"optimizer.{name}: set by bench (use optimizer.budget and the problem's bounds)")
            if setter is None or name in ("min_objective", "max_objective", "param", "local_optimizer"):
                raise BenchError(
                    f"optimizer.{name}: not an NLopt setting "
                    "(expected e.g. xtol_rel, ftol_rel, initial_step, stopval, maxtime)"
                )
            try:
                setter(value)
            except (TypeError, ValueError, nlopt.invalid_argument) as e:
                raise BenchError(f"optimizer.{name}: NLopt rejected {value!r} ({e})") from None
        return opt

    def minimize(self, problem: Any, seed: int) -> str | None:
        """Run NLopt on ``problem`` from ``problem.x0`` with at most ``budget`` evaluations."""
        lower = np.asarray(problem.lower, dtype=float)
        upper = np.asarray(problem.upper, dtype=float)
        x0 = np.asarray(problem.x0, dtype=float)
        m = int(problem.n_constraints)
        nlopt.srand(int(seed))  # neither algorithm is randomised; kept for uniformity
        opt = self._build(problem, lower, upper)

        # NLopt asks for f and for the constraints in separate callbacks (AGS: constraints
        # first, the objective only where they hold). One roll-out gives both, so cache the
        # last point: f and every g_j at one x cost one problem.evaluate.
        last: dict[str, Any] = {"key": None, "ev": None}
        calls = [0]

        def at(x: np.ndarray):
            key = x.tobytes()
            if key != last["key"]:
                if not np.all(np.isfinite(x)):
                    raise _NonFinitePoint
                if calls[0] >= self.budget:
                    raise _OutOfBudget
                calls[0] += 1
                last["ev"] = problem.evaluate(x.copy())
                last["key"] = key
            return last["ev"]

        def objective(x: np.ndarray, grad: np.ndarray) -> float:
            f = float(at(x).f)
            return f if np.isfinite(f) else float(np.finfo(float).max)  # NLopt needs a number

        def margins(x: np.ndarray) -> np.ndarray:
            g = np.asarray(at(x).g, dtype=float)
            return np.where(np.isnan(g), np.finfo(float).max, g)  # NaN margin = violated

        if m:
            if self.algorithm == "GN_AGS":
                # AGS accepts only scalar constraints (a vector constraint is INVALID_ARGS).
                for j in range(m):
                    opt.add_inequality_constraint(lambda x, grad, j=j: float(margins(x)[j]), 0.0)
            else:
                def mconstraint(result: np.ndarray, x: np.ndarray, grad: np.ndarray) -> None:
                    result[:] = margins(x)

                opt.add_inequality_mconstraint(mconstraint, np.zeros(m))
        opt.set_min_objective(objective)

        # NLopt requires x0 within bounds; bench guarantees it, the clip guards round-off.
        start = np.clip(x0, lower, upper)
        try:
            opt.optimize(start)
        except _OutOfBudget:
            return None
        except (nlopt.RoundoffLimited, nlopt.roundoff_limited, _NonFinitePoint):
            return "roundoff_limited"
        except (nlopt.ForcedStop, nlopt.forced_stop):
            return "forced_stop"
        except nlopt.invalid_argument as e:
            raise BenchError(
                f"optimizer.algorithm={self.algorithm}: NLopt rejected the problem ({e or 'invalid arguments'})"
            ) from None
        except nlopt.runtime_error:
            return "nlopt_failure"
        # Anything else (bench's BudgetExhausted, a BenchError, a roll-out crash) propagates:
        # NLopt's Python wrapper stops and re-raises the callback's own exception.
        return None
