"""The grid's config: splitting the command line, the QUICK preset, fail-fast errors."""

from __future__ import annotations

import pytest

from bench.errors import BenchError
from bench.table2.settings import load_settings, split_overrides

pytestmark = pytest.mark.unit


def test_split_grid_and_run_level_overrides():
    grid, run = split_overrides(["grid.inits=[r1,all]", "controller=weighted", "out=/tmp/x", "quick=true",
                                 "parallel.n_jobs=1", "task.max_tilt=0.4", "+grid.budgets.mine=5"])
    assert grid == ["grid.inits=[r1,all]", "out=/tmp/x", "quick=true", "parallel.n_jobs=1", "+grid.budgets.mine=5"]
    assert run == ["controller=weighted", "task.max_tilt=0.4"]


@pytest.mark.parametrize("arg, hint", [("init=r1", "grid.inits"), ("optimizer=cobyla", "grid.optimizers"),
                                       ("seed=3", "grid.seeds"), ("optimizer.budget=10", "grid.budgets")])
def test_run_keys_the_grid_owns_are_rejected(arg, hint):
    with pytest.raises(BenchError, match=hint):
        split_overrides([arg])


def test_quick_preset_then_command_line():
    full = load_settings([])
    assert full.grid.grid.seeds == 30 and full.grid.grid.budgets.ags is None
    quick = load_settings(["quick=true"])
    assert quick.grid.grid.seeds == 5
    assert dict(quick.grid.grid.budgets) == {"none": None, "cobyla": 100, "ags": 200, "ccmaes": 100, "cmaes": None}
    both = load_settings(["grid.seeds=2", "quick=true", "grid.budgets.ags=7"])  # the command line wins
    assert both.grid.grid.seeds == 2 and both.grid.grid.budgets.ags == 7 and both.grid.grid.budgets.cobyla == 100


def test_defaults_are_the_papers_grid():
    g = load_settings([]).grid
    assert list(g.grid.inits) == ["r1", "r2", "r3", "r4", "rall", "s1", "s2", "s3", "s4", "s5", "sall", "all"]
    assert sorted(g.grid.optimizers) == ["ags", "ccmaes", "cobyla"]
    assert g.parallel.backend == "loky" and g.parallel.n_jobs == -1 and g.out == "outputs/table2"


@pytest.mark.parametrize("args, match", [(["grid.nope=1"], "table2.yaml"), (["grid.seeds=0"], "grid.seeds"),
                                         (["grid.inits=[]"], "grid.inits"), (["parallel.n_jobs=0"], "n_jobs")])
def test_bad_grid_settings_fail_in_one_line(args, match):
    with pytest.raises(BenchError, match=match) as err:
        load_settings(args)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("args, line", [
    (["quick=maybe"], "quick: expected true or false, got 'maybe'"),
    (["quick=1"], "quick: expected true or false, got 1"),
    (["grid.seeds=x"], "grid.seeds: expected an integer >= 1, got 'x'"),
    (["grid.deterministic_seed=-1"], "grid.deterministic_seed: expected an integer >= 0, got -1"),
    (["parallel.n_jobs=two"], "parallel.n_jobs: expected an integer other than 0 (-1 = every core), got 'two'"),
    (["parallel.exit_with_parent=yes"], "parallel.exit_with_parent: expected true or false, got 'yes'"),
    (["dry_run=maybe"], "dry_run: expected true or false, got 'maybe'"),
    (["grid.budgets.cobyla=0"], "grid.budgets.cobyla: expected an integer >= 1 or null, got 0"),
    (["quick=true", "grid.budgets.ags=-5"], "grid.budgets.ags: expected an integer >= 1 or null, got -5"),
    (["table.quantiles=[0.25,0.5]"], "table.quantiles: expected [q1, median, q3] (numbers in [0, 1]), got [0.25, 0.5]"),
])
def test_every_grid_value_is_checked(args, line):
    with pytest.raises(BenchError) as err:
        load_settings(args)
    assert str(err.value) == line


@pytest.mark.parametrize("args, line", [
    (["promp.n_basis=1"], "promp.n_basis: expected an integer >= 2"),
    (["task.bounds.com_x=[0.5,-0.5]"], "task.bounds.com_x: expected [lower, upper] with lower < upper (m), got [0.5, -0.5]"),
    (["controller.dt=0"], "controller.dt: expected a number > 0 (s), got 0"),
])
def test_run_level_values_are_checked_before_any_run(args, line):
    with pytest.raises(BenchError, match=line.replace("[", r"\[").replace("(", r"\(").replace(")", r"\)")):
        load_settings(["grid.inits=[r1]", "grid.optimizers=[cobyla]", *args])


def test_run_level_checks_leave_unknown_choices_to_the_plan():
    """An override that does not compose is named by `plan` (with the known choices), not here."""
    settings = load_settings(["grid.optimizers=[nope]", "controller=weighted"])
    assert settings.run_overrides == ("controller=weighted",)


@pytest.mark.parametrize("flag", ["--help", "-h"])
def test_help_prints_usage_and_the_grid_keys(flag, capsys):
    from bench.table2.__main__ import main

    assert main([flag, "grid.seeds=0"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: python -m bench.table2")
    for key in ("grid.inits=", "grid.seeds=30", "parallel.n_jobs=-1", "quick=false", "out=outputs/table2",
                "store.code_version=auto", "figures.convergence_init=r2", "grid.budgets.<optimizer>=K"):
        assert key in out, key
    assert "examples:" in out and "dry_run=true" in out
