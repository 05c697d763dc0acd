# bench: one run = one optimizer on one initial set. Every stage is a config group.
defaults:
  - init: rall
  - robot: icub_nancy01
  - controller: hqp
  - solver: daqp
  - cost: effort
  - optimizer: none
  - _self_

seed: 0
demos_dir: null            # a folder whose demonstration files replace the embedded ones of the same name

promp:                     # Eqs. 5-9
  n_basis: 5
  width: 0.04              # h of Eq. 7 (phase units squared): the lab's value, centres -0.08 ... 1.08
  ridge: 1.0e-12

retarget:                  # Eq. 10: y_r = k (y_h - y_h0) + y_r0, k = robot/human limb length
  human_limbs:             # Xsens segment origins, measured on a recording's first frame
    waist_height: [Pelvis, floor]
    leg: [RightUpperLeg, RightLowerLeg, RightFoot, floor]
    arm: [RightUpperArm, RightForeArm, RightHand]
    trunk: [RightUpperLeg, RightUpperArm]
  trajectories:            # reference -> human source (segment or com), axis, limb of k, robot start point
    waist_z: {human: Pelvis, axis: z, limb: waist_height, robot: "body:root"}
    com_x: {human: com, axis: x, limb: leg, robot: com}
    hand_x: {human: RightHand, axis: x, limb: arm, robot: "site:r_hand"}
    hand_z: {human: RightHand, axis: z, limb: arm, robot: "site:r_hand"}

task:                      # the lift (Sec. IV-A)
  optimized: [waist_z, com_x]        # Eq. 14: x = (w_waistZ, w_comX)
  bounds: {waist_z: [0.0, 1.0], com_x: [-0.5, 0.5]}   # m
  grasp_region: {x_min: 0.15, z_max: 0.30, return_z: 0.40}   # m, Eqs. 15-17
  min_root_height: 0.30    # m: the root below this height means the robot fell (about knee height)
  max_tilt: 0.5236         # rad (30 deg): the root link tilted past this means it fell
  hold_s: 0.5              # s the final reference is held after the phase reaches 1
  failure_margin: 1.0      # added to the standing margin when a roll-out fails (divergence, no QP solution)
  early_stop:              # end a roll-out that fell (infeasible for good; see bench/rollout.py); null: never
    tilt: 1.0              # rad, root tilt past max_tilt: ~0.15 s after passing 30 deg, a fall under way
    root_height: 0.15      # m, root below min_root_height

diagnostics:               # what a start's physics did (bench/diagnostics.py): result.json, make initial
  _target_: bench.diagnostics.Diagnostics
  joint_groups:            # F_by_group: group -> joint-name regex
    hips: '._hip_.*'
    torso: 'torso_.*'
    shoulders: '._shoulder_.*'
    elbows: '._elbow'
    wrists: '._wrist_.*'
    neck: 'neck_.*'
    knees: '._knee'
    ankles: '._ankle_.*'
  stop_distance: 0.02      # rad from a physical stop that counts as resting on it ...
  stop_time_s: 0.1         # ... for longer than this (joints_at_stop)
  torso_pitch: torso_pitch
  knees: [l_knee, r_knee]
  knee_flexion_sign: -1.0  # iCub's knees flex negative (range [-90, 0] deg)

hydra:
  job:
    chdir: false
  callbacks:
    run_dir:               # records what the run directory adds: a refused run removes it (bench/rundir.py)
      _target_: bench.rundir.RunDir
    sweep_summary:         # python -m bench -m ...: one line per job at the end of the sweep (bench/sweep.py)
      _target_: bench.sweep.SweepSummary
  job_logging:
    handlers:
      file:
        delay: true        # <run dir>/__main__.log is written only when something is logged
