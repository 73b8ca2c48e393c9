"""`hp topic list|echo|hz` and `hp node list` against a simulator running in its own process."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest
from sensor_msgs.msg import JointState

from humanoid_primitives.introspection import message_to_yaml

HP = [sys.executable, "-m", "humanoid_primitives"]


def start_simulator(*parameters: str) -> subprocess.Popen:
    args = [sys.executable, "-m", "humanoid_primitives.nodes.simulator_node", "--ros-args"]
    for parameter in parameters:
        args += ["-p", parameter]
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


@pytest.fixture(params=["lockstep"])
def simulator_process(request):
    """A simulator node in its own process; parametrize indirectly for another clock mode."""
    process = start_simulator(f"clock_mode:={request.param}")
    yield process
    process.terminate()
    process.wait(timeout=10)


def hp(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run(HP + list(args), capture_output=True, text=True, timeout=timeout)


def test_message_to_yaml_is_shaped_like_ros2_topic_echo():
    msg = JointState(name=["a", "b"], position=[0.5, -1.0], velocity=[], effort=[2.0, 3.0])
    msg.header.frame_id = "world"
    text = message_to_yaml(msg)
    assert text.splitlines()[:6] == [
        "header:",
        "  stamp:",
        "    sec: 0",
        "    nanosec: 0",
        "  frame_id: world",
        "name:",
    ]
    assert "- a\n- b" in text and "velocity: []" in text and "- -1.0" in text
    assert "position: '<sequence type: 2 items>'" in message_to_yaml(msg, no_arr=True)


def test_echo_once_prints_a_joint_state(simulator_process):
    result = hp("topic", "echo", "/joint_states", "--once", "--timeout", "20")
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert out.startswith("header:") and out.rstrip().endswith("---")
    assert "- left_hip_z" in out and "- right_wrist" in out
    assert re.search(r"^position:\n- ", out, re.M) and re.search(r"^effort:\n- ", out, re.M)


def test_topic_and_node_list(simulator_process):
    hp("topic", "echo", "/clock", "--once", "--timeout", "20")  # wait until the simulator is up
    listing = hp("topic", "list", "-t")
    assert listing.returncode == 0, listing.stderr
    for line in (
        "/joint_states [sensor_msgs/msg/JointState]",
        "/clock [rosgraph_msgs/msg/Clock]",
        "/base_state [nav_msgs/msg/Odometry]",
        "/foot_contacts [std_msgs/msg/Float64MultiArray]",
        "/effort_commands [sensor_msgs/msg/JointState]",
    ):
        assert line in listing.stdout.splitlines()
    nodes = hp("node", "list")
    assert "/simulator" in nodes.stdout.splitlines()


@pytest.mark.parametrize("simulator_process", ["realtime"], indirect=True)
def test_hz_reports_the_realtime_rate(simulator_process):
    result = hp("topic", "hz", "/joint_states", "--duration", "4", "--timeout", "20")
    assert result.returncode == 0, result.stderr
    rates = [float(r) for r in re.findall(r"^average rate: ([0-9.]+)$", result.stdout, re.M)]
    assert rates, result.stdout
    assert re.search(r"\tmin: [0-9.]+s max: [0-9.]+s std dev: [0-9.]+s window: \d+", result.stdout)
    # A functional check only (the rate itself is measured in benchmarks/sim_speed.py):
    # the simulator steps in real time at 1 kHz, so the rate is far above the idle republish.
    assert rates[-1] > 100.0


def test_echo_of_a_missing_topic_fails_clearly():
    result = hp("topic", "echo", "/no_such_topic", "--once", "--timeout", "1")
    assert result.returncode == 1
    assert "has no publisher" in result.stderr


def test_the_subscription_qos_follows_the_publishers_and_hz_takes_no_history(ros_context):
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    from std_msgs.msg import String

    from humanoid_primitives.introspection import compatible_qos
    from humanoid_primitives.nodes.common import STATUS_QOS

    node = Node("qos_probe", context=ros_context)
    try:
        node.create_publisher(String, "/qos_probe_status", STATUS_QOS)
        echo, hz = compatible_qos(node, "/qos_probe_status"), compatible_qos(node, "/qos_probe_status", history=False)
        assert echo.durability == DurabilityPolicy.TRANSIENT_LOCAL and echo.reliability == ReliabilityPolicy.RELIABLE
        assert hz.durability == DurabilityPolicy.VOLATILE, "stored statuses would arrive as one burst"
    finally:
        node.destroy_node()
