"""`python -m bench.view run_dir=DIR [which=best|initial] [loop=false] [render.KEY=VALUE ...]`

Replays one point of a run live in MuJoCo's own viewer (`mujoco.viewer.launch_passive`), with
the iCub's meshes, the box and the grasp region: re-simulated from the stored weights (refused
when the F does not reproduce, as `bench.render` does), then played in real time
(``render.speed``), over and over until the window is closed (``loop=false``: once).

A window needs a display. Where there is none (``DISPLAY`` and ``WAYLAND_DISPLAY`` unset, as
on CI or over plain ssh) it says so in one line and exits with status 1: make a video instead
with ``python -m bench.render run_dir=DIR``.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Sequence

from bench.errors import BenchError, asks_for_help

EXIT_INPUT, EXIT_NO_DISPLAY = 2, 1
DISPLAY_ENV = ("DISPLAY", "WAYLAND_DISPLAY")
OWN_KEYS = ("run_dir", "which", "loop")
WHICH = {"best": "best", "initial": "initial", "start": "initial"}


def has_display() -> bool:
    """A window system to open a window on (X11 or Wayland)."""
    return any(os.environ.get(k) for k in DISPLAY_ENV)


def play(run_dir: str, which: str, loop: bool, overrides: Sequence[str]) -> None:
    """Re-simulate and play in the viewer (see the module docstring)."""
    from bench.render.config import Settings, load, meshes

    cfg = load(overrides)
    import mujoco
    import mujoco.viewer

    from bench.render.frames import box_between, decorate
    from bench.render.replay import load_run, render_robot, replay
    from bench.render.timeline import frame_instants, phases

    settings = Settings.of(cfg)
    raw = settings.raw
    run = load_run(run_dir)
    rp = replay(run, which)
    robot = render_robot(run, meshes(cfg))
    model, data = robot.model, mujoco.MjData(robot.model)
    payload = [model.body(b).id for b in robot.payload_bodies]
    ph = phases(rp.record, rp.dt, float(raw["phase"]["grasp_min_s"]))
    instants = frame_instants(len(rp.record.time), rp.dt, settings.fps, settings.speed, settings.hold_end_s)
    ghost = None
    if ph.grasp is not None:
        data.qpos[:] = rp.qpos[ph.grasp]
        mujoco.mj_kinematics(model, data)
        ghost = box_between(data.xpos[payload[0]], data.xpos[payload[1]], raw["box"])
    period = 1.0 / settings.fps  # s of wall time per frame
    with mujoco.viewer.launch_passive(model, data, show_left_ui=False, show_right_ui=False) as viewer:
        cam = settings.camera
        viewer.cam.lookat[:] = cam["lookat"]
        viewer.cam.distance = cam["distance"]
        viewer.cam.azimuth, viewer.cam.elevation = cam["azimuth"], cam["elevation"]
        viewer.opt.sitegroup[:] = 0
        while viewer.is_running():
            for k in instants:
                t0 = time.perf_counter()
                data.qpos[:] = rp.qpos[k]
                mujoco.mj_kinematics(model, data)
                with viewer.lock():
                    viewer.user_scn.ngeom = 0
                    if ph.grasp is None:
                        box, alpha = None, 0.0
                    elif k < ph.grasp:
                        box, alpha = ghost, float(raw["box"]["ghost_alpha"])
                    else:
                        box = box_between(data.xpos[payload[0]], data.xpos[payload[1]], raw["box"])
                        alpha = float(raw["box"]["rgba"][3])
                    decorate(viewer.user_scn, raw, run.problem.rollout.region, box, alpha)
                viewer.sync()
                if not viewer.is_running():
                    return
                time.sleep(max(0.0, period - (time.perf_counter() - t0)))
            if not loop:
                return


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point; the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if asks_for_help(argv, __doc__):
        return 0
    try:
        own, overrides = {}, []
        for arg in argv:
            key, sep, value = arg.partition("=")
            if not sep:
                raise BenchError(f"{arg}: expected key=value (run_dir=DIR, which=best|initial, loop=true|false)")
            if key in OWN_KEYS:
                own[key] = value
            elif key.split(".")[0] in ("render", "meshes"):
                overrides.append(arg)
            else:
                raise BenchError(f"{key}: unknown key (expected {', '.join(OWN_KEYS)}, "
                                 "or render.*/meshes.* of conf/render.yaml)")
        if "run_dir" not in own:
            raise BenchError("run_dir: missing (python -m bench.view run_dir=DIR, a folder with result.json)")
        which = own.get("which", "best")
        if which not in WHICH:
            raise BenchError(f"which={which}: expected one of {', '.join(WHICH)}")
        loop = own.get("loop", "true").lower()
        if loop not in ("true", "false"):
            raise BenchError(f"loop={own['loop']}: expected true or false")
        if not has_display():
            print(f"bench.view: no display here ({' and '.join(DISPLAY_ENV)} unset), so no viewer window; "
                  f"make a video instead: python -m bench.render run_dir={own['run_dir']}", file=sys.stderr)
            return EXIT_NO_DISPLAY
        play(own["run_dir"], WHICH[which], loop == "true", overrides)
    except BenchError as err:
        print(f"error: {str(err).splitlines()[0]}", file=sys.stderr)
        return EXIT_INPUT
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
