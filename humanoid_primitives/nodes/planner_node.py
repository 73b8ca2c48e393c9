"""The planner node: a thin rclpy shell over :class:`WalkPlanner`.

Subscribes ``/walk_commands`` (std_msgs/String, JSON, see
:mod:`humanoid_primitives.core.protocol`) and ``/primitive_status`` (whose ``contact``
events time touchdown);
publishes ``/primitive_commands`` and ``/walk_status``. Times are the node clock's (sim
time with ``use_sim_time``, which the launcher sets).
"""

from __future__ import annotations

import json

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy
from std_msgs.msg import String

from humanoid_primitives.core import protocol
from humanoid_primitives.core.planner import ANSWER_CHECK_PERIOD_S, WalkPlanner
from humanoid_primitives.nodes.common import COMMAND_QOS, STATUS_QOS, log_throttled, run_node, typed_parameter

COMMAND_TYPE = "std_msgs/msg/String"


class PlannerNode(Node):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("planner", **node_kwargs)
        first_swing = typed_parameter(self, "first_swing", "left", str)
        learned_swing = typed_parameter(self, "learned_swing", False, bool)
        self.planner = WalkPlanner(first_swing, learned_swing)
        self._primitive_pub = self.create_publisher(String, "/primitive_commands", COMMAND_QOS)
        self._walk_pub = self.create_publisher(String, "/walk_status", STATUS_QOS)
        self.create_subscription(String, "/walk_commands", self._on_walk_command, COMMAND_QOS)
        self.create_subscription(String, "/primitive_status", self._on_status, COMMAND_QOS)
        self.stats = {"walk_commands": 0, "rejected": 0}
        self.create_timer(ANSWER_CHECK_PERIOD_S, lambda: self._send(self.planner.check_answers(self._now())))

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _send(self, outgoing: list[tuple[str, str]]) -> None:
        for topic, text in outgoing:
            (self._primitive_pub if topic == "primitive" else self._walk_pub).publish(String(data=text))
            if topic == "walk":
                document = json.loads(text)
                self.stats["rejected"] += document["status"] == "rejected"
                if document["status"] in ("step", "finished", "stopped", "aborted"):
                    self.get_logger().info(f"walk {document['id']}: {document['status']} {text}")

    def _on_walk_command(self, msg: String) -> None:
        self.stats["walk_commands"] += 1
        now = self._now()
        # With sim time the clock reads 0 until the first /clock: a walk taken then was timed
        # from 0, and the executor, 0.82 s on already, refused its first step as too early
        # (seen once in CI). So the planner is ready once it has sim time and an executor.
        self._send(self.planner.command(msg.data, now, ready=now > 0.0 and self._executor_listening()))

    def _executor_listening(self) -> bool:
        """True once an executor (a node that subscribes to /primitive_commands and publishes
        /primitive_status) is discovered and the command publisher has matched every
        subscription it can match: a command sent now reaches the executor. (Discovery can
        take seconds; a reliable, volatile publisher drops what it sends before matching.)"""
        # the subscriptions this publisher can match: of its type, and not transient-local
        subscriptions = [
            s
            for s in self.get_subscriptions_info_by_topic("/primitive_commands")
            if s.topic_type == COMMAND_TYPE and s.qos_profile.durability != DurabilityPolicy.TRANSIENT_LOCAL
        ]
        executors = {(p.node_namespace, p.node_name) for p in self.get_publishers_info_by_topic("/primitive_status")}
        if not any((s.node_namespace, s.node_name) in executors for s in subscriptions):
            return False
        # a reader enters the graph before the publisher pairs with it: all counted, all paired
        return self._primitive_pub.get_subscription_count() >= len(subscriptions)

    def _on_status(self, msg: String) -> None:
        try:
            status = protocol.decode(msg.data)
        except protocol.ProtocolError as error:
            log_throttled(self, "warning", f"ignored /primitive_status: {error}", "bad_status")
            return
        self._send(self.planner.on_status(status, self._now()))


def main(args=None) -> None:
    run_node(PlannerNode, "planner", args)


if __name__ == "__main__":
    main()
