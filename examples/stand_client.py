"""A user's own controller, in its own process, against a running simulator node.

Start the simulator (lockstep: it steps once per command) in one terminal:

    .venv/bin/simulator_node --ros-args --params-file config/simulator.yaml

and this script in another:

    .venv/bin/python examples/stand_client.py --seconds 5

It assembles each step's state from /joint_states and /base_state, computes PD + standing
(gravity and foot contact) torques and sends them on /effort_commands, then prints how the
pelvis height and the foot loads went.
"""

from __future__ import annotations

import argparse

import numpy as np
import rclpy
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from humanoid_primitives.core.control import PostureController
from humanoid_primitives.core.dynamics import RigidBodyDynamics
from humanoid_primitives.core.robot_model import RobotModel
from humanoid_primitives.core.simulator import SimConfig
from humanoid_primitives.nodes.messages import LATEST_VALUE_QOS, StateSynchronizer


class StandClient(Node):
    """PD + standing-equilibrium torques for every simulator step (``node_kwargs`` go to
    rclpy's Node, e.g. ``context=``)."""

    def __init__(self, **node_kwargs) -> None:
        super().__init__("stand_client", **node_kwargs)
        self.model = RobotModel.load()
        self.dynamics = RigidBodyDynamics(self.model)
        time_step = SimConfig.from_yaml().time_step  # the simulator's step (config/simulator.yaml)
        self.controller = PostureController(self.dynamics, self.model.standing_posture(), time_step)
        self.sync = StateSynchronizer(self.model.joint_names)
        self.states = []
        self.commands = self.create_publisher(JointState, "/effort_commands", 10)
        joint_states = self.sync.add_joint_state
        self.create_subscription(
            JointState, "/joint_states", lambda m: self.on_state(joint_states(m)), LATEST_VALUE_QOS
        )
        base_states = self.sync.add_base_state
        self.create_subscription(Odometry, "/base_state", lambda m: self.on_state(base_states(m)), LATEST_VALUE_QOS)
        self.create_subscription(Float64MultiArray, "/foot_contacts", self.sync.add_foot_contacts, LATEST_VALUE_QOS)

    def destroy_node(self) -> None:
        self.dynamics.close()
        super().destroy_node()

    def on_state(self, state) -> None:
        if state is None:
            return
        self.states.append(state)
        tau = self.controller.torques(state.q, state.dq, state.base_position, state.base_orientation)
        self.commands.publish(JointState(name=list(self.model.joint_names), effort=tau.tolist()))


def main() -> None:
    parser = argparse.ArgumentParser(description="hold the simulated humanoid standing over ROS topics")
    parser.add_argument("--seconds", type=float, default=5.0, help="sim seconds to run")
    args = parser.parse_args()
    rclpy.init()
    client = StandClient()
    try:
        while rclpy.ok() and (not client.states or client.states[-1].time_s < args.seconds):
            rclpy.spin_once(client, timeout_sec=1.0)
    except KeyboardInterrupt:
        pass
    finally:
        if client.states:
            heights = np.array([s.base_position[2] for s in client.states])
            loads = client.states[-1].contact_forces.reshape(2, 6).sum(axis=1)
            print(
                f"{len(client.states)} steps to t={client.states[-1].time_s:.3f} s; pelvis height "
                f"{heights.min():.4f}..{heights.max():.4f} m; foot loads left {loads[0]:.1f} N, right {loads[1]:.1f} N"
            )
        client.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
