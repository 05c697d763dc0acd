"""Perturbed starts (grid.perturb_starts, task.x0_perturbation): a deterministic optimizer's spread."""

from __future__ import annotations

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from bench.config import CONF_DIR, load_config
from bench.errors import BenchError
from bench.problem import perturbed_start
from bench.table2.grid import PERTURB_SCALE, PLAIN, plan, run_key
from bench.table2.settings import load_settings

ARGS = ["grid.inits=[r1,all]", "grid.optimizers=[cobyla,ccmaes]", "grid.seeds=2", "grid.budgets.cobyla=3",
        "grid.budgets.ccmaes=3"]


def _plan(args, code="c0"):
    s = load_settings(args)
    return plan(s.grid, s.run_overrides, code)


@pytest.mark.integration  # no roll-out, but seconds composing a grid's run configs: not in the fast set
def test_runs_without_perturbation_keep_the_key_they_had():
    """The key of a plain run is the one the grid computed before perturbed starts existed: the
    config composed with init, optimizer, seed and budget, and nothing else."""
    specs = _plan(ARGS)
    assert _plan([*ARGS, "grid.perturb_starts=0"]) == specs
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        for spec in specs:
            assert spec.perturbation == PLAIN and "x0_perturbation" not in spec.config_yaml
            cfg = compose(config_name="config", overrides=[f"init={spec.init}", f"optimizer={spec.optimizer}"])
            cfg.seed = spec.seed
            cfg.optimizer.budget = spec.budget
            text = OmegaConf.to_yaml(cfg, resolve=True)
            assert spec.config_yaml == text
            assert spec.key == run_key(spec.optimizer, text, "c0")


@pytest.mark.integration  # no roll-out, but seconds composing a grid's run configs: not in the fast set
def test_perturb_starts_gives_a_deterministic_optimizer_n_starts():
    plain = {(s.optimizer, s.init, s.seed): s.key for s in _plan(ARGS)}
    specs = _plan([*ARGS, "grid.perturb_starts=3"])
    cobyla = [s for s in specs if s.optimizer == "cobyla"]
    assert [(s.init, s.seed, s.perturbation) for s in cobyla] == [(i, 0, p) for i in ("r1", "all") for p in range(3)]
    assert len({s.key for s in cobyla}) == 6 and not {s.key for s in cobyla} & set(plain.values())
    for s in cobyla:
        cfg = OmegaConf.create(s.config_yaml)
        assert OmegaConf.to_container(cfg.task.x0_perturbation) == {"index": s.perturbation, "scale": PERTURB_SCALE}
        assert s.label.endswith(f"/p{s.perturbation}")
    ccmaes = [s for s in specs if s.optimizer == "ccmaes"]  # stochastic: its seeds, unperturbed, same keys
    assert {(s.optimizer, s.init, s.seed): s.key for s in ccmaes} == {k: v for k, v in plain.items()
                                                                       if k[0] == "ccmaes"}


@pytest.mark.unit
def test_perturb_starts_is_checked():
    with pytest.raises(BenchError, match=r"^grid.perturb_starts: expected an integer >= 0"):
        load_settings([*ARGS, "grid.perturb_starts=-1"])


@pytest.mark.unit
def test_perturbed_start_is_seeded_small_and_inside_the_bounds():
    lower, upper = np.zeros(10), np.ones(10)
    x0 = np.full(10, 0.5)
    a = perturbed_start(x0, lower, upper, 0, 1e-6)
    assert np.array_equal(a, perturbed_start(x0, lower, upper, 0, 1e-6))  # seeded by the index
    assert not np.array_equal(a, perturbed_start(x0, lower, upper, 1, 1e-6))
    assert np.array_equal(a, x0 + 1e-6 * (upper - lower) * np.random.default_rng(0).standard_normal(10))
    edge = perturbed_start(np.zeros(10), lower, upper, 0, 1e-6)  # at the lower bound: clipped
    assert edge.min() == 0.0 and np.all(edge <= upper)


@pytest.mark.integration
def test_the_problem_starts_from_the_perturbed_point():
    from bench.pipeline import build

    plain, _ = build(load_config(["init=r1"]))
    moved, _ = build(load_config(["init=r1", "+task.x0_perturbation={index: 2, scale: 1.0e-6}"]))
    assert np.array_equal(moved.x0, perturbed_start(plain.x0, plain.lower, plain.upper, 2, 1e-6))
    same, _ = build(load_config(["init=r1", "+task.x0_perturbation={index: -1, scale: 1.0e-6}"]))
    assert np.array_equal(same.x0, plain.x0)
