"""The plugin contract: every conf/optimizer/*.yaml alone, budgets, determinism, an external
plugin, and a foreign problem driven exactly as docs/optimizers.md says."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import hydra.utils
import numpy as np
import pytest
from omegaconf import OmegaConf

from bench.optimize import run_optimizer

from .problems import G06, TR2

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = sorted((ROOT / "conf" / "optimizer").glob("*.yaml"))
EXAMPLE = ROOT / "examples" / "random_search"
EXPECTED = {"none": 1, "cobyla": 500, "ags": 2000, "ccmaes": 500, "cmaes": 500}


def build(path: Path, **override):
    cfg = OmegaConf.load(path)
    for k, v in override.items():
        cfg[k] = v
    return cfg, hydra.utils.instantiate(cfg)


@pytest.mark.unit
def test_the_expected_configs_exist():
    assert {p.stem for p in CONFIGS} >= set(EXPECTED)


@pytest.mark.parametrize("path", CONFIGS, ids=[p.stem for p in CONFIGS])
@pytest.mark.unit
def test_config_instantiates_alone(path):
    text = path.read_text()
    assert "${" not in text  # no interpolations
    cfg = OmegaConf.load(path)
    assert "defaults" not in cfg and "_target_" in cfg
    opt = hydra.utils.instantiate(OmegaConf.load(path))
    assert callable(opt.minimize) and opt.budget == cfg.budget
    if path.stem in EXPECTED:
        assert cfg.budget == EXPECTED[path.stem]
    if path.stem == "ccmaes":
        assert cfg.sigma == 0.1


@pytest.mark.parametrize("path", CONFIGS, ids=[p.stem for p in CONFIGS])
@pytest.mark.unit
def test_budget_is_respected_at_the_configured_budget(path):
    cfg, opt = build(path)
    p = TR2()
    r = run_optimizer(opt, p, seed=1, budget=cfg.budget)
    assert r.status != "budget_exhausted"  # plugins police their own budget
    assert r.n_calls <= cfg.budget and r.n_evaluations <= cfg.budget + 1
    assert p.n_simulated == r.n_evaluations == len(r.history)


@pytest.mark.parametrize("budget", [1, 2, 9])
@pytest.mark.parametrize("path", CONFIGS, ids=[p.stem for p in CONFIGS])
@pytest.mark.unit
def test_budget_is_respected_at_tiny_budgets(path, budget):
    cfg, opt = build(path, budget=budget)
    r = run_optimizer(opt, G06(), seed=2, budget=budget)
    assert r.status != "budget_exhausted" and r.n_calls <= budget
    assert r.n_evaluations <= budget + 1


@pytest.mark.parametrize("path", CONFIGS, ids=[p.stem for p in CONFIGS])
@pytest.mark.unit
def test_same_seed_gives_the_same_history(path):
    def history():
        cfg, opt = build(path, budget=min(300, OmegaConf.load(path).budget))
        return run_optimizer(opt, G06(), seed=5, budget=cfg.budget).history

    a, b = history(), history()
    assert [(h.x.tobytes(), h.f, h.g.tobytes()) for h in a] == [(h.x.tobytes(), h.f, h.g.tobytes()) for h in b]


@pytest.mark.unit
def test_external_plugin_runs_through_run_optimizer(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLE))
    path = EXAMPLE / "conf" / "optimizer" / "random_search.yaml"
    cfg = OmegaConf.load(path)
    opt = hydra.utils.instantiate(cfg)
    p = TR2()
    r = run_optimizer(opt, p, seed=0, budget=cfg.budget)
    assert type(opt).__module__ == "random_search"
    assert r.status == "ok" and r.n_calls == cfg.budget and r.n_evaluations == cfg.budget + 1
    assert r.feasible_best and r.F_best <= r.F_initial


SCRIPT = textwrap.dedent(
    """
    # A problem bench has never seen, driven exactly as the contract says: instantiate each
    # conf/optimizer/*.yaml alone, call minimize(problem, seed), count evaluate calls.
    import glob, json, sys
    import numpy as np
    import hydra.utils
    from omegaconf import OmegaConf

    class Result:                       # not bench's Evaluation: only .f and .g
        __slots__ = ("f", "g")
        def __init__(self, f, g):
            self.f, self.g = f, g

    class Problem:                      # exactly the contract's attributes, nothing else
        __slots__ = ("dim", "n_constraints", "lower", "upper", "x0", "_calls", "_best")
        def __init__(self):
            self.dim, self.n_constraints = 3, 2
            self.lower, self.upper = np.array([-2.0, -2.0, -1.0]), np.array([2.0, 2.0, 3.0])
            self.x0 = np.array([0.5, 0.5, 2.0])
            self._calls, self._best = 0, np.inf
        def evaluate(self, x):
            self._calls += 1
            x = np.asarray(x, dtype=float)
            assert x.shape == (3,) and np.all(np.isfinite(x))
            f = (x[0] - 1) ** 2 + 2 * (x[1] + 1) ** 2 + (x[2] - x[0]) ** 2 + x[0] * x[1]
            g = np.array([x[0] ** 2 + x[1] ** 2 - 1.0, 0.5 - x[2]])
            if np.all(g <= 0) and f < self._best:
                self._best = f
            return Result(float(f), g)

    out = {}
    for path in sorted(glob.glob("conf/optimizer/*.yaml")):
        cfg = OmegaConf.load(path)
        opt = hydra.utils.instantiate(OmegaConf.load(path))
        problem = Problem()
        status = opt.minimize(problem, 7)
        assert status is None or isinstance(status, str), status
        assert problem._calls <= cfg.budget, (path, problem._calls, cfg.budget)
        out[path] = {"calls": problem._calls, "budget": cfg.budget, "status": status,
                     "best": None if problem._best == np.inf else problem._best}
    out["bench.optimize imported"] = "bench.optimize" in sys.modules
    print(json.dumps(out))
    """
)


@pytest.mark.integration
def test_plugins_follow_the_contract_on_a_foreign_problem(tmp_path):
    script = tmp_path / "drive_plugins.py"
    script.write_text(SCRIPT)
    proc = subprocess.run([sys.executable, str(script)], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out.pop("bench.optimize imported") is False  # plugins need nothing of the runner
    assert {Path(k).stem for k in out} >= set(EXPECTED)
    for path, res in out.items():
        assert res["calls"] <= res["budget"], path
    assert out["conf/optimizer/none.yaml"]["calls"] == 0
    for name in ("cobyla", "ccmaes", "cmaes", "ags"):
        assert out[f"conf/optimizer/{name}.yaml"]["best"] is not None, name
