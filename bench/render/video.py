"""Film a run: re-simulate, draw every frame, encode an H.264 MP4 (and a poster PNG).

`film` makes one video in this process (its OpenGL backend must be set before mujoco was
imported: `bench.render.config.use_backend`). `film_many` makes many in spawned processes
(joblib's loky), each with ``MUJOCO_GL`` set before it imports mujoco: a process forked from
one that has rendered can hang in its first render, and a process that imported mujoco without
the backend cannot render offscreen at all.

Encoding: imageio-ffmpeg's bundled ffmpeg, ``render.video`` (libx264, CRF, preset, yuv420p,
``+faststart`` so that a browser starts playing before the whole file is read). Written to a
temporary file and renamed: a video on disk is always whole.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bench.errors import BenchError

VIDEO_NAME = "lift.mp4"
POSTER_SUFFIX = ".png"


@dataclass(frozen=True)
class Clip:
    """One video to make: the points of a run folder side by side, written to `out`."""

    run_dir: str
    which: tuple[str, ...] = ("initial", "best")
    out: str | None = None  # default: <run_dir>/lift.mp4
    poster: bool | None = None  # default: render.poster
    label: str | None = None  # the best point's title (default "<optimizer> best (seed s)")


@dataclass
class Filmed:
    """What `film` wrote and measured."""

    path: Path
    poster: Path | None
    n_frames: int
    bytes: int
    frame_ms: float  # mean wall time per panel drawn (render + text), ms
    wall_s: float
    f: dict[str, float] = field(default_factory=dict)  # which -> F re-simulated (= stored)
    torso_pitch_max_deg: dict[str, float | None] = field(default_factory=dict)  # which -> deepest torso pitch


def display_name(optimizer: str) -> str:
    """An optimizer's name as the tables print it (``table.names`` of conf/table2.yaml)."""
    from omegaconf import OmegaConf

    from bench.config import CONF_DIR

    grid = OmegaConf.load(CONF_DIR / "table2.yaml")
    names = OmegaConf.select(grid, "table.names", default={}) or {}
    return str(names.get(optimizer, optimizer))


def _title(run: Any, which: str, f: float, feasible: bool, label: str | None = None) -> str:
    r = run.result
    if which == "initial":
        return f"start ({r.get('init', '?')}) · F = {f:.2f}" + ("" if feasible else " · infeasible")
    f0 = r.get("F_initial")
    # the improvement as the tables give it: I = (F_initial - F) / |F_initial|, positive when F fell
    gain = f" · I = {100 * (f0 - f) / abs(f0):.1f} %" if f0 and r.get("feasible_initial") and feasible else ""
    head = label or f"{display_name(str(r.get('optimizer', '?')))} best (seed {r.get('seed', '?')})"
    return (f"{head} · F = {f:.2f}{gain}"
            + ("" if feasible else " · infeasible"))


def _writer(path: Path, size: tuple[int, int], fps: float, video: dict) -> Any:
    import imageio_ffmpeg

    params = ["-crf", str(video["crf"]), "-preset", str(video["preset"]), "-movflags", "+faststart"]
    writer = imageio_ffmpeg.write_frames(str(path), size, fps=fps, codec=str(video["codec"]),
                                         pix_fmt_out=str(video["pix_fmt"]), quality=None, macro_block_size=2,
                                         ffmpeg_log_level="error", output_params=params)
    writer.send(None)  # start ffmpeg
    return writer


def film(clip: Clip, cfg: Any, progress: bool = True) -> Filmed:
    """Make one video (see the module docstring); returns what it wrote.

    Raises:
        BenchError: a bad run folder, an F that the re-simulation does not reproduce, a bad
            render setting (one line each, naming the file or key).
    """
    from tqdm import tqdm

    from bench.render.config import Settings, meshes
    from bench.render.frames import Filmer, side_by_side
    from bench.render.replay import load_run, render_robot, replay, torso_pitch_deg, torso_pitch_max_deg
    from bench.render.timeline import frame_instants, phases

    t0 = time.perf_counter()
    settings = Settings.of(cfg)
    run = load_run(clip.run_dir)
    out = Path(clip.out) if clip.out else run.path / VIDEO_NAME
    out.parent.mkdir(parents=True, exist_ok=True)
    replays = [replay(run, w) for w in clip.which]
    robot = render_robot(run, meshes(cfg))
    filmer = Filmer(robot, settings, run.problem.rollout.region, int(cfg.meshes.group))
    raw = settings.raw
    dt = replays[0].dt
    n_instants = len(replays[0].record.time)
    instants = frame_instants(n_instants, dt, settings.fps, settings.speed, settings.hold_end_s)
    plans = []
    for rp in replays:
        ph = phases(rp.record, dt, float(raw["phase"]["grasp_min_s"]))
        ghost = None
        if ph.grasp is not None:
            filmer.pose(rp.qpos[ph.grasp])
            ghost = filmer.box_pose()
        plans.append((rp, ph, ghost, _title(run, rp.which, rp.f, rp.feasible, clip.label), torso_pitch_deg(run, rp)))
    want_poster = raw["poster"] if clip.poster is None else clip.poster
    poster_k = next((ph.grasp for _, ph, _, _, _ in reversed(plans) if ph.grasp is not None), n_instants // 2)
    poster_frame = None
    tmp = out.with_name(f".{out.stem}.{os.getpid()}.tmp{out.suffix}")
    width, height = settings.size
    height += int(raw["overlay"]["strip_px"])  # the text strip above each panel
    writer = _writer(tmp, (width * len(plans), height), settings.fps, raw["video"])
    drawing = 0.0
    try:
        for k in tqdm(instants, desc=out.name, unit="frame", disable=not progress, dynamic_ncols=True):
            t1 = time.perf_counter()
            panels = []
            for rp, ph, ghost, title, pitch in plans:
                mode = "none" if ph.grasp is None else ("ghost" if k < ph.grasp else "held")
                stopped = ph.stop is not None and k >= ph.stop
                torso = "" if pitch is None else f" · torso pitch {pitch[k]:.0f}°"
                lines = [title, f"t = {k * dt:.2f} s{torso} · {ph.at(int(k))}"]
                panels.append(filmer.panel(rp.qpos[k], mode, ghost, lines, alert=stopped))
            drawing += time.perf_counter() - t1
            frame = np.ascontiguousarray(side_by_side(panels))
            if poster_frame is None and k >= poster_k:
                poster_frame = frame
            writer.send(frame)
        writer.close()
        os.replace(tmp, out)
    except BaseException:
        writer.close()
        tmp.unlink(missing_ok=True)
        raise
    finally:
        filmer.close()
    poster = None
    if want_poster:
        from PIL import Image

        poster = out.with_suffix(POSTER_SUFFIX)
        Image.fromarray(poster_frame if poster_frame is not None else frame).save(poster, optimize=True)
    n_panels = len(instants) * len(plans)
    return Filmed(out, poster, len(instants), out.stat().st_size, 1000 * drawing / max(1, n_panels),
                  time.perf_counter() - t0, {rp.which: rp.f for rp in replays},
                  {rp.which: torso_pitch_max_deg(run, rp) for rp in replays})


def _film_in_worker(clip: Clip, overrides: Sequence[str]) -> Filmed | str:
    """`film` in a spawned worker; an error comes back as one line (the caller goes on)."""
    from bench.render.config import load

    try:
        return film(clip, load(overrides), progress=False)
    except BenchError as err:
        return f"{clip.out or clip.run_dir}: {err}"
    except Exception as err:  # noqa: BLE001 - one video that fails must not stop the others
        why = str(err).splitlines()[0] if str(err) else ""
        return f"{clip.out or clip.run_dir}: {type(err).__name__}: {why}"


def film_many(clips: Sequence[Clip], overrides: Sequence[str] = (), n_jobs: int = 1,
              progress: bool = True) -> list[Filmed | str]:
    """Make several videos in `n_jobs` spawned processes; for each clip what it wrote, or the
    one-line reason it was not made. A bar counts the videos."""
    from joblib.externals.loky import get_reusable_executor
    from tqdm import tqdm

    from bench.render.config import GL_ENV, load

    cfg = load(overrides)
    if not clips:
        return []
    # A fresh executor (kill_workers, reuse=False): workers left by an earlier pool of this
    # process may have imported mujoco without the backend.
    executor = get_reusable_executor(max_workers=max(1, min(n_jobs, len(clips))), reuse=False, kill_workers=True,
                                     env={GL_ENV: str(cfg.render.backend)})
    futures = [executor.submit(_film_in_worker, clip, list(overrides)) for clip in clips]
    out: list[Filmed | str] = []
    with tqdm(total=len(futures), desc="videos", unit="video", disable=not progress, dynamic_ncols=True) as bar:
        for future in futures:
            out.append(future.result())
            bar.update(1)
    executor.shutdown(wait=True)
    return out
