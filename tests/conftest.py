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
