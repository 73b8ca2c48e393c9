"""The primitive-executor node: a thin rclpy shell over :class:`ExecutorCore`.

Subscribes ``/joint_states``, ``/base_state`` and ``/foot_contacts``: one state per
/joint_states message, with the newest base state and foot contacts (the simulator
publishes them every step unless its ``base_state_period`` says otherwise, see
:class:`LatestBaseSynchronizer`; a pelvis seen only every 5 ms made the robot's feet
chatter and fall in realtime) and ``/primitive_commands``
(std_msgs/String, JSON, see :mod:`humanoid_primitives.core.protocol`); publishes
``/effort_commands`` (stamped with the time of the state they were computed from),
``/primitive_status`` and, every ``diagnostics_period`` s, ``/executor_diagnostics`` (JSON:
loop rate, share of periods over 2 ms, per-tick compute p50/p99/max from the tick's start
to its torques' publication (ticks with a new state), the same of every tick's whole work,
learned torque share).

Callbacks only validate and store. The fixed-rate loop (``rate_hz``, default 1000) runs
apart from them: as its own process's main loop (``main``: between ticks it lets the rclpy
executor run the callbacks that are ready, up to the next deadline, so that no second
Python thread competes for the interpreter), or, for a node built in-process
(``ExecutorNode()``, as the tests do), on a thread of its own. Each tick it takes the
newest complete state and, if it is new, computes the torques and publishes them (a tick without a new state publishes
nothing, so a lockstep simulator advances one step per computed command), then does the
refresh that is due while the simulator steps (:meth:`ExecutorCore.refresh`: the contact
forces every ``hold_refresh_ticks`` ticks and when the contacts change; with the pelvis
held, the gravity term). When no state
arrived for ``state_timeout`` s of wall time, running learned primitives are aborted, no
torques are sent (the simulator's watchdog then damps the joints) and ``stale_state`` is
published; ``state_resumed`` when states come back.
"""

from __future__ import annotations

import json
import threading
import time

from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from humanoid_primitives.core import protocol
from humanoid_primitives.core.executor import ExecutorCore
from humanoid_primitives.core.loop import LoopTimer
from humanoid_primitives.core.primitives import PrimitiveLibrary
from humanoid_primitives.core.robot_model import RobotModel
from humanoid_primitives.core.simulator import SimConfig
from humanoid_primitives.core.svr_model import LEARNED_PRIMITIVES, load_learned, load_model
from humanoid_primitives.nodes import messages
from humanoid_primitives.nodes.common import (
    COMMAND_QOS,
    STATUS_QOS,
    FixedRateLoop,
    log_throttled,
    run_node,
    typed_parameter,
)


class ExecutorNode(Node):
    def __init__(self, own_thread: bool = True, **node_kwargs) -> None:
        super().__init__("primitive_executor", **node_kwargs)
        rate_hz = typed_parameter(self, "rate_hz", 1000.0, float)
        if not 1.0 <= rate_hz <= 10_000.0:
            raise ValueError(f"parameter rate_hz must be in [1, 10000], got {rate_hz}")
        self.state_timeout = typed_parameter(self, "state_timeout", 0.5, float)
        if not self.state_timeout > 0:
            raise ValueError(f"parameter state_timeout must be positive, got {self.state_timeout}")
        model_paths = {
            primitive: typed_parameter(self, f"{primitive}_model", "", str) for primitive in LEARNED_PRIMITIVES
        }
        use_learned = typed_parameter(self, "use_learned", True, bool)
        fixed_base = typed_parameter(self, "fixed_base", False, bool)
        time_step = typed_parameter(self, "time_step", 0.001, float)
        refresh = typed_parameter(self, "hold_refresh_ticks", 10, int)
        delay = typed_parameter(self, "feedback_delay", 0.008, float)
        if not 0 <= delay <= 0.05:
            raise ValueError(f"parameter feedback_delay must be in [0, 0.05] s, got {delay}")
        step_adjustment = typed_parameter(self, "step_adjustment", True, bool)
        learned_set_down = typed_parameter(self, "learned_set_down", False, bool)
        learned_support = typed_parameter(self, "learned_support", False, bool)
        support_path = typed_parameter(self, "support_stretching_model", "", str)
        diagnostics_period = typed_parameter(self, "diagnostics_period", 1.0, float)
        urdf_path = typed_parameter(self, "urdf_path", "", str)

        model = RobotModel.load(urdf_path or None)
        learned = load_learned(model_paths) if use_learned else []
        support = load_model("support_stretching", support_path) if use_learned and learned_support else None
        library = PrimitiveLibrary.load(model=model)
        fall_height = typed_parameter(self, "fall_pelvis_height", SimConfig.fall_pelvis_height, float)
        if not 0 <= fall_height < 2:
            raise ValueError(f"parameter fall_pelvis_height must be in [0, 2) m, got {fall_height}")
        self.core = ExecutorCore(model, library, learned, time_step, fixed_base, refresh, delay, step_adjustment,
                                 learned_set_down, support, fall_height)  # fmt: skip
        self.sync = messages.LatestBaseSynchronizer(model.joint_names)
        self._joint_names = list(model.joint_names)

        self._lock = threading.Lock()
        self._latest_state = None
        self._latest_state_wall = None
        self._stale = False
        self.stats = {"states": 0, "commands": 0, "rejected": 0, "ticks_without_state": 0}
        self._effort_pub = self.create_publisher(JointState, "/effort_commands", messages.LATEST_VALUE_QOS)
        self._status_pub = self.create_publisher(String, "/primitive_status", STATUS_QOS)
        self._diagnostics_pub = self.create_publisher(String, "/executor_diagnostics", 10)
        # the base and the contacts first: the simulator publishes them before the joints of a
        # step, and callbacks ready in one wake run in the order of their subscriptions, so a
        # state is assembled with the pelvis of its own step (with /joint_states first, 1340
        # of 3000 states of a lockstep walk had the pelvis of the step before; now 0 of 3000)
        self.create_subscription(Odometry, "/base_state", self._on_base_state, messages.LATEST_VALUE_QOS)
        self.create_subscription(Float64MultiArray, "/foot_contacts", self._on_contacts, messages.LATEST_VALUE_QOS)
        self.create_subscription(JointState, "/joint_states", self._on_joint_state, messages.LATEST_VALUE_QOS)
        self.create_subscription(String, "/primitive_commands", self._on_command, COMMAND_QOS)
        if diagnostics_period > 0:
            self.create_timer(diagnostics_period, self._publish_diagnostics)

        self.timer = LoopTimer(1.0 / rate_hz)
        self._last_state = None
        self.loop = FixedRateLoop(self, self.timer, self._tick, "executor loop")
        if own_thread:
            self.loop.start()
        driven = [*self.core.model_driven, *(["support leg (learned_support)"] if support is not None else [])]
        self.get_logger().info(
            f"{rate_hz:g} Hz loop, learned: {', '.join(driven) or 'none'}, "
            f"{'fixed' if fixed_base else 'floating'} base, state timeout {self.state_timeout * 1e3:g} ms"
        )

    # --------------------------------------------------------------- callbacks
    def _store(self, state) -> None:
        if state is not None:
            with self._lock:
                self._latest_state, self._latest_state_wall = state, time.monotonic()

    def _on_joint_state(self, msg: JointState) -> None:
        try:
            self._store(self.sync.add_joint_state(msg))
        except ValueError as error:
            log_throttled(self, "warning", f"ignored /joint_states: {error}", "bad_joint_states")

    def _on_base_state(self, msg: Odometry) -> None:
        self.sync.add_base_state(msg)

    def _on_contacts(self, msg: Float64MultiArray) -> None:
        try:
            self.sync.add_foot_contacts(msg)
        except ValueError as error:
            log_throttled(self, "warning", f"ignored /foot_contacts: {error}", "bad_foot_contacts")

    def _on_command(self, msg: String) -> None:
        self.stats["commands"] += 1
        try:
            command = protocol.parse_primitive_command(msg.data)
            with self._lock:
                self.core.submit(command)
                statuses = self.core.take_statuses()
        except protocol.ProtocolError as error:
            self.stats["rejected"] += 1
            statuses = [protocol.rejection(error, self.core.now)]
        for status in statuses:
            self._status_pub.publish(String(data=status))

    # -------------------------------------------------------------------- loop
    @property
    def loop_error(self) -> Exception | None:
        return self.loop.error

    def spin_with(self, executor) -> None:
        """Run the loop in this thread, the callbacks of ``executor`` (which holds this node)
        between the ticks, until shutdown."""
        self.loop.run(executor)

    def _tick(self) -> None:
        """One tick: torques for a new state, or the stale-state check."""
        tau = None
        with self._lock:
            state, received = self._latest_state, self._latest_state_wall
            if state is not None and state is not self._last_state:
                self._last_state = state
                tau = self.core.command(state)
                if self._stale:
                    self._stale = False
                    self.core.outbox.append(protocol.status_message("state_resumed", None, state.time_s))
            elif received is not None and not self._stale and time.monotonic() - received > self.state_timeout:
                self._stale = True
                self.core.abort_learned("joint state stale")
                self.core.outbox.append(
                    protocol.status_message("stale_state", None, self.core.now, timeout_s=self.state_timeout)
                )
                self.get_logger().warning(f"no state for {self.state_timeout * 1e3:g} ms: no torques sent")
            if tau is not None:  # (in the lock: no command is taken between the torques and their refresh)
                self._effort_pub.publish(messages.effort_message(self._joint_names, tau, state.time_s))
                self.timer.output_sent()
                self.core.refresh()  # the model-based terms for the next ticks, once the torques are out
            else:
                self.stats["ticks_without_state"] += 1
            statuses = self.core.take_statuses()
        for status in statuses:
            self._status_pub.publish(String(data=status))

    def _publish_diagnostics(self) -> None:
        document = {
            "t": round(self.core.now, 6),
            "loop": self.timer.summary(),
            "active_primitives": sorted(self.core.runs),
            "learned_torque_share": round(self.core.learned_torque_share, 4),
            "torque_shares": {name: round(share, 4) for name, share in self.core.torque_shares.items()},
            **self.stats,
        }
        self._diagnostics_pub.publish(String(data=json.dumps(document)))

    def destroy_node(self) -> None:
        self.loop.stop()
        self.core.close()
        super().destroy_node()


def main(args=None) -> None:
    run_node(lambda: ExecutorNode(own_thread=False), "primitive_executor", args)


if __name__ == "__main__":
    main()
