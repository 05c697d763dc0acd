"""An example robot plugin that lives outside bench: iCubNancy01 with stronger motors.

Use it without touching bench (from the repository root)::

    PYTHONPATH=examples/icub_variant_robot python -m bench robot=icub_stronger \
        'hydra.searchpath=[file://examples/icub_variant_robot/conf]'

The robot contract (docs/plugins.md): the group's ``_target_`` returns a `bench.robot.model.Robot`
(a compiled MuJoCo model with a free-floating root, one position servo, one ``<joint>_motorfrc``
and one ``<joint>_limitfrc`` sensor per actuated joint, the sites of the frame roles, two
payload bodies, the standing ``qpos0``, effort limits, limbs for retargeting). The simplest way
is bench's own `build_robot` with other keys (``conf/robot/icub_urdf_limits.yaml`` needs no code
at all); this function post-processes its result: every motor's torque limit times
`effort_scale`, in the physics (the actuators' force range) and in Eq. 13's normalization
(`Robot.effort_limit`) alike.
"""

from __future__ import annotations

from typing import Any

from bench.robot.model import Robot, build_robot


def stronger(effort_scale: float = 2.0, **config: Any) -> Robot:
    """`build_robot(**config)` with every effort limit multiplied by `effort_scale` (> 0)."""
    if not effort_scale > 0:
        raise ValueError(f"robot.effort_scale: expected a number > 0, got {effort_scale}")
    robot = build_robot(**config)
    robot.model.actuator_forcerange[:] *= effort_scale  # N·m, actuators in the order of robot.joints
    robot.effort_limit = robot.effort_limit * effort_scale
    robot.name = f"{robot.name} (motors x{effort_scale:g})"
    robot.changes.append(f"every effort limit multiplied by {effort_scale:g} (examples/icub_variant_robot)")
    return robot
