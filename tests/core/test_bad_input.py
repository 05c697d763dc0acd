"""Bad input, as a user types it, on both entry points and the console scripts: one line on
stderr (``error: <key or file>: expected ..., got ...``), exit status 2, and no output folder
left behind (each command runs in an empty working directory, which must stay empty).

Every case is refused before a roll-out, a few seconds each; ``-m bad_input`` selects them.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from bench.demos.mvnx import Recording, read_mvnx, write_mvnx

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
TIMEOUT = 120  # s: the slowest case builds the robot and the controller before it refuses

pytestmark = [pytest.mark.bad_input, pytest.mark.integration]  # integration: subprocesses, seconds each


def _three_frames(path: Path) -> None:
    """r1 cut to its first 3 frames (0.033 s): fewer frames than promp.n_basis = 5."""
    r1 = read_mvnx(ROOT / "bench/data/demos/r1.mvnx")
    write_mvnx(path, Recording(str(path), r1.frame_rate_hz, r1.segments, r1.time_s[:3], r1.positions[:3], r1.com[:3]))


def _inputs(folder: Path) -> None:
    """The bad files the cases name, in `folder` (not the working directory)."""
    (folder / "plugins" / "optimizer").mkdir(parents=True)
    (folder / "plugins" / "optimizer" / "ghost.yaml").write_text("_target_: nosuch_module.Nope\nbudget: 10\n")
    _three_frames(folder / "three.mvnx")
    (folder / "empty.mvnx").write_text("")
    (folder / "truncated.mvnx").write_text((ROOT / "bench/data/demos/r1.mvnx").read_text()[:5000])


def _command(entry: str) -> list[str]:
    """``python -m <entry>``, or the console script for ``script:<name>``."""
    if entry.startswith("script:"):
        script = BIN / entry.removeprefix("script:")
        if not script.exists():
            pytest.skip(f"{script.name} is not installed in this environment (pip install -e . installs it)")
        return [str(script)]
    return [sys.executable, "-m", entry]


GRID = ["grid.inits=[r1]", "grid.optimizers=[cobyla]", "out=out"]  # out: in the (empty) working directory

# (id, entry point, arguments ({in}: the inputs' folder), what the one line says)
CASES = [
    ("run_dir", "bench", ["optimizer=none", "init=r1", "hydra.run.dir=/proc/forbidden"],
     "hydra.run.dir: expected a folder that can be created, got '/proc/forbidden'"),
    ("typo", "bench", ["optimizer.budgett=5"],
     "optimizer.budgett: expected a key of the config (did you mean optimizer.budget?"),
    ("typo_script", "script:bench", ["optimizer.budgett=5"], "optimizer.budgett: expected a key of the config"),
    ("ghost_target", "bench", ["optimizer=ghost", "init=r1", "hydra.searchpath=[file://{in}/plugins]"],
     "optimizer._target_: expected an importable class or function (module.Name), got 'nosuch_module.Nope' "
     "(No module named 'nosuch_module') (set in {in}/plugins/optimizer/ghost.yaml)"),
    ("plugin_argument", "bench", ["init=r1", "+cost.nope=1"],
     "cost: expected the arguments bench.cost.EffortCost takes, got TypeError"),
    ("three_frames", "bench", ["init=files", "init.paths=[{in}/three.mvnx]"],
     "{in}/three.mvnx: expected at least 5 frames at increasing times over at least 0.05 s (promp.n_basis = 5"),
    ("seed", "bench", ["seed=-1"], "seed: expected an integer >= 0, got -1"),
    ("seed_script", "script:bench", ["seed=-1"], "seed: expected an integer >= 0, got -1"),
    ("seed_multirun", "bench", ["-m", "seed=-1,0", "init=r1"], "seed: expected an integer >= 0, got -1"),
    ("budget", "bench", ["optimizer=cobyla", "optimizer.budget=0"],
     "optimizer.budget: expected an integer >= 1, got 0"),
    ("mvnx_absent", "bench", ["init=files", "init.paths=[{in}/absent.mvnx]"],
     "{in}/absent.mvnx: expected an Xsens MVNX file, got nothing (file not found)"),
    ("mvnx_empty", "bench", ["init=files", "init.paths=[{in}/empty.mvnx]"],
     "{in}/empty.mvnx: expected an Xsens MVNX file, got an empty file"),
    ("mvnx_truncated", "bench", ["init=files", "init.paths=[{in}/truncated.mvnx]"],
     "{in}/truncated.mvnx: expected an Xsens MVNX file (XML), got a truncated or malformed MVNX"),
    ("table2_typo", "bench.table2", [*GRID, "optimizer.budgett=5"],
     "optimizer.budgett: expected a key of the config (did you mean optimizer.budget?"),
    ("table2_grid_typo", "script:bench-table2", [*GRID, "grid.seedz=5"],
     "grid.seedz: expected a key of conf/table2.yaml (did you mean grid.seeds?"),
    ("table2_ghost", "bench.table2", ["grid.inits=[r1]", "grid.optimizers=[ghost]", "out=out",
                                      "hydra.searchpath=[file://{in}/plugins]"],
     "optimizer._target_: expected an importable class or function (module.Name), got 'nosuch_module.Nope'"),
]


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("inputs")
    _inputs(folder)
    return folder


@pytest.mark.parametrize("entry,args,needle", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_exit_2_and_no_folder(entry, args, needle, inputs, tmp_path):
    argv = [a.format(**{"in": inputs}) for a in args]
    proc = subprocess.run([*_command(entry), *argv], cwd=tmp_path, capture_output=True, text=True, timeout=TIMEOUT)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1 and lines[0].startswith("error: ") and ": expected " in lines[0] and ", got " in lines[0], \
        proc.stderr
    assert needle.format(**{"in": inputs}) in lines[0]
    assert not list(tmp_path.iterdir())  # no outputs/<date>/<time>/, no out/


def test_a_run_leaves_no_empty_log(tmp_path):
    """A run that logs nothing writes no __main__.log (Hydra's file handler opens on the first record)."""
    proc = subprocess.run([sys.executable, "-m", "bench", "optimizer=none", "init=r1"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    (run,) = (tmp_path / "outputs").glob("*/*")
    assert (run / "result.json").is_file() and (run / ".hydra" / "config.yaml").is_file()
    assert not (run / "__main__.log").exists()


@pytest.mark.parametrize("entry", ["script:bench-table2", "bench.table2", "bench", "script:bench"])
def test_help_into_a_closed_pipe_exits_quietly(entry, tmp_path):
    """``--help | head -3``: the reader is gone before the text is written (its end of the pipe
    closed before the command starts), and the command ends without a BrokenPipeError."""
    read, write = os.pipe()
    os.close(read)
    try:
        proc = subprocess.run([*_command(entry), "--help"], cwd=tmp_path, stdout=write, stderr=subprocess.PIPE,
                              text=True, timeout=TIMEOUT)
    finally:
        os.close(write)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
