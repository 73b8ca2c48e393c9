"""The simulator node in-process: standing through /effort_commands in lockstep, every
bad-input path, and the command watchdog in realtime mode."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosutil import load_example, spin_until
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from humanoid_primitives.core.simulator import GRAVITY_MPS2
from humanoid_primitives.nodes import messages
from humanoid_primitives.nodes.common import COMMAND_QOS
from humanoid_primitives.nodes.simulator_node import SimulatorNode

StandClient = load_example("stand_client").StandClient


def make_sim(context, **parameters) -> SimulatorNode:
    overrides = [Parameter(name, value=value) for name, value in parameters.items()]
    return SimulatorNode(context=context, parameter_overrides=overrides)


def test_stands_five_seconds_through_effort_commands_in_lockstep(ros_context, robot_model):
    sim = make_sim(ros_context, clock_mode="lockstep")
    controller = StandClient(context=ros_context)  # the user-facing example, in-process
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(sim)
    executor.add_node(controller)
    try:
        start_height = sim.sim.read_state().base_position[2]
        assert spin_until(executor, lambda: sim.sim.time_s >= 5.0, timeout=240.0), f"only {sim.sim.time_s} s simulated"
        heights = np.array([s.base_position[2] for s in controller.states])
        assert len(controller.states) >= 5000, "one state per step reached the controller"
        assert np.abs(heights - start_height).max() < 0.02
        assert not sim.fallen
        weight = robot_model.total_mass * GRAVITY_MPS2
        final = sim.sim.read_state()
        assert final.contact_forces.sum() == pytest.approx(weight, rel=0.05)
        assert controller.states[-1].contact_forces.sum() == pytest.approx(weight, rel=0.05)
        assert sim.stats["rejected"] == 0
    finally:
        executor.shutdown()
        controller.destroy_node()
        sim.destroy_node()


class SimulatorHarness:
    """A simulator node and a tester node (publisher of /effort_commands, recorder of
    /joint_states) on one executor."""

    def __init__(self, context, history: int = 10, **parameters) -> None:
        self.sim = make_sim(context, **parameters)
        self.tester = Node("simulator_tester", context=context)
        self.received: list[JointState] = []
        self.tester.create_subscription(JointState, "/joint_states", self.received.append, history)
        self.pub = self.tester.create_publisher(JointState, "/effort_commands", 10)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.sim)
        self.executor.add_node(self.tester)
        assert spin_until(self.executor, lambda: self.pub.get_subscription_count() > 0 and self.received, 10.0)

    def close(self) -> None:
        self.executor.shutdown()
        self.tester.destroy_node()
        self.sim.destroy_node()


@pytest.fixture
def lockstep(ros_context):
    harness = SimulatorHarness(ros_context, clock_mode="lockstep")
    yield harness.sim, harness.pub, harness.executor, harness.received
    harness.close()


def _send_and_wait(executor, pub, sim, msg, expect_step: bool) -> None:
    steps, rejected = sim.stats["steps"], sim.stats["rejected"]
    pub.publish(msg)
    if expect_step:
        assert spin_until(executor, lambda: sim.stats["steps"] > steps, 5.0)
    else:
        assert spin_until(executor, lambda: sim.stats["rejected"] > rejected, 5.0)
        assert sim.stats["steps"] == steps, "a rejected command does not step the simulation"


@pytest.mark.parametrize(
    "names, efforts",
    [
        (["left_knee", "no_such_joint"], [1.0, 2.0]),
        (["left_knee"], [math.nan]),
        (["left_knee", "right_knee"], [1.0, math.inf]),
        (["left_knee"], [-math.inf]),
        (["left_knee", "right_knee", "left_elbow"], [1.0, 2.0]),
        (["left_knee"], [1.0, 2.0]),
        (["left_knee", "left_knee"], [1.0, 2.0]),
        ([], []),
    ],
    ids=["unknown-name", "nan", "inf", "-inf", "fewer-efforts", "more-efforts", "repeated-name", "empty"],
)
def test_bad_commands_are_rejected_and_change_nothing(lockstep, names, efforts):
    sim, pub, executor, received = lockstep
    before = sim.sim.read_state()
    _send_and_wait(executor, pub, sim, JointState(name=names, effort=efforts), expect_step=False)
    after = sim.sim.read_state()
    assert after.time_s == before.time_s
    np.testing.assert_array_equal(after.q, before.q)
    # The node keeps working after the bad message.
    _send_and_wait(executor, pub, sim, JointState(name=["left_knee"], effort=[0.0]), expect_step=True)


def test_effort_beyond_limit_is_clamped(lockstep, robot_model):
    sim, pub, executor, received = lockstep
    knee = robot_model.joint_index["left_knee"]
    limit = robot_model.effort_limits[knee]
    _send_and_wait(executor, pub, sim, JointState(name=["left_knee", "right_elbow"], effort=[10 * limit, -1e9]), True)
    assert spin_until(executor, lambda: received[-1].header.stamp.nanosec == 1_000_000, 5.0)
    effort = dict(zip(received[-1].name, received[-1].effort))
    assert effort["left_knee"] == limit
    assert effort["right_elbow"] == -robot_model.effort_limits[robot_model.joint_index["right_elbow"]]
    assert sim.stats["clamped"] == 1


def test_watchdog_damps_within_one_step_and_recovers(ros_context, robot_model):
    timeout = 0.02
    harness = SimulatorHarness(ros_context, history=1000, clock_mode="realtime", command_timeout=timeout)
    sim, pub, executor, received = harness.sim, harness.pub, harness.executor, harness.received
    elbow = robot_model.joint_index["left_elbow"]
    command = JointState(name=["left_elbow"], effort=[3.0])
    try:
        # 1. commands flow: the elbow torque is applied
        for _ in range(200):
            pub.publish(command)
            executor.spin_once(timeout_sec=0.001)
        # 2. commands stop: let any still in flight arrive, then wait well past the timeout
        spin_until(executor, lambda: False, 0.1)
        last_feed = sim.watchdog.last_command_time
        assert last_feed is not None
        assert spin_until(executor, lambda: messages.seconds(received[-1].header.stamp) > last_feed + 5 * timeout, 10.0)
        by_time = {round(messages.seconds(m.header.stamp), 6): m for m in received}
        dt = sim.sim.time_step
        # The step that was running when the last command came in may not have used it yet.
        commanded = [m for t, m in by_time.items() if last_feed + dt + 1e-9 < t <= last_feed + timeout + dt + 1e-9]
        damped = {t: m for t, m in by_time.items() if t >= last_feed + timeout + 2 * dt - 1e-9}
        assert commanded and all(m.effort[elbow] == 3.0 for m in commanded), "the command holds until the timeout"
        pairs = [(damped[t], by_time[round(t - dt, 6)]) for t in sorted(damped) if round(t - dt, 6) in by_time]
        assert len(pairs) > 10
        for state, previous in pairs:
            # the simulator applies (and reports) torques within the effort limits: a collapsing robot's
            # damping can reach them
            limits = robot_model.effort_limits
            expected = np.clip(-sim.damping_gains * np.asarray(previous.velocity), -limits, limits)
            np.testing.assert_allclose(state.effort, expected, atol=1e-9)
        assert sim.stats["watchdog_expiries"] >= 1
        # 3. fresh commands resume control
        count = len(received)
        for _ in range(100):
            pub.publish(command)
            executor.spin_once(timeout_sec=0.001)
        assert spin_until(executor, lambda: len(received) > count + 5 and received[-1].effort[elbow] == 3.0, 5.0)
    finally:
        harness.close()


def test_invalid_clock_mode_is_refused(ros_context):
    with pytest.raises(ValueError, match="clock_mode must be one of"):
        make_sim(ros_context, clock_mode="warp")


@pytest.mark.parametrize(
    "parameter, value, message",
    [("time_step", 0.0, "time_step must be positive"), ("command_timeout", -1.0, "command_timeout"),
     ("safe_damping_gain", -2.0, "safe_damping_gain"), ("idle_republish_period", 0.0, "idle_republish_period")],
)  # fmt: skip
def test_bad_parameters_are_refused(ros_context, parameter, value, message):
    with pytest.raises(ValueError, match=message):
        make_sim(ros_context, **{parameter: value})


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_reset_service_stands_the_robot_up_again(ros_context, mode):
    from std_srvs.srv import Trigger

    harness = SimulatorHarness(ros_context, history=1000, clock_mode=mode)
    client = harness.tester.create_client(Trigger, "/simulator/reset")
    try:
        sim, pub, executor = harness.sim, harness.pub, harness.executor
        assert spin_until(executor, client.service_is_ready, 10.0)

        # Let the robot collapse a little (zero torque), then reset.
        def collapsed() -> bool:
            pub.publish(JointState(name=["left_knee"], effort=[0.0]))
            return sim.sim.time_s > 0.2

        assert spin_until(executor, collapsed, 20.0, step=0.001)
        before = len(harness.received)
        future = client.call_async(Trigger.Request())
        assert spin_until(executor, future.done, 10.0)
        assert future.result().success, future.result().message

        def fresh_state():  # the earliest state published after the reset (stamps start again at 0)
            fresh = [m for m in harness.received[before:] if messages.seconds(m.header.stamp) < 0.15]
            return min(fresh, key=lambda m: messages.seconds(m.header.stamp)) if fresh else None

        assert spin_until(executor, lambda: fresh_state() is not None, 10.0), "sim time starts again at 0"
        if mode == "lockstep":  # the reset state itself is published at once; in realtime the
            # robot is already moving (safe damping) by the time this executor gets to it
            assert messages.seconds(fresh_state().header.stamp) == 0.0
            np.testing.assert_allclose(fresh_state().position, sim.sim.model.standing_posture(), atol=1e-9)
    finally:
        harness.close()


def test_integer_values_are_accepted_for_float_parameters(ros_context):
    sim = make_sim(ros_context, command_timeout=0, safe_damping_gain=5)
    try:
        assert sim.watchdog.timeout == 0.0 and not sim.watchdog.enabled
    finally:
        sim.destroy_node()


def test_wrongly_typed_parameter_is_refused_by_name(ros_context):
    with pytest.raises(ValueError, match="parameter time_step must be a float"):
        make_sim(ros_context, time_step="fast")


def test_state_synchronizer_starts_afresh_after_a_reset():
    from nav_msgs.msg import Odometry

    sync = messages.StateSynchronizer(("a",))

    def pair(t):
        joints = JointState(name=["a"], position=[0.0], velocity=[0.0], effort=[0.0])
        joints.header.stamp = messages.stamp(t)
        base = Odometry()
        base.header.stamp = messages.stamp(t)
        base.pose.pose.orientation.w = 1.0
        sync.add_joint_state(joints)
        return sync.add_base_state(base)

    assert pair(5.0).time_s == 5.0
    assert pair(4.999) is None, "a late part of an older step is dropped"
    assert pair(0.001).time_s == 0.001, "after a reset the stamps start again"
    assert pair(0.001).time_s == 0.001, "a republished state (lockstep waiting for a lost command) is emitted again"


def test_a_push_on_push_moves_the_pelvis_and_a_bad_one_changes_nothing(lockstep):
    sim, pub, executor, received = lockstep
    pusher = sim.create_publisher(String, "/push", COMMAND_QOS)  # (the harness's tester publishes efforts only)
    try:
        assert spin_until(executor, lambda: pusher.get_subscription_count() > 0, 5.0)
        pusher.publish(String(data='{"v": 1, "force": [0, 100], "duration": 0.1}'))
        assert spin_until(executor, lambda: sim.stats["rejected_pushes"] == 1, 5.0)
        assert sim.stats["pushes"] == 0 and sim.sim._push is None, "the bad push changed nothing"
        pusher.publish(String(data='{"v": 1, "force": [300, 0, 0], "duration": 0.05}'))
        assert spin_until(executor, lambda: sim.stats["pushes"] == 1, 5.0)
        for _ in range(50):  # 50 ms of steps with no torque: the pushed pelvis goes forward
            _send_and_wait(executor, pub, sim, JointState(name=["left_knee"], effort=[0.0]), expect_step=True)
        assert sim.sim.read_state().base_linear_velocity[0] > 0.1
    finally:
        sim.destroy_publisher(pusher)
