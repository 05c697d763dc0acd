# Parameters of the embedded demonstrations (bench/demos/generator.py): a sagittal-plane human
# model lifting a box, squat (r1-r4, straight back) and stoop (s1-s5, bent back).
# Units: metres, kilograms, seconds, degrees. World frame: origin on the floor midway between
# the ankles, X forward (the person faces +X), Y left, Z up.
#
# Anthropometry: D. A. Winter, Biomechanics and Motor Control of Human Movement (4th ed., Wiley
# 2009), Fig. 4.1 (segment lengths and landmark heights as fractions of height H) and
# Table 4.1 (segment masses as fractions of body mass, centres of mass as fractions of the
# segment length from its proximal end). Values marked "estimate" are ours, not Winter's.

seed: 20140609            # numpy default_rng seed of the per-demonstration variation
frame_rate_hz: 60         # Xsens MVN's usual rate
subject_label: winter-1.75m-70kg

human:
  height: 1.75
  mass: 70.0
  lengths:                # fractions of H, Winter Fig. 4.1
    ankle_height: 0.039   # floor -> ankle joint
    shank: 0.246          # knee -> ankle (0.285 - 0.039)
    thigh: 0.245          # hip -> knee (0.530 - 0.285)
    trunk: 0.288          # hip -> shoulder (0.818 - 0.530)
    head_neck: 0.118      # shoulder (C7-T1, 0.818) -> ear canal, taken at eye level (0.936)
    head_origin: 0.052    # shoulder -> chin (0.870 - 0.818): Xsens Head origin (head-neck joint)
    upper_arm: 0.186      # shoulder -> elbow
    forearm: 0.146        # elbow -> wrist
    hand: 0.108           # wrist -> fingertip
    foot: 0.152           # heel -> toe tip
    hip_width: 0.191      # Fig. 4.1 hip breadth; used as the distance between the hip joints
    shoulder_width: 0.259 # Fig. 4.1; used as the distance between the shoulder joints
  masses:                 # fractions of body mass, Winter Table 4.1 (sum over the body = 1.000)
    foot: 0.0145
    shank: 0.0465
    thigh: 0.100
    trunk: 0.497
    head_neck: 0.081
    upper_arm: 0.028
    forearm: 0.016
    hand: 0.006
  com_from_proximal:      # Winter Table 4.1, fraction of segment length from the proximal end
    foot: 0.50            # lateral malleolus -> head of metatarsal II
    shank: 0.433          # femoral condyles -> medial malleolus
    thigh: 0.433          # greater trochanter -> femoral condyles
    trunk: 0.50           # greater trochanter -> glenohumeral joint
    head_neck: 1.000      # C7-T1 -> ear canal
    upper_arm: 0.436      # glenohumeral joint -> elbow
    forearm: 0.430        # elbow -> ulnar styloid
    hand: 0.506           # wrist -> knuckle II of the middle finger; applied to wrist->fingertip
                          # (estimate; the hand is 0.6 % of the mass: < 1 mm of whole-body CoM)
  foot_geometry:          # estimates (Winter gives only the foot length)
    heel_behind_ankle: 0.25  # fraction of foot length behind the ankle; the rest is in front
    ball_forward: 0.50       # ankle -> ball of foot (metatarsal heads, Xsens Toe origin),
                             # fraction of foot length, on the floor
  spine_layout:           # estimates: Xsens segment origins along the hip->shoulder line
    L5: 0.10              # (layout only: they carry no mass of their own)
    L3: 0.25
    T12: 0.45
    T8: 0.70
    clavicle: 0.90        # RightShoulder / LeftShoulder origin, on the trunk line ...
    clavicle_lateral: 0.25  # ... offset by this fraction of the shoulder half-width
  grip_along_hand: 0.75   # estimate: hook grip, the handle lies in the flexed fingers (middle
                          # phalanges) at this fraction of the wrist->fingertip length, the
                          # hand in line with the forearm (arm IK chain: upper arm, forearm+this)

box:
  mass: 1.0               # kg; not part of the written body CoM, neglected in the balance

grasp:                    # where the hands go: the robot's box, mapped into the human's frame
  robot_target: {x: 0.20, z: 0.2696} # m, world: the robot's palm point at the grasp, fixed from the reach
                                     # before any roll-out at it was seen: X = 0.20, Z halfway between the
                                     # grasp threshold 0.30 (Eqs. 15-16) and the lowest palm Z the default
                                     # stack can reach at X = 0.20, 0.2392 (bench.reach.grasp_target;
                                     # docs/results/reach.md)
  robot_overrides: []     # bench config overrides for the robot whose start and ratio map it (Eq. 10)
  elbow_flexion: 10.0     # deg, estimate: the arms reach the box nearly straight
  pelvis_drop_range: [0.0, 0.6]       # m, where the solvers look for the pelvis drop (the legs' reach)
  trunk_flexion_range: [30.0, 120.0]  # deg, where the stoop's trunk flexion is looked for (beyond a squat's)

posture:
  standing_hip_lowering: 0.005   # estimate: relaxed knees, hip this far below the straight-leg
                                 # height (0.530 H), so the legs can lean to balance
  com_x_standing: 0.05    # CoM this far in front of the ankles in quiet standing (estimate,
                          # the usual 4-6 cm; the support spans heel -0.067 .. toe +0.20)
  rest_arms: {shoulder: 0.0, elbow: 0.0}    # start: arms hanging straight (world angle from
                                            # the downward vertical, elbow flexion)
  carry_arms: {shoulder: 10.0, elbow: 70.0} # end: box held in front of the thighs (estimate)
  shoulder_protraction: 0.04  # estimate: reaching, the shoulder girdle brings the shoulder
                              # joints this far forward of the trunk line (m, at the grasp)

timing:                   # nominal phase durations, s (total 4.9 s)
  stand_before: 0.8
  descend: 1.3
  hold: 0.5
  ascend: 1.5
  stand_after: 0.8

variation:                # half-widths of the uniform relative per-demo variation
  depth: 0.08             # the strategy's fixed input: the squat's trunk flexion, the stoop's knee flexion
  timing: 0.10            # the three still phases
  speed: 0.10             # descent and ascent speed (durations divided by 1 + u)

lifts:                    # the two strategies: one input fixed (varied per demonstration), the
                          # other solved so that the wrist reaches the grasp (generator.py)
  squat:                  # straight back: the trunk flexion is fixed (<= 30 deg), the legs bend
    names: [r1, r2, r3, r4]   # as far as the reach needs (the pelvis drop is solved)
    trunk_flexion: 26.0   # deg
    com_x_shift: 0.02     # estimate: CoM moves this far forward while reaching the box
  stoop:                  # bent back: knees nearly straight (the knee flexion is fixed), hips
    names: [s1, s2, s3, s4, s5]   # and trunk flex as far as the reach needs (solved)
    knee_flexion: 15.0    # deg at the bottom (estimate; standing: ~6 deg)
    com_x_shift: 0.02

solver:
  balance_xtol: 1.0e-12   # m, root find of the hip's X (brentq)
  leg_margin: 1.0e-9      # m, keeps the hip strictly inside the legs' reach in the bracket
