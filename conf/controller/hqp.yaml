# Strict priorities as a cascade of QPs (Eqs. 1-4). The stack is written in the paper's notation:
# "/" = hard priority (highest level first), "+" = soft priority (a weighted sum in one level).
# S1 of Eq. 4 forms the two top levels, untouched; below it, a postural task resolves the
# redundancy S1 leaves (OpenSoT stacks end with one). Without it the damping term alone picks
# the spare motion, the posture drifts with the path and F jumps by ~10 % for 5 mm of CoM-X
# weight (docs/findings.md). Bare S1: controller=hqp_s1.
_target_: bench.controller.controller.HQPController
hierarchy: cascade       # the strict levels' solver: cascade (one QP per level through solver=) or daqp (DAQP's native hierarchy)
stack: (l_foot + r_foot + head + waist) / (l_hand + r_hand + com) / posture
dt: 0.01                 # s, control period (100 Hz, as the lab's QP loop)
velocity_limit: 3.0      # rad/s; the URDF's 100 rad/s is a placeholder
velocity_limits:         # per-joint exceptions (regex -> rad/s); 0 holds a joint at its initial angle
  '._wrist_.*': 0.0      # the wrists orient the hands and are too weak for whole-body motion (docs/findings.md)
position_margin: 0.05    # rad kept from the joint ranges (room for the servos' dynamic tracking error) ...
sag_margin: true         # ... plus each joint's static servo sag under the load it can carry (the robot's
                         # static_sag: largest gravity torque over kp): a loaded joint stays off its stop
limit_gain: 0.5          # mink ConfigurationLimit gain (fraction of the distance to a limit per step)
damping: 1.0e-06         # Tikhonov term of every QP (rad^2)
# A level the QP backend (solver=) fails is re-solved by the `fallback` solvers, in order, the
# first answer kept: quadprog (Goldfarb-Idnani), which solves the near-degenerate levels on
# which DAQP stalls at primal_tol 1e-9 (s2, docs/findings.md 2026-12-16), then DAQP, which
# solves those quadprog rejects (r1's). null: none, and only the cascade's active-set re-solve
# stands between a backend failure and the end of the roll-out. Roll-outs record how many
# levels fell back (qp_fallbacks).
fallback:
  - {_target_: bench.controller.qp.QpsolversSolver, name: quadprog}
  - {_target_: bench.controller.qp.DaqpSolver, primal_tol: 1.0e-09}
tasks:                   # name -> task (or list of parts); costs multiply the residual rows
  l_foot: {_target_: bench.controller.tasks.FrameTask, frame: l_sole, cost: 1.0}
  r_foot: {_target_: bench.controller.tasks.FrameTask, frame: r_sole, cost: 1.0}
  head: {_target_: bench.controller.tasks.PostureTask, joints: [neck_pitch, neck_roll, neck_yaw], cost: 1.0}
  waist:                 # root orientation held, height from the waist-Z ProMP, X/Y free
    - {_target_: bench.controller.tasks.FrameTask, frame: root, position_cost: 0.0, orientation_cost: 1.0}
    - {_target_: bench.controller.tasks.PositionTask, frame: root, axes: [z], follow: {z: waist_z}, cost: 1.0}
  l_hand: {_target_: bench.controller.tasks.PositionTask, frame: l_hand, axes: [x, y, z], follow: {x: hand_x, z: hand_z}, cost: 1.0}
  r_hand: {_target_: bench.controller.tasks.PositionTask, frame: r_hand, axes: [x, y, z], follow: {x: hand_x, z: hand_z}, cost: 1.0}
  com: {_target_: bench.controller.tasks.ComTask, axes: [x, y], follow: {x: com_x}, cost: 1.0}
  posture: {_target_: bench.controller.tasks.PostureTask, cost: 1.0}   # every joint held at its initial angle
