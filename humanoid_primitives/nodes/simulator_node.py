"""The simulator node: a thin rclpy shell over :class:`HumanoidSim`.

Publishes /joint_states, /clock, /base_state and /foot_contacts (see
:mod:`humanoid_primitives.nodes.messages`) and takes /effort_commands
(sensor_msgs/JointState, ``name`` + ``effort``) and /push (std_msgs/String, JSON, see
:mod:`humanoid_primitives.core.protocol`: a disturbance force on the pelvis). The service
``~/reset`` (std_srvs/Trigger) stands the robot up again at t = 0.

Clock modes (parameter ``clock_mode``):

* ``lockstep``: one physics step per valid effort command; the state after the step is
  published at once. Deterministic. While no command arrives the last state is republished
  every ``idle_republish_period`` s of wall time, so a controller that starts late (or lost a
  best-effort message) can join.
* ``realtime``: a dedicated thread steps at 1 / time_step Hz of wall time, holding the latest
  valid command. With ``wait_for_first_command`` the clock starts only at the first valid
  command (after start-up and after each reset; until then the state is republished as in
  lockstep), so that the robot does not sag before its controller is up. If no valid
  command arrived within ``command_timeout`` s of sim time (0 disables), the joints get
  the safe damping torque from the next step on and a warning is logged; a fresh command
  resumes control.

Every ``diagnostics_period`` s of wall time (0 disables) ``/simulator_diagnostics``
(std_msgs/String, JSON) gives the step count, the realtime loop's rate and timing
(:class:`LoopTimer`), dropped backlog, rejected and clamped commands, and the round trip
from publishing a state to receiving the effort command stamped with that state's time
(``round_trip_p50_ms``/``p99``; commands stamped otherwise are not counted).
"""

from __future__ import annotations

import collections
import json
import sys
import threading
import time

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger

from humanoid_primitives.core import protocol
from humanoid_primitives.core.commands import CommandError, CommandWatchdog, EffortCommandParser, damping_torques
from humanoid_primitives.core.control import bounded_gains
from humanoid_primitives.core.dynamics import RigidBodyDynamics
from humanoid_primitives.core.loop import LoopTimer
from humanoid_primitives.core.robot_model import STANDING_KNEE_FLEXION_RAD, RobotModel
from humanoid_primitives.core.simulator import ContactParams, HumanoidSim, SimConfig
from humanoid_primitives.nodes import messages
from humanoid_primitives.nodes.common import COMMAND_QOS, FixedRateLoop, log_throttled, run_node, typed_parameter

CLOCK_MODES = ("lockstep", "realtime")
# A late step is caught up only within a few periods: racing through a longer backlog would
# advance sim time faster than the controller can answer (its commands go stale, the
# watchdog fires); sim time falls behind wall time instead, and the drop is counted.
MAX_BACKLOG_S = 0.003
ROUND_TRIP_WINDOW = 10_000


class SimulatorNode(Node):
    def __init__(self, own_thread: bool = True, **node_kwargs) -> None:
        """``own_thread``: run the realtime loop on a thread (a node built in-process);
        ``main`` passes False and runs it in the main thread through :meth:`spin_with`."""
        super().__init__("simulator", **node_kwargs)
        contact = ContactParams()
        config = SimConfig()
        self.clock_mode = self._parameter("clock_mode", "lockstep", str)
        if self.clock_mode not in CLOCK_MODES:
            raise ValueError(f"parameter clock_mode must be one of {CLOCK_MODES}, got {self.clock_mode!r}")
        command_timeout = self._parameter("command_timeout", 0.02, float)
        gui = self._parameter("gui", False, bool)
        urdf_path = self._parameter("urdf_path", "", str)
        params = {
            "time_step": self._parameter("time_step", config.time_step, float),
            "solver_iterations": self._parameter("solver_iterations", config.solver_iterations, int),
            "solver_residual_threshold": self._parameter(
                "solver_residual_threshold", config.solver_residual_threshold, float
            ),
            "cone_friction": self._parameter("cone_friction", config.cone_friction, bool),
            "fall_pelvis_height": self._parameter("fall_pelvis_height", config.fall_pelvis_height, float),
            "fixed_base": self._parameter("fixed_base", config.fixed_base, bool),
            "base_lift": self._parameter("base_lift", config.base_lift, float),
        }
        for name, default in vars(contact).items():
            params[f"contact_{name}"] = self._parameter(f"contact_{name}", default, float)
        knee = self._parameter("standing_knee_flexion", STANDING_KNEE_FLEXION_RAD, float)
        safe_damping = self._parameter("safe_damping_gain", 10.0, float)
        self._idle_period = self._parameter("idle_republish_period", 0.1, float)
        diagnostics_period = self._parameter("diagnostics_period", 1.0, float)
        self._clock_period = self._parameter("clock_period", 0.01, float)
        self._base_period = self._parameter("base_state_period", 0.0, float)
        self._wait_for_command = self._parameter("wait_for_first_command", False, bool)
        if not self._base_period >= 0:
            raise ValueError(f"parameter base_state_period must be >= 0, got {self._base_period}")
        self._next_base_s = 0.0
        if not self._clock_period >= 0:
            raise ValueError(f"parameter clock_period must be >= 0, got {self._clock_period}")
        self._next_clock_s = 0.0
        if not self._idle_period > 0:
            raise ValueError(f"parameter idle_republish_period must be positive, got {self._idle_period}")
        config = SimConfig.from_parameters(params)  # validates the physics settings
        if not safe_damping >= 0:
            raise ValueError(f"parameter safe_damping_gain must be >= 0, got {safe_damping}")
        self.watchdog = CommandWatchdog(command_timeout)  # validates command_timeout

        model = RobotModel.load(urdf_path or None)
        self.sim = HumanoidSim(config, model, gui=gui)
        self.sim.reset(model.standing_posture(knee))
        self.parser = EffortCommandParser(model.joint_names, model.effort_limits)
        self._joint_name_list = list(model.joint_names)
        dynamics = RigidBodyDynamics(model)
        inertia = dynamics.effective_joint_inertia(model.standing_posture(knee))
        dynamics.close()
        _, self.damping_gains = bounded_gains(
            np.zeros(model.n_joints), np.full(model.n_joints, safe_damping), inertia, self.sim.time_step
        )
        self.stats = {"steps": 0, "rejected": 0, "clamped": 0, "watchdog_expiries": 0, "dropped_s": 0.0,
                      "pushes": 0, "rejected_pushes": 0}  # fmt: skip
        self.fallen = False
        self.fallen_at_s: float | None = None

        self._joint_pub = self.create_publisher(JointState, "/joint_states", messages.STATE_PUBLISH_QOS)
        self._clock_pub = self.create_publisher(Clock, "/clock", messages.STATE_PUBLISH_QOS)
        self._base_pub = self.create_publisher(Odometry, "/base_state", messages.STATE_PUBLISH_QOS)
        self._contact_pub = self.create_publisher(Float64MultiArray, "/foot_contacts", messages.STATE_PUBLISH_QOS)
        self.create_subscription(JointState, "/effort_commands", self._on_command, messages.LATEST_VALUE_QOS)
        self.create_subscription(String, "/push", self._on_push, COMMAND_QOS)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self._diagnostics_pub = self.create_publisher(String, "/simulator_diagnostics", 10)
        if diagnostics_period > 0:
            self.create_timer(diagnostics_period, self._publish_diagnostics)
        self.timer = LoopTimer(config.time_step, MAX_BACKLOG_S)
        self._published_at: collections.OrderedDict[int, float] = collections.OrderedDict()
        self.round_trips_s: collections.deque[float] = collections.deque(maxlen=ROUND_TRIP_WINDOW)
        self._standing_posture = model.standing_posture(knee)
        self._reset_done = threading.Event()
        self._reset_requested = False

        self._lock = threading.Lock()
        self._latest_tau: np.ndarray | None = None
        self._last_publish_wall = time.monotonic()
        self.loop: FixedRateLoop | None = None
        self._last_state = self.sim.read_state()
        self._publish(self._last_state)
        if self.clock_mode == "lockstep":
            self.create_timer(self._idle_period, self._republish_if_idle)
        else:
            self.loop = FixedRateLoop(self, self.timer, self._realtime_tick, "simulation loop")
            if own_thread:
                self.loop.start()
        self.get_logger().info(
            f"{model.n_joints} joints, {self.clock_mode} mode, time step {self.sim.time_step * 1e3:g} ms, "
            f"command timeout {command_timeout * 1e3:g} ms"
        )

    def _parameter(self, name: str, default, kind: type):
        return typed_parameter(self, name, default, kind)

    # ------------------------------------------------------------- commands
    def _on_command(self, msg: JointState) -> None:
        published = self._published_at.get(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
        if published is not None:
            self.round_trips_s.append(time.perf_counter() - published)
        try:
            command = self.parser.parse(msg.name, msg.effort)
        except CommandError as error:
            self.stats["rejected"] += 1
            log_throttled(self, "warning", f"rejected /effort_commands: {error}", "rejected")
            return
        if command.clamped:
            self.stats["clamped"] += 1
            log_throttled(self, "warning", f"clamped to effort limits: {', '.join(command.clamped)}", "clamped")
        if self.clock_mode == "lockstep":
            self.watchdog.feed(self.sim.time_s)
            self._step_and_publish(command.tau)
        else:
            with self._lock:
                self._latest_tau = command.tau
                self.watchdog.feed(self.sim.time_s)

    def _on_push(self, msg: String) -> None:
        try:
            push = protocol.parse_push_command(msg.data)
        except protocol.ProtocolError as error:
            self.stats["rejected_pushes"] += 1
            log_throttled(self, "warning", f"rejected /push: {error}", "rejected_push")
            return
        self.sim.push(push.force, push.duration)  # one attribute set: the stepping thread reads it whole
        self.stats["pushes"] += 1
        self.get_logger().info(f"push of {list(push.force)} N for {push.duration:g} s at t={self.sim.time_s:.3f} s")

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """Stand the robot up again in double support at t = 0 (in realtime mode the loop
        thread does it between two steps; the last command is dropped). When the loop runs
        in this very thread (the node's own process), this callback runs between two steps
        already, so it resets at once."""
        if self.clock_mode == "lockstep" or not self.loop.on_own_thread:
            with self._lock:
                self._reset()
        else:
            self._reset_done.clear()
            with self._lock:
                self._reset_requested = True
            if not self._reset_done.wait(timeout=2.0):
                with self._lock:
                    self._reset_requested = False
                response.success, response.message = False, "the simulation loop did not answer within 2 s"
                return response
        response.success, response.message = True, "reset to standing at t=0"
        return response

    def _reset(self) -> None:
        self._last_state = self.sim.reset(self._standing_posture)
        self._latest_tau = None
        self.watchdog = CommandWatchdog(self.watchdog.timeout)
        self.fallen, self.fallen_at_s = False, None
        self._next_clock_s = self._next_base_s = 0.0
        self._publish(self._last_state, every_topic=True)
        self.get_logger().info("reset to standing")

    # ----------------------------------------------------------------- loop
    def _step_and_publish(self, tau: np.ndarray) -> None:
        self.sim.step(tau)
        self.stats["steps"] += 1
        state = self._last_state = self.sim.read_state()
        self._publish(state)
        if not self.fallen and self.sim.has_fallen(state):
            self.fallen, self.fallen_at_s = True, state.time_s
            self.get_logger().warning(
                f"robot has fallen at t={state.time_s:.3f} s (pelvis {state.base_position[2]:.3f} m, "
                f"ground contact: {', '.join(state.foreign_ground_contacts) or 'none'})"
            )

    def _realtime_tick(self) -> bool:
        """One realtime step (the loop keeps 1 / time_step Hz of wall time on absolute
        deadlines; a late step is caught up by not sleeping, a backlog over
        ``MAX_BACKLOG_S`` is dropped and counted in ``stats['dropped_s']``). Returns False
        while waiting for the first command."""
        with self._lock:
            if self._reset_requested:
                self._reset_requested = False
                self._reset()
                self._reset_done.set()
            if self._wait_for_command and self._latest_tau is None:
                self._republish_if_idle()
                return False
            stale = self.watchdog.check(self.sim.time_s)
            transition = self.watchdog.take_transition()
            tau = self._latest_tau
        if transition == "expired":
            self.stats["watchdog_expiries"] += 1
            message = f"no valid /effort_commands for {self.watchdog.timeout * 1e3:g} ms: safe damping"
            log_throttled(self, "warning", message, "watchdog")
        elif transition == "resumed":
            log_throttled(self, "info", "effort commands resumed", "watchdog")
        if stale or tau is None:
            tau = damping_torques(self._last_state.dq, self.damping_gains)
        self._step_and_publish(tau)
        self.stats["dropped_s"] = self.timer.dropped_s
        return True

    @property
    def loop_error(self) -> Exception | None:
        return None if self.loop is None else self.loop.error

    def spin_with(self, executor) -> None:
        """In realtime mode run the stepping loop in this thread, the callbacks of
        ``executor`` (which holds this node) between the steps; in lockstep just spin."""
        if self.loop is not None:
            self.loop.run(executor)

    def _republish_if_idle(self) -> None:
        if time.monotonic() - self._last_publish_wall >= self._idle_period:
            self._publish(self._last_state, every_topic=True)

    def _publish_diagnostics(self) -> None:
        trips = np.fromiter(self.round_trips_s, float) * 1e3
        document = {
            "t": round(self.sim.time_s, 6),
            "clock_mode": self.clock_mode,
            **{k: (round(v, 4) if isinstance(v, float) else v) for k, v in self.stats.items()},
            "loop": self.timer.summary() if self.clock_mode == "realtime" else None,
            "round_trip_p50_ms": round(float(np.percentile(trips, 50)), 3) if len(trips) else None,
            "round_trip_p99_ms": round(float(np.percentile(trips, 99)), 3) if len(trips) else None,
            "fallen": self.fallen,
            "fallen_at_s": self.fallen_at_s,
            "pelvis_m": [round(float(v), 4) for v in self._last_state.base_position],
        }
        self._diagnostics_pub.publish(String(data=json.dumps(document)))

    def _publish(self, state, every_topic: bool = False) -> None:
        stamp_ns = int(round(state.time_s * 1e9))
        self._published_at[stamp_ns] = time.perf_counter()
        if len(self._published_at) > 1000:
            self._published_at.popitem(last=False)
        if state.time_s >= self._next_clock_s - 1e-9 or state.time_s < self._next_clock_s - 1.0:
            self._clock_pub.publish(messages.clock_message(state.time_s))
            self._next_clock_s = state.time_s + self._clock_period
        if every_topic or state.time_s >= self._next_base_s - 1e-9 or state.time_s < self._next_base_s - 1.0:
            # before /joint_states, so that a subscriber assembling a state has the base first
            self._base_pub.publish(messages.odometry_message(state))
            self._contact_pub.publish(messages.foot_contacts_message(state))
            self._next_base_s = state.time_s + self._base_period
        self._joint_pub.publish(messages.joint_state_message(self._joint_name_list, state))
        self._last_publish_wall = time.monotonic()

    def destroy_node(self) -> None:
        if self.loop is not None:
            self.loop.stop()
            summary = (
                f"realtime loop: {self.stats['steps']} steps to t={self.sim.time_s:.3f} s, "
                f"{self.stats['dropped_s']:.3f} s of backlog dropped"
            )
            if self.context.ok():
                self.get_logger().info(summary)
            else:  # after Ctrl-C the context (and /rosout) is gone
                print(f"[simulator] {summary}", file=sys.stderr)
        self.sim.close()
        super().destroy_node()


def main(args=None) -> None:
    run_node(lambda: SimulatorNode(own_thread=False), "simulator", args)


if __name__ == "__main__":
    main()
