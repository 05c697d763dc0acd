"""Generate the embedded demonstrations: 9 box lifts of a human model, written as MVNX files.

    python -m bench.demos.generator [--out DIR] [--config FILE]   # default: bench/data/demos/, its generator.yaml

Every number lives in `bench/data/demos/generator.yaml` (with its sources). The model:

- **Body.** A 1.75 m, 70 kg human with Winter's segment lengths (fractions of height), masses
  (fractions of body mass) and centres of mass (fractions along each segment). A sagittal
  chain: ankle fixed on the floor, shank, thigh, a rigid trunk from the hips to the shoulders,
  head and neck in line with the trunk; arms hang from the shoulders. The left and right sides
  are identical, at ± half of Winter's hip width (legs) and shoulder width (arms).
- **World frame.** Origin on the floor midway between the ankles, X forward (the person faces
  +X), Y left, Z up. Positions are metres.
- **Inputs of a lift.** Each frame is fixed by a progress s(t) ∈ [0, 1] (minimum-jerk
  10τ³ − 15τ⁴ + 6τ⁵, so velocities and accelerations start and end at zero): pelvis (hip
  midpoint) height = standing − drop·s, trunk flexion = flexion·s (drop and flexion those of
  the bottom posture, see Grasp), shoulder protraction =
  protraction·s, arm angles interpolated between a rest posture and the grasp posture.
  Phases: stand still, descend (s 0 → 1), hold, stand up with the box (s 1 → 0, the arms
  going to a carrying posture), stand still.
- **Balance.** The hip's X is not an input: for each frame a 1-D root find (brentq) places it
  so that the whole-body CoM X sits at a point over the feet (quiet standing value, moving
  slightly forward while reaching, `com_x_shift`·s). The knee follows from the 2-link leg IK
  (ankle → hip), bending forward.
- **Grasp.** The box is the robot's: the human's hand point (RightHand, the wrist) goes at the
  grasp where the robot's grasp target maps to through the inverse of Eq. 10,
  y_h = y_h0 + (y_r − y_r0) / k, with the start points and the hands' ratio k of bench's own
  retargeting (`bench.pipeline`, the robot of `grasp.robot_overrides`). The arms reach it nearly
  straight (a fixed elbow flexion), and each strategy's depth is what reaching it takes: a
  squat keeps its trunk flexion and bends the legs (the pelvis drop is solved), a stoop keeps
  its knees nearly straight (a small pelvis drop) and flexes the trunk (solved). The handles
  follow from the grip: `grip_along_hand`·hand length beyond the wrist along the forearm, at
  each shoulder's Y. The bottom's arm angles end the descent's interpolation.
- **Variation.** Each demonstration draws, from `numpy.random.default_rng(seed)` in a fixed
  order, uniform relative variations of its depth (the strategy's fixed input: the squat's
  trunk flexion, the stoop's knee flexion), timing (the still phases) and speed (the moving
  phases).

Output: the 23 Xsens segment origins (proximal joints: Pelvis = hip midpoint, RightUpperLeg =
right hip, RightLowerLeg = knee, RightFoot = ankle, RightToe = ball of the foot,
RightUpperArm = shoulder, RightForeArm = elbow, RightHand = wrist …) and the whole-body CoM
of the segment masses (box excluded), at 60 Hz. Same bytes on every run.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np
from omegaconf import DictConfig, OmegaConf
from scipy.optimize import brentq

from bench.demos.mvnx import DemoError, Recording, write_mvnx

DATA_DIR = Path(__file__).resolve().parent.parent / "data" / "demos"
CONFIG_PATH = DATA_DIR / "generator.yaml"

SEGMENTS = (
    "Pelvis", "L5", "L3", "T12", "T8", "Neck", "Head",
    "RightShoulder", "RightUpperArm", "RightForeArm", "RightHand",
    "LeftShoulder", "LeftUpperArm", "LeftForeArm", "LeftHand",
    "RightUpperLeg", "RightLowerLeg", "RightFoot", "RightToe",
    "LeftUpperLeg", "LeftLowerLeg", "LeftFoot", "LeftToe",
)  # fmt: skip

# Segments given by a sagittal point and a side (-1 right, +1 left, 0 midline); the lateral
# offsets are the model's half-widths (see `_lateral`).
_SIDES = {"Right": -1.0, "Left": 1.0}
_LIMB_POINTS = {
    "Shoulder": "clavicle", "UpperArm": "shoulder", "ForeArm": "elbow", "Hand": "wrist",
    "UpperLeg": "hip", "LowerLeg": "knee", "Foot": "ankle", "Toe": "ball",
}  # fmt: skip
_MIDLINE_POINTS = {"Pelvis": "hip", "Neck": "neck", "Head": "head"}


def load_config(path: str | Path = CONFIG_PATH) -> DictConfig:
    """The generator's parameters (see generator.yaml for units and sources)."""
    return cast(DictConfig, OmegaConf.load(path))  # a mapping at the top: a DictConfig


# ----------------------------------------------------------------------------- human model


@dataclass(frozen=True)
class Body:
    """Segment lengths (m), masses (kg) and CoM fractions of the human model."""

    length: dict[str, float]  # m
    mass: dict[str, float]  # kg, one segment of each kind (limbs counted twice in the CoM)
    com_fraction: dict[str, float]  # from the proximal end
    hip_half_width: float  # m
    shoulder_half_width: float  # m
    heel: float  # m behind the ankle
    ball: float  # m in front of the ankle
    spine: dict[str, float]  # fractions along the trunk line hip -> neck
    clavicle_lateral: float  # m
    grip: float  # m from the wrist along the hand

    @property
    def leg(self) -> float:
        """Hip -> ankle length with the knee straight, m."""
        return self.length["shank"] + self.length["thigh"]

    @property
    def support_x(self) -> tuple[float, float]:
        """Heel and toe X (m, world): the feet's extent on the floor."""
        return -self.heel, self.length["foot"] - self.heel


def build_body(cfg: DictConfig) -> Body:
    """Scale Winter's fractions to the configured height and mass."""
    human = cfg.human
    length = {k: float(v) * human.height for k, v in human.lengths.items()}
    foot, layout = length["foot"], human.spine_layout
    return Body(
        length=length,
        mass={k: float(v) * human.mass for k, v in human.masses.items()},
        com_fraction={k: float(v) for k, v in human.com_from_proximal.items()},
        hip_half_width=length["hip_width"] / 2,
        shoulder_half_width=length["shoulder_width"] / 2,
        heel=human.foot_geometry.heel_behind_ankle * foot,
        ball=human.foot_geometry.ball_forward * foot,
        spine={k: float(layout[k]) for k in ("L5", "L3", "T12", "T8", "clavicle")},
        clavicle_lateral=layout.clavicle_lateral * length["shoulder_width"] / 2,
        grip=human.grip_along_hand * length["hand"],
    )


def _unit(angle: float) -> np.ndarray:
    """Sagittal (x, z) unit vector at `angle` rad from the downward vertical, + forward."""
    return np.array([np.sin(angle), -np.cos(angle)])


def _two_link(
    base: np.ndarray, tip: np.ndarray, l1: float, l2: float, bend: float
) -> np.ndarray:
    """Middle joint of a planar 2-link chain from `base` towards `tip` (lengths l1, l2).

    With u the unit vector base -> tip, the joint lies on the side of (u_z, -u_x) for
    bend = +1 (backward when the chain points down) and on the other side for bend = -1.
    Out of reach, the chain is stretched straight towards the tip."""
    offset = tip - base
    d = float(np.hypot(*offset))
    u = offset / d
    d = min(d, l1 + l2)
    cos_a = np.clip((l1**2 + d**2 - l2**2) / (2 * l1 * d), -1.0, 1.0)
    normal = bend * np.array([u[1], -u[0]])
    return base + l1 * (cos_a * u + np.sqrt(1 - cos_a**2) * normal)


def sagittal_points(
    body: Body, hip: np.ndarray, trunk: float, arm: float, elbow: float, protraction: float
) -> dict[str, np.ndarray]:
    """Sagittal (x, z) joint positions, m, for a hip position (m), trunk flexion (rad, forward
    from vertical), upper-arm angle (rad from the downward vertical, + forward), elbow
    flexion (rad) and shoulder protraction (m, the shoulder joints moved forward of the
    trunk line by the shoulder girdle). The ankle is fixed at (0, ankle height); the knee
    bends forward."""
    L = body.length
    ankle = np.array([0.0, L["ankle_height"]])
    # leg IK from the hip down: the knee lies forward of the hip -> ankle line
    knee = _two_link(hip, ankle, L["thigh"], L["shank"], bend=-1.0)
    up = np.array([np.sin(trunk), np.cos(trunk)])
    forward = np.array([np.cos(trunk), -np.sin(trunk)])  # perpendicular to the trunk
    neck = hip + L["trunk"] * up  # C7-T1, top of Winter's trunk
    shoulder = neck + protraction * forward
    elbow_point = shoulder + L["upper_arm"] * _unit(arm)
    forearm_dir = _unit(arm + elbow)
    wrist = elbow_point + L["forearm"] * forearm_dir
    points = {
        "ankle": ankle,
        "ball": np.array([body.ball, 0.0]),
        "knee": knee,
        "hip": np.asarray(hip, dtype=float),
        "neck": neck,
        "shoulder": shoulder,
        "head": neck + L["head_origin"] * up,
        "ear": neck + L["head_neck"] * up,
        "elbow": elbow_point,
        "wrist": wrist,
        "grip": wrist + body.grip * forearm_dir,
        "fingertip": wrist + L["hand"] * forearm_dir,
    }
    points.update({name: hip + f * L["trunk"] * up for name, f in body.spine.items()})
    return points


# (segment kind, proximal point, distal point, bilateral?) for the CoM
_MASS_SEGMENTS = (
    ("foot", "ankle", "ball", True),
    ("shank", "knee", "ankle", True),
    ("thigh", "hip", "knee", True),
    ("trunk", "hip", "neck", False),
    ("head_neck", "neck", "ear", False),
    ("upper_arm", "shoulder", "elbow", True),
    ("forearm", "elbow", "wrist", True),
    ("hand", "wrist", "fingertip", True),
)


def body_com(body: Body, points: dict[str, np.ndarray]) -> np.ndarray:
    """Whole-body CoM (x, z), m, from Winter's segment masses and CoM fractions (both sides
    are symmetric, so the CoM's Y is 0)."""
    weighted, total = np.zeros(2), 0.0
    for kind, proximal, distal, bilateral in _MASS_SEGMENTS:
        m = body.mass[kind] * (2 if bilateral else 1)
        p = points[proximal] + body.com_fraction[kind] * (points[distal] - points[proximal])
        weighted, total = weighted + m * p, total + m
    return weighted / total


# ----------------------------------------------------------------------------- balance


def balanced_hip_x(
    cfg: DictConfig,
    body: Body,
    hip_z: float,
    trunk: float,
    protraction: float,
    com_x: float,
    arms: Callable[[np.ndarray], tuple[float, float]],
) -> float:
    """Hip X (m) that puts the whole-body CoM X on `com_x` (m) for a hip height `hip_z` (m),
    a trunk flexion `trunk` (rad) and a shoulder protraction (m).
    `arms(hip) -> (arm, elbow)` gives the arm angles (fixed, or aimed at the hand target).
    The bracket spans the hip positions the legs can reach (straight legs at either end)."""
    rise = hip_z - body.length["ankle_height"]
    half = np.sqrt(body.leg**2 - rise**2) - cfg.solver.leg_margin

    def residual(x: float) -> float:
        hip = np.array([x, hip_z])
        points = sagittal_points(body, hip, trunk, *arms(hip), protraction)
        return float(body_com(body, points)[0] - com_x)

    try:  # the CoM moves forward with the hip: one sign change inside the bracket
        return float(brentq(residual, -half, half, xtol=cfg.solver.balance_xtol))
    except ValueError:
        raise DemoError(
            f"no balanced posture at pelvis height {hip_z:.3f} m "
            f"(CoM X {com_x:.3f} m out of reach of the hips)"
        ) from None


# ----------------------------------------------------------------------------- lifts


@dataclass(frozen=True)
class LiftPlan:
    """One demonstration: strategy, the fixed input of its bottom posture (m or deg; the other
    one, None, is solved from the grasp, see `bottom_posture`) and phase durations (s)."""

    name: str
    strategy: str
    trunk_flexion_deg: float | None
    knee_flexion_deg: float | None
    com_x_shift: float
    stand_before: float
    descend: float
    hold: float
    ascend: float
    stand_after: float

    @property
    def duration(self) -> float:
        return self.stand_before + self.descend + self.hold + self.ascend + self.stand_after


def make_plans(cfg: DictConfig) -> list[LiftPlan]:
    """The 9 plans, with variations drawn from default_rng(seed) in the yaml's order."""
    rng = np.random.default_rng(cfg.seed)
    var, timing, plans = cfg.variation, cfg.timing, []
    for strategy, lift in cfg.lifts.items():
        fixed = [key for key in ("trunk_flexion", "knee_flexion") if key in lift]
        if len(fixed) != 1:
            raise DemoError(f"lifts.{strategy}: expected exactly one of trunk_flexion, knee_flexion "
                            f"(the other follows from the grasp), got {fixed}")
        for name in lift.names:
            u_depth, u_timing, u_speed = rng.uniform(-1.0, 1.0, size=3)
            depth = 1 + var.depth * u_depth
            still = 1 + var.timing * u_timing
            speed = 1 + var.speed * u_speed
            plans.append(
                LiftPlan(
                    name=str(name),
                    strategy=str(strategy),
                    trunk_flexion_deg=lift.trunk_flexion * depth if "trunk_flexion" in lift else None,
                    knee_flexion_deg=lift.knee_flexion * depth if "knee_flexion" in lift else None,
                    com_x_shift=float(lift.com_x_shift),
                    stand_before=timing.stand_before * still,
                    descend=timing.descend / speed,
                    hold=timing.hold * still,
                    ascend=timing.ascend / speed,
                    stand_after=timing.stand_after * still,
                )
            )
    return plans


# ----------------------------------------------------------------------------- the grasp


def standing_points(cfg: DictConfig, body: Body) -> dict[str, np.ndarray]:
    """Sagittal points of the first frame: standing, arms at rest, CoM balanced (m)."""
    posture, rad = cfg.posture, np.deg2rad
    rest = (rad(posture.rest_arms.shoulder), rad(posture.rest_arms.elbow))
    z = _standing_hip_z(cfg, body)
    x = balanced_hip_x(cfg, body, z, 0.0, 0.0, posture.com_x_standing, lambda _: rest)
    return sagittal_points(body, np.array([x, z]), 0.0, *rest, 0.0)


def _standing_hip_z(cfg: DictConfig, body: Body) -> float:
    return body.length["ankle_height"] + body.leg - cfg.posture.standing_hip_lowering


def hand_target(cfg: DictConfig, body: Body) -> np.ndarray:
    """The human's hand point (the wrist, RightHand) at the grasp, sagittal (x, z) in m: the
    robot's grasp target `grasp.robot_target` through the inverse of Eq. 10,
    y_h = y_h0 + (y_r − y_r0) / k, with bench's own start points and ratio for the hands
    (`retarget.trajectories.hand_x`/`hand_z` of the bench config, robot of `grasp.robot_overrides`)."""
    from hydra.utils import instantiate

    from bench.config import load_config as bench_config
    from bench.pipeline import initial_data, robot_limbs, robot_point
    from bench.retarget import FLOOR, chain_length

    bench = bench_config(list(cfg.grasp.robot_overrides))
    robot = instantiate(bench.robot, _convert_="all")
    data = initial_data(robot)
    start = _segment_positions(body, standing_points(cfg, body))
    segment = dict(zip(SEGMENTS, start, strict=True))
    target, axes = cfg.grasp.robot_target, {"x": 0, "z": 2}
    out = []
    for name in ("hand_x", "hand_z"):
        spec = bench.retarget.trajectories[name]
        limb = spec.limb
        human = chain_length([p if p == FLOOR else segment[p] for p in bench.retarget.human_limbs[limb]])
        k = robot_limbs(robot, data, {limb: robot.limbs[limb]})[limb] / human
        axis = axes[spec.axis]
        y_r0 = float(robot_point(robot.model, data, robot, spec.robot)[axis])
        out.append(segment[spec.human][axis] + (float(target[spec.axis]) - y_r0) / k)
    return np.array(out)


@dataclass(frozen=True)
class Bottom:
    """The bottom of a lift: hip (x, z) in m, trunk flexion, arm angle and elbow flexion (rad)."""

    hip: np.ndarray
    trunk: float
    arm: float
    elbow: float


def aim_arm(body: Body, shoulder: np.ndarray, target: np.ndarray, elbow: float) -> tuple[float, float]:
    """Upper-arm angle (rad from the downward vertical) that points an arm with elbow flexion
    `elbow` (rad, forward) from `shoulder` at the wrist position `target` (x, z); the upper arm
    lies behind the shoulder -> wrist line by the angle the bent elbow opens."""
    ua, fa = body.length["upper_arm"], body.length["forearm"]
    reach = np.sqrt(ua**2 + fa**2 + 2 * ua * fa * np.cos(elbow))
    offset = target - shoulder
    behind = np.arcsin(fa * np.sin(elbow) / reach)
    return float(np.arctan2(offset[0], -offset[1]) - behind), elbow


def knee_flexion(body: Body, hip: np.ndarray) -> float:
    """Knee flexion (rad) of the leg from the fixed ankle to `hip` (x, z, m): 0 when straight."""
    ankle = np.array([0.0, body.length["ankle_height"]])
    d = min(float(np.hypot(*(hip - ankle))), body.leg)
    t, s = body.length["thigh"], body.length["shank"]
    return float(np.pi - np.arccos(np.clip((t**2 + s**2 - d**2) / (2 * t * s), -1.0, 1.0)))


def bottom_posture(cfg: DictConfig, body: Body, plan: LiftPlan, wrist: np.ndarray) -> Bottom:
    """The balanced bottom posture whose wrist is on `wrist` (x, z, m) with the arms at the
    grasp's elbow flexion. A squat keeps the plan's trunk flexion and bends the legs as far
    as that takes (the pelvis drop is solved); a stoop keeps the plan's knee flexion (the
    pelvis drop that gives it, for each trunk posture) and flexes the trunk as far as that
    takes. 1-D root finds (brentq): the shoulder's distance to the wrist target against the
    bent arm's reach, and for the stoop the drop that bends the knee as planned; the hip's X is
    balanced inside both."""
    rad, grasp = np.deg2rad, cfg.grasp
    elbow = rad(grasp.elbow_flexion)
    ua, fa = body.length["upper_arm"], body.length["forearm"]
    reach = np.sqrt(ua**2 + fa**2 + 2 * ua * fa * np.cos(elbow))
    stand_z = _standing_hip_z(cfg, body)
    protraction, com_x = cfg.posture.shoulder_protraction, cfg.posture.com_x_standing + plan.com_x_shift
    xtol = cfg.solver.balance_xtol

    def balanced(drop: float, trunk: float) -> np.ndarray:
        def arms(hip: np.ndarray) -> tuple[float, float]:
            shoulder = sagittal_points(body, hip, trunk, 0.0, 0.0, protraction)["shoulder"]
            return aim_arm(body, shoulder, wrist, elbow)

        z = stand_z - drop
        return np.array([balanced_hip_x(cfg, body, z, trunk, protraction, com_x, arms), z])

    def posture(v: float) -> tuple[np.ndarray, float]:
        if plan.trunk_flexion_deg is not None:  # squat: v is the pelvis drop
            return balanced(v, rad(plan.trunk_flexion_deg)), rad(plan.trunk_flexion_deg)
        # stoop: v is the trunk flexion; the hip on the circle the bent leg reaches, balanced
        t, s = body.length["thigh"], body.length["shank"]
        assert plan.knee_flexion_deg is not None  # a stoop: make_plans set exactly one of the two
        knee = rad(plan.knee_flexion_deg)
        leg = np.sqrt(t**2 + s**2 + 2 * t * s * np.cos(knee))
        ankle_z = body.length["ankle_height"]

        def hip_at(lean: float) -> np.ndarray:  # lean: the ankle -> hip line from the vertical
            return np.array([leg * np.sin(lean), ankle_z + leg * np.cos(lean)])

        def com_error(lean: float) -> float:
            hip = hip_at(lean)
            shoulder = sagittal_points(body, hip, v, 0.0, 0.0, protraction)["shoulder"]
            points = sagittal_points(body, hip, v, *aim_arm(body, shoulder, wrist, elbow), protraction)
            return float(body_com(body, points)[0] - com_x)

        return hip_at(brentq(com_error, -np.pi / 3, np.pi / 3, xtol=xtol)), v

    def residual(v: float) -> float:
        hip, trunk = posture(v)
        shoulder = sagittal_points(body, hip, trunk, 0.0, 0.0, protraction)["shoulder"]
        return float(np.hypot(*(wrist - shoulder)) - reach)

    lo, hi = (grasp.pelvis_drop_range if plan.trunk_flexion_deg is not None
              else np.deg2rad(list(grasp.trunk_flexion_range)))
    try:
        v = float(brentq(residual, lo, hi, xtol=xtol))
    except ValueError:
        raise DemoError(f"{plan.name}: the hand target x={wrist[0]:.3f}, z={wrist[1]:.3f} m is out of the "
                        f"{plan.strategy}'s reach") from None
    hip, trunk = posture(v)
    shoulder = sagittal_points(body, hip, trunk, 0.0, 0.0, protraction)["shoulder"]
    arm, elbow = aim_arm(body, shoulder, wrist, elbow)
    return Bottom(hip=hip, trunk=trunk, arm=arm, elbow=elbow)


def minimum_jerk(tau: np.ndarray) -> np.ndarray:
    """0 -> 1 over tau in [0, 1] with zero velocity and acceleration at both ends."""
    tau = np.clip(tau, 0.0, 1.0)
    return tau**3 * (10 - 15 * tau + 6 * tau**2)


def _lateral(body: Body, point: str) -> float:
    """Half-width (m) at which a limb point sits."""
    if point == "clavicle":
        return body.clavicle_lateral
    arm_points = ("shoulder", "elbow", "wrist")
    return body.shoulder_half_width if point in arm_points else body.hip_half_width


def _segment_positions(body: Body, points: dict[str, np.ndarray]) -> np.ndarray:
    """(23, 3) Xsens segment origins in the world frame from the sagittal points."""
    rows = []
    for segment in SEGMENTS:
        side = next((s for s in _SIDES if segment.startswith(s)), None)
        if side is None:
            point, y = _MIDLINE_POINTS.get(segment, segment), 0.0
        else:
            point = _LIMB_POINTS[segment[len(side) :]]
            y = _SIDES[side] * _lateral(body, point)
        x, z = points[point]
        rows.append((x, y, z))
    return np.array(rows)


def simulate(cfg: DictConfig, body: Body, plan: LiftPlan, wrist: np.ndarray, path: str = "") -> Recording:
    """Sample one lift at the configured frame rate (see the module docstring); `wrist` is the
    hand point's target at the grasp (x, z, m: `hand_target`)."""
    posture, rad = cfg.posture, np.deg2rad
    stand_z = _standing_hip_z(cfg, body)
    rest = (rad(posture.rest_arms.shoulder), rad(posture.rest_arms.elbow))
    carry = (rad(posture.carry_arms.shoulder), rad(posture.carry_arms.elbow))
    protraction = posture.shoulder_protraction  # at the grasp; 0 when standing
    bottom = bottom_posture(cfg, body, plan, wrist)
    drop, trunk_max, grasp = stand_z - bottom.hip[1], bottom.trunk, (bottom.arm, bottom.elbow)

    def com_target(s: float) -> float:
        return posture.com_x_standing + plan.com_x_shift * s

    t0 = plan.stand_before
    t_up = t0 + plan.descend + plan.hold
    n = int(round(plan.duration * cfg.frame_rate_hz)) + 1
    time_s = np.arange(n) / cfg.frame_rate_hz
    positions, com = np.empty((n, len(SEGMENTS), 3)), np.empty((n, 3))
    for k, t in enumerate(time_s):
        if t < t_up:  # stand, descend, hold: arms rest -> grasp
            s = float(minimum_jerk((t - t0) / plan.descend))
            start = rest
        else:  # stand up with the box, stand: arms grasp -> carry
            s = 1.0 - float(minimum_jerk((t - t_up) / plan.ascend))
            start = carry
        arms = cast(tuple[float, float], tuple(a + (g - a) * s for a, g in zip(start, grasp, strict=True)))
        hip_z = stand_z - drop * s

        def fixed_arms(_: np.ndarray, arms: tuple[float, float] = arms) -> tuple[float, float]:
            return arms  # the same at every hip position

        x = balanced_hip_x(cfg, body, hip_z, trunk_max * s, protraction * s, com_target(s), fixed_arms)
        hip = np.array([x, hip_z])
        points = sagittal_points(body, hip, trunk_max * s, *arms, protraction * s)
        positions[k] = _segment_positions(body, points)
        cx, cz = body_com(body, points)
        com[k] = (cx, 0.0, cz)
    return Recording(path, float(cfg.frame_rate_hz), SEGMENTS, time_s, positions, com)


def describe(cfg: DictConfig, body: Body, plan: LiftPlan, wrist: np.ndarray) -> dict[str, float]:
    """A plan's bottom posture in words a reader checks: pelvis drop (m), trunk and knee
    flexion (deg), the wrist and the handle (x, z, m)."""
    bottom = bottom_posture(cfg, body, plan, wrist)
    points = sagittal_points(body, bottom.hip, bottom.trunk, bottom.arm, bottom.elbow,
                             cfg.posture.shoulder_protraction)
    return {"pelvis_drop_m": _standing_hip_z(cfg, body) - float(bottom.hip[1]),
            "trunk_flexion_deg": float(np.degrees(bottom.trunk)),
            "knee_flexion_deg": float(np.degrees(knee_flexion(body, bottom.hip))),
            "wrist_x": float(points["wrist"][0]), "wrist_z": float(points["wrist"][1]),
            "handle_x": float(points["grip"][0]), "handle_z": float(points["grip"][1])}


def generate(out_dir: str | Path = DATA_DIR, config: str | Path = CONFIG_PATH) -> list[Path]:
    """Write r1..r4 and s1..s5 as `<out_dir>/<name>.mvnx`; returns the paths written."""
    cfg = load_config(config)
    body = build_body(cfg)
    written = []
    try:
        wrist = hand_target(cfg, body)
        for plan in make_plans(cfg):
            path = Path(out_dir) / f"{plan.name}.mvnx"
            recording = simulate(cfg, body, plan, wrist, str(path))
            comment = (
                f"bench.demos.generator: {plan.name} {plan.strategy} lift of a Winter human model "
                f"(H {cfg.human.height} m, {cfg.human.mass} kg); segment origins and CoM in m, "
                "world frame: origin on the floor between the ankles, X forward, Y left, Z up"
            )
            write_mvnx(path, recording, subject_label=cfg.subject_label, comment=comment)
            written.append(path)
    except DemoError as error:  # name the parameter file that cannot be realised
        raise DemoError(f"{config}: {error}") from None
    return written


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DATA_DIR, help="output folder")
    parser.add_argument("--config", type=Path, default=CONFIG_PATH, help="the generator's parameters (YAML)")
    args = parser.parse_args(argv)
    if not args.config.is_file():
        parser.error(f"--config: no such file: {args.config}")
    for path in generate(args.out, args.config):
        print(path)


if __name__ == "__main__":
    main()
