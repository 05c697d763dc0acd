"""Run keys: stable for the same run, new for any changed value or code."""

from __future__ import annotations

import shutil

import pytest

from bench.errors import BenchError
from bench.table2.grid import plan
from bench.table2.settings import PROJECT_DIR, load_settings
from bench.table2.version import code_version, source_files


ARGS = ["grid.inits=[r1,all]", "grid.optimizers=[cobyla,ccmaes]", "grid.seeds=3", "grid.budgets.cobyla=3",
        "grid.budgets.ccmaes=3"]


def _keys(args, code="c0"):
    s = load_settings(args)
    return {(r.optimizer, r.init, r.seed, r.budget): r.key for r in plan(s.grid, s.run_overrides, code)}


@pytest.mark.unit
def test_plan_has_one_run_per_optimizer_init_seed():
    keys = _keys(ARGS)
    assert sorted(keys) == sorted([("cobyla", i, 0, 3) for i in ("r1", "all")]
                                  + [("ccmaes", i, s, 3) for i in ("r1", "all") for s in range(3)])
    assert len(set(keys.values())) == len(keys)


@pytest.mark.integration  # no roll-out, but seconds composing a grid's run configs: not in the fast set
def test_key_is_stable_and_changes_with_any_value():
    base = _keys(ARGS)
    assert _keys(ARGS) == base
    assert _keys(ARGS, code="c1").keys() == base.keys()
    assert not set(_keys(ARGS, code="c1").values()) & set(base.values())
    tilt = _keys([*ARGS, "task.max_tilt=0.4"])
    assert not set(tilt.values()) & set(base.values())
    budget = _keys([*ARGS[:-1], "grid.budgets.ccmaes=4"])
    assert budget[("cobyla", "r1", 0, 3)] == base[("cobyla", "r1", 0, 3)]
    assert budget[("ccmaes", "r1", 0, 4)] != base[("ccmaes", "r1", 0, 3)]
    # grid-level settings that do not change a run keep its key
    assert _keys([*ARGS, "out=/tmp/elsewhere", "parallel.n_jobs=1", "grid.seeds=2"])[("ccmaes", "r1", 1, 3)] \
        == base[("ccmaes", "r1", 1, 3)]


def _project_copy(tmp_path):
    """bench/, plugins/ and conf/ copied (bench/conf stays a link to ../conf); no demos, for speed."""
    for d in ("bench", "plugins", "conf"):
        shutil.copytree(PROJECT_DIR / d, tmp_path / d, symlinks=True,
                        ignore=shutil.ignore_patterns("__pycache__", "*.mvnx"))
    return tmp_path


@pytest.mark.integration  # no roll-out, but ten seconds of code versions of a project copy: not in the fast set
def test_code_version_follows_the_files_a_run_executes(tmp_path):
    root = _project_copy(tmp_path)
    store = load_settings([]).grid.store
    v0 = code_version(root, store)
    assert code_version(root, store) == v0  # deterministic
    files = set(source_files(root))
    assert {"bench/table2/worker.py", "bench/pipeline.py", "bench/results.py", "bench/diagnostics.py",
            "plugins/optimizers/nlopt.py", "conf/config.yaml", "conf/optimizer/cobyla.yaml"} <= files
    for post in ("bench/table2/aggregate.py", "bench/table2/figures.py", "bench/table2/report.py",
                 "bench/table2/runner.py", "bench/table2/__main__.py", "bench/table2/version.py",
                 "bench/initial_sets.py", "conf/table2.yaml"):
        assert post not in files, post  # post-processing: no run imports it

    def edit(rel, text="\n# edit\n"):
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text((path.read_text() if path.exists() else "") + text)
        return code_version(root, store)

    v1 = edit("bench/rollout.py")
    assert v1 != v0
    assert edit("bench/table2/figures.py") == v1  # post-processing: never invalidates a run
    assert edit("bench/table2/helper_for_figures.py", "import numpy\n") == v1  # a new post-processing module
    assert edit("conf/table2.yaml") == v1  # the grid's own config
    assert edit("conf/render.yaml", "fps: 30\n") == v1  # another program's config
    v2 = edit("bench/new_physics.py", "G = 9.81\n")
    assert v2 == v1  # not imported by any run yet ...
    v3 = edit("bench/rollout.py", "from bench.new_physics import G  # noqa\n")
    assert v3 != v2  # ... now it is: and its edits count
    assert edit("bench/new_physics.py", "G = 9.8\n") != v3
    v4 = code_version(root, store)
    assert edit("bench/targeted.py", "class Thing: ...\n") == v4  # named by no config ...
    v5 = edit("conf/cost/other.yaml", "_target_: bench.targeted.Thing\n")
    assert v5 != v4  # ... a config names it (a run may instantiate it) ...
    assert edit("bench/targeted.py") != v5  # ... and its edits count
    v5 = code_version(root, store)
    assert edit("plugins/optimizers/mine.py", "class Mine: ...\n") != v5  # any plugin may be a target
    v6 = code_version(root, store)
    assert edit("bench/data/demos/new.mvnx", "<mvnx/>\n") != v6  # data the runs read
    v7 = code_version(root, store)
    assert edit("conf/task.yaml", "x: 1\n") == v7  # a top-level config no run composes ...
    assert edit("conf/controller/hqp.yaml") != v7  # ... a config group does


@pytest.mark.unit
def test_code_version_resolves_relative_imports(tmp_path):
    root = _project_copy(tmp_path)
    (root / "bench" / "table2" / "sibling.py").write_text("X = 1\n")
    worker = root / "bench" / "table2" / "worker.py"
    before = set(source_files(root))
    worker.write_text(worker.read_text() + "\nfrom . import sibling  # noqa\nfrom ..errors import BenchError  # noqa\n")
    after = set(source_files(root))
    assert after - before == {"bench/table2/sibling.py"}


@pytest.mark.unit
def test_pinned_code_version(tmp_path):
    store = load_settings(["store.code_version=mine"]).grid.store
    assert code_version(tmp_path, store) == "mine"


@pytest.mark.unit
def test_unknown_choices_and_bad_optimizer_settings_fail_before_any_run():
    with pytest.raises(BenchError, match="optimizer=nope: unknown choice"):
        _keys(["grid.optimizers=[nope]"])
    with pytest.raises(BenchError, match="init=r9: unknown choice"):
        _keys(["grid.inits=[r9]"])
    with pytest.raises(BenchError, match="grid.budgets.cobyla"):
        _keys(["grid.optimizers=[cobyla]", "grid.budgets.cobyla=0"])
    with pytest.raises(BenchError, match="optimizer"):
        _keys(["grid.optimizers=[ccmaes]", "+optimizer.nonsense=0.3"])
