"""Shared fixtures: the real robot and the real pipeline, built once per session."""

from __future__ import annotations

import pytest

from bench.config import load_config


@pytest.fixture(scope="session")
def robot():
    from hydra.utils import instantiate

    return instantiate(load_config().robot, _convert_="all")


@pytest.fixture(scope="session")
def problem_r1():
    from bench.pipeline import build

    return build(load_config(["init=r1"]))[0]


@pytest.fixture(scope="session")
def problem_s1():
    """A start that is feasible at the v3 defaults (r1's falls ~2.5 s in, docs/findings.md)."""
    from bench.pipeline import build

    return build(load_config(["init=s1"]))[0]


# The test pyramid (the markers of pyproject.toml; make test-fast runs `pytest -m unit`): every test
# is `unit` (no roll-out, no build of the real robot or pipeline, no grid, no subprocess of a
# command) or `integration` (the rest), exactly one of the two; a unit test asking for a fixture that
# builds the real stack is an integration test.
PYRAMID = ("unit", "integration")
HEAVY_FIXTURES = {"robot", "problem_r1", "problem_s1", "r1_outcome", "r1_run_dir", "tiny_grid"}


@pytest.hookimpl(tryfirst=True)  # before `-m` deselects: an unmarked test must not drop out silently
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    wrong = []
    for item in items:
        kinds = [m.name for m in item.iter_markers() if m.name in PYRAMID]
        if len(kinds) != 1:
            wrong.append(f"{item.nodeid}: {' and '.join(kinds) or 'neither'}")
        elif kinds[0] == "unit" and (heavy := HEAVY_FIXTURES.intersection(getattr(item, "fixturenames", ()))):
            wrong.append(f"{item.nodeid}: unit, but uses {', '.join(sorted(heavy))} (integration)")
    if wrong:
        shown = "\n  ".join(wrong[:20]) + (f"\n  ... and {len(wrong) - 20} more" if len(wrong) > 20 else "")
        raise pytest.UsageError(f"{len(wrong)} test(s) not marked exactly one of "
                                f"@pytest.mark.unit / @pytest.mark.integration:\n  {shown}")
