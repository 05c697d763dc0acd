# iCubNancy01 from icub-models: the paper's lab's robot, with real joint effort limits.
# See bench/robot/model.py for what is sanitized and why.
_target_: bench.robot.model.build_robot
urdf: iCubNancy01            # an icub-models name, or a path to a .urdf file
name: iCubNancy01
timestep: 0.001              # s; physics step (1 kHz)
integrator: implicitfast
armature: 0.02               # kg m^2, reflected rotor inertia on every joint
sole_thickness: 0.01         # m
friction: [1.0, 0.005, 0.0001]
base_yaw: 3.141592653589793  # rad: the root link's x axis points backward in the URDF
payload_mass: 1.0            # kg, the box of the paper, half at each point of payload_at from the grasp on
# Where the box's weight acts: at the distal end of each forearm (the wrist-pitch joint's anchor,
# on the forearm). A person holds a 1 kg box by its sides with both hands and its weight goes
# through the wrists, which carry it easily. An iCub cannot: its wrists' effort limits are
# 0.45-0.65 N·m (URDF), and half the box on a palm (0.0645 m beyond the wrist axes) already needs
# 0.32 N·m on top of the hand's own 0.15 N·m. An iCub holds such a box between its forearms, the
# hands closed around it, so that the elbows and shoulders (20-84 N·m) carry it; the wrists carry
# their hands only. [site:l_hand, site:r_hand] puts it on the palms (the first version's model).
payload_at: [joint:l_wrist_pitch, joint:r_wrist_pitch]
# The robot's joint ranges. hardware: iCubNancy01's firmware ranges below (the physical stops of
# the simulation, and what the controller keeps inside); urdf: the URDF's ranges.
joint_limits: hardware
# deg, [hardwareJntPosMin, hardwareJntPosMax] of robotology/robots-configuration, iCubNancy01/
# hardware/mechanicals/: torso-eb5-j0_2-mec.xml, {left,right}_arm-eb{1,3}-j0_3-mec.xml and
# -eb{2,4}-j4_15-mec.xml, {left,right}_leg-eb{6,8}-j0_3-mec.xml and -eb{7,9}-j4_5-mec.xml; the
# neck from head-cfw2_can0-mec.xml (jntPosMin/Max). Same sign conventions as the URDF (checked on
# iCubGenova11, whose URDF and firmware ranges agree within calibration). Where the URDF differs
# (the robot's `changes` list each one): torso pitch 84 -> 70 deg, the hip roll (the URDF's
# [-119, 17] is its mirror image: + abducts in the URDF, and the firmware, like every newer iCub
# URDF, allows abduction), the knee's and ankle's reach, the elbow's 15 deg stop, the wrists, the neck.
hardware_limits:
  torso_yaw: [-50, 50]
  torso_roll: [-30, 30]
  torso_pitch: [-20, 70]
  l_shoulder_pitch: [-95.5, 10]
  l_shoulder_roll: [0, 160.8]
  l_shoulder_yaw: [-37, 80]
  l_elbow: [15, 106]
  l_wrist_prosup: [-90, 90]
  l_wrist_pitch: [-90, 0]
  l_wrist_yaw: [-15, 35]
  r_shoulder_pitch: [-95.5, 10]
  r_shoulder_roll: [0, 160.8]
  r_shoulder_yaw: [-37, 80]
  r_elbow: [15, 106]
  r_wrist_prosup: [-90, 90]
  r_wrist_pitch: [-90, 0]
  r_wrist_yaw: [-15, 35]
  l_hip_pitch: [-30, 85]
  l_hip_roll: [0, 80]
  l_hip_yaw: [-70, 70]
  l_knee: [-90, 0]
  l_ankle_pitch: [-30, 30]
  l_ankle_roll: [-20, 20]
  r_hip_pitch: [-30, 85]
  r_hip_roll: [0, 80]
  r_hip_yaw: [-70, 70]
  r_knee: [-90, 0]
  r_ankle_pitch: [-30, 30]
  r_ankle_roll: [-20, 20]
  neck_pitch: [-30, 17]
  neck_roll: [-20, 20]
  neck_yaw: [-45, 45]
frames:                      # role -> URDF link
  l_sole: l_sole
  r_sole: r_sole
  l_hand: l_hand_dh_frame    # the palm frame of iCub's kinematic (DH) convention
  r_hand: r_hand_dh_frame
  root: root_link
soles: [l_sole, r_sole]
sanitize:
  density_kg_m3: 1000.0      # links with a mass but no valid inertia become solid spheres
  boundmass: 0.001           # kg, massless intermediate links of multi-axis joints
  boundinertia: 1.0e-06      # kg m^2
  inertia_overrides:         # ixx = 4.76593 breaks the triangle inequality: a lost e-3
    l_ankle_1: {ixx: 4.76593e-3}
    r_ankle_1: {ixx: 4.76593e-3}
# The joint position loop (docs/servos.md): iCubNancy01's firmware PID, POS_PID_DEFAULT of
# robotology/robots-configuration iCubNancy01/hardware/motorControl/<part>-mc.xml (the comment
# names the part), u = kp e + clamp(ki ∫e dt, ±imax) + kd ė saturated at the URDF effort limit,
# in MuJoCo's mujoco.pid plugin. PWM -> N·m by |ktau| of iCubGenova07's TRQ_PID_DEFAULT, same joint
# (its <part>-mc.xml; the mean of its left and right sides for a leg joint). kp N·m/rad, ki N·m/(rad s), kd N·m·s/rad, imax N·m; damping N·m·s/rad is a
# joint damping standing in for the motor's back-EMF (v2's kv; docs/servos.md says why).
# servo_law: pd runs v2's PD servos (servos_pd) instead.
servo_law: pid
servos:                      # first match wins
  - {pattern: torso_yaw, kp: 365.1, ki: 1273, kd: 0.0, imax: 3.750, damping: 6.0}  # torso-eb5-j0_2
  - {pattern: torso_roll, kp: 521.5, ki: 1273, kd: 0.0, imax: 3.750, damping: 6.0}  # torso-eb5-j0_2
  - {pattern: torso_pitch, kp: 521.5, ki: 1273, kd: 0.0, imax: 7.500, damping: 6.0}  # torso-eb5-j0_2
  - {pattern: l_hip_pitch, kp: 474.7, ki: 2317, kd: 0.0, imax: 12.945, damping: 8.0}  # left_leg-eb6-j0_3
  - {pattern: l_hip_roll, kp: 409.7, ki: 8002, kd: 80.1, imax: 13.967, damping: 8.0}  # left_leg-eb6-j0_3
  - {pattern: l_hip_yaw, kp: 196.8, ki: 1968, kd: 0.0, imax: 3.623, damping: 8.0}  # left_leg-eb6-j0_3
  - {pattern: l_knee, kp: 272.3, ki: 272.3, kd: 0.0, imax: 4.454, damping: 8.0}  # left_leg-eb6-j0_3
  - {pattern: l_ankle_pitch, kp: 572.9, ki: 0.02344, kd: 0.0, imax: 3.410, damping: 8.0}  # left_leg-eb7-j4_5
  - {pattern: l_ankle_roll, kp: 741.5, ki: 0.03033, kd: 0.0, imax: 4.412, damping: 8.0}  # left_leg-eb7-j4_5
  - {pattern: r_hip_pitch, kp: 474.7, ki: 2318, kd: 0.0, imax: 12.945, damping: 8.0}  # right_leg-eb8-j0_3
  - {pattern: r_hip_roll, kp: 409.7, ki: 8002, kd: 80.0, imax: 13.967, damping: 8.0}  # right_leg-eb8-j0_3
  - {pattern: r_hip_yaw, kp: 196.9, ki: 1969, kd: 0.0, imax: 3.623, damping: 8.0}  # right_leg-eb8-j0_3
  - {pattern: r_knee, kp: 272.2, ki: 272.2, kd: 0.0, imax: 4.454, damping: 8.0}  # right_leg-eb8-j0_3
  - {pattern: r_ankle_pitch, kp: 548.2, ki: 0.02344, kd: 0.0, imax: 3.409, damping: 8.0}  # right_leg-eb9-j4_5
  - {pattern: r_ankle_roll, kp: 778.6, ki: 0.03034, kd: 0.0, imax: 4.412, damping: 8.0}  # right_leg-eb9-j4_5
  - {pattern: l_shoulder_pitch, kp: 289.7, ki: 282.9, kd: 0.0, imax: 4.167, damping: 2.0}  # left_arm-eb1-j0_3
  - {pattern: l_shoulder_roll, kp: 112.4, ki: 109.8, kd: 0.0, imax: 1.616, damping: 2.0}  # left_arm-eb1-j0_3
  - {pattern: l_shoulder_yaw, kp: 112.6, ki: 110, kd: 0.0, imax: 1.620, damping: 2.0}  # left_arm-eb1-j0_3
  - {pattern: l_elbow, kp: 116.2, ki: 113.4, kd: 0.0, imax: 1.670, damping: 2.0}  # left_arm-eb1-j0_3
  - {pattern: r_shoulder_pitch, kp: 289.7, ki: 282.9, kd: 0.0, imax: 4.167, damping: 2.0}  # right_arm-eb3-j0_3
  - {pattern: r_shoulder_roll, kp: 112.4, ki: 109.8, kd: 0.0, imax: 1.616, damping: 2.0}  # right_arm-eb3-j0_3
  - {pattern: r_shoulder_yaw, kp: 112.6, ki: 110, kd: 0.0, imax: 1.620, damping: 2.0}  # right_arm-eb3-j0_3
  - {pattern: r_elbow, kp: 116.2, ki: 113.4, kd: 0.0, imax: 1.670, damping: 2.0}  # right_arm-eb3-j0_3
  # wrists, neck: no PWM -> N·m factor for their DC motors on any robot: v2's kp, the firmware's
  # ki/kp and maxInt/maxOutput (unit-free) kept (docs/servos.md)
  - {pattern: '._wrist_prosup', kp: 30.0, ki: 0.15, kd: 0.0, imax: 0.45, damping: 0.5}  # {left,right}_arm-eb{2,4}-j4_15
  - {pattern: 'r_wrist_yaw', kp: 30.0, ki: 0.05, kd: 0.0, imax: 0.65, damping: 0.5}  # right_arm-eb4-j4_15
  - {pattern: '._wrist_(pitch|yaw)', kp: 30.0, ki: 0.3, kd: 0.0, imax: 0.65, damping: 0.5}  # {left,right}_arm-eb{2,4}-j4_15
  - {pattern: 'neck_yaw', kp: 50.0, ki: 156.0, kd: 0.0, imax: 20.0, damping: 1.0}  # head-cfw2_can0-mec.xml PIDS
  - {pattern: 'neck_.*', kp: 50.0, ki: 50.0, kd: 0.0, imax: 20.0, damping: 1.0}  # head-cfw2_can0-mec.xml PIDS
servos_pd:                   # v2's PD servos (servo_law: pd); kp N·m/rad, kv N·m·s/rad (a prototype found these stable)
  - {pattern: '._(hip|knee|ankle)_?.*', kp: 600.0, kv: 8.0}
  - {pattern: 'torso_.*', kp: 400.0, kv: 6.0}
  - {pattern: 'neck_.*', kp: 50.0, kv: 1.0}
  - {pattern: '._wrist_.*', kp: 30.0, kv: 0.5}
  - {pattern: '._(shoulder|elbow).*', kp: 150.0, kv: 2.0}
# rad. The start corresponds to the demonstrations' first frame (Eq. 10 maps displacements from
# the two starts onto each other): standing, arms hanging along the body, soles flat.
# - Legs: knee -0.7 rad, hip pitch 0.35, ankle pitch about -0.35 (hip + knee + ankle = 0: soles flat).
#   A knee at -0.7 rad leaves the hips ~3 cm below their stretched-leg height (-0.5 rad: ~1.3 cm),
#   so a waist reference that rises a little above its start (the 5-basis ProMP fit of the
#   standing phase does) does not drive the legs into the stretched-knee singularity and stops.
# - Hip roll 0.1 rad (abducted 5.7 deg); the ankles (pitch -0.3484, roll -0.0939) put the soles
#   flat again (to 1e-4 rad; the hip-roll axis is pitched with the hip, so -0.1 would not): the firmware's
#   hip-roll range starts at 0 (legs parallel) and the controller keeps 0.05 + 0.029 (sag) =
#   0.079 rad from it (v2's PD: 0.093). iCubNancy01's own start-up posture abducts the hips 5 deg
#   (calibrators/left_leg-calib.xml, startupPosition).
# - Arms hanging: shoulder pitch 0 (the upper arm vertical), shoulder roll 0.1 and elbow 0.35
#   (20 deg), each just inside the controller's limit above its lower stop (roll: 0 + 0.05 + 0.025
#   sag = 0.075 rad; elbow: 15 deg = 0.262 + 0.05 + 0.0001 = 0.312 rad; v2's PD: 0.080, 0.323); wrist pitch -0.1 (its
#   firmware range ends at 0, the controller keeps 0.055 from it). Everything else at 0.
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
limbs:                       # for retargeting (Eq. 10): a limb's length is the summed distance along
  waist_height: [joint:r_hip_pitch, floor]  # hip-joint height: Xsens puts the Pelvis origin at the hips
  leg: [joint:r_hip_pitch, joint:r_knee, joint:r_ankle_pitch, floor]  # 'floor' = straight down to z = 0
  arm: [joint:r_shoulder_pitch, joint:r_elbow, joint:r_wrist_pitch]
  trunk: [joint:r_hip_pitch, joint:r_shoulder_pitch]
