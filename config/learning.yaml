# Training recipes of the learned primitives (humanoid_primitives.learning).
# Angles in rad, times in s. `hp train leg_bending` uses `default`; tests use `quick`.
leg_bending:
  default:
    side: left
    movements: 178             # the paper: 178 leg bendings, about 100 s, about 100 000 samples
    seed: 20260101
    sample_period: 0.001
    # Random starting posture of the three learned joints (hip about x, hip about y, knee).
    start_ranges:
      hip_x: [-0.20, 0.20]
      hip_y: [-0.80, 0.45]     # from flexed 46 deg (the paper's cases start at 30 and 40 deg) to extended
      knee: [0.10, 0.80]
    intensity_range: [0.2, 1.0]
    speed_range: [0.2, 1.0]    # S; duration = 1.104 s - 0.920 s * S
    # The ankle target of intensity I: where leg_bending at I takes the ankle from this leg posture.
    target_reference: [0.0, -0.25, 0.5]
    hold: 0.05                 # s held at the target once settled (within 2 mm, under 1 cm/s)
    start_speed_spread: 0.5    # rad/s, standard deviation of the joint speeds at the start (0: from rest)
    ankle_motion: attractor    # attractor (one law for every state) or min_jerk (the paper's line in time)
    ik_gain: 40.0              # 1/s, the PD pull onto the min_jerk reference
    min_knee: 0.05             # rad; a straighter knee makes the leg Jacobian singular: movement rejected
    training:
      subsample: 0.10          # the paper trains on 10 % of the samples
      held_out_movements: 0.2  # share of movements kept out of training for the scores
      C: 100.0
      epsilon: 0.1
      gamma_grid: [0.01, 0.02, 0.05]   # RBF width on standardized inputs, picked on validation movements
  quick:
    inherit: default
    movements: 12
    training:
      subsample: 0.10
      held_out_movements: 0.25
      C: 100.0
      epsilon: 0.1
      gamma_grid: [0.05, 0.1]

# Swing leg stretching, learned with the same pipeline: from a bent leg the ankle goes
# forward and down to where `leg_stretching` at I takes it from the fully bent posture.
leg_stretching:
  default:
    side: left
    movements: 178
    seed: 20260202
    sample_period: 0.001
    start_ranges:
      hip_x: [-0.20, 0.20]
      hip_y: [-0.90, -0.30]    # the bent leg: hip flexed 17-52 deg
      knee: [0.60, 1.40]
    intensity_range: [0.2, 1.0]
    speed_range: [0.2, 1.0]
    # leg_bending at intensity 1 from the walking posture [0, -0.25, 0.5]
    target_reference: [0.0, -0.75, 1.3]
    hold: 0.05
    start_speed_spread: 0.5
    ankle_motion: attractor
    ik_gain: 40.0
    min_knee: 0.05
    training:
      subsample: 0.10
      held_out_movements: 0.2
      C: 100.0
      epsilon: 0.1
      gamma_grid: [0.01, 0.02, 0.05]
  quick:
    inherit: default
    movements: 12
    training:
      subsample: 0.10
      held_out_movements: 0.25
      C: 100.0
      epsilon: 0.1
      gamma_grid: [0.05, 0.1]

# The trunk's part of the inclination of the overall system, learned with the same
# pipeline: the lumbar pitch joint (core.chains.TrunkLean) leans the upper body to where
# `inclination` at I takes it from upright; its task point is its own angle (rad), so the
# inputs are [I, S, q, dq]. The legs' part (hips, ankles) is the balance reflex's on the
# ground.
inclination:
  default:
    movements: 178
    seed: 20260303
    sample_period: 0.001
    start_ranges:
      lumbar_y: [-0.20, 0.35]
    intensity_range: [0.1, 1.0]
    speed_range: [0.0, 0.6]    # durations 0.55-1.10 s (the static walk's inclination takes 0.9 s)
    target_reference: [0.0]
    hold: 0.05
    start_speed_spread: 1.0    # rad/s: on the ground the walk shakes the trunk (touchdowns: up to 2 rad/s)
    ankle_motion: attractor    # the task point's motion (here: the joint angles')
    ik_gain: 40.0
    training:
      subsample: 0.10
      held_out_movements: 0.2
      C: 100.0
      epsilon: 0.1
      gamma_grid: [0.02, 0.05, 0.1]
  quick:
    inherit: default
    movements: 12
    training:
      subsample: 0.10
      held_out_movements: 0.25
      C: 100.0
      epsilon: 0.1
      gamma_grid: [0.05, 0.1]

# Support-leg stretching, learned with the same pipeline with the foot held instead of the
# pelvis (core.chains.SupportLeg): the robot rooted at its left foot, which carries the
# whole body (single support; the other leg lifted), its ankle pitch, knee and hip pitch
# take the hip to where `support_stretching` at I takes it from the walk's crouch; the task
# point is the hip [x, z, pitch] in the foot frame (m, m, rad), the inputs
# [I, S, v_hip_x, v_hip_z, pitch rate, q (3), dq (3)]. Trained and evaluated with the foot
# held; in the walk only with the executor's learned_support (the static gait's single support).
support_stretching:
  default:
    side: left
    movements: 178
    seed: 20260404
    sample_period: 0.001
    # (starts the foot cannot hold still, the pressure outside its sole, are drawn again)
    start_ranges:
      ankle_y: [-0.42, -0.15]
      knee: [0.45, 0.95]
      hip_y: [-0.55, -0.15]
    intensity_range: [0.2, 1.0]
    speed_range: [0.0, 0.4]    # durations 0.74-1.10 s (support_stretching's default: 1.0 s)
    # the walk's crouch (knee 0.7 rad, the pelvis upright over the ankle)
    target_reference: [-0.35, 0.70, -0.35]
    hold: 0.05
    # Moving the whole body, fast starts ask for pressures outside the sole: movements whose
    # pressure leaves the sole (less 1 cm) are rejected (about 8 in 9 of these; a torque past
    # its effort limit would be saturated, as for every chain, but none reaches one). The paper's min_jerk line (gain 5, spread 0.05;
    # 60 movements) did worse in closed loop than the attractor: 4 of 16 trials fell about
    # the held foot and the rest ended 4-9 mm short (the attractor: 1 of 16, 0.5 mm).
    # rad/s: with 0.1 the model was in its domain on 12-14 % of the static walk's
    # single-support ticks (learned_support), with 0.3 on 24-26 %; closed loop max 1.2 cm -> 0.03 cm
    start_speed_spread: 0.3
    ankle_motion: attractor
    ik_gain: 40.0
    min_knee: 0.05
    training:
      subsample: 0.10
      held_out_movements: 0.2
      C: 100.0
      epsilon: 0.1
      gamma_grid: [0.01, 0.02, 0.05]
  quick:
    inherit: default
    movements: 12
    training:
      subsample: 0.10
      held_out_movements: 0.25
      C: 100.0
      epsilon: 0.1
      gamma_grid: [0.05, 0.1]
