"""The config schema (bench/schema.py): every shipped config passes, a wrong type or an
out-of-range value is one line naming the key and what was expected, plugins stay open."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from bench.config import CONF_DIR, load_config
from bench.errors import BenchError
from bench.schema import SchemaError, show, validate_grid, validate_run

pytestmark = pytest.mark.unit

GROUPS = ("init", "robot", "controller", "solver", "cost", "optimizer")


def _choices(group):
    return sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml"))


@pytest.mark.parametrize("override", [f"{g}={c}" for g in GROUPS for c in _choices(g) if (g, c) != ("init", "files")])
def test_every_shipped_config_passes(override):
    validate_run(load_config([override], validate=False))


def test_the_grid_config_and_its_quick_preset_pass():
    validate_grid(load_config([], config_name="table2", validate=False))
    validate_grid(load_config(["quick=true"], config_name="table2"))


@pytest.mark.parametrize("overrides, line", [
    (["seed=x"], "seed: expected an integer >= 0, got 'x'"),
    (["seed=1.5"], "seed: expected an integer >= 0, got 1.5"),
    (["seed=true"], "seed: expected an integer >= 0, got true"),
    (["seed=-1"], "seed: expected an integer >= 0, got -1"),
    (["promp.n_basis=1"],
     "promp.n_basis: expected an integer >= 2 (a ProMP's basis functions: 2 at least, the paper's 5), got 1"),
    (["promp.width=0"], "promp.width: expected a number > 0 (h of Eq. 7, phase units squared), got 0"),
    (["promp.width=nan"], "promp.width: expected a number > 0 (h of Eq. 7, phase units squared), got nan"),
    (["promp.ridge=-1e-3"], "promp.ridge: expected a number >= 0, got -0.001"),
    (["task.bounds.waist_z=[1.0,0.0]"], "task.bounds.waist_z: expected [lower, upper] with lower < upper (m), got [1.0, 0.0]"),
    (["task.bounds.waist_z=[0.5,0.5]"], "task.bounds.waist_z: expected [lower, upper] with lower < upper (m), got [0.5, 0.5]"),
    (["task.bounds.com_x=[-0.5]"], "task.bounds.com_x: expected [lower, upper] with lower < upper (m), got [-0.5]"),
    (["task.optimized=[waist_z,elbow]"],
     "task.optimized[1]: expected a reference of retarget.trajectories (waist_z, com_x, hand_x, hand_z), got 'elbow'"),
    (["task.optimized=[waist_z,hand_x]"],
     "task.bounds.hand_x: expected [lower, upper] with lower < upper (m), got nothing (every optimized reference needs bounds)"),
    (["task.optimized=[]"], "task.optimized: expected a list of at least 1 (a non-empty string each), without duplicates, got []"),
    (["task.max_tilt=4"], "task.max_tilt: expected a number > 0 and <= 3.14159 (rad), got 4"),
    (["task.min_root_height=0"], "task.min_root_height: expected a number > 0 (m), got 0"),
    (["task.hold_s=-1"], "task.hold_s: expected a number >= 0 (s), got -1"),
    (["task.grasp_region.x_min=far"], "task.grasp_region.x_min: expected a number (m), got 'far'"),
    (["task.early_stop.tilt=-1"], "task.early_stop.tilt: expected a number > 0 (rad), got -1"),
    (["retarget.trajectories.com_x.axis=w"], "retarget.trajectories.com_x.axis: expected one of x, y, z, got 'w'"),
    (["retarget.trajectories.com_x.limb=tail"],
     "retarget.trajectories.com_x.limb: expected a limb of retarget.human_limbs (waist_height, leg, arm, trunk), got 'tail'"),
    (["controller.dt=0"], "controller.dt: expected a number > 0 (s), got 0"),
    (["controller.limit_gain=2"], "controller.limit_gain: expected a number > 0 and <= 1, got 2"),
    (["controller.sag_margin=maybe"], "controller.sag_margin: expected true or false, got 'maybe'"),
    (["controller=weighted", "controller.level_weights=[1,-1,1]"],
     "controller.level_weights[1]: expected a number > 0, got -1"),
    (["robot.timestep=0"], "robot.timestep: expected a number > 0 (s), got 0"),
    (["robot.joint_limits=firmware"], "robot.joint_limits: expected one of urdf, hardware, got 'firmware'"),
    (["robot.hardware_limits.l_knee=[0,-90]"],
     "robot.hardware_limits.l_knee: expected [lower, upper] with lower < upper (deg), got [0, -90]"),
    (["robot.initial_posture.l_knee=bent"], "robot.initial_posture.l_knee: expected a number (rad), got 'bent'"),
    (["cost.count_limit_torque=1"], "cost.count_limit_torque: expected true or false, got 1"),
    (["optimizer=cobyla", "optimizer.budget=-5"], "optimizer.budget: expected an integer >= 1, got -5"),
    (["optimizer=cobyla", "optimizer.budget=ten"], "optimizer.budget: expected an integer >= 1, got 'ten'"),
    (["init=files"],
     "init.paths: expected a list of at least one demonstration file (init.paths=[a.mvnx,...]), "
     "got ??? (a mandatory value, not set)"),
    (["init=files", "init.paths=[]"],
     "init.paths: expected a list of at least one demonstration file (init.paths=[a.mvnx,...]), got []"),
])
def test_a_bad_value_is_one_line_naming_the_key(overrides, line):
    with pytest.raises(SchemaError) as err:
        load_config(overrides)
    assert str(err.value) == line
    assert isinstance(err.value, BenchError)


@pytest.mark.parametrize("overrides", [
    ["+controller.future_option=daqp"],     # a controller key the schema does not know yet
    ["+optimizer.my_option=3"],              # plugins take any keyword
    ["+solver.max_iter=10"],
    ["+robot.future_option=true"],
    ["+extra_section.x=1"],                  # a config may grow
    ["diagnostics=null"],
    ["task.early_stop=null"],
    ["robot.joint_limits=urdf", "robot.hardware_limits=null"],
    ["init=files", "init.paths=[mine.mvnx]"],  # the file is checked when read, not here
    ["promp.width=1"],                       # an int is a number
])
def test_plugins_and_extra_keys_stay_open(overrides):
    load_config(overrides)


def test_a_plugin_group_needs_a_target_and_the_optimizer_a_budget():
    cfg = OmegaConf.to_container(load_config([]), resolve=True)
    del cfg["solver"]["_target_"]
    with pytest.raises(SchemaError, match=r"^solver._target_: expected a class or function path \(module.Name\), "
                                          r"got nothing \(the key is missing\)$"):
        validate_run(cfg)
    cfg = OmegaConf.to_container(load_config([]), resolve=True)
    del cfg["optimizer"]["budget"]
    with pytest.raises(SchemaError, match=r"^optimizer.budget: expected an integer >= 1, got nothing"):
        validate_run(cfg)


def test_values_are_shown_as_typed():
    assert show("x") == "'x'" and show(None) == "null" and show(True) == "true" and show(3) == "3"
    assert show("???").startswith("???") and show(list(range(100))).endswith("...")
