"""Offscreen frames of a roll-out: the meshed robot, the box, the grasp region, the text.

`Filmer` owns a `mujoco.Renderer` on the render model (the run's robot with its visual meshes,
`bench.render.replay.render_robot`) and draws one panel for a state: the scene from the free
camera of ``render.camera``, then the decorations appended to the scene as geoms of its own
(`mujoco.mjv_initGeom`; they are never part of any model):

- the box (``render.box``), between the two payload points (where the box's weight acts:
  the forearms' distal ends), oriented by the line joining them; before the grasp a ghost of it
  where it will be grasped, from the grasp instant on solid, carried;
- the grasp region of Eqs. 15–16 (x > x_min, z < z_max): its two boundaries as thin
  translucent sheets (blue), and the return height of Eq. 17 (z = return_z, red);
- a backdrop behind the floor, facing the camera, so that the background has
  ``render.background``'s colour (MuJoCo clears to black without a skybox).

The text (time, phase, F) is drawn with PIL in a white strip above the scene. Units: metres in
the world frame (X forward, Y left, Z up), seconds, pixels.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from bench.render.config import Settings

BACKDROP_DISTANCE_FACTOR = 4.0  # backdrop this many camera distances beyond the look-at point: behind the floor's edge
BACKDROP_HALF_SIZE = 100.0  # m: wider than any view at that distance
FLOOR_HALF_THICKNESS = 0.001  # m: the drawn floor's top face at z = 0, where the model's plane is
SEPARATOR_PX = 2  # px of dark line between two panels (even: the frame width stays even)


@dataclass(frozen=True)
class BoxPose:
    """The box's centre (m, world), orientation (3x3, columns = box axes in world) and half-sizes (m)."""

    pos: np.ndarray
    mat: np.ndarray
    half: np.ndarray


class Filmer:
    """Frames of one render model from one camera (see the module docstring).

    Args:
        robot: the render robot (`bench.robot.model.Robot` built with visual meshes).
        settings: the render settings.
        region: the run's grasp region (`bench.rollout.GraspRegion`: x_min, z_max, return_z, m).
        mesh_group: the geom group of the visual meshes (shown with group 0, the floor and soles).
    """

    def __init__(self, robot: Any, settings: Settings, region: Any, mesh_group: int) -> None:
        self.settings = settings
        raw = settings.raw
        model = robot.model
        width, height = settings.size
        model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), width)
        model.vis.global_.offheight = max(int(model.vis.global_.offheight), height)
        model.vis.global_.fovy = float(raw["fovy"])
        light = raw["headlight"]
        model.vis.headlight.ambient[:] = light["ambient"]
        model.vis.headlight.diffuse[:] = light["diffuse"]
        model.vis.headlight.specular[:] = light["specular"]
        floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        self.floor_size = None
        if floor >= 0:  # hidden in the render model, drawn lighter by `_decorate`
            self.floor_size = model.geom_size[floor, :2].copy()
            model.geom_rgba[floor, 3] = 0.0
        self.model = model
        self.data = mujoco.MjData(model)
        self.renderer = mujoco.Renderer(model, height=height, width=width)
        flags = self.renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = bool(raw["shadows"])
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = bool(raw["reflection"])
        flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = bool(raw["skybox"])
        self.option = mujoco.MjvOption()
        self.option.sitegroup[:] = 0  # the controller's frames are not part of the robot's look
        self.option.geomgroup[:] = 0
        self.option.geomgroup[0] = self.option.geomgroup[mesh_group] = 1
        cam = settings.camera
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.lookat[:] = cam["lookat"]
        self.camera.distance = float(cam["distance"])
        self.camera.azimuth = float(cam["azimuth"])
        self.camera.elevation = float(cam["elevation"])
        self.region = region
        self.payload = [model.body(b).id for b in robot.payload_bodies]
        self._font: Any = None  # PIL's font, loaded at the first text

    # -- geometry ----------------------------------------------------------------------------
    def pose(self, qpos: np.ndarray) -> None:
        """Put the render data in state `qpos` (kinematics only: nothing is simulated here)."""
        self.data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self.data)

    def box_pose(self) -> BoxPose:
        """The box held between the payload points of the current state."""
        left, right = (self.data.xpos[b] for b in self.payload)
        return box_between(left, right, self.settings.raw["box"])

    def _decorate(self, box: BoxPose | None, box_alpha: float) -> None:
        decorate(self.renderer.scene, self.settings.raw, self.region, box, box_alpha)
        raw = self.settings.raw
        if self.floor_size is not None:
            fl = raw["floor"]
            add_geom(self.renderer.scene, mujoco.mjtGeom.mjGEOM_BOX, [*self.floor_size, FLOOR_HALF_THICKNESS],
                     [0.0, 0.0, -FLOOR_HALF_THICKNESS], np.eye(3), fl["rgba"], emission=float(fl["emission"]))
        if not raw["skybox"]:
            az, el = math.radians(self.camera.azimuth), math.radians(self.camera.elevation)
            forward = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
            side = np.cross(forward, [0.0, 0.0, 1.0])
            side /= np.linalg.norm(side)
            mat = np.column_stack([forward, side, np.cross(forward, side)])
            where = np.asarray(self.camera.lookat) + forward * self.camera.distance * BACKDROP_DISTANCE_FACTOR
            add_geom(self.renderer.scene, mujoco.mjtGeom.mjGEOM_BOX, [0.01, BACKDROP_HALF_SIZE, BACKDROP_HALF_SIZE],
                     where, mat, [*raw["background"], 1.0], emission=1.0)

    # -- pixels ------------------------------------------------------------------------------
    def panel(self, qpos: np.ndarray, box: str, ghost: BoxPose | None, lines: Sequence[str],
              alert: bool = False) -> np.ndarray:
        """One panel (size[1] + overlay.strip_px, size[0], 3) uint8 for state `qpos`.

        Args:
            box: ``none``, ``ghost`` (draw `ghost`, translucent) or ``held`` (between the payload
                points of this state, solid).
            lines: text lines for the strip above the scene; `alert` draws the last one in
                ``overlay.fell_color``.
        """
        self.pose(qpos)
        self.renderer.update_scene(self.data, self.camera, self.option)
        raw_box = self.settings.raw["box"]
        if box == "held":
            self._decorate(self.box_pose(), float(raw_box["rgba"][3]))
        elif box == "ghost" and ghost is not None:
            self._decorate(ghost, float(raw_box["ghost_alpha"]))
        else:
            self._decorate(None, 0.0)
        pixels = self.renderer.render()
        return self.text(pixels, lines, alert)

    def text(self, pixels: np.ndarray, lines: Sequence[str], alert: bool) -> np.ndarray:
        """The panel with a text strip above it (``overlay.strip_px`` high, white): `lines`
        there never hide the robot, nor are hidden by a video player's controls."""
        from PIL import Image, ImageDraw, ImageFont

        o = self.settings.raw["overlay"]
        if self._font is None:
            self._font = ImageFont.load_default(size=int(o["font_size"]))
        strip = int(o["strip_px"])
        image = Image.new("RGB", (pixels.shape[1], pixels.shape[0] + strip), (255, 255, 255))
        image.paste(Image.fromarray(pixels), (0, strip))
        draw = ImageDraw.Draw(image)
        margin, spacing = int(o["margin"]), int(o["line_spacing"])
        y: float = margin
        for i, line in enumerate(lines):
            colour = o["fell_color"] if alert and i == len(lines) - 1 else o["color"]
            draw.text((margin, y), line, font=self._font, fill=tuple(colour))
            y = draw.textbbox((margin, y), line, font=self._font)[3] + spacing
        return np.asarray(image)

    def close(self) -> None:
        self.renderer.close()


def box_between(left: np.ndarray, right: np.ndarray, box: dict) -> BoxPose:
    """The box held between two points (m, world; left then right hand), its sides at
    ``box.inset`` inside them, upright, its depth along the robot's forward axis."""
    across = np.asarray(left, float) - np.asarray(right, float)
    span = float(np.linalg.norm(across))
    y = across / span if span > 0 else np.array([0.0, 1.0, 0.0])
    x = np.cross(y, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    z = np.cross(x, y)
    half = np.array([box["depth"] / 2, max(span / 2 - box["inset"], box["inset"]), box["height"] / 2])
    return BoxPose((np.asarray(left, float) + np.asarray(right, float)) / 2, np.column_stack([x, y, z]), half)


def add_geom(scene: mujoco.MjvScene, type_: int, half: Sequence[float] | np.ndarray, pos: Sequence[float] | np.ndarray,
             mat: np.ndarray,
             rgba: Sequence[float], emission: float = 0.0) -> None:
    """Append one decoration geom to `scene` (half-sizes and position in m, world frame)."""
    if scene.ngeom >= scene.maxgeom:
        return  # a full scene drops decorations rather than failing the video
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, type_, np.asarray(half, float), np.asarray(pos, float),
                        np.asarray(mat, float).reshape(9), np.asarray(rgba, np.float32))
    geom.emission = emission
    scene.ngeom += 1


def decorate(scene: mujoco.MjvScene, raw: dict, region: Any, box: BoxPose | None, box_alpha: float) -> None:
    """The grasp region's boundaries, the return height and the box (if any) appended to `scene`
    (``render.grasp_region``, ``render.return_height``, ``render.box`` of `raw`)."""
    eye = np.eye(3)
    r = raw["grasp_region"]
    x_min, z_max = float(region.x_min), float(region.z_max)
    thin = float(r["thickness"]) / 2
    box_type = mujoco.mjtGeom.mjGEOM_BOX
    sheet = [r["depth"] / 2, r["half_width"], thin]  # half-sizes of a horizontal sheet over the region
    centre_x = x_min + r["depth"] / 2
    add_geom(scene, box_type, [thin, r["half_width"], z_max / 2], [x_min, 0.0, z_max / 2], eye, r["rgba"])
    add_geom(scene, box_type, sheet, [centre_x, 0.0, z_max], eye, r["rgba"])
    add_geom(scene, box_type, sheet, [centre_x, 0.0, float(region.return_z)], eye, raw["return_height"]["rgba"])
    if box is not None:
        rgba = list(raw["box"]["rgba"])
        rgba[3] = box_alpha
        add_geom(scene, box_type, box.half, box.pos, box.mat, rgba)


def side_by_side(panels: Sequence[np.ndarray]) -> np.ndarray:
    """Panels next to each other, a dark line between them (over the left panel's edge, so the
    width stays the panels' sum)."""
    frame = np.concatenate(panels, axis=1)
    width = panels[0].shape[1]
    for i in range(1, len(panels)):
        frame[:, i * width - SEPARATOR_PX // 2:i * width + SEPARATOR_PX // 2] = 40
    return frame
