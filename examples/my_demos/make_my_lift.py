"""An example demonstration set that lives outside bench: one recording of your own.

``my_lift.mvnx`` stands for a recording of yours. It is made here from bench's embedded squat
r1 (60 Hz) by keeping every second frame (30 Hz), and written by bench's own MVNX writer; the
same script re-creates it byte for byte::

    python examples/my_demos/make_my_lift.py            # writes examples/my_demos/my_lift.mvnx

Use it as an initial set without touching bench (from the repository root: ``init.paths`` are
relative to the working directory)::

    python -m bench init=mine 'hydra.searchpath=[file://examples/my_demos/conf]'

or without a config file: ``python -m bench init=files init.paths=[examples/my_demos/my_lift.mvnx]``.

What bench reads from an MVNX file (docs/plugins.md): ``subject/@frameRate`` (Hz), the segment
labels of ``<segments>``, and per ``<frame type="normal">`` its ``time`` (ms), ``<position>``
(each segment's origin, x y z in metres) and ``<centerOfMass>`` (x y z, metres); Z up, the
person facing +X. The retargeting (conf/config.yaml, ``retarget:``) uses the segments Pelvis,
RightUpperLeg, RightLowerLeg, RightFoot, RightUpperArm, RightForeArm and RightHand.
"""

from __future__ import annotations

from pathlib import Path

from bench.demos import Recording, read_mvnx, write_mvnx
from bench.pipeline import DEMO_DIR

HERE = Path(__file__).resolve().parent


def make(out: Path = HERE / "my_lift.mvnx", step: int = 2) -> Path:
    """Write r1 with every `step`-th frame kept to `out`; the path written."""
    r1 = read_mvnx(DEMO_DIR / "r1.mvnx")
    mine = Recording(path=str(out), frame_rate_hz=r1.frame_rate_hz / step, segments=r1.segments,
                     time_s=r1.time_s[::step], positions=r1.positions[::step], com=r1.com[::step])
    comment = f"bench's r1 squat lift at 1/{step} of its frame rate (examples/my_demos/make_my_lift.py)"
    return write_mvnx(out, mine, subject_label="my-subject", comment=comment)


if __name__ == "__main__":
    print(make())
