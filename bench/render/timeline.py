"""Which control instant each video frame shows, and the lift's phase there.

Frames: frame i shows simulated time t_i = i · speed / fps, i.e. the nearest control instant
k = round(t_i / dt) (the roll-out is sampled at the control period dt, 10 ms; no
interpolation), and the last instant stays on screen for ``hold_end_s``.

Phases, from the roll-out's record (what the robot did, not what it was asked):

- **reach**: before the grasp instant (`Record.grasp_step`: both palms first in the grasp
  region, when the box's mass is added);
- **grasp**: from the grasp instant until the palms start rising: the last instant at the lowest
  mean height of the two measured palm points after the grasp (a hold at the bottom is part of
  the grasp), shown for at least ``render.phase.grasp_min_s``;
- **return**: after that, the palms rising with the box and the final hold.

Without a grasp the whole roll-out is "reach (no grasp)". After an early stop (a fall, see
`bench.rollout.EarlyStop`) or a failure, the label says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

REACH, GRASP, RETURN = "reach", "grasp", "return"


def frame_instants(n_instants: int, dt: float, fps: float, speed: float, hold_end_s: float) -> np.ndarray:
    """Control instant shown by each frame (int array)."""
    duration = (n_instants - 1) * dt  # s of simulated time
    n_frames = int(np.floor(duration / speed * fps + 1e-9)) + 1
    k = np.rint(np.arange(n_frames) * speed / fps / dt).astype(int)
    hold = int(round(hold_end_s * fps))
    return np.concatenate([np.minimum(k, n_instants - 1), np.full(hold, n_instants - 1, dtype=int)])


@dataclass(frozen=True)
class Phases:
    """The phase boundaries of one roll-out, as control instants."""

    grasp: int | None  # first instant of "grasp" (None: no grasp)
    rise: int | None  # first instant of "return"
    stop: int | None  # instant after which nothing was simulated (a fall or a failure), else None
    why_stop: str | None

    def at(self, k: int) -> str:
        """The label at control instant k."""
        if self.grasp is None:
            label = f"{REACH} (no grasp)"
        elif k < self.grasp:
            label = REACH
        elif self.rise is None or k < self.rise:
            label = GRASP
        else:
            label = RETURN
        if self.stop is not None and k >= self.stop and self.why_stop:
            label += f" · {self.why_stop}"
        return label


def phases(record, dt: float, grasp_min_s: float) -> Phases:
    """The phases of a `bench.rollout.Record` (see the module docstring)."""
    n = len(record.time)
    done = record.n_simulated if record.n_simulated is not None else n - 1
    stop = done if done < n - 1 else None
    why = "fell" if record.stopped else ("failed" if record.failure else None)
    g = record.grasp_step
    if g is None:
        return Phases(None, None, stop, why)
    palm_z = record.palms[g:done + 1, :, 2].mean(axis=1)  # m, mean height of the two palm points
    rise = g + len(palm_z) - 1 - int(np.argmin(palm_z[::-1]))  # the last instant at the lowest height
    rise = max(rise, g + int(round(grasp_min_s / dt)))
    return Phases(g, min(rise, n - 1), stop, why)
