"""Frames and videos of the real robot (offscreen, EGL), re-simulation checks, one-line errors."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from bench.errors import BenchError

ROOT = Path(__file__).resolve().parents[2]
FAST = ["render.fps=4", "render.hold_end_s=0", "render.size=[160,120]"]  # a few frames, small


def _frames(path: Path) -> list[np.ndarray]:
    import imageio

    with imageio.get_reader(str(path), "ffmpeg") as reader:
        return [np.asarray(f) for f in reader]


@pytest.mark.integration
def test_a_video_of_the_real_robot(r1_run_dir, tmp_path):
    """Rendered in a spawned process (MUJOCO_GL=egl; this one imported mujoco without it): a
    real MP4 whose frames are neither empty nor of one colour, that move, with a poster."""
    from bench.render.video import Clip, Filmed, film_many

    out = tmp_path / "lift.mp4"
    (done,) = film_many([Clip(str(r1_run_dir), ("initial", "best"), str(out), poster=True)], FAST, n_jobs=1,
                        progress=False)
    assert isinstance(done, Filmed), done
    assert done.path == out and out.stat().st_size == done.bytes > 1000
    frames = _frames(out)
    assert len(frames) == done.n_frames >= 20  # 5.4 s at 4 frames per second
    strip = 36  # render.overlay.strip_px
    assert frames[0].shape == (120 + strip, 2 * 160, 3)  # two panels side by side, the text strip above
    for frame in frames[::5]:
        scene = frame[strip:]
        assert scene.std() > 10  # not one colour
        assert len(np.unique(scene.reshape(-1, 3) // 16, axis=0)) > 20  # a picture, not a flat fill
        assert (scene < 250).any(axis=2).mean() > 0.2  # not empty: more than the white background
    assert np.abs(frames[0].astype(int) - frames[len(frames) // 2].astype(int)).mean() > 1  # the robot moves
    left, right = frames[-1][strip:, :160].astype(int), frames[-1][strip:, 160:].astype(int)
    assert np.abs(left - right)[:, 4:-4].mean() < 3  # the same point in both panels: the same picture
    assert done.poster is not None and done.poster.is_file()
    assert done.f["initial"] == done.f["best"]  # both re-simulated, equal to the stored F


@pytest.mark.integration
def test_render_refuses_an_f_it_does_not_reproduce(r1_run_dir, tmp_path):
    from bench.render.replay import load_run, replay

    folder = tmp_path / "run"
    shutil.copytree(r1_run_dir, folder)
    result = json.loads((folder / "result.json").read_text())
    stored = result["F_best"] * (1 + 1e-6)
    result["F_best"] = stored
    (folder / "result.json").write_text(json.dumps(result))
    run = load_run(folder)
    with pytest.raises(BenchError) as err:
        replay(run, "best")
    message = str(err.value)
    assert "\n" not in message and "re-simulated F_best" in message and f"{stored:.10g}" in message
    ok = replay(run, "initial")  # the start's stored F still holds
    assert ok.qpos.shape == (len(ok.record.time), run.problem.robot.model.nq)
    assert np.array_equal(ok.qpos[0], run.problem.robot.qpos0)


@pytest.mark.parametrize("args, expected", [
    ([], "run_dir: missing"),
    (["run_dir=/nonexistent/run"], "no such folder"),
    (["run_dir=."], "no result.json"),
    (["run_dir=.", "which=middle"], "which=middle"),
    (["run_dir=.", "speed=2"], "speed: unknown key"),
    (["run_dir=.", "render.size=[321,240]"], "render.size"),
    (["run_dir=.", "render.camera=top"], "render.camera: unknown preset"),
])
@pytest.mark.integration
def test_cli_errors_are_one_line(args, expected, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "bench.render", *args], cwd=tmp_path, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and expected in lines[0], proc.stderr


@pytest.mark.unit
def test_a_run_without_weights_is_refused(tmp_path):
    from bench.render.replay import load_run

    (tmp_path / "result.json").write_text(json.dumps({"F_initial": 1.0}))
    with pytest.raises(BenchError, match="no weights 'x_initial'"):
        load_run(tmp_path)


@pytest.mark.integration
def test_view_without_a_display_says_so_in_one_line(monkeypatch, capsys, r1_run_dir):
    from bench import view

    for key in view.DISPLAY_ENV:
        monkeypatch.delenv(key, raising=False)
    assert view.main([f"run_dir={r1_run_dir}"]) == view.EXIT_NO_DISPLAY
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no display" in err[0] and "bench.render" in err[0]
    assert view.main([]) == view.EXIT_INPUT


@pytest.mark.unit
def test_frames_and_phases():
    from bench.render.timeline import GRASP, REACH, RETURN, frame_instants, phases

    k = frame_instants(n_instants=101, dt=0.01, fps=25, speed=1.0, hold_end_s=0.2)
    assert k[0] == 0 and k[25] == 100 and len(k) == 26 + 5 and (k[-5:] == 100).all()
    assert (np.diff(k[:26]) == 4).all()
    z = np.concatenate([np.linspace(0.5, 0.2, 40), np.full(20, 0.19), np.linspace(0.19, 0.6, 41)])  # m: down, hold, up
    palms = np.stack([z, z], axis=1)[:, :, None] * np.array([0, 0, 1.0])
    record = SimpleNamespace(time=np.arange(101) * 0.01, palms=palms, grasp_step=30, n_simulated=100,
                             stopped=None, failure=None)
    ph = phases(record, 0.01, grasp_min_s=0.05)
    assert ph.rise == 60  # the last instant at the lowest height (held from 40): the palms rise after it
    assert ph.at(10) == REACH and ph.at(30) == GRASP and ph.at(59) == GRASP and ph.at(61) == RETURN
    fell = SimpleNamespace(time=record.time, palms=palms, grasp_step=None, n_simulated=50, stopped="fell at ...",
                           failure=None)
    ph = phases(fell, 0.01, grasp_min_s=0.05)
    assert ph.at(10) == "reach (no grasp)" and ph.at(60).endswith("fell")


@pytest.mark.unit
def test_config_errors_name_the_key():
    from bench.render.config import load

    with pytest.raises(BenchError, match="render.fps"):
        load(["render.fps=0"])
    with pytest.raises(BenchError, match="render.camera: missing"):
        load(["render.camera={lookat: [0, 0, 0]}"])
    assert load(["render.camera=front"]).render.camera == "front"


@pytest.mark.unit
def test_captions_give_the_improvement_as_the_tables_do():
    """F fell from 89.8 to 57.56: the caption says I = 35.9 % (the tables' I), not "-35.9 %"."""
    from bench.render.video import _title

    run = SimpleNamespace(result={"optimizer": "cobyla", "seed": 3, "init": "r1", "F_initial": 89.8,
                                  "feasible_initial": True})
    title = _title(run, "best", 57.56, True)
    assert title == "COBYLA best (seed 3) · F = 57.56 · I = 35.9 %", title
    assert "-35.9" not in title and "%)" not in title
    assert _title(run, "best", 95.0, True).endswith("I = -5.8 %")  # worse than the start: a negative I, as tabled
    assert _title(run, "best", 57.56, False).endswith("F = 57.56 · infeasible")  # no I for an infeasible point
    assert _title(run, "initial", 89.8, True) == "start (r1) · F = 89.80"
    negative = SimpleNamespace(result={**run.result, "F_initial": -10.0})
    assert _title(negative, "best", -12.0, True).endswith("I = 20.0 %")  # |F_initial|: lower F is better
