"""A grid exported to a bundle and restored from it (bench.table2.bundle): the restored store
has the grid's files, which the grid then skips; a run this machine does not reproduce is
refused."""

from __future__ import annotations

import gzip
import json
import shutil

import pytest

from bench.table2.bundle import main
from bench.table2.grid import plan
from bench.table2.settings import PROJECT_DIR, load_settings
from bench.table2.store import RunStore
from bench.table2.version import code_version


def _run_files(run_dir):
    """A run folder's files as the grid reads them (trajectories decompressed)."""
    out = {}
    for name in ("result.json", "config.yaml", "history.csv", "trajectory.csv.gz", "trajectory_best.csv.gz"):
        data = (run_dir / name).read_bytes()
        out[name] = gzip.decompress(data) if name.endswith(".gz") else data
    return out


@pytest.mark.integration
def test_export_then_restore_gives_the_grids_store(tiny_grid, tmp_path, capsys):
    out, args, _ = tiny_grid
    bundle, restored = tmp_path / "bundle", tmp_path / "restored"
    assert main(["export", f"out={out}", f"to={bundle}"]) == 0
    keys = sorted(p.name for p in (bundle / "runs").iterdir())
    assert keys and {p.name for p in (bundle / "runs" / keys[0]).iterdir()} == {"config.yaml", "result.json",
                                                                                  "complete.json"}
    assert {"runs.csv", "runs.parquet", "history.parquet", "sessions.jsonl"} <= {p.name for p in bundle.iterdir()}

    assert main(["restore", f"from={bundle}", f"out={restored}", "n_jobs=1"]) == 0
    assert f"{len(keys)} restored, 0 kept, 0 refused" in capsys.readouterr().err
    for key in keys:
        assert _run_files(restored / "runs" / key) == _run_files(out / "runs" / key), key

    # the grid, pointed at the restored store, has nothing left to do
    settings = load_settings([a for a in args if not a.startswith("out=")] + [f"out={restored}"])
    specs = plan(settings.grid, settings.run_overrides, code_version(PROJECT_DIR, settings.grid.store))
    store = RunStore(restored / "runs")
    assert all(store.is_complete(s.key) for s in specs)

    # restoring again keeps what is there
    assert main(["restore", f"from={bundle}", f"out={restored}", "n_jobs=1"]) == 0
    assert f"0 restored, {len(keys)} kept" in capsys.readouterr().err


@pytest.mark.integration
def test_a_run_this_machine_does_not_reproduce_is_refused(tiny_grid, tmp_path, capsys):
    out, _, _ = tiny_grid
    bundle = tmp_path / "bundle"
    assert main(["export", f"out={out}", f"to={bundle}"]) == 0
    key = sorted(p.name for p in (bundle / "runs").iterdir())[0]
    path = bundle / "runs" / key / "result.json"
    result = json.loads(path.read_text())
    result["F_initial"] *= 1 + 1e-6  # as if computed elsewhere, with other rounding
    path.write_text(json.dumps(result))
    assert main(["restore", f"from={bundle}", f"out={tmp_path / 'restored'}", "n_jobs=1"]) == 1
    err = capsys.readouterr().err
    assert f"refused {key}: F_initial re-simulated" in err and "1 refused" in err
    assert not RunStore(tmp_path / "restored" / "runs").is_complete(key)


@pytest.mark.unit
def test_bad_input_is_one_line(tmp_path, capsys):
    assert main(["export", f"out={tmp_path}"]) == 2
    assert main(["restore", f"from={tmp_path}", f"out={tmp_path / 'x'}"]) == 2
    assert main(["pack"]) == 2
    assert main(["export", f"out={tmp_path}", f"to={tmp_path / 'b'}"]) == 2  # nothing finished there
    lines = [line for line in capsys.readouterr().err.splitlines() if line]
    assert len(lines) == 4 and all(line.startswith("error: ") for line in lines)
    shutil.rmtree(tmp_path / "b", ignore_errors=True)


@pytest.mark.unit
def test_a_restored_run_names_its_bundle_relative_to_the_project(tmp_path):
    """A committed bundle's markers name no machine's folders: inside the project the source
    is recorded relative to it, outside as given."""
    from bench.table2.bundle import _provenance

    assert _provenance(PROJECT_DIR / "docs" / "results" / "table2") == "docs/results/table2"
    assert _provenance(tmp_path / "bundle") == str(tmp_path / "bundle")
