# Strict priorities as a cascade of QPs (Eqs. 1-4). The stack is written in the paper's notation:
# "/" = hard priority (highest level first), "+" = soft priority (a weighted sum in one level).
# S1 of Eq. 4 is (LeftFoot + RightFoot + Head + Waist) / (LeftHand + RightHand + CoM). Here its
# first level is split in two, the feet alone on top: a sole in contact with the floor cannot
# move, so its pose is a constraint of the motion, not a preference to trade. In S1's sum a
# waist reference below the legs' reach is traded against the feet by least squares: the
# kinematic copy gave up 1.9 cm of sole pose and rode its CoM to the heel edge, and the robot
# fell (docs/findings.md). On top alone, the feet's 12 rows are met exactly whenever they can
# be (they always can: zero sole velocity is feasible), so every lower level, the waist
# included, moves only in their null space and is followed as far as the legs reach; the head
# and the waist keep their rank over the hands and the CoM, as in S1. The cascade keeps a level
# exactly (bench/controller/cascade.py), so this is the feet as equality constraints, which
# OpenSoT writes as its top task or constraint. Below S1, a postural task resolves the
# redundancy S1 leaves (OpenSoT stacks end with one). Without it the damping term alone picks
# the spare motion, the posture drifts with the path and F jumps by ~10 % for 5 mm of CoM-X
# weight (docs/findings.md). The paper's S1 as written, with no posture: controller=hqp_s1.
_target_: bench.controller.controller.HQPController
hierarchy: cascade       # the strict levels' solver: cascade (one QP per level through solver=) or daqp (DAQP's native hierarchy)
stack: (l_foot + r_foot) / (head + waist) / (l_hand + r_hand + com) / posture
dt: 0.01                 # s, control period (100 Hz, as the lab's QP loop)
velocity_limit: 3.0      # rad/s; the URDF's 100 rad/s is a placeholder
velocity_limits:         # per-joint exceptions (regex -> rad/s); 0 holds a joint at its initial angle
  '._wrist_.*': 0.0      # the wrists orient the hands and are too weak for whole-body motion (docs/findings.md)
contacts: [l_sole, r_sole]   # the soles' poses held exactly by the kinematic copy: integrating a velocity whose
contact_tol: 1.0e-10     # contact rows are 0 leaves a second-order drift (~1e-5 m); each step is projected back (m, rad)
position_margin: 0.05    # rad kept from the joint ranges (room for the servos' dynamic tracking error) ...
sag_margin: true         # ... plus each joint's static servo sag under the load it can carry (the robot's
                         # static_sag: what its position loop leaves, docs/servos.md): a loaded joint stays off its stop
limit_gain: 0.5          # mink ConfigurationLimit gain (fraction of the distance to a limit per step)
damping: 1.0e-06         # Tikhonov term of every QP (rad^2)
# A level the QP backend (solver=) fails is re-solved by the `fallback` solvers, in order, the
# first answer kept: quadprog (Goldfarb-Idnani), which solves the near-degenerate levels on
# which DAQP stalls at primal_tol 1e-9 (s2; docs/findings.md, "DAQP stalls on a level of s2"),
# then DAQP, which solves those quadprog rejects (r1's). null: none, and only the cascade's
# active-set re-solve stands between a backend failure and the end of the roll-out. Roll-outs
# record how many levels fell back (qp_fallbacks).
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
  # the hands: X and Z from the ProMPs, as the paper controls them (Sec. IV-A, Eqs. 11-12); Y is
  # no task axis (the posture below keeps the arms from wandering sideways)
  l_hand: {_target_: bench.controller.tasks.PositionTask, frame: l_hand, axes: [x, z], follow: {x: hand_x, z: hand_z}, cost: 1.0}
  r_hand: {_target_: bench.controller.tasks.PositionTask, frame: r_hand, axes: [x, z], follow: {x: hand_x, z: hand_z}, cost: 1.0}
  com: {_target_: bench.controller.tasks.ComTask, axes: [x, y], follow: {x: com_x}, cost: 1.0}
  posture: {_target_: bench.controller.tasks.PostureTask, cost: 1.0}   # every joint held at its initial angle
