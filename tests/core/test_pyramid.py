"""The test pyramid's check (tests/conftest.py): a collected test that is not exactly one of unit
and integration, or a unit test asking for a fixture that builds the real stack, fails the
collection with its name."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import SimpleNamespace

import pytest

pytestmark = pytest.mark.unit

CONFTEST = Path(__file__).resolve().parents[1] / "conftest.py"


def _hook():
    spec = importlib.util.spec_from_file_location("_pyramid_conftest", CONFTEST)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.pytest_collection_modifyitems


def _item(nodeid: str, *marks: str, fixtures: tuple[str, ...] = ()) -> SimpleNamespace:
    return SimpleNamespace(nodeid=nodeid, fixturenames=list(fixtures),
                           iter_markers=lambda: iter(SimpleNamespace(name=m) for m in marks))


def test_every_test_is_exactly_one_of_unit_and_integration():
    hook = _hook()
    hook(None, [_item("a::fast", "unit"), _item("b::slow", "integration", "parametrize", fixtures=("robot",))])
    with pytest.raises(pytest.UsageError) as err:
        hook(None, [_item("a::fast", "unit"), _item("c::bare"), _item("d::both", "unit", "integration"),
                    _item("e::heavy", "unit", fixtures=("tmp_path", "problem_s1"))])
    text = str(err.value)
    assert text.startswith("3 test(s) not marked exactly one of")
    assert "c::bare: neither" in text and "d::both: unit and integration" in text
    assert "e::heavy: unit, but uses problem_s1 (integration)" in text and "a::fast" not in text
