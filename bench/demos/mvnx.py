"""Read and write Xsens MVNX motion-capture files (version 4 layout), by tag name.

What is read, per `<frame type="normal">` of `<mvnx><subject><frames>`:

- `time`: milliseconds since the start of the recording (Xsens' unit); returned as seconds
  from the first normal frame.
- `<position>`: 3 values (x y z, metres) per segment, in the order of `<segments>`.
- `<centerOfMass>`: the whole-body centre of mass, x y z in metres (Xsens MVN 2019+ appends
  its velocity and acceleration: 9 values; only the position is kept).

Positions are in the recording's world frame: Z up; for the embedded demonstrations the origin
is on the floor midway between the ankles, X forward (the person faces +X), Y to the left.

Elements are found by their local tag name, never by position: the parser is indifferent to
the namespace (`xmlns="http://www.xsens.com/mvn/mvnx"` or none) and to the presence or absence
of other blocks (orientation, velocity, sensors, joints …). Calibration frames (`identity`,
`tpose`, `tpose-isb`, any type other than `normal`) are skipped. Every defect is reported as a
`DemoError` whose one-line message names the file and what was expected.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from bench.errors import BenchError

MVNX_NAMESPACE = "http://www.xsens.com/mvn/mvnx"
MS_PER_S = 1000.0  # MVNX frame `time` is in milliseconds
_COM_LENGTHS = (3, 9)  # position only, or position + velocity + acceleration (MVN 2019+)


class DemoError(BenchError):
    """A demonstration file is missing or malformed (one line: the file and what was expected)."""


@dataclass(frozen=True, eq=False)
class Recording:
    """One motion-capture recording.

    Attributes:
        path: the file it was read from (or is meant for).
        frame_rate_hz: the nominal frame rate `subject/@frameRate`, Hz.
        segments: segment labels in file order (e.g. "Pelvis", "RightHand").
        time_s: (n,) seconds from the first normal frame.
        positions: (n, n_segments, 3) segment origins, metres, world frame of the recording
            (Z up). A segment's origin is its proximal joint (Xsens convention: RightHand =
            wrist, RightFoot = ankle, Pelvis = midway between the hips).
        com: (n, 3) whole-body centre of mass, metres, same frame.
    """

    path: str
    frame_rate_hz: float
    segments: tuple[str, ...]
    time_s: np.ndarray
    positions: np.ndarray
    com: np.ndarray

    def __post_init__(self) -> None:
        for name in ("time_s", "positions", "com"):
            array = np.array(getattr(self, name), dtype=float)
            array.setflags(write=False)  # frozen means frozen, arrays included
            object.__setattr__(self, name, array)
        n = self.time_s.shape[0]
        expected = {"positions": (n, len(self.segments), 3), "com": (n, 3)}
        for name, shape in expected.items():
            if getattr(self, name).shape != shape:
                raise DemoError(
                    f"{self.path}: expected {name} of shape {shape}, got {getattr(self, name).shape}"
                )

    @property
    def n_frames(self) -> int:
        """Number of (normal) frames."""
        return int(self.time_s.shape[0])

    def segment(self, name: str) -> np.ndarray:
        """(n, 3) positions of segment `name` (metres, world frame)."""
        try:
            index = self.segments.index(name)
        except ValueError:
            raise DemoError(
                f"{self.path}: expected a segment {name!r}, got no segment {name!r}; "
                f"the file has: {', '.join(self.segments)}"
            ) from None
        return self.positions[:, index, :]


# ----------------------------------------------------------------------------- reading


def _local(tag: str) -> str:
    """Tag name without its '{namespace}' prefix."""
    return tag.rsplit("}", 1)[-1]


def _children(element: ET.Element, name: str) -> list[ET.Element]:
    return [child for child in element if _local(child.tag) == name]


def _child(element: ET.Element, name: str, path: Path, where: str) -> ET.Element:
    found = _children(element, name)
    if not found:
        raise DemoError(f"{path}: expected a <{name}> element in {where} (an MVNX 4 file), got no <{name}>")
    return found[0]


def _numbers(text: str | None, path: Path, what: str) -> np.ndarray:
    try:
        values = np.array((text or "").split(), dtype=float)
    except ValueError:
        raise DemoError(f"{path}: expected numbers, got a non-numeric value in {what}") from None
    if not np.all(np.isfinite(values)):
        raise DemoError(f"{path}: expected finite numbers, got a non-finite value in {what}")
    return values


def read_mvnx(path: str | Path) -> Recording:
    """Read the normal frames of an MVNX file into a `Recording` (metres, seconds)."""
    path = Path(path)
    if not path.is_file():
        raise DemoError(f"{path}: expected an Xsens MVNX file, got nothing (file not found)")
    if path.stat().st_size == 0:
        raise DemoError(f"{path}: expected an Xsens MVNX file, got an empty file")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as error:
        line, column = error.position
        raise DemoError(
            f"{path}: expected an Xsens MVNX file (XML), got a truncated or malformed MVNX "
            f"(XML error at line {line}, column {column})"
        ) from None
    if _local(root.tag) != "mvnx":
        raise DemoError(f"{path}: expected <mvnx> as the root element, got <{_local(root.tag)}>")

    subject = _child(root, "subject", path, "<mvnx>")
    rate_text = subject.get("frameRate")
    if rate_text is None:
        raise DemoError(f"{path}: expected a number > 0 (Hz) as <subject> frameRate, got none "
                        "(<subject> has no frameRate)")
    try:
        frame_rate = float(rate_text)
    except ValueError:
        frame_rate = float("nan")
    if not frame_rate > 0:  # also rejects NaN
        raise DemoError(f"{path}: expected a number > 0 (Hz) as <subject> frameRate, got {rate_text!r}")

    segment_elements = _children(_child(subject, "segments", path, "<subject>"), "segment")
    segments = tuple(segment.get("label", "") for segment in segment_elements)
    if not segments or not all(segments):
        raise DemoError(f"{path}: expected labelled <segment> elements in <segments>, got "
                        f"{len(segments)} segments, {sum(not s for s in segments)} without a label")

    frames = _child(subject, "frames", path, "<subject>")
    times, positions, coms = [], [], []
    for frame in _children(frames, "frame"):
        if frame.get("type", "normal") != "normal":
            continue  # identity / tpose / tpose-isb calibration frames
        where = f"frame index={frame.get('index', '?')}"
        time_values = _numbers(frame.get("time"), path, f"{where} attribute time")
        if time_values.size != 1:
            raise DemoError(f"{path}: expected one time (ms) in {where}, got {time_values.size} values")
        position = _numbers(
            _child(frame, "position", path, where).text, path, f"{where} <position>"
        )
        if position.size != 3 * len(segments):
            raise DemoError(
                f"{path}: expected {3 * len(segments)} values in {where} <position> "
                f"(3 per segment, {len(segments)} segments), got {position.size}"
            )
        com = _numbers(
            _child(frame, "centerOfMass", path, where).text, path, f"{where} <centerOfMass>"
        )
        if com.size not in _COM_LENGTHS:
            raise DemoError(
                f"{path}: expected 3 (or 9) values in {where} <centerOfMass>, got {com.size}"
            )
        times.append(time_values[0])
        positions.append(position.reshape(len(segments), 3))
        coms.append(com[:3])
    if not times:
        raise DemoError(f'{path}: expected a <frame type="normal"> in <frames>, got none')

    time_ms = np.array(times)
    return Recording(
        path=str(path),
        frame_rate_hz=frame_rate,
        segments=segments,
        time_s=(time_ms - time_ms[0]) / MS_PER_S,
        positions=np.stack(positions),
        com=np.stack(coms),
    )


# ----------------------------------------------------------------------------- writing


def _format(values: np.ndarray, decimals: int) -> str:
    # round, then add 0.0 so that -0.0 prints as 0.000000 (bytes must not depend on the sign
    # of a zero that came out of a subtraction)
    return " ".join(f"{round(float(v), decimals) + 0.0:.{decimals}f}" for v in values)


def write_mvnx(
    path: str | Path,
    recording: Recording,
    *,
    subject_label: str = "subject",
    comment: str = "",
    decimals: int = 6,
) -> Path:
    """Write `recording` as an MVNX 4 file, byte-for-byte deterministic.

    The file has the Xsens namespace, `version="4"`, the segment list and one
    `<frame type="normal">` per sample with `time` in milliseconds (3 decimals), `<position>`
    and `<centerOfMass>` in metres with `decimals` decimals. Fixed attribute order, UTF-8,
    '\\n' line endings, no timestamps. Returns the path written.
    """
    path = Path(path)
    n_segments = len(recording.segments)
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<mvnx version="4" xmlns="{MVNX_NAMESPACE}">',
        f"<comment>{escape(comment)}</comment>",
        f"<subject label={quoteattr(subject_label)} "
        f'frameRate="{recording.frame_rate_hz:.10g}" segmentCount="{n_segments}">',
        "<segments>",
    ]
    lines += [
        f'<segment label={quoteattr(label)} id="{i + 1}"/>'
        for i, label in enumerate(recording.segments)
    ]
    lines += ["</segments>", f'<frames segmentCount="{n_segments}">']
    for k in range(recording.n_frames):
        time_ms = _format(recording.time_s[k : k + 1] * MS_PER_S, 3)
        lines += [
            f'<frame time="{time_ms}" index="{k}" type="normal">',
            f"<position>{_format(recording.positions[k].ravel(), decimals)}</position>",
            f"<centerOfMass>{_format(recording.com[k], decimals)}</centerOfMass>",
            "</frame>",
        ]
    lines += ["</frames>", "</subject>", "</mvnx>", ""]
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", encoding="utf-8", newline="\n") as stream:
        stream.write("\n".join(lines))
    return path
