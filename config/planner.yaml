# Parameters of the planner node (humanoid_primitives.nodes.planner_node).
planner:
  ros__parameters:
    first_swing: left             # the leg that swings first
    learned_swing: false          # dynamic gait: the learned leg bending lifts the swing foot (less robust, docs/walk.md)
    spin_executor: single_threaded  # or events (rclpy.experimental.EventsExecutor)
