"""The runs of a grid: one `RunSpec` per optimizer x initial set x seed, each with its key.

A run's key is a hash of everything that changes its result: the run's fully resolved config
(``conf/config.yaml`` composed with ``init=``, ``optimizer=`` and the run-level overrides, then
its seed and budget set; ``OmegaConf.to_yaml(resolve=True)``), the optimizer's name and the code
version (`bench.table2.version.code_version`). A changed value anywhere makes a new key, so a
cached run is never reused silently for a different setting.

Perturbed starts (``grid.perturb_starts = N > 0``): a deterministic optimizer (one not in
``grid.stochastic``) gives one sample per set, so it runs instead from N starts, each with
``task.x0_perturbation: {index: p, scale: PERTURB_SCALE}`` (p = 0 .. N-1) added to its run config
(`bench.problem.perturbed_start`); its key follows. Without perturbation the config has no such
key, so a run has exactly the key it had before perturbed starts existed.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass

from hydra import compose, initialize_config_dir
from hydra.errors import HydraException
from omegaconf import DictConfig, OmegaConf, open_dict
from omegaconf.errors import OmegaConfBaseException

from bench.config import CONF_DIR, composition_error, instantiate_plugin
from bench.errors import BenchError
from bench.table2.settings import RUN_CONFIG

KEY_LENGTH = 20  # hex digits of the sha256 kept in a key (80 bits)
PERTURB_SCALE = 1.0e-6  # a perturbed start's std, a fraction of each weight's bound range (1 um on the 1 m ranges)
PLAIN = -1  # the perturbation index of a plain start (x0 itself)


@dataclass(frozen=True)
class RunSpec:
    """One run of the grid.

    Attributes:
        optimizer: the optimizer's config name (conf/optimizer/<name>.yaml).
        init: the initial set (conf/init/<name>.yaml).
        seed: the seed handed to the optimizer.
        budget: K, the optimizer's evaluate calls.
        key: the cache key (see the module doc).
        config_yaml: the run's fully resolved config, exactly what the worker builds.
        code_version: the code version in the key.
        perturbation: the index p of a perturbed start (``task.x0_perturbation.index``), or
            `PLAIN` (-1) for x0 itself.
    """

    optimizer: str
    init: str
    seed: int
    budget: int
    key: str
    config_yaml: str
    code_version: str
    perturbation: int = PLAIN

    @property
    def label(self) -> str:
        """``optimizer/init/seed`` for logs (``/p<index>`` added for a perturbed start)."""
        start = f"/p{self.perturbation}" if self.perturbation >= 0 else ""
        return f"{self.optimizer}/{self.init}/s{self.seed}{start}"

    @property
    def max_rollouts(self) -> int:
        """Upper bound of the run's roll-outs (x0 and the budget), its weight in the progress bar."""
        return self.budget + 1


def run_key(optimizer: str, config_yaml: str, code_version: str) -> str:
    """The cache key of a run (see the module doc)."""
    digest = hashlib.sha256()
    for part in (f"optimizer: {optimizer}\n", config_yaml, f"code_version: {code_version}\n"):
        digest.update(part.encode("utf-8"))
        digest.update(b"\0")
    return digest.hexdigest()[:KEY_LENGTH]


def _check_choices(optimizers: Sequence[str], inits: Sequence[str], run_overrides: Sequence[str]) -> None:
    """One-line error for an unknown optimizer or initial set, naming the known ones (conf/ and
    any ``hydra.searchpath`` folder among the run-level overrides)."""
    from bench.__main__ import check_choices

    for key, group, names in (("grid.optimizers", "optimizer", optimizers), ("grid.inits", "init", inits)):
        try:
            check_choices([f"{group}={','.join(names)}", *run_overrides])
        except BenchError as err:
            raise BenchError(f"{key}: {err}") from None


def _budget(grid: DictConfig, optimizer: str, cfg: DictConfig) -> int:
    budgets = grid.budgets or {}
    value = budgets.get(optimizer) if optimizer in budgets else None
    budget = cfg.optimizer.get("budget") if value is None else value
    if not isinstance(budget, int) or isinstance(budget, bool) or budget < 1:
        raise BenchError(f"grid.budgets.{optimizer}: expected a positive integer, got {budget!r}")
    return int(budget)


def seeds_of(grid: DictConfig, optimizer: str) -> list[int]:
    """The seeds an optimizer runs with: 0..seeds-1 if stochastic, else the deterministic seed."""
    if optimizer in {str(s) for s in grid.stochastic}:
        return list(range(int(grid.seeds)))
    return [int(grid.deterministic_seed)]


def perturbations_of(grid: DictConfig, optimizer: str) -> list[int]:
    """The start indices an optimizer runs from: 0..N-1 for a deterministic optimizer when
    ``grid.perturb_starts = N > 0``, else [`PLAIN`]."""
    n = int(grid.get("perturb_starts") or 0)
    if n > 0 and optimizer not in {str(s) for s in grid.stochastic}:
        return list(range(n))
    return [PLAIN]


def plan(grid_cfg: DictConfig, run_overrides: Sequence[str], code_version: str) -> list[RunSpec]:
    """Every run of the grid, in grid order (optimizer, init, seed, perturbed start).

    Composes ``conf/config.yaml`` once per (optimizer, init) and instantiates each optimizer
    once, so that a bad override fails here, in one line, before any run starts.

    Raises:
        BenchError: unknown choice, bad override, bad budget, an optimizer that cannot be built.
    """
    grid = grid_cfg.grid
    optimizers = [str(o) for o in grid.optimizers]
    inits = [str(i) for i in grid.inits]
    _check_choices(optimizers, inits, run_overrides)
    specs: list[RunSpec] = []
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            for optimizer in optimizers:
                for i, init in enumerate(inits):
                    base = compose(config_name=RUN_CONFIG,
                                   overrides=[f"init={init}", f"optimizer={optimizer}", *run_overrides])
                    budget = _budget(grid, optimizer, base)
                    for seed in seeds_of(grid, optimizer):
                        starts = perturbations_of(grid, optimizer)
                        for p in starts:
                            cfg = base.copy()
                            cfg.seed = seed
                            cfg.optimizer.budget = budget
                            if p != PLAIN:
                                with open_dict(cfg):
                                    cfg.task.x0_perturbation = {"index": p, "scale": PERTURB_SCALE}
                            if i == 0 and seed == seeds_of(grid, optimizer)[0] and p == starts[0]:
                                instantiate_plugin(cfg.optimizer, "optimizer")  # fail fast on bad optimizer settings
                            text = OmegaConf.to_yaml(cfg, resolve=True)
                            specs.append(RunSpec(optimizer, init, seed, budget, run_key(optimizer, text, code_version),
                                                 text, code_version, p))
    except BenchError:
        raise
    except (HydraException, OmegaConfBaseException) as err:
        raise composition_error(err) from None
    except Exception as err:  # instantiate wraps plugin errors
        raise BenchError(f"optimizer: {str(err).splitlines()[0]}") from None
    return specs
