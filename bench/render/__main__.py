"""`python -m bench.render run_dir=DIR [which=...] [out=FILE] [render.KEY=VALUE ...]`

Writes ``DIR/lift.mp4`` (and ``DIR/lift.png``, its poster): the run's start and its best point
side by side, from the same camera, re-simulated from the stored weights (refused when the F
re-simulated differs from the stored one). Keys:

- ``run_dir``: a run folder (``outputs/<date>/<time>`` of ``python -m bench``, or
  ``<out>/runs/<key>`` of a grid) — required;
- ``which``: ``both`` (default: start | best), ``initial`` or ``best`` (one panel);
- ``out``: the video's path (default ``DIR/lift.mp4``);
- any key of conf/render.yaml: ``render.size=[480,270]``, ``render.fps=30``,
  ``render.camera=front``, ``meshes.alpha=0.8`` ...

Bad input ends with one line on stderr naming the key or file, and exit status 2.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

EXIT_INPUT = 2
WHICH = {"both": ("initial", "best"), "initial": ("initial",), "start": ("initial",), "best": ("best",)}
OWN_KEYS = ("run_dir", "which", "out")


def parse(argv: Sequence[str]) -> tuple[dict[str, str], list[str]]:
    """(this command's keys, render config overrides) from ``key=value`` arguments."""
    from bench.errors import BenchError

    own, overrides = {}, []
    for arg in argv:
        key, sep, value = arg.partition("=")
        if not sep:
            raise BenchError(f"{arg}: expected key=value (run_dir=DIR, which=both|initial|best, out=FILE, "
                             "render.KEY=VALUE)")
        if key in OWN_KEYS:
            own[key] = value
        elif key.split(".")[0] in ("render", "meshes", "html"):
            overrides.append(arg)
        else:
            raise BenchError(f"{key}: unknown key (expected {', '.join(OWN_KEYS)}, "
                             "or render.*/meshes.* of conf/render.yaml)")
    if "run_dir" not in own:
        raise BenchError("run_dir: missing (python -m bench.render run_dir=DIR, a folder with result.json)")
    if own.get("which", "both") not in WHICH:
        raise BenchError(f"which={own['which']}: expected one of {', '.join(WHICH)}")
    return own, overrides


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point; the exit status."""
    from bench.errors import BenchError, asks_for_help

    argv = list(sys.argv[1:] if argv is None else argv)
    if asks_for_help(argv, __doc__):
        return 0
    try:
        own, overrides = parse(argv)
        from bench.render.config import load, use_backend

        cfg = load(overrides)
        use_backend(str(cfg.render.backend))  # before mujoco is imported (by the steps below)
        from bench.render.video import Clip, film

        done = film(Clip(own["run_dir"], WHICH[own.get("which", "both")], own.get("out")), cfg)
    except BenchError as err:
        print(f"error: {str(err).splitlines()[0]}", file=sys.stderr)
        return EXIT_INPUT
    print(f"bench.render: wrote {done.path} ({done.bytes / 1024:.0f} kB, {done.n_frames} frames, "
          f"{done.frame_ms:.1f} ms per panel, {done.wall_s:.1f} s)"
          + (f" and {done.poster}" if done.poster else "")
          + "; F re-simulated = stored: " + ", ".join(f"{w} {f:.6g}" for w, f in done.f.items())
          + "; deepest torso pitch: " + ", ".join(f"{w} {v:.1f} deg" for w, v in done.torso_pitch_max_deg.items()
                                                  if v is not None), file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
