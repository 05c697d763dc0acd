"""The robot: an iCub URDF from `icub-models`, sanitized and compiled into a MuJoCo scene.

We build the scene with MuJoCo's own `MjSpec` rather than dm-control's `mjcf`: MjSpec parses the
URDF directly, lets us edit bodies, inertias, sites, geoms, actuators and sensors by name before
compiling, and needs no extra package (dm-control pins an exact MuJoCo release, which would
fight mink's and our own pin). What we change in the URDF, and why:

- Every visual and collision mesh is dropped (the URDF's DAE meshes cannot be read by MuJoCo,
  and mesh self-collision made a prototype ~8x slower and collapse). The only collision
  geometry is one box per sole, bounding the URDF's foot collision mesh (read from its DAE
  file), with its bottom face on the sole frame; it collides with the floor only.
- Inertias: links that carry mass but a zero or non-positive-definite inertia get the inertia
  of a uniform solid sphere of that mass at a configured density; explicit per-link overrides
  repair values that are plainly wrong (both `*_ankle_1` have ixx = 4.76593, a lost e-3);
  massless moving links (intermediate links of multi-axis joints) get MuJoCo's `boundmass` /
  `boundinertia`.
- Sites for the frames the controller and the constraints need (soles, palms, root) are added to
  the URDF links before compiling, so that MuJoCo's fusion of static links keeps them.
- A free joint on the root, yawed so that the robot faces world +X; on every joint a position
  loop like iCubNancy01's firmware (a PID with a clamped integral, MuJoCo's ``mujoco.pid``
  actuator plugin, gains converted from the robot's configuration: docs/servos.md; v2's PD with
  ``servo_law: pd``) whose motor force saturates at the URDF effort limit; a joint-limit force sensor per
  joint (so that effort carried by a joint stop can be charged, see `bench.cost`); two payload
  bodies, massless until the grasp (the 1 kg box as added mass, half at each point of
  `payload_at`: the distal end of each forearm by default, see conf/robot/icub_nancy01.yaml).
- Joint ranges: with ``joint_limits: hardware`` the robot's own firmware ranges
  (`hardware_limits`) replace the URDF's, for the physics' stops and the controller alike.
- Each joint's static servo sag under the load it can carry (`Robot.static_sag`, rad): what
  its loop leaves of the gravity torque of what it supports (`Servo.sag`: beyond the integral's
  clamp, over kp; all of it over kp for a PD), so that the controller can keep a
  loaded joint off its stop rather than a fixed distance from it.

Frames: world X forward, Y left, Z up, origin on the floor midway between the soles.
Units: metres, radians, kilograms, N·m.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import mujoco
import numpy as np

from bench.errors import BenchError

_COLLADA = "{http://www.collada.org/2005/11/COLLADASchema}"


#: An integral slower than this (its time constant kp/ki, s) is not counted as settled in
#: `static_sag`: the ankles' (ki 0.09 PWM/(deg s), kp/ki ~ 2e4 s) never builds up in a roll-out.
SAG_SETTLE_S = 5.0


@dataclass(frozen=True)
class Servo:
    """A joint position loop for the joints whose names match `pattern` (a regex).

    ``pid`` (iCubNancy01's firmware law, MuJoCo's ``mujoco.pid`` actuator plugin):
    u = kp e + clamp(ki ∫e dt, ±imax) + kd ė, e = reference − q, ė = −q̇, u saturated at the
    joint's effort limit; `damping` is a joint viscous damping (the motor's back-EMF stand-in,
    integrated implicitly). ``pd`` (v2's servo, MuJoCo's position actuator): u = kp e − kv q̇.
    """

    pattern: str
    kp: float  # N·m/rad
    ki: float = 0.0  # N·m/(rad s)
    kd: float = 0.0  # N·m·s/rad
    imax: float | None = None  # N·m, clamp of the integral term; None: unclamped
    damping: float = 0.0  # N·m·s/rad, joint damping
    kv: float = 0.0  # N·m·s/rad (pd only)
    kind: str = "pid"

    def sag(self, load: float, effort: float) -> float:
        """Static error (rad) under a gravity torque `load` (N·m), the motor saturating at
        `effort`: what the integral leaves once settled (bounded by its clamp), or load/kp
        where there is no integral or it is slower than `SAG_SETTLE_S`."""
        carried = min(load, effort)
        if self.kind == "pd" or self.ki <= 0:
            return carried / self.kp
        integral = carried if self.imax is None else min(carried, self.imax)
        settled = (carried - integral) / self.kp
        return max(settled, carried / self.kp * math.exp(-SAG_SETTLE_S * self.ki / self.kp))


def _servo(entry: Mapping[str, Any], kind: str) -> Servo:
    fields = {k: entry[k] for k in ("kp", "ki", "kd", "imax", "damping", "kv") if entry.get(k) is not None}
    return Servo(pattern=str(entry["pattern"]), kind=kind, **{k: float(v) for k, v in fields.items()})


@dataclass
class Robot:
    """A compiled robot scene and the names the rest of the pipeline uses.

    `model` is the physics model (floor, robot, payload bodies). `joints` are the actuated joints
    in actuator order; `effort_limit` their motor torque limits (N·m); `qpos0` the standing
    initial configuration (soles flat on the floor, world frame as in the module docstring).
    `sites` maps a role (``l_sole``, ``r_sole``, ``l_hand``, ``r_hand``) to a MuJoCo site name;
    `root` is the floating-base body.
    """

    name: str
    model: mujoco.MjModel
    joints: tuple[str, ...]
    effort_limit: np.ndarray
    qpos0: np.ndarray
    sites: dict[str, str]
    root: str
    payload_bodies: tuple[str, ...]
    payload_mass: float
    limbs: dict[str, list[str]] = field(default_factory=dict)
    changes: list[str] = field(default_factory=list)
    static_sag: dict[str, float] = field(default_factory=dict)  # joint -> rad, see `static_sag`
    servos: dict[str, Servo] = field(default_factory=dict)  # joint -> its position loop

    @property
    def qpos_adr(self) -> np.ndarray:
        """qpos address of each actuated joint."""
        ids = [self.model.joint(j).id for j in self.joints]
        return self.model.jnt_qposadr[ids]

    @property
    def dof_adr(self) -> np.ndarray:
        """qvel address of each actuated joint."""
        ids = [self.model.joint(j).id for j in self.joints]
        return self.model.jnt_dofadr[ids]


def resolve_urdf(urdf: str) -> Path:
    """An `icub-models` robot name (e.g. ``iCubNancy01``) or a path to a URDF file."""
    path = Path(urdf).expanduser()
    if path.suffix == ".urdf":
        if not path.is_file():
            raise BenchError(f"robot.urdf: file not found: {path}")
        return path
    import icub_models

    names = icub_models.get_robot_names()
    if urdf not in names:
        raise BenchError(f"robot.urdf: unknown icub-models robot '{urdf}' (known: {', '.join(sorted(names))})")
    return Path(icub_models.get_model_file(urdf))


def _origin(element: ET.Element | None) -> np.ndarray:
    """4x4 transform of a URDF <origin> (xyz, fixed-axis roll-pitch-yaw)."""
    xyz = np.zeros(3)
    rpy = np.zeros(3)
    if element is not None:
        xyz = np.array([float(v) for v in element.get("xyz", "0 0 0").split()])
        rpy = np.array([float(v) for v in element.get("rpy", "0 0 0").split()])
    cr, cp, cy = np.cos(rpy)
    sr, sp, sy = np.sin(rpy)
    rot = np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = xyz
    return out


def _find(element: ET.Element, path: str) -> ET.Element:
    """`element.find(path)`, for an element the robot's URDF has (every iCub model does)."""
    found = element.find(path)
    assert found is not None, f"<{element.tag}> has no <{path}>"
    return found


def _get(element: ET.Element, key: str) -> str:
    """`element.get(key)`, for an attribute the robot's URDF has (every iCub model does)."""
    value = element.get(key)
    assert value is not None, f"<{element.tag}> has no {key}"
    return value


def _dae_vertices(path: Path) -> np.ndarray:
    """All vertex positions (n, 3) of a COLLADA mesh, in the mesh's own frame (metres)."""
    root = ET.parse(path).getroot()
    arrays = [a for a in root.iter(f"{_COLLADA}float_array") if "position" in (a.get("id") or "").lower()]
    if not arrays:
        raise BenchError(f"{path}: no vertex positions in this COLLADA mesh")
    # a float_array holds its numbers as text
    return np.concatenate([np.array(cast(str, a.text).split(), dtype=float).reshape(-1, 3) for a in arrays])


def _sole_box(urdf: ET.Element, urdf_path: Path, sole: str, thickness: float) -> tuple[np.ndarray, np.ndarray]:
    """Half-sizes and centre, in the sole frame, of a box under the foot collision mesh.

    The sole frame is a fixed child of the foot link; the box spans the mesh's bounding
    rectangle in the sole's x-y plane and is `thickness` thick, its bottom face on the sole plane.
    """
    joints = {_find(j, "child").get("link"): j for j in urdf.findall("joint")}
    joint = joints[sole]
    foot = _find(joint, "parent").get("link")
    T_foot_sole = _origin(joint.find("origin"))
    link = next(lk for lk in urdf.findall("link") if lk.get("name") == foot)
    collision = _find(link, "collision")
    mesh = _find(collision, "geometry/mesh")
    filename = _get(mesh, "filename").replace("package://", "")
    share = urdf_path.parents[2]  # .../share/iCub/robots/<name>/model.urdf -> .../share
    mesh_path = share / filename
    if not mesh_path.is_file():
        mesh_path = urdf_path.parents[3] / filename
    vertices = _dae_vertices(mesh_path)
    T_foot_mesh = _origin(collision.find("origin"))
    T_sole_mesh = np.linalg.inv(T_foot_sole) @ T_foot_mesh
    pts = vertices @ T_sole_mesh[:3, :3].T + T_sole_mesh[:3, 3]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    # The mesh lies on one side of the sole plane: that side is "up" for the box.
    up = 1.0 if abs(hi[2]) > abs(lo[2]) else -1.0
    half = np.array([(hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2, thickness / 2])
    centre = np.array([(hi[0] + lo[0]) / 2, (hi[1] + lo[1]) / 2, up * thickness / 2])
    return half, centre


def _sanitize_inertias(
    urdf: ET.Element, density: float, overrides: Mapping[str, Mapping[str, float]]
) -> list[str]:
    """Repair the URDF's inertial elements in place; return one line per change."""
    changes: list[str] = []
    for link in urdf.findall("link"):
        name = _get(link, "name")
        inertial = link.find("inertial")
        if inertial is None:
            continue
        inertia = _find(inertial, "inertia")
        for key, value in (overrides.get(name) or {}).items():
            changes.append(f"{name}: inertia {key} {inertia.get(key)} -> {value} (override)")
            inertia.set(key, repr(float(value)))
        mass = float(_get(_find(inertial, "mass"), "value"))
        eig = np.linalg.eigvalsh(_inertia_matrix(inertia))
        if mass > 0 and eig.min() <= 0:
            radius = (3 * mass / (4 * math.pi * density)) ** (1 / 3)
            moment = 0.4 * mass * radius**2
            for key in ("ixx", "iyy", "izz"):
                inertia.set(key, repr(moment))
            for key in ("ixy", "ixz", "iyz"):
                inertia.set(key, "0")
            changes.append(
                f"{name}: mass {mass} kg with a non-positive-definite inertia -> solid sphere "
                f"(r = {radius:.3f} m at {density:g} kg/m^3), I = {moment:.3e} kg m^2"
            )
    return changes


def _inertia_matrix(inertia: ET.Element) -> np.ndarray:
    g = lambda k: float(inertia.get(k, 0))  # noqa: E731
    return np.array(
        [
            [g("ixx"), g("ixy"), g("ixz")],
            [g("ixy"), g("iyy"), g("iyz")],
            [g("ixz"), g("iyz"), g("izz")],
        ]
    )


def build_robot(
    urdf: str,
    frames: Mapping[str, str],
    soles: Sequence[str],
    servos: Sequence[Mapping[str, Any]],
    initial_posture: Mapping[str, float],
    servo_law: str = "pid",
    servos_pd: Sequence[Mapping[str, Any]] | None = None,
    timestep: float = 0.001,
    integrator: str = "implicitfast",
    armature: float = 0.02,
    sole_thickness: float = 0.01,
    friction: Sequence[float] = (1.0, 0.005, 0.0001),
    base_yaw: float = math.pi,
    payload_mass: float = 1.0,
    payload_at: Sequence[str] = ("site:l_hand", "site:r_hand"),
    sanitize: Mapping[str, Any] | None = None,
    limbs: Mapping[str, Sequence[str]] | None = None,
    joint_limits: str = "urdf",
    hardware_limits: Mapping[str, Sequence[float]] | None = None,
    name: str | None = None,
    visual_meshes: bool | Mapping[str, Any] = False,
) -> Robot:
    """Compile the physics scene for one URDF.

    Args:
        urdf: an `icub-models` robot name or a URDF path.
        frames: role -> URDF link for the frames the pipeline needs: ``l_sole``, ``r_sole``,
            ``l_hand``, ``r_hand`` (palm points) and ``root`` (the floating-base link).
        soles: the roles among `frames` that get a contact box.
        servos: ordered list of ``{pattern, kp, ki, kd, imax, damping}`` (regex on joint names;
            N·m/rad, N·m/(rad s), N·m·s/rad, N·m, N·m·s/rad), the joint position loop
            (`Servo`, docs/servos.md); the first match sets a joint's servo.
        servo_law: ``pid`` (`servos`, the default) or ``pd`` (`servos_pd`: ``{pattern, kp, kv}``,
            v2's PD position servos, for the ablation).
        initial_posture: joint name -> angle (rad); unnamed joints start at 0.
        timestep: physics step (s). integrator: a MuJoCo integrator name.
        armature: reflected rotor inertia added to every joint (kg m^2).
        sole_thickness: height of the sole boxes (m). friction: sole-floor friction coefficients.
        base_yaw: yaw (rad) of the root so that the robot faces world +X.
        payload_mass: the box (kg), split evenly between the `payload_at` points at the grasp instant.
        payload_at: where the box's weight acts, one point per hand: ``site:ROLE`` (a frame
            of `frames`, e.g. the palm) or ``joint:NAME`` (that joint's anchor, on the body
            that carries the joint: ``joint:l_wrist_pitch`` is the distal end of the forearm).
        joint_limits: ``urdf`` (the URDF's joint ranges) or ``hardware`` (`hardware_limits`
            where given, the URDF's elsewhere).
        hardware_limits: joint -> [min, max] in degrees, the robot's firmware ranges.
        sanitize: ``density_kg_m3``, ``boundmass`` (kg), ``boundinertia`` (kg m^2) and
            ``inertia_overrides`` ({link: {ixx: value}}), see the module docstring.
        limbs: limb name -> chain of points for retargeting (see `bench.pipeline.robot_point`).
        visual_meshes: for rendering only: true (or the ``meshes`` options of conf/render.yaml)
            adds the URDF's visual meshes as visual-only geoms (`bench.robot.visual`).
    """
    sanitize = dict(sanitize or {})
    urdf_path = resolve_urdf(urdf)
    tree = ET.parse(urdf_path).getroot()
    links = {lk.get("name") for lk in tree.findall("link")}
    for role, link in frames.items():
        if link not in links:
            raise BenchError(f"robot.frames.{role}: link '{link}' is not in {urdf_path.name}")

    sole_boxes = {role: _sole_box(tree, urdf_path, frames[role], sole_thickness) for role in soles}
    changes = _sanitize_inertias(
        tree, float(sanitize.get("density_kg_m3", 1000.0)), sanitize.get("inertia_overrides") or {}
    )
    for urdf_link in tree.findall("link"):
        for tag in ("visual", "collision"):
            for element in urdf_link.findall(tag):
                urdf_link.remove(element)
    changes.append("all visual and collision meshes removed; one box per sole is the only collision geometry")
    spec = mujoco.MjSpec.from_string(ET.tostring(tree, encoding="unicode"))
    spec.compiler.boundmass = float(sanitize.get("boundmass", 1e-3))
    spec.compiler.boundinertia = float(sanitize.get("boundinertia", 1e-6))
    changes.append(
        f"massless moving links bounded to {spec.compiler.boundmass} kg and "
        f"{spec.compiler.boundinertia} kg m^2 (MuJoCo boundmass/boundinertia)"
    )
    spec.option.timestep = timestep
    try:
        spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
    except AttributeError:
        raise BenchError(f"robot.integrator: unknown MuJoCo integrator '{integrator}'") from None

    bodies = {b.name: b for b in spec.bodies}
    sites = {}
    for role, link in frames.items():
        site = bodies[link].add_site(name=f"{role}_site")
        sites[role] = site.name
    for role, (half, centre) in sole_boxes.items():
        bodies[frames[role]].add_geom(
            name=f"{role}_box", type=mujoco.mjtGeom.mjGEOM_BOX, size=half, pos=centre,
            friction=list(friction), condim=3, rgba=[0.3, 0.3, 0.3, 1],
        )
    spec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.1], friction=list(friction),
        rgba=[0.8, 0.8, 0.8, 1],
    )

    root = bodies[frames["root"]]
    while root.parent.name != "world":  # the URDF may put an empty base link above the root
        root = root.parent
    root.add_freejoint(name="floating_base")

    changes += _apply_joint_limits(spec, joint_limits, hardware_limits)

    if len(payload_at) != 2:
        raise BenchError(f"robot.payload_at: expected one point per hand (2), got {list(payload_at)}")
    payload = []
    for role, point in zip(("l_hand", "r_hand"), payload_at, strict=True):
        parent, pos = _payload_anchor(spec, bodies, frames, point)
        body = parent.add_body(name=f"payload_{role}", pos=pos)
        body.mass = 0.0
        payload.append(body.name)
        # A sensor on the payload body keeps MuJoCo's static-body fusion from merging it into
        # the hand (its mass must stay separately writable); it also tells where the box is.
        sensor = spec.add_sensor(name=f"{body.name}_pos", type=mujoco.mjtSensor.mjSENS_FRAMEPOS)
        sensor.objtype = mujoco.mjtObj.mjOBJ_BODY
        sensor.objname = body.name

    joint_names = [j.name for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_HINGE]
    if servo_law not in ("pid", "pd"):
        raise BenchError(f"robot.servo_law: expected 'pid' or 'pd', got {servo_law!r}")
    key = "servos" if servo_law == "pid" else "servos_pd"
    table = [_servo(e, servo_law) for e in ((servos if servo_law == "pid" else servos_pd) or [])]
    if servo_law == "pid":
        spec.activate_plugin("mujoco.pid")
    effort: list[float] = []
    chosen: list[Servo] = []
    for joint in spec.joints:
        if joint.type != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        joint.armature = armature
        servo = next((s for s in table if re.fullmatch(s.pattern, joint.name)), None)
        if servo is None:
            raise BenchError(f"robot.{key}: no pattern matches joint '{joint.name}'")
        limit = _effort_limit(tree, joint.name)
        effort.append(limit)
        chosen.append(servo)
        act = spec.add_actuator(name=joint.name, target=joint.name)
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        if servo.kind == "pd":
            act.set_to_position(kp=servo.kp, kv=servo.kv)
        else:
            _set_to_pid(spec, act, joint.name, servo)
            joint.damping = joint.damping + [servo.damping, 0.0, 0.0]  # on top of the URDF's <dynamics damping>
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-limit, limit]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        sensor = spec.add_sensor(name=f"{joint.name}_limitfrc", type=mujoco.mjtSensor.mjSENS_JOINTLIMITFRC)
        sensor.objtype = mujoco.mjtObj.mjOBJ_JOINT
        sensor.objname = joint.name
        # The motor torque as a sensor too (= actuator_force, gear 1): a roll-out then sums one
        # vector per physics step, the sensors, for both of Eq. 13's torque series.
        sensor = spec.add_sensor(name=f"{joint.name}_motorfrc", type=mujoco.mjtSensor.mjSENS_ACTUATORFRC)
        sensor.objtype = mujoco.mjtObj.mjOBJ_ACTUATOR
        sensor.objname = joint.name

    unknown = sorted(set(initial_posture) - set(joint_names))
    if unknown:
        raise BenchError(f"robot.initial_posture: unknown joints {unknown}")
    if visual_meshes:  # render-only geoms that never collide nor weigh (bench/robot/visual.py)
        from bench.robot.visual import attach

        changes += attach(spec, urdf_path, visual_meshes)
    model = spec.compile()
    if servo_law == "pid" and not np.array_equal(model.actuator_plugin, np.arange(model.nu)):
        # mujoco.pid reads its integral at actuator_actadr[instance]: right only if the
        # instances are numbered as their actuators (one instance per actuator, in order).
        raise BenchError("robot.servos: PID plugin instances are not numbered as their actuators")
    qpos0 = _standing_configuration(model, joint_names, initial_posture, sites, soles, base_yaw)
    load = load_torque(model, qpos0, joint_names, [sites[r] for r in soles], payload, payload_mass)
    sag = {j: s.sag(t, lim) for j, t, lim, s in zip(joint_names, load, effort, chosen, strict=True)}
    return Robot(
        name=name or urdf_path.parent.name,
        model=model,
        joints=tuple(joint_names),
        effort_limit=np.array(effort),
        qpos0=qpos0,
        sites=sites,
        root=root.name,
        payload_bodies=tuple(payload),
        payload_mass=payload_mass,
        limbs={k: list(v) for k, v in (limbs or {}).items()},
        changes=changes,
        static_sag=sag,
        servos=dict(zip(joint_names, chosen, strict=True)),
    )


def _set_to_pid(spec: mujoco.MjSpec, act: Any, name: str, servo: Servo) -> None:
    """Make `act` a ``mujoco.pid`` plugin actuator with `servo`'s gains: its own plugin instance
    (the plugin keeps one integral per instance, in the actuator's activation)."""
    config = {"kp": repr(servo.kp), "ki": repr(servo.ki), "kd": repr(servo.kd)}
    if servo.imax is not None:
        config["imax"] = repr(servo.imax)
    plugin = spec.add_plugin(name=f"pid_{name}", plugin_name="mujoco.pid", active=True)
    plugin.config = config
    act.plugin = plugin
    act.actdim = 1 if servo.ki else 0  # the plugin's activation: the integral, when ki != 0


def _apply_joint_limits(spec: mujoco.MjSpec, which: str,
                        hardware: Mapping[str, Sequence[float]] | None) -> list[str]:
    """Set the hinge ranges to the robot's firmware ones (``hardware``) or keep the URDF's
    (``urdf``); one line per range changed."""
    if which == "urdf":
        return []
    if which != "hardware":
        raise BenchError(f"robot.joint_limits: expected 'hardware' or 'urdf', got {which!r}")
    joints = {j.name: j for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_HINGE}
    unknown = sorted(set(hardware or {}) - set(joints))
    if unknown:
        raise BenchError(f"robot.hardware_limits: unknown joints {unknown}")
    changes = []
    for name, bounds in (hardware or {}).items():
        if len(bounds) != 2 or not bounds[0] < bounds[1]:
            raise BenchError(f"robot.hardware_limits.{name}: expected [min, max] in degrees with min < max, "
                             f"got {list(bounds)}")
        old = np.degrees(joints[name].range)
        joints[name].range = np.radians(np.asarray(bounds, dtype=float))
        if not np.allclose(old, bounds, atol=0.05):
            changes.append(f"{name}: range [{old[0]:.1f}, {old[1]:.1f}] deg (URDF) -> "
                           f"[{bounds[0]:g}, {bounds[1]:g}] deg (hardware)")
    return changes


def _payload_anchor(spec: mujoco.MjSpec, bodies: Mapping[str, Any], frames: Mapping[str, str],
                    point: str) -> tuple[Any, list[float]]:
    """The body a payload point is fixed to and its position in that body (m)."""
    kind, _, name = point.partition(":")
    if kind == "site" and name in frames:
        return bodies[frames[name]], [0.0, 0.0, 0.0]
    if kind == "joint":
        joint = next((j for j in spec.joints if j.name == name), None)
        if joint is not None:
            child = joint.parent  # the body the joint moves; its frame origin is the anchor here
            if np.any(joint.pos != 0):
                raise BenchError(f"robot.payload_at: joint '{name}' is not at its body's origin")
            return child.parent, list(child.pos)
    raise BenchError(f"robot.payload_at: '{point}' is neither site:ROLE (one of {sorted(frames)}) nor joint:NAME")


def load_torque(model: mujoco.MjModel, qpos: np.ndarray, joints: Sequence[str], sole_sites: Sequence[str],
                payload_bodies: Sequence[str], payload_mass: float) -> np.ndarray:
    """The largest static gravity torque (N·m) each joint can carry, from the model.

    What a joint carries: for the upper body, its distal subtree (the box included where it
    hangs); for a joint of a leg, the leg above it plus the robot's upper body (root, torso,
    arms, head) shared by the soles it stands on. Each carried body counts at its farthest from
    the joint's axis: the parts rigid with the axis at their own distance from it (invariant),
    those beyond further joints at that distance plus the stretched length of the chain. The
    bound is the moment if every carried part were turned horizontal at once, on one side.
    `qpos` (any configuration) only fixes the rigid distances.
    """
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    mass = model.body_mass.copy()
    point = data.xipos.copy()  # each body's centre of mass, world frame
    payload_ids = [model.body(b).id for b in payload_bodies]
    mass[payload_ids] = payload_mass / len(payload_ids)
    point[payload_ids] = data.xpos[payload_ids]
    parent = model.body_parentid
    g = float(np.linalg.norm(model.opt.gravity))

    def up(b: int) -> list[int]:
        """b and its ancestors below the world."""
        path = []
        while b > 0:
            path.append(b)
            b = parent[b]
        return path

    def anchors(bodies: Sequence[int]) -> list[np.ndarray]:
        """The anchors of the hinges of `bodies`, in order."""
        return [data.xanchor[j] for b in bodies
                for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b])
                if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]

    def farthest(j: int, chain: list[np.ndarray], b: int) -> float:
        """Largest distance of body b's point from joint j's axis over the chain's motion."""
        axis, origin = data.xaxis[j], data.xanchor[j]
        first = chain[0] if chain else point[b]
        r = first - origin
        rest = [*chain, point[b]] if chain else []
        return float(np.linalg.norm(r - (r @ axis) * axis)
                     + sum(np.linalg.norm(q - p) for p, q in zip(rest[:-1], rest[1:], strict=True)))

    sole_bodies = [model.site_bodyid[model.site(s).id] for s in sole_sites]
    top = {b: up(b)[-2] for b in sole_bodies}  # the first body of each leg, below the root
    out = []
    for name in joints:
        j = model.joint(name).id
        bj = model.jnt_bodyid[j]
        path_j = up(bj)
        legs = [s for s in sole_bodies if bj in up(s)]
        torque = 0.0
        for b in range(1, model.nbody):
            if mass[b] <= 0:
                continue
            path_b = up(b)
            if not legs:  # upper body: the subtree beyond the joint
                if bj not in path_b:
                    continue
                chain = anchors(path_b[:path_b.index(bj)][::-1])  # joints beyond j, outwards
                share = 1.0
            else:  # a leg: its part above the joint, and the upper body shared by the soles
                if bj in path_b or (b not in path_j and any(top[s] in path_b for s in sole_bodies)):
                    continue  # below the joint, or in another leg (it stands on its own sole)
                if b in path_j[:-1]:  # the leg above the joint (not the root): the joints between, upwards
                    chain = anchors(path_j[1:path_j.index(b)])
                    share = 1.0
                else:  # the upper body: up the leg to the root, then out to the body
                    chain = anchors(path_j[1:]) + anchors(path_b[:-1][::-1])
                    share = 1.0 / len(sole_bodies)
            torque += share * mass[b] * g * farthest(j, chain, b)
        out.append(torque)
    return np.array(out)


def _effort_limit(urdf: ET.Element, joint: str) -> float:
    element = next(j for j in urdf.findall("joint") if j.get("name") == joint)
    limit = element.find("limit")
    if limit is None or float(limit.get("effort", 0)) <= 0:
        raise BenchError(f"robot.urdf: joint '{joint}' has no positive effort limit")
    return float(_get(limit, "effort"))  # there: checked above


def _standing_configuration(
    model: mujoco.MjModel,
    joints: Sequence[str],
    posture: Mapping[str, float],
    sites: Mapping[str, str],
    soles: Sequence[str],
    base_yaw: float,
) -> np.ndarray:
    """qpos with the posture applied, the base yawed, the soles' midpoint at the origin and
    the lowest sole at z = 0 (its box's bottom face on the floor)."""
    data = mujoco.MjData(model)
    qpos = model.qpos0.copy()
    qpos[3:7] = [math.cos(base_yaw / 2), 0, 0, math.sin(base_yaw / 2)]
    for joint, angle in posture.items():
        qpos[model.jnt_qposadr[model.joint(joint).id]] = angle
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    soles_pos = np.array([data.site(sites[r]).xpos for r in soles])
    qpos[0] -= soles_pos[:, 0].mean()
    qpos[1] -= soles_pos[:, 1].mean()
    qpos[2] -= soles_pos[:, 2].min()
    return qpos
