"""The primitive executor in-process with the simulator: a learned leg bending sent on
/primitive_commands moves the ankle to its target and ends with ``finished``; an update
changes the outcome; cancel stops it; every class of bad input is rejected with a reason
naming the field, and the nodes keep running.

The simulator holds the pelvis (as in the data generation), so the leg bends in the air."""

from __future__ import annotations

import json

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosutil import spin_until
from std_msgs.msg import String

from humanoid_primitives.nodes.common import COMMAND_QOS, STATUS_QOS
from humanoid_primitives.nodes.executor_node import ExecutorNode
from humanoid_primitives.nodes.simulator_node import SimulatorNode


def overrides(**parameters) -> list[Parameter]:
    return [Parameter(name, value=value) for name, value in parameters.items()]


class Graph:
    """Simulator (lockstep, pelvis held 15 cm up) + executor + a client node on one executor."""

    def __init__(self, context, fixed_base: bool = True) -> None:
        sim_parameters = {"clock_mode": "lockstep", "fixed_base": fixed_base}
        if fixed_base:
            sim_parameters["base_lift"] = 0.15
        self.sim = SimulatorNode(context=context, parameter_overrides=overrides(**sim_parameters))
        self.executor_node = ExecutorNode(context=context, parameter_overrides=overrides(fixed_base=fixed_base))
        self.client = Node("executor_test_client", context=context)
        self.publisher = self.client.create_publisher(String, "/primitive_commands", COMMAND_QOS)
        self.statuses: list[dict] = []
        self.client.create_subscription(
            String, "/primitive_status", lambda msg: self.statuses.append(json.loads(msg.data)), COMMAND_QOS
        )
        self.executor = SingleThreadedExecutor(context=context)
        for node in (self.sim, self.executor_node, self.client):
            self.executor.add_node(node)
        assert spin_until(self.executor, lambda: self.sim.sim.time_s > 0.05, timeout=30.0), "the loop does not run"
        spin_until(self.executor, lambda: self.publisher.get_subscription_count() > 0, timeout=10.0)

    def send(self, document) -> None:
        text = document if isinstance(document, str) else json.dumps(document)
        self.publisher.publish(String(data=text))

    def status_of(self, identifier, status):
        return next((s for s in self.statuses if s["id"] == identifier and s["status"] == status), None)

    def wait_for(self, identifier, status, timeout=30.0) -> dict:
        assert spin_until(self.executor, lambda: self.status_of(identifier, status) is not None, timeout), (
            f"no {status} for {identifier}; statuses: {self.statuses[-5:]}"
        )
        return self.status_of(identifier, status)

    def ankle(self, side="left") -> np.ndarray:
        leg = self.executor_node.core.learned["leg_bending"].chains[side]
        return leg.ankle_position(self.sim.sim.read_state().q[leg.indices])

    def close(self) -> None:
        self.executor.shutdown()
        for node in (self.client, self.executor_node, self.sim):
            node.destroy_node()


@pytest.fixture
def graph(ros_context):
    graph = Graph(ros_context)
    yield graph
    graph.close()


def bending(identifier="c1", **fields):
    return {"v": 1, "id": identifier, "primitive": "leg_bending", "side": "left", "intensity": 0.6,
            "duration": 0.6, **fields}  # fmt: skip


def test_leg_bending_reaches_its_target_and_finishes(graph):
    start = graph.ankle()
    graph.send(bending())
    assert graph.wait_for("c1", "accepted")["start"] >= 0
    started = graph.wait_for("c1", "started")
    target = np.array(started["ankle_target_m"])
    finished = graph.wait_for("c1", "finished")
    reached = graph.ankle()
    assert np.linalg.norm(reached - target) < 0.01
    assert np.linalg.norm(reached - start) > 0.05, "the ankle moved"
    assert finished["result"]["ankle_target_error_m"] < 0.01
    assert finished["result"]["settled"]
    assert graph.executor_node.core.learned_torque_share > 0.0


def test_a_learned_bending_then_a_learned_stretching_make_the_papers_swing(graph):
    """With the pelvis held, both learned models drive the leg in turn through the nodes:
    the stretching starts where the bending's time ends and takes the leg from it."""
    start = round(graph.sim.sim.time_s + 0.1, 3)
    entries = [bending("b1", intensity=0.9, start=start),
               bending("s1", primitive="leg_stretching", start=round(start + 0.6, 3))]  # fmt: skip
    commands = [{key: value for key, value in entry.items() if key != "v"} for entry in entries]
    graph.send({"v": 1, "op": "schedule", "commands": commands})
    bent = graph.wait_for("b1", "finished")["result"]
    ankle_bent = graph.ankle()
    started = graph.wait_for("s1", "started")
    assert started["learned"] and graph.wait_for("b1", "started")["learned"]
    target = np.array(started["ankle_target_m"])
    finished = graph.wait_for("s1", "finished")["result"]
    assert bent["superseded_by"] == "s1" and bent["ankle_target_error_m"] < 0.02
    assert finished["ankle_target_error_m"] < 0.01 and finished["fallback_share"] < 0.05
    assert np.linalg.norm(graph.ankle() - target) < 0.01
    assert graph.ankle()[0] - ankle_bent[0] > 0.05, "the stretching took the ankle forward"


def test_update_mid_movement_changes_the_outcome(graph):
    graph.send(bending(intensity=0.3))
    low_target = np.array(graph.wait_for("c1", "started")["ankle_target_m"])
    t0 = graph.sim.sim.time_s
    spin_until(graph.executor, lambda: graph.sim.sim.time_s > t0 + 0.2, timeout=20.0)
    graph.send({"v": 1, "op": "update", "id": "c1", "intensity": 0.9})
    assert graph.wait_for("c1", "accepted")
    graph.wait_for("c1", "finished")
    high_target = graph.executor_node.core.learned["leg_bending"].target("left", 0.9)
    reached = graph.ankle()
    assert np.linalg.norm(reached - high_target) < 0.015
    assert np.linalg.norm(reached - low_target) > 0.03, "the update changed where the ankle went"


def test_cancel_stops_the_movement_and_holds(graph):
    graph.send(bending(duration=0.9, intensity=0.9))
    target = np.array(graph.wait_for("c1", "started")["ankle_target_m"])
    t0 = graph.sim.sim.time_s
    spin_until(graph.executor, lambda: graph.sim.sim.time_s > t0 + 0.2, timeout=20.0)
    graph.send({"v": 1, "op": "cancel", "id": "c1"})
    assert graph.wait_for("c1", "aborted")["reason"] == "cancelled"
    at_cancel = graph.ankle()
    t1 = graph.sim.sim.time_s
    spin_until(graph.executor, lambda: graph.sim.sim.time_s > t1 + 0.5, timeout=20.0)
    held = graph.ankle()
    assert np.linalg.norm(held - at_cancel) < 0.03, "the leg holds near where it was cancelled"
    assert np.linalg.norm(held - target) > 0.03, "it did not go on to the target"
    assert not graph.executor_node.core.runs


def test_a_client_that_subscribes_late_still_gets_every_status(graph):
    """Statuses are kept for late joiners: a transient-local subscriber created after a
    primitive started and finished receives its accepted, started and finished."""
    graph.send(bending(duration=0.3))
    graph.wait_for("c1", "finished")
    late: list[dict] = []
    graph.client.create_subscription(
        String, "/primitive_status", lambda msg: late.append(json.loads(msg.data)), STATUS_QOS
    )
    ours = lambda: [s["status"] for s in late if s["id"] == "c1"]  # noqa: E731
    assert spin_until(graph.executor, lambda: "finished" in ours(), timeout=10.0), late
    assert ours() == ["accepted", "started", "finished"]


BAD_INPUT = [
    ("x" * 20_000, "", "longer than"),
    ("{not json", "", "invalid JSON"),
    ('{"v": 1, "id": "b1", "primitive": "leg_bending", "side": "left", "intensity": NaN}', "intensity", "NaN"),
    ('{"v": 1, "id": "b2", "primitive": "leg_bending", "side": "left", "intensity": Infinity}', "intensity",
     "Infinity"),
    ("[" * 50 + "]" * 50, "", "nesting"),
    ('{"v": 1, "id": "b3", "primitive": "arm_swing", "side": "left", "intensity": 1e999}', "intensity", "out of range"),
    ('{"v": 1, "id": "b4", "primitive": "arm_swing", "side": "left", "intensity": 1' + "0" * 30 + "}", "intensity",
     "too large"),
    ('{"v": 1, "id": "b5", "id": "b6", "primitive": "arm_swing", "intensity": 0.5}', "id", "duplicate"),
    ('{"v": 1, "id": "b7", "primitive": "moonwalk", "side": "left", "intensity": 0.5}', "primitive", "unknown"),
    ('{"v": 1, "id": "b8", "primitive": "arm_swing", "side": "left", "intensity": 1.5}', "intensity", "[0, 1]"),
    ('{"v": 1, "id": "b9", "primitive": "leg_bending", "side": "left", "intensity": 0.1}', "intensity", "knows"),
    ('{"v": 1, "id": "b10", "primitive": "leg_bending", "side": "left", "intensity": 0.5, "duration": 3}',
     "duration", "knows"),
    ('{"v": 1, "id": "b11", "primitive": "arm_swing", "side": "left", "intensity": 0.5, "start": 0.0001}',
     "start", "past"),
    ('{"v": 1, "id": "b12", "primitive": "arm_swing", "intensity": 0.5}', "side", "missing"),
    ('{"v": 2, "id": "b13", "primitive": "arm_swing", "side": "left", "intensity": 0.5}', "v", "version"),
    ('{"v": 1, "id": "b14", "primitive": "arm_swing", "side": "left", "intensity": 0.5, "speed": 1}',
     "speed", "unknown field"),
    ('{"v": 1, "op": "update", "id": "nothing", "intensity": 0.5}', "id", "no running"),
    ('{"v": 1, "op": "dance"}', "op", "must be"),
]  # fmt: skip


def test_each_bad_input_is_rejected_with_a_reason_and_changes_nothing(graph):
    for text, field, words in BAD_INPUT:
        before = len(graph.statuses)
        graph.send(text)
        assert spin_until(graph.executor, lambda n=before: len(graph.statuses) > n, timeout=10.0), text[:60]
        status = graph.statuses[-1]
        assert status["status"] == "rejected", text[:60]
        assert status["field"] == field, (text[:60], status)
        assert words in status["reason"], (text[:60], status)
    assert not graph.executor_node.core.runs
    assert graph.executor_node.stats["rejected"] == len(BAD_INPUT)
    t0 = graph.sim.sim.time_s
    assert spin_until(graph.executor, lambda: graph.sim.sim.time_s > t0 + 0.1, timeout=10.0), "the nodes run on"
    graph.send(bending("after"))
    graph.wait_for("after", "started")


def test_fuzzed_commands_are_all_rejected_and_the_nodes_keep_running(ros_context):
    """2,000 generated malformed messages: 1,200 on /primitive_commands, 800 on /walk_commands."""
    from hypothesis import HealthCheck, given, settings
    from test_protocol import MALFORMED_PRIMITIVE, MALFORMED_WALK

    from humanoid_primitives.nodes.planner_node import PlannerNode

    graph = Graph(ros_context)
    planner = PlannerNode(context=ros_context)
    graph.executor.add_node(planner)
    walk_publisher = graph.client.create_publisher(String, "/walk_commands", COMMAND_QOS)
    walk_statuses: list[dict] = []
    graph.client.create_subscription(
        String, "/walk_status", lambda msg: walk_statuses.append(json.loads(msg.data)), COMMAND_QOS
    )
    spin_until(graph.executor, lambda: walk_publisher.get_subscription_count() > 0, timeout=10.0)
    fuzz = settings(max_examples=1, deadline=None, database=None, suppress_health_check=list(HealthCheck))

    def exchange(publisher, text, received) -> dict:
        """The answer (accepted or rejected) to one message; other events are skipped."""

        def answers():
            return [s for s in received[before:] if s["status"] in ("accepted", "rejected")]

        before = len(received)
        publisher.publish(String(data=text))
        assert spin_until(graph.executor, lambda: answers(), timeout=10.0), f"no answer to {text[:80]!r}"
        return answers()[0]

    @settings(fuzz, max_examples=1200)
    @given(MALFORMED_PRIMITIVE)
    def primitive_command(text):
        status = exchange(graph.publisher, text, graph.statuses)
        assert status["status"] == "rejected", (text[:80], status)

    @settings(fuzz, max_examples=800)
    @given(MALFORMED_WALK)
    def walk_command(text):
        status = exchange(walk_publisher, text, walk_statuses)
        assert status["status"] == "rejected", (text[:80], status)

    try:
        primitive_command()
        walk_command()
        assert graph.executor_node.stats["rejected"] == graph.executor_node.stats["commands"] >= 1200
        assert planner.stats["rejected"] == planner.stats["walk_commands"] >= 800
        assert not graph.executor_node.core.runs and not planner.planner.walking
        assert graph.executor_node.loop_error is None and graph.sim.loop_error is None
        graph.send(bending("alive"))
        graph.wait_for("alive", "finished")
        import rclpy
        from std_msgs.msg import Int32

        # a subscriber of another type (another participant) never matches the planner's
        # publisher: the planner must not wait for it
        foreign_context = rclpy.Context()
        rclpy.init(context=foreign_context)
        foreign = Node("foreign_type_subscriber", context=foreign_context)
        foreign.create_subscription(Int32, "/primitive_commands", lambda msg: None, 10)
        try:
            spin_until(
                graph.executor, lambda: len(planner.get_subscriptions_info_by_topic("/primitive_commands")) > 1, 5.0
            )
            walk = exchange(walk_publisher, '{"v": 1, "op": "walk", "id": "real"}', walk_statuses)
        finally:
            foreign.destroy_node()
            foreign_context.try_shutdown()
        assert walk["status"] == "accepted", "with the executor matched, a walk starts"
        assert exchange(walk_publisher, '{"v": 1, "op": "stand"}', walk_statuses)["status"] == "accepted"
    finally:
        graph.executor.remove_node(planner)
        planner.destroy_node()
        graph.close()


def _assert_walk_refused_as_not_ready(ros_context, sim_time: bool, executor_publishes_status: bool, walk_id: str):
    """A planner node (``use_sim_time`` if ``sim_time``, no /clock) and a client that
    subscribes /primitive_commands (and, if ``executor_publishes_status``, publishes
    /primitive_status: an executor as the planner sees one): a walk is rejected with
    :data:`NOT_READY_REASON` and does not start."""
    from humanoid_primitives.core.planner import NOT_READY_REASON
    from humanoid_primitives.nodes.planner_node import PlannerNode

    planner = PlannerNode(
        context=ros_context, parameter_overrides=overrides(use_sim_time=True) if sim_time else overrides()
    )
    client = Node(f"planner_test_client_{walk_id}", context=ros_context)
    walk_statuses: list[dict] = []
    client.create_subscription(
        String, "/walk_status", lambda msg: walk_statuses.append(json.loads(msg.data)), STATUS_QOS
    )
    walk_publisher = client.create_publisher(String, "/walk_commands", COMMAND_QOS)
    client.create_subscription(String, "/primitive_commands", lambda msg: None, COMMAND_QOS)
    if executor_publishes_status:
        client.create_publisher(String, "/primitive_status", COMMAND_QOS)
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (planner, client):
        executor.add_node(node)
    try:
        if executor_publishes_status:
            assert spin_until(executor, lambda: planner._executor_listening(), timeout=10.0), "the executor is seen"
        assert spin_until(executor, lambda: walk_publisher.get_subscription_count() > 0, timeout=10.0)
        walk_publisher.publish(String(data=json.dumps({"v": 1, "op": "walk", "id": walk_id})))
        assert spin_until(executor, lambda: walk_statuses, timeout=10.0)
        assert walk_statuses[0]["status"] == "rejected" and walk_statuses[0]["reason"] == NOT_READY_REASON
        assert not planner.planner.walking
    finally:
        executor.shutdown()
        for node in (client, planner):
            node.destroy_node()


def test_the_planner_refuses_a_walk_while_no_executor_listens(ros_context):
    """A recorder of the commands is no executor."""
    _assert_walk_refused_as_not_ready(ros_context, sim_time=False, executor_publishes_status=False, walk_id="early")


def test_the_planner_refuses_a_walk_before_its_first_sim_time(ros_context):
    """With ``use_sim_time`` and no /clock yet the planner's clock reads 0: a walk taken
    then would be timed from 0 s, so it is refused as not ready although an executor (a
    node subscribing /primitive_commands and publishing /primitive_status) listens."""
    _assert_walk_refused_as_not_ready(ros_context, sim_time=True, executor_publishes_status=True, walk_id="no_clock")


def test_learned_set_down_is_a_parameter_off_by_default(ros_context):
    """``learned_set_down`` (the learned stretching sets the dynamic steps down) reaches the
    executor core; by default the reflex sets the feet down."""
    for chosen, expected in (({}, False), ({"learned_set_down": True}, True)):
        node = ExecutorNode(context=ros_context, parameter_overrides=overrides(**chosen))
        try:
            assert node.core.learned_set_down is expected
        finally:
            node.destroy_node()


def test_learned_support_is_a_parameter_off_by_default_and_its_model_is_checked(ros_context):
    """``learned_support`` (off by default: its torques chatter in the walk) loads the
    learned support leg into the executor core; a ``support_stretching_model`` that holds
    another primitive's model is refused."""
    from humanoid_primitives import paths
    from humanoid_primitives.core.svr_model import ModelFileError

    for chosen, expected in (({}, None), ({"learned_support": True}, "support_stretching")):
        node = ExecutorNode(context=ros_context, parameter_overrides=overrides(**chosen))
        try:
            model = node.core.support_model
            assert (model.meta["primitive"] if model is not None else None) == expected
        finally:
            node.destroy_node()
    swapped = str(paths.share_dir() / "models" / "leg_bending")
    with pytest.raises(ModelFileError, match="a model of 'leg_bending', expected support_stretching"):
        ExecutorNode(context=ros_context,
                     parameter_overrides=overrides(learned_support=True, support_stretching_model=swapped))  # fmt: skip
