"""``hp topic list|echo|hz`` and ``hp node list``: the ROS 2 CLI's introspection on rclpy's
graph API (the ``ros2`` CLI is not installable from the pip wheels). Output is shaped like
``ros2 topic`` / ``ros2 node``.
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import sys
import time
from collections import deque
from collections.abc import Callable
from typing import TextIO

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

DISCOVERY_TIMEOUT_S = 5.0
SPIN_TIME_S = 2.0  # a listing discovers at least this long, and until the graph has not changed for 1 s
SPIN_TIME_HELP = f"seconds to discover the graph at least (default {SPIN_TIME_S:g}; then until it is still for 1 s)"


def message_class(type_name: str):
    """The Python class for a type string such as ``sensor_msgs/msg/JointState``."""
    parts = type_name.split("/")
    if len(parts) != 3 or not all(parts):
        raise ValueError(f"not a message type name: {type_name!r}")
    package, kind, name = parts
    module = importlib.import_module(f"{package}.{kind}")
    return getattr(module, name)


def message_to_yaml(msg, indent: int = 0, no_arr: bool = False) -> str:
    """The YAML text ``ros2 topic echo`` prints for ``msg``."""
    lines: list[str] = []
    _yaml_fields(msg, indent, no_arr, lines)
    return "\n".join(lines)


def _scalar(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return ".nan"
        if math.isinf(value):
            return ".inf" if value > 0 else "-.inf"
        return repr(value)
    if isinstance(value, str):
        return "''" if value == "" else (repr(value) if any(c in value for c in ":#{}[],&*?|<>=!%@`'\"") else value)
    return str(value)


def _is_message(value) -> bool:
    return hasattr(value, "get_fields_and_field_types")


def _yaml_fields(msg, indent: int, no_arr: bool, lines: list[str]) -> None:
    pad = "  " * indent
    for field in msg.get_fields_and_field_types():
        value = getattr(msg, field)
        if _is_message(value):
            lines.append(f"{pad}{field}:")
            _yaml_fields(value, indent + 1, no_arr, lines)
        elif isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
            items = value.tolist() if hasattr(value, "tolist") else list(value)
            if no_arr:
                lines.append(f"{pad}{field}: '<sequence type: {len(items)} items>'")
            elif not items:
                lines.append(f"{pad}{field}: []")
            else:
                lines.append(f"{pad}{field}:")
                for item in items:
                    if _is_message(item):
                        sub: list[str] = []
                        _yaml_fields(item, indent + 1, no_arr, sub)
                        first = sub[0].lstrip()
                        lines.append(f"{pad}- {first}")
                        lines.extend(sub[1:])
                    else:
                        lines.append(f"{pad}- {_scalar(item)}")
        else:
            lines.append(f"{pad}{field}: {_scalar(value)}")


def compatible_qos(node: Node, topic: str, depth: int = 10, history: bool = True) -> QoSProfile:
    """A subscription QoS that matches every current publisher of ``topic`` (as ros2cli
    chooses it): reliable only if all publishers are reliable, transient-local (the
    publishers' stored messages are delivered first) only if all are and ``history``."""
    publishers = node.get_publishers_info_by_topic(topic)
    reliable = bool(publishers) and all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers)
    latched = (
        history
        and bool(publishers)
        and all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers)
    )
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def wait_for_topic(node: Node, topic: str, timeout: float = DISCOVERY_TIMEOUT_S) -> str:
    """The type name of ``topic`` once a publisher is discovered; LookupError on timeout."""
    deadline = time.monotonic() + timeout
    while True:
        for name, types in node.get_topic_names_and_types():
            if name == topic and node.count_publishers(topic) > 0:
                return types[0]
        if time.monotonic() > deadline:
            raise LookupError(f"topic {topic} has no publisher (waited {timeout:g} s)")
        rclpy.spin_once(node, timeout_sec=0.05)


def _other_nodes(node: Node) -> list[str]:
    """Fully qualified names of the nodes in the graph other than ``node``."""
    own = node.get_fully_qualified_name()
    names = []
    for name, namespace in node.get_node_names_and_namespaces():
        full = (namespace.rstrip("/") + "/" + name) if namespace != "/" else "/" + name
        if full != own:
            names.append(full)
    return sorted(names)


def _settled_graph(node: Node, read: Callable[[], list], min_wait: float = SPIN_TIME_S, settle_s: float = 1.0) -> list:
    """Spin for discovery until another node is known, at least ``min_wait`` s have passed and
    ``read()`` has not changed for ``settle_s``; at most ``min_wait`` + :data:`DISCOVERY_TIMEOUT_S`.
    There is no daemon that remembers the graph, and a new participant can take seconds to
    learn the others: on two loaded cores the three nodes of ``hp launch`` came in 1.2, 1.4
    and 2.1 s after the start, with pauses of over 0.5 s between them."""
    timeout = min_wait + DISCOVERY_TIMEOUT_S
    start = time.monotonic()
    last = read()
    last_change = start
    while time.monotonic() - start < timeout:
        rclpy.spin_once(node, timeout_sec=0.05)
        current = read()
        now = time.monotonic()
        if current != last:
            last, last_change = current, now
        elif _other_nodes(node) and now - start >= min_wait and now - last_change >= settle_s:
            break
    return last


def topic_list(node: Node, show_types: bool, out: TextIO, spin_time: float = SPIN_TIME_S) -> int:
    topics = _settled_graph(node, lambda: sorted(node.get_topic_names_and_types()), spin_time)
    for name, types in topics:
        out.write(f"{name} [{', '.join(types)}]\n" if show_types else f"{name}\n")
    return 0


def node_list(node: Node, out: TextIO, spin_time: float = SPIN_TIME_S) -> int:
    for full in _settled_graph(node, lambda: _other_nodes(node), spin_time):
        out.write(full + "\n")
    return 0


def topic_echo(node: Node, topic: str, once: bool, no_arr: bool, timeout: float, out: TextIO) -> int:
    msg_type = message_class(wait_for_topic(node, topic, timeout))
    received: list = []

    def on_message(msg) -> None:
        received.append(msg)

    node.create_subscription(msg_type, topic, on_message, compatible_qos(node, topic))
    deadline = time.monotonic() + timeout
    while rclpy.ok(context=node.context):
        rclpy.spin_once(node, timeout_sec=0.1)
        while received:
            out.write(message_to_yaml(received.pop(0), no_arr=no_arr) + "\n---\n")
            out.flush()
            if once:
                return 0
        if once and time.monotonic() > deadline:
            sys.stderr.write(f"no message on {topic} within {timeout:g} s\n")
            return 1
    return 0


def topic_hz(node: Node, topic: str, window: int, duration: float | None, timeout: float, out: TextIO) -> int:
    """Print the receive rate every second, like ``ros2 topic hz`` (wall clock)."""
    msg_type = message_class(wait_for_topic(node, topic, timeout))
    arrivals: deque[float] = deque(maxlen=window + 1)
    node.create_subscription(
        msg_type,
        topic,
        lambda _msg: arrivals.append(time.monotonic()),
        compatible_qos(node, topic, depth=100, history=False),  # a stored burst is no rate
    )
    start = time.monotonic()
    next_report = start + 1.0
    printed = False
    while rclpy.ok(context=node.context):
        rclpy.spin_once(node, timeout_sec=0.01)
        now = time.monotonic()
        if now >= next_report:
            next_report += 1.0
            if len(arrivals) >= 2:
                stamps = list(arrivals)
                gaps = [b - a for a, b in zip(stamps, stamps[1:])]
                mean = sum(gaps) / len(gaps)
                std = math.sqrt(sum((g - mean) ** 2 for g in gaps) / len(gaps))
                out.write(
                    f"average rate: {1.0 / mean:.3f}\n\tmin: {min(gaps):.3f}s max: {max(gaps):.3f}s "
                    f"std dev: {std:.5f}s window: {len(gaps) + 1}\n"
                )
                out.flush()
                printed = True
        if duration is not None and now - start >= duration:
            break
    return 0 if printed else 1


def add_arguments(subparsers) -> None:
    from humanoid_primitives.cli import positive_int

    topic = subparsers.add_parser("topic", help="list, echo or measure topics (like ros2 topic)")
    topic_sub = topic.add_subparsers(dest="topic_command", required=True)
    listing = topic_sub.add_parser("list", help="print the topics in the graph")
    listing.add_argument("-t", "--show-types", action="store_true", help="also print each topic's type")
    listing.add_argument("--spin-time", type=float, default=SPIN_TIME_S, help=SPIN_TIME_HELP)
    echo = topic_sub.add_parser("echo", help="print messages of a topic as YAML")
    echo.add_argument("topic")
    echo.add_argument("--once", action="store_true", help="print one message and exit")
    echo.add_argument("--no-arr", action="store_true", help="print array sizes instead of their contents")
    echo.add_argument("--timeout", type=float, default=DISCOVERY_TIMEOUT_S, help="seconds to wait for the topic")
    hz = topic_sub.add_parser("hz", help="print the rate of a topic")
    hz.add_argument("topic")
    hz.add_argument("--window", "-w", type=positive_int, default=10000, help="number of messages the statistics cover")
    hz.add_argument(
        "--duration", type=float, default=None, help="stop after this many seconds (default: run until Ctrl-C)"
    )
    hz.add_argument("--timeout", type=float, default=DISCOVERY_TIMEOUT_S, help="seconds to wait for the topic")
    node = subparsers.add_parser("node", help="list nodes (like ros2 node list)")
    node_sub = node.add_subparsers(dest="node_command", required=True)
    node_sub.add_parser("list", help="print the nodes in the graph").add_argument(
        "--spin-time", type=float, default=SPIN_TIME_S, help=SPIN_TIME_HELP
    )


def _absolute(topic: str) -> str:
    """Topic names are taken as absolute, as ros2cli does from the root namespace."""
    return topic if topic.startswith("/") else "/" + topic


def run(args: argparse.Namespace, out: TextIO = sys.stdout) -> int:
    rclpy.init(args=[])
    node = Node(f"hp_introspection_{os.getpid()}", start_parameter_services=False, enable_rosout=False)
    try:
        if args.command == "node":
            return node_list(node, out, args.spin_time)
        if args.topic_command == "list":
            return topic_list(node, args.show_types, out, args.spin_time)
        if args.topic_command == "echo":
            return topic_echo(node, _absolute(args.topic), args.once, args.no_arr, args.timeout, out)
        return topic_hz(node, _absolute(args.topic), args.window, args.duration, args.timeout, out)
    except LookupError as error:
        sys.stderr.write(f"{error}\n")
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):  # Ctrl-C, or SIGTERM (rclpy shuts the context down)
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
