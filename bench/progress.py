"""Progress bars over roll-outs (tqdm) that a log can bear.

On a terminal a bar refreshes live. Anywhere else (stderr to a file, a pipe, a batch job's log)
it draws its first line, at most one refresh every `QUIET_INTERVAL_S` seconds, and its final line
at `close`: tqdm would otherwise append a refresh ten times a second to the log.

- `bar(total, **tqdm_kwargs)`: a tqdm bar on stderr with these refresh rules.
- `live(stream)`: whether a stream is a terminal (the bar refreshes live).
- `RunProgress(total, enabled)`: the bar of one run (``python -m bench``), an
  ``on_evaluation`` callback of `bench.optimize.run_optimizer`; opened at the first roll-out (an
  input error is reported on a clean line), its postfix the best feasible F so far. At `close`
  its total becomes the roll-outs that ran: a run takes at most ``budget + 1`` (the start and
  one per optimizer call), fewer when the optimizer stops early or a call hits the memo (COBYLA
  asks for the start again), and the bar ends at ``20/20 100%``, not ``20/21 95%``.
"""

from __future__ import annotations

import math
import sys
from typing import IO, Any

QUIET_INTERVAL_S = 30.0  # seconds between two refreshes of a bar that is not on a terminal


def live(stream: Any) -> bool:
    """Whether `stream` is a terminal (False for a file, a pipe or a closed stream)."""
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


def bar(total: float | None, file: IO[str] | None = None, **kwargs: Any):
    """A tqdm bar on `file` (stderr): live on a terminal, quiet elsewhere (module docstring).
    Keyword arguments go to tqdm; those of the refresh rules are set here."""
    from tqdm import tqdm

    stream = sys.stderr if file is None else file
    if live(stream):
        kwargs.setdefault("dynamic_ncols", True)
    else:
        # mininterval spaces the refreshes of update(); maxinterval those of tqdm's monitor thread
        kwargs.update(mininterval=QUIET_INTERVAL_S, maxinterval=QUIET_INTERVAL_S, dynamic_ncols=False)
    return tqdm(total=total, file=stream, **kwargs)


class RunProgress:
    """The progress bar of one run over its roll-outs (module docstring)."""

    def __init__(self, total: int | None, enabled: bool = True, file: IO[str] | None = None) -> None:
        self.total, self.enabled, self.file = total, enabled, file
        self.best = math.inf
        self.n = 0  # roll-outs counted
        self.bar: Any = None

    def __call__(self, record: Any) -> None:
        """Count one roll-out (an `EvaluationRecord`: ``.feasible``, ``.f``)."""
        if self.bar is None:
            self.bar = bar(self.total, file=self.file, disable=not self.enabled, unit="roll-out")
        self.n += 1
        if record.feasible and record.f < self.best:
            self.best = record.f
            # no refresh of its own: update() draws it (at once on a terminal, rarely elsewhere)
            self.bar.set_postfix(best_F=f"{self.best:.2f}", refresh=False)
        self.bar.update(1)

    def close(self) -> None:
        """End the bar at the roll-outs that ran (its total set to its count), one final line."""
        if self.bar is None:
            return
        if self.bar.total is None or self.n < self.bar.total:
            self.bar.total = self.n
        self.bar.close()
