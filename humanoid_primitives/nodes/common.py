"""What every node of the package shares: typed parameters, QoS of command streams, and
the ``main`` that spins a node on the chosen executor and shuts it down the Jazzy way."""

from __future__ import annotations

import math
import sys
import threading
import time
from collections.abc import Callable

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from humanoid_primitives.core.loop import prefer_loop_threads

# Commands and statuses must not be lost: reliable, with room for bursts.
COMMAND_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
# Statuses (/primitive_status, /walk_status) are also kept for late joiners: a subscriber
# that asks for transient-local durability gets the last STATUS_HISTORY statuses when it
# matches, so a client whose discovery finishes after the first "started" still sees it.
# Volatile subscribers (the planner, a user's script with COMMAND_QOS) match as well.
STATUS_HISTORY = 1000
STATUS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=STATUS_HISTORY,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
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


class FixedRateLoop:
    """The fixed-rate loop of a node (simulator realtime stepping, executor ticks), run
    either on a thread of its own (:meth:`start`: a node built in-process) or in the
    calling thread with an rclpy executor's ready callbacks run between ticks until the
    next deadline, and at least one after every tick however late (:meth:`run`: a node in
    its own process, where no second Python thread then competes for the interpreter).

    ``tick()`` does one tick's work and returns False to skip the timing of that round
    (e.g. while waiting for input). An exception in it is logged as fatal, kept in
    ``error``, and shuts the node's context down rather than dying silently.
    """

    def __init__(self, node: Node, timer, tick: Callable[[], bool], name: str) -> None:
        self.node, self.timer, self.tick, self.name = node, timer, tick, name
        self.error: Exception | None = None
        self.running = True
        self._thread: threading.Thread | None = None

    @property
    def on_own_thread(self) -> bool:
        return self._thread is not None

    def start(self) -> None:
        prefer_loop_threads()
        self._thread = threading.Thread(target=self.run, name=self.name, daemon=True)
        self._thread.start()

    def run(self, executor=None) -> None:
        context = self.node.context
        while self.running and context.ok():
            self.timer.tick_started()
            try:
                timed = self.tick()
            except Exception as error:  # noqa: BLE001 - report, then stop the node rather than die silently
                if isinstance(error, RuntimeError) and not context.ok():
                    return  # shut down (Ctrl-C) between the check and a publish (see below)
                self.node.get_logger().fatal(f"{self.name} stopped: {error!r}")
                self.error = error
                context.try_shutdown()
                return
            if timed is False:
                self.timer.pause()
            else:
                self.timer.tick_done()
            if executor is None:
                self.timer.sleep()
                continue
            deadline = self.timer.next_deadline()
            try:
                self._run_callbacks(executor, deadline)
            except (RuntimeError, ExternalShutdownException):
                if context.ok():
                    raise
                # shut down (SIGTERM, Ctrl-C) while waiting: rclpy raises RCLError (a
                # RuntimeError), and a message taken as the context went down raised a plain
                # RuntimeError ("Unable to convert call argument '0' to Python object", seen
                # once at the end of a launched realtime walk)
                return

    def _run_callbacks(self, executor, deadline: float) -> None:
        """Ready callbacks until ``deadline``, and one even when it has passed: a loop
        catching up on its deadlines must not starve its inputs (the simulator went 20 ms
        without taking a command, the executor without taking a state). rclpy's
        SingleThreadedExecutor, called again with the same zero timeout, first finishes the
        work of its previous wait and times out without running anything; the second call
        then waits anew."""
        context = self.node.context
        if deadline <= time.perf_counter():
            for _ in range(2):
                if context.ok():
                    executor.spin_once(timeout_sec=0.0)
        while (remaining := deadline - time.perf_counter()) > 0 and context.ok():
            executor.spin_once(timeout_sec=remaining)

    def stop(self) -> None:
        """Stop the loop and wait for its thread (never close what a running tick uses)."""
        self.running = False
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            if self._thread.is_alive():
                raise RuntimeError(f"{self.name} did not stop within 5 s")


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
        try:
            node = factory()
            executor = make_executor(typed_parameter(node, "spin_executor", "single_threaded", str))
        except ValueError as error:  # a bad parameter (only here: later errors keep their traceback)
            print(f"{name}: {error}", file=sys.stderr)
            failed = True
        if not failed:
            executor.add_node(node)
            if hasattr(node, "spin_with"):  # a node whose fixed-rate loop runs the callbacks between ticks
                node.spin_with(executor)
            # spin_once in a loop: the EventsExecutor's own spin() never returns here (it
            # ignores the shutdown that SIGINT/SIGTERM cause).
            while rclpy.ok():
                executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            failed = failed or getattr(node, "loop_error", None) is not None
            node.destroy_node()
        rclpy.try_shutdown()
    if failed:
        sys.exit(1)
