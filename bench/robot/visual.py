"""The robot's look: icub-models' visual meshes as visual-only geoms, for rendering.

`bench.robot.model.build_robot` drops every mesh of the URDF (MuJoCo cannot read COLLADA, and
the physics needs none). For videos (`bench.render`) and the viewer (`bench.view`), `attach`
puts the URDF's visual meshes back on their links, converted once into a cache folder:

- **Conversion** (`convert`): each COLLADA (.dae) file is read with trimesh (through pycollada,
  a library made for COLLADA), its node transforms applied, and its triangles grouped by
  material colour into one Wavefront OBJ per colour (with vertex normals), which MuJoCo reads;
  a part above ``meshes.max_faces`` triangles is simplified (quadric decimation).
  The folder of a mesh is named by a hash of the source file's bytes and of the converter's
  format version, so a changed source or converter gives a new folder, and the same inputs give
  the same files on every machine. Nothing converted is committed: the cache lives in
  ``meshes.cache`` of conf/render.yaml (default ``~/.cache/bench/meshes``; ``$BENCH_MESH_CACHE``
  wins).
- **Visual only** (`attach`): every added geom has ``contype = conaffinity = 0`` (it never
  collides) and sits in geom group ``meshes.group``, which the compiler's
  ``inertiagrouprange`` leaves out, so it adds no mass or inertia to any body. The model's
  bodies, joints, actuators, sensors, masses, inertias and contacts are those of the model
  without meshes; ``tests/render`` checks that a roll-out's F is bit for bit the same.

Frames: each geom is placed at its URDF ``<visual><origin>`` in its link's frame (metres,
fixed-axis roll-pitch-yaw), as the URDF's meshes were authored (checked against the collision
meshes, whose raw vertices `bench.robot.model` reads: the two agree to a few millimetres).
"""

from __future__ import annotations

import hashlib
import json
import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import mujoco
import numpy as np

from bench.errors import BenchError

#: Bump when the converted files' layout changes: it is part of every cache folder's name.
FORMAT = "obj-by-colour-1"
PARTS = "parts.json"
RENDER_FILE = "render.yaml"  # in the project's config folder (bench.config.CONF_DIR)
CACHE_ENV = "BENCH_MESH_CACHE"


@dataclass(frozen=True)
class MeshPart:
    """One converted piece of a source mesh: an OBJ file and its material colour (RGBA, 0-1)."""

    file: Path
    rgba: tuple[float, float, float, float]


def mesh_options(options: Mapping[str, Any] | bool | None = None) -> dict[str, Any]:
    """The ``meshes`` section of conf/render.yaml, updated with `options` (a mapping; True
    or None: the file's values as they are)."""
    from omegaconf import OmegaConf

    from bench.config import CONF_DIR

    base = cast(dict[str, Any], OmegaConf.to_container(OmegaConf.load(CONF_DIR / RENDER_FILE).meshes, resolve=True))
    if isinstance(options, Mapping):
        base.update(dict(options))
    return base


def cache_dir(options: Mapping[str, Any]) -> Path:
    """Where converted meshes are kept: ``$BENCH_MESH_CACHE``, else ``meshes.cache``."""
    return Path(os.environ.get(CACHE_ENV) or str(options["cache"])).expanduser()


def _package_path(urdf_path: Path, filename: str) -> Path:
    """A URDF mesh reference (``package://iCub/meshes/...``) as a file of the installed
    icub-models (``<share>/iCub/meshes/...``, `urdf_path` = ``<share>/iCub/robots/<name>/model.urdf``)."""
    relative = filename.replace("package://", "")
    for base in (urdf_path.parents[3], urdf_path.parents[2]):
        if (base / relative).is_file():
            return base / relative
    raise BenchError(f"{urdf_path}: visual mesh '{filename}' not found under {urdf_path.parents[3]}")


def convert(source: Path, root: Path, max_faces: int | None = None) -> list[MeshPart]:
    """The converted parts of one COLLADA file, converting it into `root` if not done yet.

    A part with more than `max_faces` triangles is simplified to that many (quadric
    decimation, fast-simplification through trimesh): offscreen rendering in software
    (Mesa llvmpipe) spends its time on vertices, and a 320x240 frame shows no more detail.
    Parts are written to a temporary folder and renamed into place, so that two processes
    converting at once never see a half-written folder.
    """
    recipe = f"{FORMAT};max_faces={max_faces}".encode()
    digest = hashlib.sha256(source.read_bytes() + recipe).hexdigest()[:16]
    folder = root / f"{source.stem}-{digest}"
    index = folder / PARTS
    if not index.is_file():
        import trimesh  # only to convert: importing it takes seconds

        scene: Any = trimesh.load(source, force="scene")
        by_colour: dict[tuple[int, ...], list[Any]] = {}
        for node in sorted(scene.graph.nodes_geometry):  # sorted: the same parts in the same order everywhere
            transform, name = scene.graph[node]
            geometry = scene.geometry[name].copy()
            geometry.apply_transform(transform)
            material = getattr(geometry.visual, "material", None)
            colour = getattr(material, "main_color", None)
            key = tuple(int(c) for c in (colour if colour is not None else (255, 255, 255, 255)))
            by_colour.setdefault(key, []).append(geometry)
        tmp = root / f".{folder.name}.{os.getpid()}.tmp"
        tmp.mkdir(parents=True, exist_ok=True)
        entries = []
        for i, (colour, pieces) in enumerate(sorted(by_colour.items())):
            mesh: Any = trimesh.util.concatenate(pieces)
            if max_faces is not None and len(mesh.faces) > max_faces:
                mesh = mesh.simplify_quadric_decimation(face_count=int(max_faces))
            name = f"part{i}.obj"
            mesh.export(tmp / name, file_type="obj", include_normals=True, include_texture=False)
            entries.append({"file": name, "rgba": [c / 255.0 for c in colour], "faces": int(len(mesh.faces))})
        (tmp / PARTS).write_text(json.dumps({"source": source.name, "format": FORMAT, "parts": entries}, indent=2))
        try:
            os.rename(tmp, folder)
        except OSError:  # another process finished first: keep its folder
            import shutil

            shutil.rmtree(tmp, ignore_errors=True)
    parts = json.loads(index.read_text())["parts"]
    return [MeshPart(folder / p["file"], tuple(p["rgba"])) for p in parts]


def _rpy_quat(rpy: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a URDF fixed-axis roll-pitch-yaw (rad): Rz(y) Ry(p) Rx(r)."""
    quat = np.zeros(4)
    mujoco.mju_euler2Quat(quat, np.asarray(rpy, dtype=float), "XYZ")
    return quat


def attach(spec: mujoco.MjSpec, urdf_path: Path, options: Mapping[str, Any] | bool | None = True) -> list[str]:
    """Add the URDF's visual meshes to `spec` as visual-only geoms; one line per change.

    Args:
        spec: the robot's spec, before compiling (its bodies named as the URDF's links).
        urdf_path: the URDF the spec was made from (its ``<visual>`` elements are read again:
            `build_robot` removed them from the XML it compiled).
        options: the ``meshes`` options (conf/render.yaml): ``group`` (geom group of the
            meshes, above every physics geom's), ``cache`` (folder), ``rgba`` (null: the
            meshes' own colours; else one colour for all), ``alpha`` (opacity 0-1),
            ``max_faces`` (triangles per part at most; null: as converted).
    """
    opts = mesh_options(options)
    group = int(opts["group"])
    if group < 1:
        raise BenchError(f"meshes.group: expected a geom group >= 1 (group 0 holds the physics geoms), got {group}")
    root = cache_dir(opts)
    colour_override = opts.get("rgba")
    alpha = float(opts.get("alpha", 1.0))
    max_faces = None if opts.get("max_faces") is None else int(opts["max_faces"])
    bodies = {b.name: b for b in spec.bodies}
    urdf = ET.parse(urdf_path).getroot()
    n_geoms = n_faces = 0
    for link in urdf.findall("link"):
        body = bodies.get(link.get("name"))
        for i, visual in enumerate(link.findall("visual")):
            mesh_el = visual.find("geometry/mesh")
            if body is None or mesh_el is None:
                continue
            scale = [float(v) for v in mesh_el.get("scale", "1 1 1").split()]
            origin = visual.find("origin")
            xyz = np.array([float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()])
            rpy = np.array([float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()])
            source = _package_path(urdf_path, mesh_el.get("filename", ""))
            for j, part in enumerate(convert(source, root, max_faces)):
                name = f"visual_{link.get('name')}_{i}_{j}"
                mesh = spec.add_mesh(name=name, file=str(part.file))
                mesh.scale = scale
                # Never used for inertia (see inertiagrouprange below); "shell" accepts the
                # open, flat pieces a visual mesh has, which a volume computation rejects.
                mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
                rgba = list(colour_override) if colour_override is not None else list(part.rgba)
                rgba[3] = rgba[3] * alpha
                body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name, pos=xyz,
                              quat=_rpy_quat(rpy), contype=0, conaffinity=0, group=group, rgba=rgba)
                n_geoms += 1
                n_faces += json.loads((part.file.parent / PARTS).read_text())["parts"][j]["faces"]
    if n_geoms == 0:
        raise BenchError(f"{urdf_path}: no <visual> mesh on any link of the robot")
    # The URDF parser discards geoms that never collide (discardvisual); these are wanted. The
    # inertia range keeps them out of every body's inertia, whatever the body's own inertial.
    spec.compiler.discardvisual = False
    spec.compiler.inertiagrouprange = [0, group - 1]
    return [f"{n_geoms} visual-only mesh geoms ({n_faces} triangles, geom group {group}) from the URDF's "
            f"visual meshes, converted to OBJ in {root}"]
