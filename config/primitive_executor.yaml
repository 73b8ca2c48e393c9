# Parameters of the primitive-executor node (humanoid_primitives.nodes.executor_node).
primitive_executor:
  ros__parameters:
    rate_hz: 1000.0               # fixed-rate loop; a tick computes torques for the newest new state
    state_timeout: 0.5            # s of wall time without a new state before learned primitives abort (stale_state)
    leg_bending_model: ""         # empty: the package's models/leg_bending (.npz + .json)
    leg_stretching_model: ""      # empty: the package's models/leg_stretching
    inclination_model: ""         # empty: the package's models/inclination
    use_learned: true             # false: no learned model (every primitive by the laws of the kinematic ones)
    fixed_base: false             # true when the simulator holds the pelvis (hold law = gravity only)
    time_step: 0.001              # s, the simulator's step (bounds the PD gains)
    feedback_delay: 0.008         # s: the PD gains are bounded for time_step + this (state-to-command delay;
                                  # measured round trips are 2-5 ms; standing holds with up to 5 ms of constant delay)
    hold_refresh_ticks: 10        # ticks between refreshes of the contact forces (pelvis held: the gravity term)
    step_adjustment: true         # the dynamic walk moves a flying foot's foothold to catch a push (false: as planned)
    learned_set_down: false       # true: the learned leg stretching sets each dynamic step of 0.2 m or more down
    learned_support: false        # true: the learned support-leg stretching drives the static gait's single support leg
                                  # (off: its torques chatter at 500 Hz in the walk, docs/primitives.md)
    support_stretching_model: ""  # empty: the package's models/support_stretching (read with learned_support)
    fall_pelvis_height: 0.6       # m; the pelvis below it: fallen, every primitive aborted (keep it the simulator's)
    diagnostics_period: 1.0       # s between /executor_diagnostics messages; 0 disables
    urdf_path: ""                 # empty: the package's urdf/humanoid.urdf
    spin_executor: single_threaded  # or events (rclpy.experimental.EventsExecutor)
