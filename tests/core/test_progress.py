"""The progress bars (bench.progress): a run's bar ends at the roll-outs that ran, and a bar that
is not on a terminal (a log, a pipe) draws its first and last lines and nearly nothing between."""

from __future__ import annotations

import io
import re
from types import SimpleNamespace

import pytest

from bench import progress

pytestmark = pytest.mark.unit


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def _draws(text: str) -> list[str]:
    """The bar's drawings in what it wrote (each begins with a carriage return)."""
    return [s for s in re.split(r"[\r\n]", text) if "roll-out" in s]


def _records(n: int, f0: float = 10.0) -> list[SimpleNamespace]:
    return [SimpleNamespace(feasible=True, f=f0 - k) for k in range(n)]


def _last_draw(total: int, records: int) -> str:
    """The last line a bar of `total` draws after `records` roll-outs and its close."""
    out = io.StringIO()
    bar = progress.RunProgress(total, file=out)
    for record in _records(records):
        bar(record)
    bar.close()
    return _draws(out.getvalue())[-1]


def test_live_only_on_a_terminal():
    assert progress.live(_Terminal()) is True
    assert progress.live(io.StringIO()) is False
    assert progress.live(object()) is False
    closed = io.StringIO()
    closed.close()
    assert progress.live(closed) is False


def test_a_run_that_stops_early_ends_its_bar_at_its_count():
    """COBYLA at budget 20 took 20 roll-outs of the 21 the bar allowed: the bar ends 20/20 100%."""
    last = _last_draw(total=21, records=20)
    assert "20/20" in last and "100%" in last and "21" not in last.split("|")[-1], last
    assert "best_F=-9.00" in last  # the best feasible F so far, on the last line too


def test_a_run_that_uses_its_whole_budget_keeps_its_total():
    assert "21/21" in _last_draw(total=21, records=21)


def test_an_infeasible_point_is_counted_but_never_the_best():
    out = io.StringIO()
    bar = progress.RunProgress(3, file=out)
    bar(SimpleNamespace(feasible=False, f=-100.0))
    bar(SimpleNamespace(feasible=True, f=5.0))
    bar.close()
    assert bar.n == 2 and bar.best == 5.0 and "best_F=5.00" in _draws(out.getvalue())[-1]


def test_a_disabled_or_unopened_bar_writes_nothing():
    out = io.StringIO()
    progress.RunProgress(5, file=out).close()  # no roll-out: never opened
    off = progress.RunProgress(5, enabled=False, file=out)
    for record in _records(3):
        off(record)
    off.close()
    assert out.getvalue() == ""


def test_not_a_terminal_draws_the_first_and_last_lines_only():
    """500 roll-outs, improving every time (each a set_postfix): two drawings in a log, not 500."""
    out = io.StringIO()
    bar = progress.RunProgress(501, file=out)
    for record in _records(500):
        bar(record)
    bar.close()
    draws = _draws(out.getvalue())
    assert len(draws) <= 3, draws
    assert "0/501" in draws[0] and "500/500" in draws[-1]
    assert out.getvalue().endswith("\n")  # the final line is a whole line of the log


def test_a_terminal_refreshes_live():
    term = _Terminal()
    bar = progress.bar(10, file=term, unit="roll-out", mininterval=0)
    for _ in range(10):
        bar.update(1)
    bar.close()
    assert len(_draws(term.getvalue())) >= 10


def test_the_grids_bar_is_quiet_in_a_log(capsys):
    """The grid's bar (bench.table2.runner) refreshes every refresh_s on a terminal; on stderr to a
    file it draws its first line, none of the hundred refreshes, and its final line."""
    from bench.table2.runner import _Bar

    store = SimpleNamespace(progress=lambda token: {})
    weights = {f"run{i}": 21 for i in range(100)}
    bar = _Bar(store, "token", weights, refresh_s=0.001, n_cached=3)  # type: ignore[arg-type]
    assert not bar.live
    for key in weights:
        bar.finished(key, failed=key == "run7")
        bar._refresh()
    bar.close()
    draws = _draws(capsys.readouterr().err)
    assert len(draws) <= 3, draws
    assert "2100/2100" in draws[-1] and "runs 100/100, 1 failed" in draws[-1] and "3 cached" in draws[-1]
