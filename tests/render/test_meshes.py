"""The iCub's visual meshes: converted reproducibly, visual only, and the physics unchanged."""

from __future__ import annotations

import numpy as np
import pytest
from hydra.utils import instantiate

from bench.config import load_config
from bench.pipeline import build
from bench.robot.model import resolve_urdf
from bench.robot.visual import cache_dir, convert, mesh_options


@pytest.fixture(scope="module")
def meshed_robot():
    return instantiate(load_config().robot, _convert_="all", visual_meshes=True)


@pytest.mark.integration
def test_meshes_are_visual_only_and_weigh_nothing(robot, meshed_robot):
    plain, meshed = robot.model, meshed_robot.model
    group = int(mesh_options()["group"])
    visual = meshed.geom_group == group
    assert visual.sum() > 20 and meshed.nmeshface > 10_000  # the robot's links, with real meshes
    assert (meshed.geom_contype[visual] == 0).all() and (meshed.geom_conaffinity[visual] == 0).all()
    assert meshed.ngeom - visual.sum() == plain.ngeom  # every physics geom kept, none added
    for field in ("body_mass", "body_inertia", "body_ipos", "body_iquat", "body_pos", "body_quat", "jnt_range",
                  "dof_armature", "dof_damping", "actuator_gainprm", "actuator_biasprm", "actuator_forcerange"):
        assert np.array_equal(getattr(plain, field), getattr(meshed, field)), field
    assert (plain.nq, plain.nv, plain.nu, plain.nbody, plain.nsensor) == (meshed.nq, meshed.nv, meshed.nu,
                                                                         meshed.nbody, meshed.nsensor)
    assert meshed.stat.meaninertia == plain.stat.meaninertia
    assert np.array_equal(robot.qpos0, meshed_robot.qpos0)


@pytest.mark.integration
def test_f_with_meshes_is_f_without_bit_for_bit(problem_r1, r1_outcome):
    """A real roll-out (r1's start) on the model with meshes: the same F, margins and motion."""
    meshed, _ = build(load_config(["init=r1", "+robot.visual_meshes=true"]))
    assert int((meshed.robot.model.geom_group == int(mesh_options()["group"])).sum()) > 0
    outcome = meshed.simulate(meshed.x0)
    assert outcome.evaluation.f == r1_outcome.evaluation.f  # bit for bit, not approximately
    assert np.array_equal(outcome.evaluation.g, r1_outcome.evaluation.g)
    assert np.array_equal(outcome.record.joint_pos, r1_outcome.record.joint_pos)
    assert np.array_equal(outcome.record.torque, r1_outcome.record.torque)
    assert outcome.record.grasp_step == r1_outcome.record.grasp_step


@pytest.mark.unit
def test_conversion_is_reproducible(tmp_path):
    """The same COLLADA file converts to the same OBJ bytes in two fresh caches; a second call
    reuses the cache."""
    urdf = resolve_urdf("iCubNancy01")
    source = urdf.parents[3] / "iCub" / "meshes" / "upmc" / "visual" / "icub_l_hip_2.dae"
    a = convert(source, tmp_path / "a")
    b = convert(source, tmp_path / "b")
    assert [p.file.read_bytes() for p in a] == [p.file.read_bytes() for p in b]
    assert [p.rgba for p in a] == [p.rgba for p in b] and all(len(p.rgba) == 4 for p in a)
    assert convert(source, tmp_path / "a") == a
    assert not list((tmp_path / "a").glob(".*.tmp"))  # no half-written folder left


@pytest.mark.unit
def test_cache_folder_from_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("BENCH_MESH_CACHE", str(tmp_path))
    assert cache_dir(mesh_options()) == tmp_path
