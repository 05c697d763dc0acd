# python -m bench.reach (bench/reach.py; make reach): the lowest palm Z the robot can reach at a
# palm X, on the project's model under the default stack's own constraints, read at run time
# from the composed run config (conf/config.yaml and its groups: the robot, the controller's
# stack, tasks, limits and margins). Only what the run config does not say is here. Every key
# can be overridden on the command line (reach.x.step=0.025, reach.torso_cap_deg=20); other
# arguments are the run config's Hydra overrides (controller=hqp_s1, robot.servos=...).
# Units: metres, degrees where named; world frame X forward, Y left, Z up, origin on the floor
# midway between the soles.
reach:
  x: {start: 0.15, stop: 0.30, step: 0.01}   # m, the palm X grid (both palms), ends included
  com_margin: 0.01         # m the whole-body CoM's ground projection keeps inside the support
                           # polygon (the task asks "CoM >= 1 cm inside the support")
  support_geoms: [l_sole_box, r_sole_box]    # MuJoCo geoms whose bottom faces' hull is the support
  hands: [l_hand, r_hand]  # the palm roles (sites) and the controller's tasks of the same names
  torso_joint: torso_pitch
  torso_cap_deg: 30.0      # the capped variant: torso_pitch <= this (a straight-back squat)
  grasp_x: 0.20            # m, the grasp target's X (docs/results/reach.md)
  min_room: 0.02           # m the reach must leave below task.grasp_region.z_max for a target
                           # to be placed halfway (half of it is the target's spare, >= 1 cm)
  spare: 0.01              # m the test asks between the lowest reachable Z and the target's Z
  tolerance: 1.0e-6        # m / rad: every constraint of a solution, checked by forward kinematics
  binding_tolerance: 1.0e-5  # rad / m: a joint or the CoM margin this close to its bound is binding
  solver: {method: SLSQP, maxiter: 500, ftol: 1.0e-12}   # scipy.optimize.minimize
  # Starting postures (joint -> rad, the rest at the initial posture; the base where the initial
  # one is), then `random_starts` drawn uniformly inside the controller's limits (seeded: the same
  # every run). Each X of the table also starts from its neighbours' best solutions in the grid.
  random_starts: {count: 3, seed: 0}
  starts:
    initial: {}
    squat:                 # knees deep, back near upright, arms forward
      l_hip_pitch: 1.0
      r_hip_pitch: 1.0
      l_knee: -1.4
      r_knee: -1.4
      l_ankle_pitch: -0.4
      r_ankle_pitch: -0.4
      torso_pitch: 0.3
      l_shoulder_pitch: -0.8
      r_shoulder_pitch: -0.8
    stoop:                 # knees nearly straight, hips and torso flexed, arms down
      l_hip_pitch: 0.9
      r_hip_pitch: 0.9
      l_knee: -0.3
      r_knee: -0.3
      l_ankle_pitch: -0.1
      r_ankle_pitch: -0.1
      torso_pitch: 1.0
      l_shoulder_pitch: -0.3
      r_shoulder_pitch: -0.3
  out_dir: docs/results    # reach.md and reach.csv (relative to the project, or absolute)
  code_version: null       # what reach.md names as the code version; null: the project's git commit
