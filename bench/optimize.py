"""The bench side of the optimizer plugin contract.

An optimizer plugin (see ``docs/optimizers.md``) is a class built from
``conf/optimizer/<name>.yaml`` whose ``minimize(problem, seed)`` calls ``problem.evaluate(x)``
at most ``budget`` times. Everything else -- recording every roll-out, answering repeated
points from memory, enforcing the budget, picking the best point -- is done here, so that a
plugin needs to know nothing about bench and every optimizer is measured the same way.

Public API
----------
- `Evaluation`: what a black box returns for one point (cost ``f``, constraint margins ``g``,
  feasible where every ``g_j <= 0``, free-form ``info`` such as a failure reason).
- `BlackBox`: the protocol of the problem being optimized (the robot roll-out, a test problem).
- `EvaluationRecord`: one simulated point of a run.
- `RecordedProblem`: wraps a black box; memo, history, best point, budget enforcement.
- `ProblemView`: what the optimizer is handed -- exactly the contract's attributes.
- `BudgetExhausted`: raised by the optimizer's ``budget + 1``-th call; caught by the runner.
- `RunResult`: the outcome of one run (``to_json_dict()``, ``history_frame()``).
- `run_optimizer(optimizer, blackbox, seed, budget, on_evaluation=None) -> RunResult`.

Conventions (documented in ``docs/optimizers.md``)
-------------------------------------------------
- ``n_evaluations`` counts simulated roll-outs, x0 included (at most ``budget + 1``); the
  budget counts the optimizer's ``evaluate`` calls, memo hits included.
- A record is *feasible* when every ``g_j <= 0``, ``f`` is not NaN and ``lower <= x <= upper``.
  Points outside the bounds are still passed to the black box (it decides what happens: the
  contract lets an optimizer probe anywhere and the black box may have a meaningful answer),
  but bench never reports one as a feasible best point, because the bounds (Eq. 14 of the
  paper) are part of the problem's constraints.
- When no feasible point was seen, the "best" point is the least infeasible one (in bounds
  first, then the smallest ``max_j g_j``, then the smallest ``f``, then the earliest), reported
  with ``feasible_best = False``, so a table can print "/" and a figure can still show how
  close a run came.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from numbers import Integral
from typing import Any, Protocol, TypeGuard, cast

import numpy as np

from bench.errors import BenchError

__all__ = [
    "BlackBox",
    "BudgetExhausted",
    "Evaluation",
    "EvaluationRecord",
    "ProblemView",
    "RecordedProblem",
    "RunResult",
    "run_optimizer",
]


class BudgetExhausted(Exception):
    """The optimizer asked for more than ``budget`` evaluations.

    Raised by `RecordedProblem.evaluate` on the optimizer's ``budget + 1``-th call and caught
    by `run_optimizer` (status ``"budget_exhausted"``). A plugin need not catch it; a plugin
    that wraps a C library must let it propagate.
    """


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Evaluation:
    """The answer of a black box for one point.

    Attributes:
        f: cost (for the robot, Eq. 13 of the paper, dimensionless).
        g: constraint margins, shape ``(n_constraints,)``; the point is feasible where every
            ``g_j <= 0`` (a NaN margin counts as violated).
        info: free-form details, e.g. ``{"reason": "fell at t=2.1 s"}`` for a failed roll-out.
    """

    f: float
    g: np.ndarray
    info: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        # Normalise once so that the memo can hand the same object out safely: a float cost
        # and a read-only float64 vector that an optimizer cannot corrupt in place.
        object.__setattr__(self, "f", float(self.f))
        g = np.array(self.g, dtype=np.float64).reshape(-1)
        object.__setattr__(self, "g", _readonly(g))
        object.__setattr__(self, "info", dict(self.info or {}))

    @property
    def feasible(self) -> bool:
        """True where every constraint margin is ``<= 0`` (NaN counts as violated)."""
        return bool(np.all(self.g <= 0.0))


class BlackBox(Protocol):
    """The problem bench optimizes (the robot roll-out, or a test problem).

    Attributes:
        dim: number of decision variables (10 ProMP weights for the robot).
        n_constraints: number of constraint margins returned by `evaluate`.
        lower, upper: bounds, shape ``(dim,)``.
        x0: the initial point, shape ``(dim,)``, inside the bounds.

    Optionally ``constraint_names: tuple[str, ...]`` (length ``n_constraints``) names the
    margins for tables and `RunResult.history_frame` (``g_<name>`` columns, else ``g_<j>``).
    """

    dim: int
    n_constraints: int
    lower: np.ndarray
    upper: np.ndarray
    x0: np.ndarray

    def evaluate(self, x: np.ndarray) -> Evaluation:
        """Simulate one point; an object with ``.f`` and ``.g`` (``.info`` optional)."""
        ...


@dataclass(frozen=True)
class EvaluationRecord:
    """One simulated point of a run.

    Attributes:
        index: roll-out number, 0 for x0 (evaluated by bench before the optimizer starts).
        x: the point, read-only float64 array.
        f: cost.
        g: constraint margins, read-only.
        feasible: every ``g_j <= 0``, ``f`` not NaN and ``lower <= x <= upper``.
        wall_s: wall-clock seconds of this roll-out.
        call: the optimizer's ``evaluate`` call that caused the roll-out (0 for x0).
        in_bounds: ``lower <= x <= upper``.
        info: the black box's ``info`` dict (e.g. a failure reason).
    """

    index: int
    x: np.ndarray
    f: float
    g: np.ndarray
    feasible: bool
    wall_s: float
    call: int
    in_bounds: bool = True
    info: dict = field(default_factory=dict)

    @property
    def max_violation(self) -> float:
        """``max_j g_j`` (NaN counts as +inf, no constraint counts as -inf)."""
        if self.g.size == 0:
            return -math.inf
        return float(np.max(np.where(np.isnan(self.g), np.inf, self.g)))


def _rank_key(r: EvaluationRecord) -> tuple:
    """Order records best first: feasible by f; else least infeasible (see module doc)."""
    f = math.inf if math.isnan(r.f) else r.f
    if r.feasible:
        return (0, 0, 0.0, f, r.index)
    return (1, 0 if r.in_bounds else 1, r.max_violation, f, r.index)


def _as_vector(value: Any, n: int, what: str) -> np.ndarray:
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise BenchError(f"{what}: expected {n} numbers, got {value!r} ({e})") from None
    if a.shape != (n,):
        raise BenchError(f"{what}: expected shape ({n},), got shape {a.shape}")
    return a


class RecordedProblem:
    """A black box wrapped with a memo, a history, the best point and a budget.

    The optimizer never sees this object directly: it gets `view` (a `ProblemView`), which has
    exactly the contract's attributes (``dim, n_constraints, lower, upper, x0, evaluate``).
    The remaining attributes are for bench (the runner, tables, tests).

    Args:
        blackbox: the problem (see `BlackBox`).
        budget: maximum number of optimizer ``evaluate`` calls (memo hits count).
        on_evaluation: called with each new `EvaluationRecord` (progress display).
    """

    def __init__(
        self,
        blackbox: BlackBox,
        budget: int,
        on_evaluation: Callable[[EvaluationRecord], None] | None = None,
    ) -> None:
        self._bb = blackbox
        dim = getattr(blackbox, "dim", None)
        m = getattr(blackbox, "n_constraints", None)
        if not _is_int(dim) or dim < 1:
            raise BenchError(f"problem.dim: expected a positive integer, got {dim!r}")
        if not _is_int(m) or m < 0:
            raise BenchError(f"problem.n_constraints: expected an integer >= 0, got {m!r}")
        self.dim: int = int(dim)
        self.n_constraints: int = int(m)
        self.lower: np.ndarray = _readonly(_as_vector(blackbox.lower, self.dim, "problem.lower"))
        self.upper: np.ndarray = _readonly(_as_vector(blackbox.upper, self.dim, "problem.upper"))
        self.x0: np.ndarray = _readonly(_as_vector(blackbox.x0, self.dim, "problem.x0"))
        bad = np.flatnonzero(np.isnan(self.lower) | np.isnan(self.upper) | (self.lower > self.upper))
        if bad.size:
            raise BenchError(f"problem bounds: need lower <= upper, violated at coordinate(s) {bad.tolist()}")
        names = getattr(blackbox, "constraint_names", None)
        if names is not None:
            names = tuple(str(n) for n in names)
            if len(names) != self.n_constraints:
                raise BenchError(
                    f"problem.constraint_names: expected {self.n_constraints} names, got {len(names)}"
                )
        self.constraint_names: tuple[str, ...] | None = names
        self.budget: int = int(budget)
        self.on_evaluation = on_evaluation
        self.history: list[EvaluationRecord] = []
        self.n_calls: int = 0  # optimizer evaluate() calls, memo hits included
        self.exhausted: bool = False  # the optimizer hit the budget at least once
        self._memo: dict[bytes, Evaluation] = {}
        self._best: EvaluationRecord | None = None
        self.view = ProblemView(self)

    # ----------------------------------------------------------------- bench side
    @property
    def n_evaluations(self) -> int:
        """Number of roll-outs simulated (x0 included)."""
        return len(self.history)

    @property
    def best(self) -> EvaluationRecord | None:
        """The best feasible record seen, x0 included; else the least infeasible one."""
        return self._best

    def evaluate_initial(self) -> Evaluation:
        """Simulate x0 (bench's own roll-out, not an optimizer call)."""
        return self._lookup_or_simulate(self.x0, call=0)

    # ------------------------------------------------------------ optimizer side
    def evaluate(self, x: Any) -> Evaluation:
        """The optimizer's evaluation: validated, budgeted, memoised, recorded."""
        xa = self._validate_x(x)
        if self.n_calls >= self.budget:
            self.exhausted = True
            raise BudgetExhausted(f"optimizer.budget={self.budget} evaluations used")
        self.n_calls += 1
        return self._lookup_or_simulate(xa, call=self.n_calls)

    def _validate_x(self, x: Any) -> np.ndarray:
        try:
            xa = np.array(x, dtype=np.float64)
        except (TypeError, ValueError):
            raise BenchError(f"optimizer passed a non-numeric x to problem.evaluate: {x!r}") from None
        if xa.shape != (self.dim,):
            raise BenchError(
                f"optimizer passed x of shape {xa.shape} to problem.evaluate; expected ({self.dim},)"
            )
        if not np.all(np.isfinite(xa)):
            raise BenchError(f"optimizer passed a non-finite x to problem.evaluate: {xa.tolist()}")
        return xa

    @staticmethod
    def _coerce(raw: Any) -> Evaluation:
        if isinstance(raw, Evaluation):
            return raw
        try:
            # a missing info (None) becomes {} in Evaluation.__post_init__
            return Evaluation(raw.f, raw.g, cast(dict, getattr(raw, "info", None)))
        except (AttributeError, TypeError, ValueError) as e:
            raise BenchError(
                f"problem.evaluate returned {type(raw).__name__};"
                f" expected an object with a float .f and an array .g ({e})"
            ) from None

    def _lookup_or_simulate(self, xa: np.ndarray, call: int) -> Evaluation:
        key = np.ascontiguousarray(xa, dtype=np.float64).tobytes()
        hit = self._memo.get(key)
        if hit is not None:
            return hit
        x = _readonly(xa.copy())  # the black box and the record must not see later mutations
        t0 = time.perf_counter()
        raw = self._bb.evaluate(x)
        wall = time.perf_counter() - t0
        ev = self._coerce(raw)
        if ev.g.shape != (self.n_constraints,):
            raise BenchError(
                f"problem.evaluate returned g of shape {ev.g.shape}; expected ({self.n_constraints},)"
            )
        in_bounds = bool(np.all(x >= self.lower) and np.all(x <= self.upper))
        rec = EvaluationRecord(
            index=len(self.history),
            x=x,
            f=ev.f,
            g=ev.g,
            feasible=ev.feasible and in_bounds and not math.isnan(ev.f),
            wall_s=wall,
            call=call,
            in_bounds=in_bounds,
            info=dict(ev.info),
        )
        self._memo[key] = ev
        self.history.append(rec)
        if self._best is None or _rank_key(rec) < _rank_key(self._best):
            self._best = rec
        if self.on_evaluation is not None:
            self.on_evaluation(rec)
        return ev


class ProblemView:
    """What an optimizer plugin is handed: exactly ``dim, n_constraints, lower, upper, x0`` and
    ``evaluate(x)``. Arrays are read-only (copy them to modify)."""

    __slots__ = ("_rec",)

    def __init__(self, recorded: RecordedProblem) -> None:
        self._rec = recorded

    @property
    def dim(self) -> int:
        return self._rec.dim

    @property
    def n_constraints(self) -> int:
        return self._rec.n_constraints

    @property
    def lower(self) -> np.ndarray:
        return self._rec.lower

    @property
    def upper(self) -> np.ndarray:
        return self._rec.upper

    @property
    def x0(self) -> np.ndarray:
        return self._rec.x0

    def evaluate(self, x: Any) -> Evaluation:
        """Cost and constraint margins at ``x`` (``.f``, ``.g``; feasible where all ``g <= 0``)."""
        return self._rec.evaluate(x)

    def __repr__(self) -> str:
        return f"<Problem dim={self.dim} n_constraints={self.n_constraints}>"


def _finite_or_none(v: float | None) -> float | None:
    if v is None or not math.isfinite(v):
        return None
    return float(v)


@dataclass
class RunResult:
    """The outcome of one optimizer run.

    Attributes:
        F_initial: cost of x0; feasible_initial; constraints_initial: g of x0.
        F_best, x_best, feasible_best: the best feasible point seen (x0 included); when none
            is feasible, the least infeasible one with ``feasible_best = False``.
        improvement: ``(F_initial - F_best) / |F_initial|`` as a fraction -- Eq. 18,
            ``1 - F*/F_initial``, for the paper's positive costs; None when x0 is infeasible
            or ``F_initial`` is 0 or not finite.
        n_evaluations: roll-outs simulated, x0 included (<= budget + 1).
        n_calls: the optimizer's ``evaluate`` calls (<= budget; memo hits included).
        status: "ok", "budget_exhausted" or the string ``minimize`` returned.
        wall_s: wall-clock seconds of the whole run (x0 included).
        history: every simulated point in order (`EvaluationRecord`).
    """

    F_initial: float
    feasible_initial: bool
    constraints_initial: np.ndarray
    F_best: float
    feasible_best: bool
    x_best: np.ndarray
    improvement: float | None
    n_evaluations: int
    n_calls: int
    status: str
    wall_s: float
    history: list[EvaluationRecord]
    seed: int
    budget: int
    constraint_names: tuple[str, ...] | None = None

    def to_json_dict(self, optimizer: str, init: str) -> dict[str, Any]:
        """The run's summary as JSON-ready values (non-finite floats become null)."""
        return {
            "optimizer": str(optimizer),
            "init": str(init),
            "seed": int(self.seed),
            "budget": int(self.budget),
            "n_evaluations": int(self.n_evaluations),
            "F_initial": _finite_or_none(self.F_initial),
            "feasible_initial": bool(self.feasible_initial),
            "F_best": _finite_or_none(self.F_best),
            "feasible_best": bool(self.feasible_best),
            "improvement": _finite_or_none(self.improvement),
            "x_best": [float(v) for v in self.x_best],
            "status": str(self.status),
            "wall_s": float(self.wall_s),
        }

    def history_frame(self):
        """Every roll-out as a pandas DataFrame: index, x_0.., f, g_<name or j>.., feasible, wall_s."""
        import pandas as pd

        dim = len(self.x_best)
        m = len(self.constraints_initial)
        gcols = [f"g_{n}" for n in self.constraint_names] if self.constraint_names else [f"g_{j}" for j in range(m)]
        columns = ["index", *[f"x_{i}" for i in range(dim)], "f", *gcols, "feasible", "wall_s"]
        rows = [[r.index, *r.x.tolist(), r.f, *r.g.tolist(), r.feasible, r.wall_s] for r in self.history]
        df = pd.DataFrame(rows, columns=columns)
        return df.astype({"index": "int64", "feasible": "bool"})


def _is_int(v: Any) -> TypeGuard[int]:
    return isinstance(v, Integral) and not isinstance(v, bool)


def _check_bounds(recorded: RecordedProblem) -> None:
    x0, lo, hi = recorded.x0, recorded.lower, recorded.upper
    if not np.all(np.isfinite(x0)):
        raise BenchError(f"problem.x0: expected finite values, got {x0.tolist()}")
    bad = np.flatnonzero((x0 < lo) | (x0 > hi))
    if bad.size:
        detail = ", ".join(f"x0[{i}]={x0[i]:g} not in [{lo[i]:g}, {hi[i]:g}]" for i in bad)
        raise BenchError(f"problem.x0 outside the bounds at coordinate(s) {bad.tolist()}: {detail}")


def run_optimizer(
    optimizer: Any,
    blackbox: BlackBox,
    seed: int,
    budget: int,
    on_evaluation: Callable[[EvaluationRecord], None] | None = None,
) -> RunResult:
    """Run one optimization: simulate x0, call ``optimizer.minimize``, collect the result.

    Args:
        optimizer: a plugin instance (``minimize(problem, seed)``); if it has an integer
            ``budget`` attribute it must equal ``budget``.
        blackbox: the problem (see `BlackBox`).
        seed: non-negative integer handed to ``minimize``.
        budget: maximum number of optimizer ``evaluate`` calls, a positive integer (the
            config key ``optimizer.budget``).
        on_evaluation: called with each new `EvaluationRecord`, x0 first.

    Raises:
        BenchError: budget not a positive integer, seed not a non-negative integer, x0 outside
            the bounds, malformed problem, or ``minimize`` returned something other than None
            or a string.
    """
    if not _is_int(budget) or budget < 1:
        raise BenchError(f"optimizer.budget: expected a positive integer, got {budget!r}")
    own = getattr(optimizer, "budget", None)
    if _is_int(own) and own != budget:
        raise BenchError(f"optimizer.budget: the optimizer was built with {own} but the run was given {budget}")
    if not _is_int(seed) or seed < 0:
        raise BenchError(f"seed: expected a non-negative integer, got {seed!r}")
    if not callable(getattr(optimizer, "minimize", None)):
        raise BenchError(f"optimizer: {type(optimizer).__name__} has no minimize(problem, seed) method")

    t0 = time.perf_counter()
    recorded = RecordedProblem(blackbox, int(budget), on_evaluation)
    _check_bounds(recorded)
    ev0 = recorded.evaluate_initial()
    rec0 = recorded.history[0]
    try:
        returned = optimizer.minimize(recorded.view, int(seed))
    except BudgetExhausted:
        returned = None
        recorded.exhausted = True
    if returned is not None and not isinstance(returned, str):
        raise BenchError(
            f"optimizer: {type(optimizer).__name__}.minimize returned {returned!r}; expected None or a status string"
        )
    if recorded.exhausted:
        status = "budget_exhausted"  # even if the plugin swallowed BudgetExhausted
    else:
        status = returned if returned else "ok"

    best = recorded.best
    assert best is not None  # x0 at least
    improvement = None
    if rec0.feasible and math.isfinite(ev0.f) and ev0.f != 0.0:
        improvement = (ev0.f - best.f) / abs(ev0.f)
    return RunResult(
        F_initial=ev0.f,
        feasible_initial=rec0.feasible,
        constraints_initial=ev0.g.copy(),
        F_best=best.f,
        feasible_best=best.feasible,
        x_best=best.x.copy(),
        improvement=improvement,
        n_evaluations=recorded.n_evaluations,
        n_calls=recorded.n_calls,
        status=status,
        wall_s=time.perf_counter() - t0,
        history=list(recorded.history),
        seed=int(seed),
        budget=int(budget),
        constraint_names=recorded.constraint_names,
    )
