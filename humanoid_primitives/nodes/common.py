"""What every node of the package shares: typed parameters, QoS of command streams, and
the ``main`` that spins a node on the chosen executor and shuts it down the Jazzy way."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Commands and statuses must not be lost: reliable, with room for bursts.
COMMAND_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
EXECUTORS = ("single_threaded", "events")
LOG_THROTTLE_S = 1.0


_last_logged: dict[tuple[int, str], float] = {}


def log_throttled(node: Node, level: str, text: str, key: str) -> None:
    """Log ``text`` at ``level`` at most once per LOG_THROTTLE_S per node and ``key``.
    (rclpy's own ``throttle_duration_sec`` inspects the caller's frame on every call, some
    50 µs, which a 1 kHz callback cannot afford.)"""
    now = time.monotonic()
    if now - _last_logged.get((id(node), key), -math.inf) < LOG_THROTTLE_S:
        return
    _last_logged[(id(node), key)] = now
    # One call site per severity: rclpy refuses a call site whose severity changes.
    if level == "info":
        node.get_logger().info(text)
    elif level == "warning":
        node.get_logger().warning(text)
    else:
        raise ValueError(f"level must be info or warning, got {level!r}")


def typed_parameter(node: Node, name: str, default, kind: type):
    """Declare a parameter and read it as ``kind``; integers are accepted for floats
    (``-p command_timeout:=0``), anything else of the wrong type is refused by name."""
    descriptor = ParameterDescriptor(dynamic_typing=True)
    value = node.declare_parameter(name, default, descriptor).value
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise ValueError(f"parameter {name} must be a {kind.__name__}, got {value!r}")
    return value


def make_executor(kind: str, context=None):
    """rclpy's SingleThreadedExecutor (``single_threaded``) or EventsExecutor (``events``)."""
    if kind == "single_threaded":
        return SingleThreadedExecutor(context=context)
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    raise ValueError(f"parameter spin_executor must be one of {EXECUTORS}, got {kind!r}")


def run_node(factory: Callable[[], Node], name: str, args=None) -> None:
    """Init rclpy, build the node, spin it on the executor its ``spin_executor`` parameter
    names (default single_threaded) until Ctrl-C or shutdown, then clean up. A bad
    parameter (ValueError) or a failed loop (``node.loop_error``) exits with status 1."""
    rclpy.init(args=args)
    node = None
    failed = False
    try:
        node = factory()
        kind = typed_parameter(node, "spin_executor", "single_threaded", str)
        executor = make_executor(kind)
        executor.add_node(node)
        if hasattr(node, "spin_with"):  # a node whose fixed-rate loop runs the callbacks between ticks
            node.spin_with(executor)
        # spin_once in a loop: the EventsExecutor's own spin() never returns here (it
        # ignores the shutdown that SIGINT/SIGTERM cause).
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as error:  # a bad parameter: say which, without a traceback
        print(f"{name}: {error}", file=sys.stderr)
        failed = True
    finally:
        if node is not None:
            failed = failed or getattr(node, "loop_error", None) is not None
            node.destroy_node()
        rclpy.try_shutdown()
    if failed:
        sys.exit(1)
