# Parameters of the simulator node (humanoid_primitives.nodes.simulator_node).
# The same block is read by `hp stand` and the benchmarks through SimConfig.from_yaml.
simulator:
  ros__parameters:
    clock_mode: lockstep          # lockstep: one step per effort command; realtime: 1 kHz wall clock
    command_timeout: 0.02         # s of sim time without a valid command before safe damping; 0 disables
    gui: false                    # open pybullet's window (needs a display)
    urdf_path: ""                 # empty: the package's urdf/humanoid.urdf
    time_step: 0.001              # s, fixed physics step
    solver_iterations: 50
    solver_residual_threshold: 0.0001  # N·s; pybullet's default 1e-7 costs about 25 % more per step
    cone_friction: false          # false: Bullet's pyramid friction (faster than the cone)
    fixed_base: false             # true: the pelvis is held (the learned primitives' data-generation setup)
    base_lift: 0.0                # m above standing height at which a fixed pelvis is held
    fall_pelvis_height: 0.6       # m; below this (or a non-foot link on the ground) counts as a fall
    standing_knee_flexion: 0.2    # rad, knee flexion of the reset posture
    safe_damping_gain: 10.0       # N·m·s/rad of the watchdog's damping (bounded per joint for stability)
    idle_republish_period: 0.1    # s of wall time between republished states while lockstep waits
    clock_period: 0.01            # s of sim time between /clock messages (0: every step); nodes with use_sim_time
                                  # subscribe to /clock, and 1 kHz of it costs each Python node a fifth of a core
    wait_for_first_command: false # realtime: start the clock at the first valid command (the launcher sets true)
    base_state_period: 0.0        # s of sim time between /base_state and /foot_contacts messages (0: every step)
    diagnostics_period: 1.0       # s between /simulator_diagnostics messages; 0 disables
    spin_executor: single_threaded  # or events (rclpy.experimental.EventsExecutor)
    # Visco-elastic contact of each of the 12 foot contact points (see benchmarks/contact_sweep.py)
    contact_stiffness: 1000000.0  # N/m
    contact_damping: 3000.0       # N·s/m
    contact_lateral_friction: 0.9
    contact_spinning_friction: 0.005
    contact_rolling_friction: 0.0
