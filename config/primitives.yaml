# The primitive library (humanoid_primitives.core.primitives.PrimitiveLibrary).
#
# Each primitive moves its joints together along one minimum-jerk "s" curve; `joints` maps a
# joint to its change in rad at intensity 1. Sided primitives are written for the LEFT side:
# {side} is the side the primitive is applied to, {other} the opposite side. For the right
# side the names swap and each amplitude is multiplied by its `mirror` sign, which defaults
# to -1 for roll (x) and yaw (z) joints and +1 for pitch (y) joints (the URDF's axes are
# not mirrored). A joint entry is a number, or {amplitude: A, mirror: 1 or -1}.
#
# Sign conventions (docs/robot_and_simulator.md): pitch positive = hip extension, knee flexion, ankle
# plantarflexion, trunk forward, shoulder extension; roll positive moves a left limb outward.
# Amplitudes are for a full step (intensity 1) of the kinematic walk
# (humanoid_primitives.core.gait), with the knees flexed 0.5 rad at the start: in double
# support the body moves forward while the front leg turns from 0.10 rad in front of the
# vertical to the vertical (weight acceptance: the knee yields) and the rear leg from the
# vertical to 0.10 rad behind (support stretching: the knee extends), the knee changes
# keeping both hips at one height; in single support the swing leg goes from 0.10 rad behind
# to 0.10 rad in front (bending lifts the foot about 8 cm, stretching sets it down). A full
# weight transfer moves the pelvis from over one foot to over the other (0.18 m).
primitives:
  weight_transfer:
    description: >
      Lateral shift of the pelvis over the {side} foot, both legs tilting in roll with the
      feet kept flat; intensity 1 moves it across from the other foot, 0.5 from the middle.
    sided: true
    default_duration: 1.0
    joints:
      "{side}_hip_x": -0.21
      "{other}_hip_x": -0.21
      "{side}_ankle_x": 0.21
      "{other}_ankle_x": 0.21
    follows: [support_stretching]

  leg_bending:
    description: >
      Swing leg bending: hip and knee flex and lift the {side} foot off the ground, the ankle
      keeping the foot parallel to it; the first half of the swing.
    sided: true
    default_duration: 0.5
    joints:
      "{side}_hip_y": -0.50
      "{side}_knee": 0.80
      "{side}_ankle_y": -0.30
    follows: [weight_transfer]

  leg_stretching:
    description: >
      Swing leg stretching: the {side} knee extends and the foot reaches forward and down to
      the ground, parallel to it; completes the swing that leg_bending began.
    sided: true
    default_duration: 0.5
    joints:
      "{side}_hip_y": 0.30
      "{side}_knee": -0.80
      "{side}_ankle_y": 0.50
    follows: [leg_bending]

  support_stretching:
    description: >
      Support leg stretching: the {side} (rear support) hip and knee extend and the ankle
      dorsiflexes as the body moves forward over the front foot; the foot stays flat.
    sided: true
    default_duration: 1.0
    joints:
      "{side}_hip_y": 0.10
      "{side}_knee": -0.038
      "{side}_ankle_y": -0.062
    follows: [leg_stretching]

  weight_acceptance:
    description: >
      The {side} (front) leg takes the weight after touchdown: the hip extends and the knee
      yields a little as the body comes over the foot, which stays flat.
    sided: true
    default_duration: 1.0
    joints:
      "{side}_hip_y": 0.10
      "{side}_knee": 0.038
      "{side}_ankle_y": -0.138
    follows: [leg_stretching]

  dynamic_step:
    description: >
      A half-step of the dynamic walk: the {side} foot lifts and lands intensity × 0.35 m
      ahead of the {other} foot after a single support of the duration less 0.3 s, within
      0.7-0.8 s (double support for the rest, at least 0.2 s), while
      the centre of mass follows the linear inverted pendulum over all scheduled steps
      instead of stopping over each foot (the balance reflex's dynamic walk); the hips turn
      as a full step's legs do.
    sided: true
    default_duration: 1.0
    joints:
      "{side}_hip_y": -0.22
      "{other}_hip_y": 0.22
    follows: [dynamic_step]

  inclination:
    description: >
      Inclination of the overall system: the trunk leans forward at the hips and the body
      forward at the ankles.
    sided: false
    default_duration: 0.8
    joints:
      left_hip_y: -0.10
      right_hip_y: -0.10
      left_ankle_y: -0.04
      right_ankle_y: -0.04
      lumbar_y: 0.06
    follows: [support_stretching]

  arm_swing:
    description: >
      Arm swing: the {side} arm swings forward and the {other} arm back, elbows flexing a
      little; intensity 1 swings from one extreme to the other.
    sided: true
    default_duration: 1.2
    joints:
      "{side}_shoulder_y": -0.30
      "{other}_shoulder_y": 0.30
      "{side}_elbow": -0.15
      "{other}_elbow": 0.15
    follows: [arm_swing]

  crouch:
    description: >
      Both knees flex and the hips and ankles share the opposite pitch, lowering the pelvis
      with the trunk upright and the feet flat; intensity 1 takes the knees from the
      standing posture's 0.2 rad to the walking posture's 0.5 rad.
    sided: false
    default_duration: 1.0
    joints:
      left_hip_y: -0.15
      right_hip_y: -0.15
      left_knee: 0.30
      right_knee: 0.30
      left_ankle_y: -0.15
      right_ankle_y: -0.15
