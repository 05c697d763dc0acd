init:
  name: s2
  paths:
  - s2.mvnx
robot:
  _target_: bench.robot.model.build_robot
  urdf: iCubNancy01
  name: iCubNancy01
  timestep: 0.001
  integrator: implicitfast
  armature: 0.02
  sole_thickness: 0.01
  friction:
  - 1.0
  - 0.005
  - 0.0001
  base_yaw: 3.141592653589793
  payload_mass: 1.0
  payload_at:
  - joint:l_wrist_pitch
  - joint:r_wrist_pitch
  joint_limits: hardware
  hardware_limits:
    torso_yaw:
    - -50
    - 50
    torso_roll:
    - -30
    - 30
    torso_pitch:
    - -20
    - 70
    l_shoulder_pitch:
    - -95.5
    - 10
    l_shoulder_roll:
    - 0
    - 160.8
    l_shoulder_yaw:
    - -37
    - 80
    l_elbow:
    - 15
    - 106
    l_wrist_prosup:
    - -90
    - 90
    l_wrist_pitch:
    - -90
    - 0
    l_wrist_yaw:
    - -15
    - 35
    r_shoulder_pitch:
    - -95.5
    - 10
    r_shoulder_roll:
    - 0
    - 160.8
    r_shoulder_yaw:
    - -37
    - 80
    r_elbow:
    - 15
    - 106
    r_wrist_prosup:
    - -90
    - 90
    r_wrist_pitch:
    - -90
    - 0
    r_wrist_yaw:
    - -15
    - 35
    l_hip_pitch:
    - -30
    - 85
    l_hip_roll:
    - 0
    - 80
    l_hip_yaw:
    - -70
    - 70
    l_knee:
    - -90
    - 0
    l_ankle_pitch:
    - -30
    - 30
    l_ankle_roll:
    - -20
    - 20
    r_hip_pitch:
    - -30
    - 85
    r_hip_roll:
    - 0
    - 80
    r_hip_yaw:
    - -70
    - 70
    r_knee:
    - -90
    - 0
    r_ankle_pitch:
    - -30
    - 30
    r_ankle_roll:
    - -20
    - 20
    neck_pitch:
    - -30
    - 17
    neck_roll:
    - -20
    - 20
    neck_yaw:
    - -45
    - 45
  frames:
    l_sole: l_sole
    r_sole: r_sole
    l_hand: l_hand_dh_frame
    r_hand: r_hand_dh_frame
    root: root_link
  soles:
  - l_sole
  - r_sole
  sanitize:
    density_kg_m3: 1000.0
    boundmass: 0.001
    boundinertia: 1.0e-06
    inertia_overrides:
      l_ankle_1:
        ixx: 0.00476593
      r_ankle_1:
        ixx: 0.00476593
  servo_law: pid
  servos:
  - pattern: torso_yaw
    kp: 365.1
    ki: 1273
    kd: 0.0
    imax: 3.75
    damping: 6.0
  - pattern: torso_roll
    kp: 521.5
    ki: 1273
    kd: 0.0
    imax: 3.75
    damping: 6.0
  - pattern: torso_pitch
    kp: 521.5
    ki: 1273
    kd: 0.0
    imax: 7.5
    damping: 6.0
  - pattern: l_hip_pitch
    kp: 474.7
    ki: 2317
    kd: 0.0
    imax: 12.945
    damping: 8.0
  - pattern: l_hip_roll
    kp: 409.7
    ki: 8002
    kd: 80.1
    imax: 13.967
    damping: 8.0
  - pattern: l_hip_yaw
    kp: 196.8
    ki: 1968
    kd: 0.0
    imax: 3.623
    damping: 8.0
  - pattern: l_knee
    kp: 272.3
    ki: 272.3
    kd: 0.0
    imax: 4.454
    damping: 8.0
  - pattern: l_ankle_pitch
    kp: 572.9
    ki: 0.02344
    kd: 0.0
    imax: 3.41
    damping: 8.0
  - pattern: l_ankle_roll
    kp: 741.5
    ki: 0.03033
    kd: 0.0
    imax: 4.412
    damping: 8.0
  - pattern: r_hip_pitch
    kp: 474.7
    ki: 2318
    kd: 0.0
    imax: 12.945
    damping: 8.0
  - pattern: r_hip_roll
    kp: 409.7
    ki: 8002
    kd: 80.0
    imax: 13.967
    damping: 8.0
  - pattern: r_hip_yaw
    kp: 196.9
    ki: 1969
    kd: 0.0
    imax: 3.623
    damping: 8.0
  - pattern: r_knee
    kp: 272.2
    ki: 272.2
    kd: 0.0
    imax: 4.454
    damping: 8.0
  - pattern: r_ankle_pitch
    kp: 548.2
    ki: 0.02344
    kd: 0.0
    imax: 3.409
    damping: 8.0
  - pattern: r_ankle_roll
    kp: 778.6
    ki: 0.03034
    kd: 0.0
    imax: 4.412
    damping: 8.0
  - pattern: l_shoulder_pitch
    kp: 289.7
    ki: 282.9
    kd: 0.0
    imax: 4.167
    damping: 2.0
  - pattern: l_shoulder_roll
    kp: 112.4
    ki: 109.8
    kd: 0.0
    imax: 1.616
    damping: 2.0
  - pattern: l_shoulder_yaw
    kp: 112.6
    ki: 110
    kd: 0.0
    imax: 1.62
    damping: 2.0
  - pattern: l_elbow
    kp: 116.2
    ki: 113.4
    kd: 0.0
    imax: 1.67
    damping: 2.0
  - pattern: r_shoulder_pitch
    kp: 289.7
    ki: 282.9
    kd: 0.0
    imax: 4.167
    damping: 2.0
  - pattern: r_shoulder_roll
    kp: 112.4
    ki: 109.8
    kd: 0.0
    imax: 1.616
    damping: 2.0
  - pattern: r_shoulder_yaw
    kp: 112.6
    ki: 110
    kd: 0.0
    imax: 1.62
    damping: 2.0
  - pattern: r_elbow
    kp: 116.2
    ki: 113.4
    kd: 0.0
    imax: 1.67
    damping: 2.0
  - pattern: ._wrist_prosup
    kp: 30.0
    ki: 0.15
    kd: 0.0
    imax: 0.45
    damping: 0.5
  - pattern: r_wrist_yaw
    kp: 30.0
    ki: 0.05
    kd: 0.0
    imax: 0.65
    damping: 0.5
  - pattern: ._wrist_(pitch|yaw)
    kp: 30.0
    ki: 0.3
    kd: 0.0
    imax: 0.65
    damping: 0.5
  - pattern: neck_yaw
    kp: 50.0
    ki: 156.0
    kd: 0.0
    imax: 20.0
    damping: 1.0
  - pattern: neck_.*
    kp: 50.0
    ki: 50.0
    kd: 0.0
    imax: 20.0
    damping: 1.0
  servos_pd:
  - pattern: ._(hip|knee|ankle)_?.*
    kp: 600.0
    kv: 8.0
  - pattern: torso_.*
    kp: 400.0
    kv: 6.0
  - pattern: neck_.*
    kp: 50.0
    kv: 1.0
  - pattern: ._wrist_.*
    kp: 30.0
    kv: 0.5
  - pattern: ._(shoulder|elbow).*
    kp: 150.0
    kv: 2.0
  initial_posture:
    l_hip_pitch: 0.35
    r_hip_pitch: 0.35
    l_hip_roll: 0.1
    r_hip_roll: 0.1
    l_knee: -0.7
    r_knee: -0.7
    l_ankle_pitch: -0.3484
    r_ankle_pitch: -0.3484
    l_ankle_roll: -0.0939
    r_ankle_roll: -0.0939
    l_shoulder_roll: 0.1
    r_shoulder_roll: 0.1
    l_elbow: 0.35
    r_elbow: 0.35
    l_wrist_pitch: -0.1
    r_wrist_pitch: -0.1
  limbs:
    waist_height:
    - joint:r_hip_pitch
    - floor
    leg:
    - joint:r_hip_pitch
    - joint:r_knee
    - joint:r_ankle_pitch
    - floor
    arm:
    - joint:r_shoulder_pitch
    - joint:r_elbow
    - joint:r_wrist_pitch
    trunk:
    - joint:r_hip_pitch
    - joint:r_shoulder_pitch
controller:
  _target_: bench.controller.controller.HQPController
  hierarchy: cascade
  stack: (l_foot + r_foot) / (head + waist) / (l_hand + r_hand + com) / posture
  dt: 0.01
  velocity_limit: 3.0
  velocity_limits:
    ._wrist_.*: 0.0
  contacts:
  - l_sole
  - r_sole
  contact_tol: 1.0e-10
  position_margin: 0.05
  sag_margin: true
  limit_gain: 0.5
  damping: 1.0e-06
  fallback:
  - _target_: bench.controller.qp.QpsolversSolver
    name: quadprog
  - _target_: bench.controller.qp.DaqpSolver
    primal_tol: 1.0e-09
  tasks:
    l_foot:
      _target_: bench.controller.tasks.FrameTask
      frame: l_sole
      cost: 1.0
    r_foot:
      _target_: bench.controller.tasks.FrameTask
      frame: r_sole
      cost: 1.0
    head:
      _target_: bench.controller.tasks.PostureTask
      joints:
      - neck_pitch
      - neck_roll
      - neck_yaw
      cost: 1.0
    waist:
    - _target_: bench.controller.tasks.FrameTask
      frame: root
      position_cost: 0.0
      orientation_cost: 1.0
    - _target_: bench.controller.tasks.PositionTask
      frame: root
      axes:
      - z
      follow:
        z: waist_z
      cost: 1.0
    l_hand:
      _target_: bench.controller.tasks.PositionTask
      frame: l_hand
      axes:
      - x
      - z
      follow:
        x: hand_x
        z: hand_z
      cost: 1.0
    r_hand:
      _target_: bench.controller.tasks.PositionTask
      frame: r_hand
      axes:
      - x
      - z
      follow:
        x: hand_x
        z: hand_z
      cost: 1.0
    com:
      _target_: bench.controller.tasks.ComTask
      axes:
      - x
      - 'y'
      follow:
        x: com_x
      cost: 1.0
    posture:
      _target_: bench.controller.tasks.PostureTask
      cost: 1.0
solver:
  _target_: bench.controller.qp.DaqpSolver
  primal_tol: 1.0e-09
cost:
  _target_: bench.cost.EffortCost
  weights:
    ._hip_(pitch|roll|yaw): 5.0
    torso_(pitch|roll|yaw): 5.0
    ._shoulder_(pitch|roll|yaw): 5.0
    ._knee: 0.1
    ._ankle_(pitch|roll): 0.1
  default_weight: 1.0
  count_limit_torque: true
optimizer:
  _target_: plugins.optimizers.ccmaes.CCMAES
  budget: 500
  sigma: 0.1
seed: 18
demos_dir: null
promp:
  n_basis: 5
  width: 0.04
  ridge: 1.0e-12
retarget:
  human_limbs:
    waist_height:
    - Pelvis
    - floor
    leg:
    - RightUpperLeg
    - RightLowerLeg
    - RightFoot
    - floor
    arm:
    - RightUpperArm
    - RightForeArm
    - RightHand
    trunk:
    - RightUpperLeg
    - RightUpperArm
  trajectories:
    waist_z:
      human: Pelvis
      axis: z
      limb: waist_height
      robot: body:root
    com_x:
      human: com
      axis: x
      limb: leg
      robot: com
    hand_x:
      human: RightHand
      axis: x
      limb: arm
      robot: site:r_hand
    hand_z:
      human: RightHand
      axis: z
      limb: arm
      robot: site:r_hand
task:
  optimized:
  - waist_z
  - com_x
  bounds:
    waist_z:
    - 0.0
    - 1.0
    com_x:
    - -0.5
    - 0.5
  grasp_region:
    x_min: 0.15
    z_max: 0.3
    return_z: 0.4
  min_root_height: 0.3
  max_tilt: 0.5236
  hold_s: 0.5
  failure_margin: 1.0
  early_stop:
    tilt: 1.0
    root_height: 0.15
diagnostics:
  _target_: bench.diagnostics.Diagnostics
  joint_groups:
    hips: ._hip_.*
    torso: torso_.*
    shoulders: ._shoulder_.*
    elbows: ._elbow
    wrists: ._wrist_.*
    neck: neck_.*
    knees: ._knee
    ankles: ._ankle_.*
  stop_distance: 0.02
  stop_time_s: 0.1
  torso_pitch: torso_pitch
  knees:
  - l_knee
  - r_knee
  knee_flexion_sign: -1.0
