"""The peer table of `make bench`: other whole-body IK solvers on the closest equivalent of our
stack, along the same reference trajectory, against our controller.

    python -m bench.perf.peers [init=all] [steps=500]     # placo's row: in .venv-peers (make peers)

Each peer runs the trajectory the start of `init` follows (its waist height, CoM X and hand X/Z
references at 100 Hz) on its own kinematic model of iCubNancy01 from the same configuration,
for `steps` control steps; per step we time its solve and kinematics update, and record its
joint angles. Rows: µs per control step (median, p90), the stack it ran (written out), and the
largest difference of its joint trajectory from ours (rad, over joints and steps).

- ours: `HQPController.step` (tasks, the strict cascade of the configured stack, integration);
- mink: `mink.solve_ik` on our tasks as one weighted QP (each level weighted 100 times the one
  below it, the lowest 1e-4: 1e2, 1, 1e-2, 1e-4 for the default stack's four levels, the soft
  stack closest to ours), mink's limits, DAQP;
- placo (Rhoban; C++ on pinocchio): feet, neck, root orientation and height `hard`; hands and
  CoM `soft` (weight 1); posture `soft` (1e-3); our joint ranges less margins, 3 rad/s, the
  wrists masked (held, as ours). By default, and with ``sparse_elimination`` on. placo wants
  numpy < 2.4 (its boost build), so it runs in its own environment (`make peers`), which
  writes outputs/bench/peers.json; `make bench` adds the rows it finds there.
"""

from __future__ import annotations

import json
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from bench.config import load_config
from bench.errors import asks_for_help
from bench.pipeline import build

PEERS_JSON = Path("outputs/bench/peers.json")


def _summary(times: list[float], ours_q: np.ndarray, q: np.ndarray, stack: str) -> dict[str, Any]:
    return {"us_per_step_median": statistics.median(times) * 1e6,
            "us_per_step_p90": float(np.percentile(times, 90)) * 1e6,
            "stack": stack, "max_joint_difference_rad": float(np.abs(q - ours_q).max()), "steps": len(times)}


def ours(problem, steps: int) -> tuple[dict[str, Any], np.ndarray]:
    """Our controller along the start's references: its row and its joint trajectory (steps, nj)."""
    ctl = problem.rollout.controller
    refs = problem.references(problem.x0)
    ctl.reset(problem.robot.qpos0)
    times: list[float] = []
    steps_q: list[np.ndarray] = []
    for k in range(1, steps + 1):
        t0 = time.perf_counter()
        steps_q.append(ctl.step(refs, k))
        times.append(time.perf_counter() - t0)
    q = np.array(steps_q)
    return _summary(times, q, q, f"strict: {ctl.stack}; "
                    "joint ranges less margins, 3 rad/s, wrists held; damped cascade, DAQP"), q


def level_weights(n_levels: int) -> tuple[float, ...]:
    """The soft stack's weight per strict level, highest first: 100 times the level below, the
    lowest 1e-4 (three levels: 1, 1e-2, 1e-4), so the lowest stays 100 times the default damping (1e-6)."""
    return tuple(10.0 ** (2 * (n_levels - 1 - i) - 4) for i in range(n_levels))


def mink_peer(problem, steps: int, ours_q: np.ndarray) -> dict[str, Any]:
    """mink.solve_ik on our tasks as one weighted QP along the same references."""
    import mink

    ctl = problem.rollout.controller
    refs = problem.references(problem.x0)
    ctl.reset(problem.robot.qpos0)
    weights = level_weights(len(ctl.levels))
    tasks, saved = [], []
    for weight, level in zip(weights, ctl.levels, strict=True):
        for task in level:
            saved.append((task, task.cost.copy()))
            task.cost = task.cost * weight
            tasks.append(task)
    limits = [mink.ConfigurationLimit(ctl.model, gain=ctl.limit_gain, min_distance_from_limits=ctl.position_margin),
              mink.VelocityLimit(ctl.model, dict(zip(problem.robot.joints, ctl.joint_speeds(problem.robot.joints),
                                                     strict=True)))]
    configuration = ctl.configuration
    times, q = [], []
    try:
        for k in range(1, steps + 1):
            for task in tasks:
                task.track(refs, k)
            t0 = time.perf_counter()
            velocity = mink.solve_ik(configuration, tasks, ctl.dt, solver="daqp", damping=ctl.damping, limits=limits)
            configuration.integrate_inplace(velocity, ctl.dt)
            times.append(time.perf_counter() - t0)
            q.append(configuration.data.qpos[ctl.joint_qpos].copy())
    finally:
        for task, cost in saved:
            task.cost = cost
    return _summary(times, ours_q, np.array(q), "soft: our tasks weighted " + " / ".join(f"{w:g}" for w in weights)
                    + " by level in one QP; mink's ConfigurationLimit and VelocityLimit; DAQP")


def placo_peer(problem, steps: int, ours_q: np.ndarray, sparse: bool) -> dict[str, Any]:
    """placo's KinematicsSolver on the closest stack it can express (one strict level: hard
    tasks; soft ones weighted), along the same references, from the same configuration."""
    import icub_models
    import placo

    robot_model = problem.robot
    ctl = problem.rollout.controller
    refs = problem.references(problem.x0)
    robot = placo.RobotWrapper(str(icub_models.get_model_file("iCubNancy01")), placo.Flags.ignore_collisions)
    data = mujoco.MjData(robot_model.model)
    data.qpos[:] = robot_model.qpos0
    mujoco.mj_kinematics(robot_model.model, data)
    mujoco.mj_comPos(robot_model.model, data)
    root = robot_model.model.body(robot_model.root).id
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = data.xmat[root].reshape(3, 3), data.xpos[root]
    robot.set_T_world_fbase(T)
    joints = list(robot_model.joints)
    lo, hi = ctl._q_low, ctl._q_high  # our controller's limits: ranges less margins and sags
    speeds = ctl.joint_speeds(joints)
    for j, name in enumerate(joints):
        robot.set_joint(name, float(robot_model.qpos0[robot_model.qpos_adr[j]]))
        robot.set_joint_limits(name, float(lo[j]), float(hi[j]))
        robot.set_velocity_limit(name, float(max(speeds[j], 0.0)))
    robot.update_kinematics()
    solver = placo.KinematicsSolver(robot)
    solver.mask_fbase(False)
    solver.enable_joint_limits(True)
    solver.enable_velocity_limits(True)
    solver.dt = ctl.dt
    for j, name in enumerate(joints):
        if speeds[j] == 0.0:
            solver.mask_dof(name)  # held, as our controller holds them
    if sparse:
        solver.problem.sparse_elimination = True
    for side in ("l", "r"):
        solver.add_frame_task(f"{side}_sole", robot.get_T_world_frame(f"{side}_sole")).configure(
            f"{side}_foot", "hard", 1.0, 1.0)
    neck = {n: robot.get_joint(n) for n in ("neck_pitch", "neck_roll", "neck_yaw")}
    head = solver.add_joints_task()
    head.set_joints(neck)
    head.configure("head", "hard", 1.0)
    T_root = robot.get_T_world_frame("root_link")
    solver.add_orientation_task("root_link", T_root[:3, :3]).configure("waist_orientation", "hard", 1.0)
    waist = solver.add_position_task("root_link", T_root[:3, 3].copy())
    waist.mask.set_axises("z")
    waist.configure("waist_height", "hard", 1.0)
    hands = {}
    for side in ("l", "r"):
        hands[side] = solver.add_position_task(
            f"{side}_hand_dh_frame", robot.get_T_world_frame(f"{side}_hand_dh_frame")[:3, 3].copy())
        hands[side].configure(f"{side}_hand", "soft", 1.0)
    com = solver.add_com_task(robot.com_world().copy())
    com.mask.set_axises("xy")
    com.configure("com", "soft", 1.0)
    posture = solver.add_joints_task()
    posture.set_joints({n: robot.get_joint(n) for n in joints})
    posture.configure("posture", "soft", 1e-3)
    times, q = [], []
    for k in range(1, steps + 1):
        t0 = time.perf_counter()
        target = waist.target_world.copy()
        target[2] = refs["waist_z"][k]
        waist.target_world = target
        c = com.target_world.copy()
        c[0] = refs["com_x"][k]
        com.target_world = c
        for side in ("l", "r"):
            h = hands[side].target_world.copy()
            h[0], h[2] = refs["hand_x"][k], refs["hand_z"][k]
            hands[side].target_world = h
        solver.solve(True)
        robot.update_kinematics()
        times.append(time.perf_counter() - t0)
        q.append([robot.get_joint(n) for n in joints])
    return _summary(times, ours_q, np.array(q),
                    "one strict level: feet (6-D), neck joints, root orientation and height hard; hands (x, y, z) and "
                    "CoM (x, y) soft 1; posture soft 1e-3; our joint limits, 3 rad/s, wrists masked"
                    + ("; sparse_elimination" if sparse else ""))


def main(argv: list[str]) -> int:
    if asks_for_help(argv, __doc__):
        return 0
    opts: dict[str, Any] = {"init": "all", "steps": 500}
    for arg in argv:
        key, _, value = arg.partition("=")
        if key not in opts:
            print(f"error: {key}: expected one of {', '.join(opts)}", file=sys.stderr)
            return 2
        opts[key] = type(opts[key])(value)
    problem, _ = build(load_config([f"init={opts['init']}"]))
    steps = opts["steps"]
    mine, ours_q = ours(problem, steps)
    rows = {"ours": mine}
    for name, sparse in (("placo", False), ("placo_sparse_elimination", True)):
        rows[name] = placo_peer(problem, steps, ours_q, sparse)
    mine_again, _ = ours(problem, steps)  # ours once more after the peers: the same machine state
    rows["ours"]["us_per_step_median_after"] = mine_again["us_per_step_median"]
    import placo

    out = {"init": opts["init"], "steps": steps, "rows": rows, "placo": getattr(placo, "__version__", "?"),
           "numpy": np.__version__, "machine": platform.platform(), "measured": time.strftime("%Y-%m-%d %H:%M")}
    PEERS_JSON.parent.mkdir(parents=True, exist_ok=True)
    PEERS_JSON.write_text(json.dumps(out, indent=2) + "\n")
    for name, row in rows.items():
        print(f"{name:26s} {row['us_per_step_median']:7.1f} us (p90 {row['us_per_step_p90']:7.1f}); "
              f"max |q - ours| {row['max_joint_difference_rad']:.3g} rad; {row['stack']}")
    print(f"wrote {PEERS_JSON}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
