"""MVNX reader/writer: round trip, tag-name parsing, and one-line errors naming the file."""

from pathlib import Path

import numpy as np
import pytest

from bench.demos.mvnx import DemoError, Recording, read_mvnx, write_mvnx
from bench.errors import BenchError

pytestmark = pytest.mark.unit

SEGMENTS = ("Pelvis", "RightHand", "LeftHand")


def _recording(path: str = "mem.mvnx") -> Recording:
    n = 5
    t = np.arange(n) / 60.0
    positions = np.stack(
        [np.column_stack([np.sin(t + i), 0.1 * i - t, np.cos(t * i) - 0.5]) for i in range(3)],
        axis=1,
    )
    com = np.column_stack([0.05 + t, np.zeros(n), 1.0 - t])
    return Recording(path, 60.0, SEGMENTS, t, positions, com)


def test_round_trip(tmp_path: Path) -> None:
    original = _recording()
    path = write_mvnx(tmp_path / "a.mvnx", original, subject_label="x & <y>")
    back = read_mvnx(path)
    assert back.path == str(path)
    assert back.segments == SEGMENTS
    assert back.frame_rate_hz == 60.0
    np.testing.assert_allclose(back.time_s, original.time_s, atol=1e-6)
    np.testing.assert_allclose(back.positions, original.positions, atol=1e-6)
    np.testing.assert_allclose(back.com, original.com, atol=1e-6)
    np.testing.assert_allclose(back.segment("LeftHand"), original.positions[:, 2], atol=1e-6)


def test_writer_is_deterministic_and_canonical(tmp_path: Path) -> None:
    a = write_mvnx(tmp_path / "a.mvnx", _recording()).read_bytes()
    b = write_mvnx(tmp_path / "b.mvnx", _recording()).read_bytes()
    assert a == b
    assert b"\r" not in a and b"-0.000000" not in a
    assert a.startswith(b'<?xml version="1.0" encoding="UTF-8"?>\n<mvnx version="4" xmlns=')
    assert b'<frame time="16.667" index="1" type="normal">' in a  # time in ms


def test_recording_is_read_only() -> None:
    with pytest.raises(ValueError):
        _recording().positions[0, 0, 0] = 1.0


def _xml(frames: str, namespace: bool = True, rate: str = 'frameRate="100"') -> str:
    xmlns = ' xmlns="http://www.xsens.com/mvn/mvnx"' if namespace else ""
    return f"""<?xml version="1.0" encoding="UTF-8" standalone="yes"?>
<mvnx version="4"{xmlns}>
<mvn version="2022.0.0" build="1"/>
<comment>recorded</comment>
<subject label="p1" {rate} segmentCount="2" configuration="FullBody">
<segments>
<segment label="Pelvis" id="1"><points><point label="pHipOrigin">
<pos_b>0 0 0</pos_b></point></points></segment>
<segment label="T8" id="2"/>
</segments>
<sensors><sensor label="Pelvis"/></sensors>
<joints><joint label="jL5S1"><connector1>Pelvis/jL5S1</connector1></joint></joints>
<frames segmentCount="2" sensorCount="1" jointCount="1">
{frames}
</frames>
</subject>
</mvnx>
"""


_CALIBRATION = """<frame time="0" index="" tc="" ms="" type="identity">
<orientation>1 0 0 0 1 0 0 0</orientation><position>0 0 0 0 0 0</position></frame>
<frame time="0" index="" type="tpose"><position>9 9 9 9 9 9</position></frame>
<frame time="0" index="" type="tpose-isb"><position>8 8 8 8 8 8</position></frame>"""


def _normal(time: str, position: str, com: str = "<centerOfMass>0.1 0 0.9</centerOfMass>") -> str:
    return f"""<frame time="{time}" index="0" tc="00:00:01:00" ms="1700000000000" type="normal">
<orientation>1 0 0 0 1 0 0 0</orientation>
<position>{position}</position>
<velocity>0 0 0 0 0 0</velocity>
<sensorFreeAcceleration>0 0 0</sensorFreeAcceleration>
{com}
<jointAngle>0 0 0</jointAngle>
</frame>"""


_TWO_NORMAL = (
    _CALIBRATION
    + _normal("1000", "0 0 1 0 0 1.5")
    + _normal("1010", "0.1 0 1 0.2 0 1.4", "<centerOfMass>0.2 0 0.8 1 1 1 2 2 2</centerOfMass>")
)


@pytest.mark.parametrize("namespace", [True, False])
def test_reads_by_tag_name_with_or_without_namespace(tmp_path: Path, namespace: bool) -> None:
    path = tmp_path / "real.mvnx"
    path.write_text(_xml(_TWO_NORMAL, namespace=namespace))
    rec = read_mvnx(path)
    assert rec.segments == ("Pelvis", "T8")
    assert rec.frame_rate_hz == 100.0
    np.testing.assert_allclose(rec.time_s, [0.0, 0.010])  # calibration frames skipped
    np.testing.assert_allclose(rec.segment("T8"), [[0, 0, 1.5], [0.2, 0, 1.4]])
    np.testing.assert_allclose(rec.com, [[0.1, 0, 0.9], [0.2, 0, 0.8]])  # position part only


def test_unknown_segment_names_file_and_lists_segments(tmp_path: Path) -> None:
    path = tmp_path / "real.mvnx"
    path.write_text(_xml(_TWO_NORMAL))
    with pytest.raises(DemoError, match=r"real\.mvnx: expected a segment 'Head', got no segment 'Head'.*Pelvis, T8"):
        read_mvnx(path).segment("Head")


_GOOD = _normal("0", "0 0 1 0 0 1.5")
_BAD_FILES = {
    "empty": ("", "empty file"),
    "truncated": (_xml(_GOOD)[:-60], r"truncated or malformed MVNX \(XML error at line \d+"),
    "not_xml": ("this is not xml", "truncated or malformed"),
    "wrong_root": ("<bvh/>", "expected <mvnx>"),
    "no_subject": ('<mvnx version="4"><comment/></mvnx>', "no <subject>"),
    "no_segments": (_xml(_GOOD).replace("segments>", "segs>"), "no <segments>"),
    "no_frames": (_xml(_GOOD).replace("frames", "frms"), "no <frames>"),
    "no_normal_frame": (_xml(_CALIBRATION), 'expected a <frame type="normal"> in <frames>, got none'),
    "short_position": (_xml(_normal("0", "0 0 1 0 0")), r"expected 6 values in frame .* <position> .*, got 5"),
    "no_com": (_xml(_normal("0", "0 0 1 0 0 1.5", com="")), "no <centerOfMass>"),
    "bad_com": (_xml(_normal("0", "0 0 1 0 0 1.5", "<centerOfMass>1 2</centerOfMass>")), "3"),
    "no_position": (_xml(_GOOD.replace("position>", "pos>")), "no <position>"),
    "text_value": (_xml(_normal("0", "0 0 1 0 zero 1.5")), "non-numeric value in frame"),
    "nan_value": (_xml(_normal("0", "0 0 1 0 nan 1.5")), "non-finite value"),
    "bad_time": (_xml(_normal("soon", "0 0 1 0 0 1.5")), "non-numeric value in frame"),
    "no_rate": (_xml(_GOOD, rate=""), "has no frameRate"),
    "zero_rate": (_xml(_GOOD, rate='frameRate="0"'), "expected a number > 0"),
    "negative_rate": (_xml(_GOOD, rate='frameRate="-60"'), "expected a number > 0"),
    "text_rate": (_xml(_GOOD, rate='frameRate="fast"'), "expected a number > 0"),
}


@pytest.mark.parametrize("case", sorted(_BAD_FILES))
def test_bad_files_give_one_line_naming_the_file(tmp_path: Path, case: str) -> None:
    text, expected = _BAD_FILES[case]
    path = tmp_path / f"{case}.mvnx"
    path.write_text(text)
    with pytest.raises(DemoError, match=expected) as caught:
        read_mvnx(path)
    message = str(caught.value)
    assert message.startswith(f"{path}: expected ") and ", got " in message and "\n" not in message
    assert isinstance(caught.value, BenchError)


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "absent.mvnx"
    with pytest.raises(DemoError, match=f"{path}: expected an Xsens MVNX file, got nothing \\(file not found\\)"):
        read_mvnx(path)
