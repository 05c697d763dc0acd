"""conf/render.yaml, its overrides, and the choice of OpenGL backend.

MuJoCo picks its OpenGL context type (``MUJOCO_GL``: egl, osmesa, glfw) once, when it is first
imported, so `use_backend` must run before anything imports mujoco; a process that imported it
with another backend renders in a spawned child instead (`bench.render.video.render_many`).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, cast

from omegaconf import DictConfig, OmegaConf

from bench.config import CONF_DIR, load_file
from bench.errors import BenchError

CONFIG_FILE = CONF_DIR / "render.yaml"
GL_ENV = "MUJOCO_GL"
BACKENDS = ("egl", "osmesa", "glfw", "glx")
CAMERA_KEYS = ("lookat", "distance", "azimuth", "elevation")


def plain(node: Any) -> dict[str, Any]:
    """A config mapping as a plain, resolved dict."""
    return cast(dict[str, Any], OmegaConf.to_container(node, resolve=True))


def load(overrides: Sequence[str] = ()) -> DictConfig:
    """conf/render.yaml with dotted overrides (``render.fps=30``), validated.

    Raises:
        BenchError: a malformed override or a value out of range, naming its key.
    """
    cfg = load_file(CONFIG_FILE, overrides)
    validate(cfg)
    return cfg


def validate(cfg: DictConfig) -> None:
    """One-line errors for the values a video cannot be made with."""
    r = cfg.render
    size = list(r.size)
    if len(size) != 2 or any(not isinstance(v, int) or v < 16 or v % 2 for v in size):
        raise BenchError(f"render.size: expected [width, height], even integers >= 16 px, got {size}")
    if not float(r.fps) > 0:
        raise BenchError(f"render.fps: expected a positive number, got {r.fps}")
    if not float(r.speed) > 0:
        raise BenchError(f"render.speed: expected a positive number, got {r.speed}")
    if str(r.backend) not in BACKENDS:
        raise BenchError(f"render.backend: expected one of {', '.join(BACKENDS)}, got {r.backend!r}")
    strip = r.overlay.strip_px
    if not isinstance(strip, int) or strip < 0 or strip % 2:
        raise BenchError(f"render.overlay.strip_px: expected an even integer >= 0 (px), got {strip!r}")
    camera(cfg)


def camera(cfg: DictConfig) -> dict[str, Any]:
    """The free camera of ``render.camera``: a preset name of ``render.cameras`` or a mapping
    {lookat (m, world), distance (m), azimuth, elevation (deg)}."""
    spec = cfg.render.camera
    if isinstance(spec, str):
        presets = cfg.render.cameras
        if spec not in presets:
            raise BenchError(f"render.camera: unknown preset {spec!r} (render.cameras: {', '.join(presets)})")
        spec = presets[spec]
    values = plain(spec) if isinstance(spec, DictConfig) else dict(spec)
    missing = [k for k in CAMERA_KEYS if k not in values]
    if missing:
        raise BenchError(f"render.camera: missing {', '.join(missing)} (expected {', '.join(CAMERA_KEYS)})")
    if len(values["lookat"]) != 3:
        raise BenchError(f"render.camera.lookat: expected [x, y, z] in metres, got {values['lookat']}")
    return values


def use_backend(backend: str) -> None:
    """Set ``MUJOCO_GL`` for this process (and the processes it spawns).

    Raises:
        BenchError: mujoco is already imported here with another backend (it would ignore the
            setting): render in a spawned process instead.
    """
    current = os.environ.get(GL_ENV, "")
    if "mujoco" in sys.modules and current != backend:
        raise BenchError(f"render.backend={backend}: mujoco was imported in this process with {GL_ENV}={current!r}; "
                         f"set {GL_ENV}={backend} before importing it, or render in a spawned process")
    os.environ[GL_ENV] = backend


@dataclass(frozen=True)
class Settings:
    """The numbers a frame and a video need, read once from the config (plain Python values)."""

    size: tuple[int, int]  # px (width, height) of one panel
    fps: float
    speed: float
    hold_end_s: float
    camera: dict[str, Any]
    raw: dict[str, Any]  # the whole ``render`` section, resolved

    @classmethod
    def of(cls, cfg: DictConfig) -> Settings:
        r = cfg.render
        raw = plain(r)
        return cls(size=(int(r.size[0]), int(r.size[1])), fps=float(r.fps), speed=float(r.speed),
                   hold_end_s=float(r.hold_end_s), camera=camera(cfg), raw=raw)


def meshes(cfg: DictConfig) -> Mapping[str, Any]:
    """The ``meshes`` section (bench.robot.visual's options) as a plain dict."""
    return plain(cfg.meshes)
