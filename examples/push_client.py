"""Push the walking robot from a user's own script, against the launched graph.

Start the graph (lockstep, runs until stopped) in one terminal:

    .venv/bin/hp launch

and this script in another:

    .venv/bin/python examples/push_client.py --steps 10 --push-step 5 --phase 0.1 --force 0 100 0

It sends a walk on /walk_commands (again, while the planner has not matched the executor
yet), pushes the pelvis on /push (std_msgs/String, JSON)
``--phase`` s of sim time after the ``--push-step``-th half-step has started (its
``started`` status on /primitive_status), and prints the walk's outcome once it has ended:
whether every half-step was completed, and how far each landed foot was moved to catch
the push (``step_adjustment_m`` of the dynamic steps). The statuses are kept for late
joiners: it takes only those of its own walk (an id of its own, the planner's primitive ids
prefixed by it).
"""

from __future__ import annotations

import argparse
import json
import uuid

import rclpy
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from humanoid_primitives.core.planner import NOT_READY_REASON, issued_for_walk
from humanoid_primitives.nodes.common import COMMAND_QOS, STATUS_QOS

ENDS = ("finished", "stopped", "aborted", "rejected")


class PushClient(Node):
    def __init__(self, steps: int, push_step: int, phase_s: float, force: list[float], push_s: float) -> None:
        super().__init__("push_client")
        self.push_step, self.phase_s, self.push = push_step, phase_s, {"v": 1, "force": force, "duration": push_s}
        self.at_s: float | None = None  # sim time of the push, once its half-step has started
        self.started_steps = 0
        self.pushed, self.walk_end, self.adjustments = False, None, []
        # an id of this run's own: the statuses are kept for late joiners, earlier runs' too
        self.walk = {"v": 1, "op": "walk", "id": f"pushed_walk_{uuid.uuid4().hex[:8]}", "steps": steps}
        self._walk_pub = self.create_publisher(String, "/walk_commands", COMMAND_QOS)
        self._push_pub = self.create_publisher(String, "/push", COMMAND_QOS)
        self.create_subscription(Clock, "/clock", self._on_clock, 10)
        self.create_subscription(String, "/walk_status", self._on_walk_status, STATUS_QOS)
        self.create_subscription(String, "/primitive_status", self._on_primitive_status, STATUS_QOS)
        self.sent = False

    def send_walk(self) -> bool:
        if self._walk_pub.get_subscription_count() == 0 or self._push_pub.get_subscription_count() == 0:
            return False  # the planner or the simulator is not up yet
        self._walk_pub.publish(String(data=json.dumps(self.walk)))
        self.sent = True
        return True

    def _on_clock(self, msg: Clock) -> None:
        t = msg.clock.sec + msg.clock.nanosec * 1e-9
        if self.at_s is not None and not self.pushed and t >= self.at_s:
            self._push_pub.publish(String(data=json.dumps(self.push)))
            self.pushed = True
            self.get_logger().info(f"pushed at t={t:.3f} s: {self.push}")

    def _on_walk_status(self, msg: String) -> None:
        status = json.loads(msg.data)
        if status.get("id") != self.walk["id"] or status["status"] not in ENDS:
            return
        if status["status"] == "rejected" and status.get("reason") == NOT_READY_REASON:
            self.sent = False  # the planner has not matched the executor yet: send again
            return
        self.walk_end = status

    def _on_primitive_status(self, msg: String) -> None:
        status = json.loads(msg.data)
        if not issued_for_walk(status.get("id"), self.walk["id"]):
            return  # not a primitive of this walk
        if status["status"] == "started" and status.get("primitive") == "dynamic_step":
            self.started_steps += 1
            if self.started_steps == self.push_step:
                self.at_s = status["t"] + self.phase_s
        adjustment = status.get("result", {}).get("step_adjustment_m")  # (finished or aborted dynamic steps)
        if adjustment is not None and any(abs(a) > 0 for a in adjustment):
            self.adjustments.append((status["id"], adjustment))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=10, help="half-steps to walk")
    parser.add_argument("--push-step", type=int, default=5, help="the half-step to push in")
    parser.add_argument("--phase", type=float, default=0.1, help="s after that half-step has started")
    parser.add_argument("--force", type=float, nargs=3, default=[0.0, 100.0, 0.0], help="N, world frame")
    parser.add_argument("--push-s", type=float, default=0.1)
    parser.add_argument("--timeout", type=float, default=120.0, help="s of wall time")
    args = parser.parse_args()
    rclpy.init()
    node = PushClient(args.steps, args.push_step, args.phase, args.force, args.push_s)
    try:
        deadline = node.get_clock().now().nanoseconds * 1e-9 + args.timeout
        while rclpy.ok() and node.walk_end is None and node.get_clock().now().nanoseconds * 1e-9 < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
            if not node.sent:
                node.send_walk()
        print(f"walk: {node.walk_end}")
        for key, adjustment in node.adjustments:
            print(f"  {key}: foothold moved {adjustment} m")
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
