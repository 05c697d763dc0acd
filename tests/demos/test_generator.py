"""The embedded demonstrations: reproducible bytes and the squat/stoop properties of
bench/data/demos/generator.yaml."""

from pathlib import Path

import numpy as np
import pytest

from bench.demos import generator
from bench.demos.mvnx import Recording, read_mvnx

CFG = generator.load_config()
BODY = generator.build_body(CFG)
SQUATS, STOOPS = list(CFG.lifts.squat.names), list(CFG.lifts.stoop.names)
NAMES = SQUATS + STOOPS
TOLERANCE = 1e-4  # m: the bottom posture is solved onto the hand target (nested root finds)


@pytest.fixture(scope="module")
def target() -> np.ndarray:
    """The wrist's target at the grasp (x, z), m: the robot's grasp target in the human's frame."""
    return generator.hand_target(CFG, BODY)


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    return generator.generate(tmp_path_factory.mktemp("demos"))


@pytest.fixture(scope="module")
def demos() -> dict[str, Recording]:
    return {name: read_mvnx(generator.DATA_DIR / f"{name}.mvnx") for name in NAMES}


@pytest.mark.integration
def test_generator_recreates_the_committed_files_bit_for_bit(regenerated: list[Path]) -> None:
    assert [p.stem for p in regenerated] == NAMES
    for path in regenerated:
        assert path.read_bytes() == (generator.DATA_DIR / path.name).read_bytes(), path.name


@pytest.mark.integration
def test_cli_writes_to_out(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    generator.main(["--out", str(tmp_path)])
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f"{n}.mvnx" for n in NAMES)
    assert str(tmp_path / "r1.mvnx") in capsys.readouterr().out


# ----------------------------------------------------------------------------- measures


def trunk_flexion_deg(rec: Recording) -> np.ndarray:
    """Angle of the Pelvis -> T8 vector from the vertical, forward positive."""
    v = rec.segment("T8") - rec.segment("Pelvis")
    return np.degrees(np.arctan2(v[:, 0], v[:, 2]))


def knee_flexion_deg(rec: Recording) -> np.ndarray:
    thigh = rec.segment("RightUpperLeg") - rec.segment("RightLowerLeg")
    shank = rec.segment("RightFoot") - rec.segment("RightLowerLeg")
    cos = np.sum(thigh * shank, 1) / np.linalg.norm(thigh, axis=1) / np.linalg.norm(shank, axis=1)
    return 180.0 - np.degrees(np.arccos(np.clip(cos, -1, 1)))


def pelvis_drop(rec: Recording) -> float:
    z = rec.segment("Pelvis")[:, 2]
    return float(z[0] - z.min())


# ----------------------------------------------------------------------------- properties


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.unit
def test_timing_and_stillness(demos: dict[str, Recording], name: str) -> None:
    rec = demos[name]
    assert rec.frame_rate_hz == 60.0
    np.testing.assert_allclose(np.diff(rec.time_s), 1 / 60, atol=2e-6)
    assert 4.0 <= rec.time_s[-1] <= 6.0
    assert len(rec.segments) == 23 and rec.segments == generator.SEGMENTS
    # stands still at both ends, moves smoothly in between (< 2 cm per frame anywhere)
    steps = np.linalg.norm(np.diff(rec.positions, axis=0), axis=2)
    assert steps[:5].max() < 1e-6 and steps[-5:].max() < 1e-6
    assert steps.max() < 0.02


@pytest.mark.parametrize("name", SQUATS)
@pytest.mark.unit
def test_squat_bends_knees_deeply_with_a_straight_back(
    demos: dict[str, Recording], name: str
) -> None:
    rec = demos[name]
    assert 0.20 <= pelvis_drop(rec) <= 0.45  # as deep as reaching the box takes
    assert 0.0 <= trunk_flexion_deg(rec).max() <= 30.0
    assert knee_flexion_deg(rec).max() > 80.0


@pytest.mark.parametrize("name", STOOPS)
@pytest.mark.unit
def test_stoop_bends_the_back_with_knees_nearly_straight(
    demos: dict[str, Recording], name: str
) -> None:
    rec = demos[name]
    assert pelvis_drop(rec) <= 0.05
    assert 45.0 <= trunk_flexion_deg(rec).max() <= 90.0
    assert knee_flexion_deg(rec).max() < 25.0  # vs > 80 in the squats (the bottom's is its input, ~15 deg)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.integration
def test_the_wrist_reaches_the_robots_target_at_the_bottom(demos: dict[str, Recording], name: str,
                                                            target: np.ndarray) -> None:
    rec = demos[name]
    k = int(np.argmin(rec.segment("Pelvis")[:, 2]))  # the bottom of the lift
    for side, sign in (("Right", -1.0), ("Left", 1.0)):
        wrist = rec.segment(f"{side}Hand")
        assert np.hypot(*(wrist[k, [0, 2]] - target)) < TOLERANCE
        assert wrist[k, 1] == pytest.approx(sign * BODY.shoulder_half_width, abs=1e-6)
        assert wrist[:, 2].min() > target[1] - 1e-3  # never dips below it


@pytest.mark.integration
def test_hand_target_is_the_inverse_of_eq10(target: np.ndarray) -> None:
    """Retargeted as bench retargets the hands (Eq. 10: their ratio and both starts), the
    human's wrist target lands on the robot's grasp target."""
    from hydra.utils import instantiate

    from bench.config import load_config
    from bench.pipeline import human_limbs, initial_data, robot_limbs, robot_point
    from bench.retarget import retarget

    cfg = load_config()
    rt = cfg.retarget
    robot = instantiate(cfg.robot, _convert_="all")
    data = initial_data(robot)
    demo = generator.simulate(CFG, BODY, generator.make_plans(CFG)[0], target)
    k = int(np.argmin(demo.segment("Pelvis")[:, 2]))
    for name in ("hand_x", "hand_z"):
        spec = rt.trajectories[name]
        ratio = (robot_limbs(robot, data, {spec.limb: robot.limbs[spec.limb]})[spec.limb]
                 / human_limbs(demo, {spec.limb: rt.human_limbs[spec.limb]})[spec.limb])
        axis = {"x": 0, "z": 2}[spec.axis]
        y = retarget(demo.segment(spec.human)[:, axis], ratio, robot_point(robot.model, data, robot, spec.robot)[axis])
        assert y[k] == pytest.approx(float(CFG.grasp.robot_target[spec.axis]), abs=1e-9)


@pytest.mark.integration
def test_cli_reads_another_config(tmp_path: Path) -> None:
    other = tmp_path / "generator.yaml"
    other.write_text(generator.CONFIG_PATH.read_text().replace("subject_label: winter-1.75m-70kg",
                                                               "subject_label: someone-else"))
    generator.main(["--out", str(tmp_path), "--config", str(other)])
    assert "someone-else" in (tmp_path / "r1.mvnx").read_text()
    with pytest.raises(SystemExit):
        generator.main(["--config", str(tmp_path / "missing.yaml")])


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.unit
def test_com_stays_over_the_feet(demos: dict[str, Recording], name: str) -> None:
    com_x = demos[name].com[:, 0]
    heel, toe = BODY.support_x
    assert heel < com_x.min() and com_x.max() < toe
    assert com_x[0] == pytest.approx(CFG.posture.com_x_standing, abs=1e-6)
    np.testing.assert_allclose(demos[name].com[:, 1], 0.0, atol=1e-6)


@pytest.mark.unit
def test_first_frame_limb_lengths_match_winter(demos: dict[str, Recording]) -> None:
    height = CFG.human.height
    for rec in demos.values():
        hip, ankle = rec.segment("RightUpperLeg")[0], rec.segment("RightFoot")[0]
        leg = np.linalg.norm(hip - ankle) + ankle[2]
        assert leg == pytest.approx(0.530 * height, rel=0.01)  # Winter: hip height
        arm = np.linalg.norm(rec.segment("RightUpperArm")[0] - rec.segment("RightHand")[0])
        assert arm == pytest.approx((0.186 + 0.146) * height, rel=0.01)
        left = rec.positions[:, [rec.segments.index(s) for s in rec.segments if "Left" in s]]
        right = rec.positions[:, [rec.segments.index(s) for s in rec.segments if "Right" in s]]
        np.testing.assert_allclose(left * [1, -1, 1], right, atol=1e-6)  # mirrored sides


@pytest.mark.unit
def test_demonstrations_vary(demos: dict[str, Recording]) -> None:
    for group in (SQUATS, STOOPS):
        drops = [round(pelvis_drop(demos[n]), 4) for n in group]
        durations = [demos[n].time_s[-1] for n in group]
        assert len(set(drops)) == len(group) and len(set(durations)) > 1
