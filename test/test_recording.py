"""Run recordings: MCAP written from the graph's topics, read back, and the figures."""

from __future__ import annotations

import json

import numpy as np
import pytest
from rosutil import spin_until

from humanoid_primitives.recording import McapRecorder, message_definition, read_recording


def test_message_definitions_carry_their_dependencies():
    text = message_definition("nav_msgs/msg/Odometry")
    blocks = [line for line in text.splitlines() if line.startswith("MSG: ")]
    assert blocks[:2] == ["MSG: std_msgs/Header", "MSG: builtin_interfaces/Time"]
    assert "MSG: geometry_msgs/Quaternion" in blocks and len(blocks) == len(set(blocks))
    assert text.splitlines()[0].startswith("#")  # the Odometry.msg text comes first


def test_a_recording_holds_what_was_published_and_reads_back(ros_context, tmp_path, robot_model):
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    from humanoid_primitives.nodes.common import STATUS_QOS
    from humanoid_primitives.nodes.messages import LATEST_VALUE_QOS, STATE_PUBLISH_QOS

    recorder_node = Node("recorder", context=ros_context)
    publisher = Node("publisher", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (recorder_node, publisher):
        executor.add_node(node)
    recorder = McapRecorder(recorder_node, tmp_path / "run.mcap")
    joints = publisher.create_publisher(JointState, "/joint_states", STATE_PUBLISH_QOS)
    efforts = publisher.create_publisher(JointState, "/effort_commands", LATEST_VALUE_QOS)
    base = publisher.create_publisher(Odometry, "/base_state", STATE_PUBLISH_QOS)
    status = publisher.create_publisher(String, "/primitive_status", STATUS_QOS)
    assert spin_until(executor, lambda: joints.get_subscription_count() and status.get_subscription_count(), 10.0)
    names = list(reversed(robot_model.joint_names))  # any order: the reader sorts them
    sent = []
    for k in range(20):
        state = JointState(name=names, position=[0.01 * k + 0.001 * j for j in range(len(names))])
        state.header.stamp.sec, state.header.stamp.nanosec = 1, 1_000_000 * k
        sent.append(dict(zip(names, state.position)))
        joints.publish(state)
        efforts.publish(state)
        odometry = Odometry()
        odometry.header.stamp = state.header.stamp
        odometry.pose.pose.position.x = 0.1 * k
        odometry.pose.pose.orientation.w = 1.0
        base.publish(odometry)
        status.publish(String(data=json.dumps({"v": 1, "status": "started", "id": f"c{k}", "t": 1 + 0.001 * k})))
        spin_until(executor, lambda k=k: recorder.counts.get("/joint_states", 0) > k, 2.0)
    spin_until(executor, lambda: recorder.counts.get("/primitive_status", 0) >= 20, 5.0)
    path = recorder.close()
    executor.shutdown()
    assert path.exists() and not (tmp_path / "run.mcap.partial").exists()

    run = read_recording(path, robot_model.joint_names)
    assert len(run.t) == recorder.counts["/joint_states"] >= 15  # best effort: a few may drop
    assert run.t[0] == pytest.approx(1.0) and np.all(np.diff(run.t) > 0)
    first = sent[0]
    np.testing.assert_allclose(run.q[0], [first[name] for name in robot_model.joint_names])
    assert [s["id"] for s in run.statuses] == [f"c{k}" for k in range(20)]
    position, orientation = run.base_at(run.t)
    assert position[-1, 0] == pytest.approx(0.1 * round((run.t[-1] - 1.0) * 1000), abs=1e-9)
    np.testing.assert_allclose(orientation[:, 3], 1.0)


def test_a_recording_without_states_is_refused(tmp_path):
    from mcap.writer import Writer

    path = tmp_path / "empty.mcap"
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2", library="test")
        writer.finish()
    with pytest.raises(ValueError, match="no /joint_states"):
        read_recording(path)
    for junk in (b"junk", bytes(range(100))):  # too short for MCAP's magic; long, but not MCAP
        path.write_bytes(junk)
        with pytest.raises(ValueError, match="not a readable MCAP recording"):
            read_recording(path)
