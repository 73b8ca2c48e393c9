"""The launcher end to end: three node processes, driven from this (separate) process.

The first walks here are graph tests, not balance tests: the simulator holds the pelvis so
that the swing legs move in the air, and the tests check that states flow, that a walk
command from another process turns into primitives that start and finish, and that the
launcher shuts down cleanly. The last one is the paper's walk on the ground."""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rosutil import spin_until
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from humanoid_primitives import launch
from humanoid_primitives.core.planner import NOT_READY_REASON
from humanoid_primitives.nodes import messages
from humanoid_primitives.nodes.common import COMMAND_QOS, STATUS_QOS

LAUNCH = [sys.executable, "-m", "humanoid_primitives.launch"]
HELD_PELVIS = ["--param", "simulator:fixed_base:=true", "--param", "simulator:base_lift:=0.15",
               "--param", "primitive_executor:fixed_base:=true"]  # fmt: skip


def start_launcher(*args: str) -> subprocess.Popen:
    domain = os.environ["ROS_DOMAIN_ID"]
    return subprocess.Popen(
        [*LAUNCH, "--domain-id", domain, *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )


def test_a_walk_command_from_another_process_runs_through_the_launched_graph(ros_context, tmp_path):
    from humanoid_primitives.recording import read_recording

    launcher = start_launcher(*HELD_PELVIS, "--record", "--output", str(tmp_path))
    client = Node("launch_test_client", context=ros_context)
    states: list[JointState] = []
    primitive_statuses: list[dict] = []
    walk_statuses: list[dict] = []
    client.create_subscription(JointState, "/joint_states", states.append, messages.LATEST_VALUE_QOS)
    client.create_subscription(String, "/primitive_status", lambda m: primitive_statuses.append(json.loads(m.data)),
                               STATUS_QOS)  # fmt: skip
    client.create_subscription(String, "/walk_status", lambda m: walk_statuses.append(json.loads(m.data)), STATUS_QOS)
    walk = client.create_publisher(String, "/walk_commands", COMMAND_QOS)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(client)
    output = ""
    try:

        def ready():  # states flow, the planner listens, and this node hears both status streams
            publishers = client.count_publishers("/primitive_status") and client.count_publishers("/walk_status")
            return len(states) > 100 and walk.get_subscription_count() > 0 and publishers

        assert spin_until(executor, ready, timeout=90.0), "the launched graph did not come up"
        command = String(
            data=json.dumps({"v": 1, "op": "walk", "id": "e2e", "steps": 1, "duration": 2.5, "gait": "static"})
        )
        for _ in range(20):  # as a user would: again while the planner has not matched the executor
            walk.publish(command)
            spin_until(executor, lambda: walk_statuses, timeout=5.0)
            walk_statuses[:] = [s for s in walk_statuses if s.get("reason") != NOT_READY_REASON]
            if walk_statuses:
                assert walk_statuses[0]["status"] == "accepted", walk_statuses
                break
            spin_until(executor, lambda: False, timeout=0.5)
        done = spin_until(executor, lambda: any(s["status"] == "finished" for s in walk_statuses), timeout=120.0)
        assert done, f"walk statuses: {walk_statuses}"

        def ids(kind):
            return {s["id"] for s in primitive_statuses if s["status"] == kind}

        # the executor's last statuses may reach this process just after the planner's
        spin_until(executor, lambda: ids("started") == ids("finished"), timeout=5.0)
        assert any("bending" in i for i in ids("finished")), "the learned leg bending ran through"
        assert ids("started") and ids("started") == ids("finished"), "every primitive that started finished"
        stamps = [messages.seconds(s.header.stamp) for s in states]
        assert stamps[-1] > stamps[0] + 2.0, "the joint states flowed all along"
    finally:
        executor.shutdown()
        client.destroy_node()
        launcher.send_signal(signal.SIGINT)
        try:
            output, _ = launcher.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            launcher.kill()
            output, _ = launcher.communicate()
    assert launcher.returncode == 0, output[-3000:]
    for name in ("simulator", "primitive_executor", "planner"):
        assert f"[launch] started {name}" in output
        assert f"[{name}]" in output
    run = read_recording(tmp_path / "run.mcap")  # --record: the whole session, until Ctrl-C
    assert run.t[-1] - run.t[0] > 2.0 and run.q.shape[1] == 32
    assert {s["id"] for s in run.statuses if s["status"] == "started"} == ids("started")
    assert [s["status"] for s in run.walk_statuses if s["id"] == "e2e"][-1] == "finished"


def test_the_launcher_stops_everything_and_fails_when_a_node_dies():
    launcher = start_launcher("--param", "simulator:time_step:=-1.0")
    output, _ = launcher.communicate(timeout=90)
    assert launcher.returncode == 1
    assert "simulator exited with code 1" in output
    assert "time_step" in output, "the node's reason reaches the user"


@pytest.mark.parametrize(
    "options, message, environment",
    [
        (["--param", "nonode:x:=1"], "NODE:NAME:=VALUE", {}),
        (["--param", "planner:bogus_param:=1"], "planner has no parameter 'bogus_param'; its parameters: first", {}),
        (["--change-after", "3", "--no-figures"], "--change-after, --no-figures: only a --walk scenario uses them", {}),
        (["--gui"], "--gui opens pybullet's window, which needs a display: DISPLAY is not set", {"DISPLAY": ""}),
        (["--param", "simulator:gui:=true"], "the launcher sets gui: --gui", {}),
        (["--report", "r.json"], "--report: only a --walk scenario uses it", {}),
        (["--walk", "1", "--output", "/dev/null/run"], "--output: cannot write in /dev/null/run", {}),
        (["--walk", "1", "--report", "/dev/null/r.json"], "--report: cannot write in /dev/null", {}),
        (["--record", "--output", "/dev/null/run"], "--output: cannot write in /dev/null/run", {}),
        (["--param", "primitive_executor:learned_support:=maybe"], "learned_support must be true or false "
         "(default false)", {}),
        (["--param", "primitive_executor:rate_hz:=fast"], "rate_hz must be a number (default 1000.0)", {}),
        (["--param", "primitive_executor:hold_refresh_ticks:=2.5"], "hold_refresh_ticks must be an integer", {}),
        (["--param", "primitive_executor:urdf_path:=123"], "urdf_path must be a string (this reads as int", {}),
        (["--walk", "1", "--report", "/tmp"], "--report: /tmp is a directory", {}),
    ],
)  # fmt: skip
def test_bad_launcher_options_are_refused_before_anything_starts(options, message, environment):
    """Each refused with a message naming it, not ignored (a misspelled parameter, an
    option only a scenario reads) or left to fail once the nodes run (no display, an
    output that cannot be written, a parameter value of the wrong type)."""
    env = {**os.environ, **environment}
    result = subprocess.run([*LAUNCH, *options], capture_output=True, text=True, timeout=60, env=env)
    assert result.returncode == 2 and message in result.stderr, result.stderr
    assert not result.stdout, "no node was started"


@pytest.mark.parametrize(
    "text, kind",
    [("true", bool), ("TRUE", bool), ("Y", bool), ("off", bool), ("tRuE", str), ("1e3", float), ("0x10", int),
     ("-0x10", int), ("1_000", str), (".inf", float), ("-5", int), ("007", int), ("0o7", str), ("1.", float),
     ("abc", str), ("''", str)],
)  # fmt: skip
def test_a_param_value_is_typed_as_rcl_types_it(text, kind):
    """As rclpy's nodes read ``-p p:=TEXT`` on this machine (checked with a node declaring
    its overrides), so that the launcher refuses before any node starts exactly what a
    node would refuse once started."""
    assert launch.ros_value_type(text) is kind


def test_a_refused_output_leaves_nothing_behind(tmp_path):
    result = subprocess.run([*LAUNCH, "--walk", "1", "--report", "/dev/null/r.json"], capture_output=True, text=True,
                            timeout=60, cwd=tmp_path)  # fmt: skip
    assert result.returncode == 2 and "--report: cannot write" in result.stderr, result.stderr
    assert not list(tmp_path.iterdir()), "no walk_output directory made for a run that never started"


def test_every_parameter_a_node_declares_is_in_its_yaml_file():
    """The launcher checks --param names against the nodes' YAML files: they must list
    every parameter the nodes declare."""
    import re
    from pathlib import Path

    from humanoid_primitives.core.simulator import ContactParams
    from humanoid_primitives.core.svr_model import LEARNED_PRIMITIVES

    nodes = Path(launch.__file__).parent / "nodes"
    looped = {  # declared in loops, by names made up there
        "primitive_executor": {f"{primitive}_model" for primitive in LEARNED_PRIMITIVES},
        "simulator": {f"contact_{name}" for name in vars(ContactParams())},
    }
    for name, module, _ in launch.NODES:
        source = (nodes / f"{module.rsplit('.', 1)[1]}.py").read_text()
        declared = set(re.findall(r'_parameter\((?:self, )?"(\w+)"', source)) | looped.get(name, set())
        declared.add("spin_executor")  # every node's, declared in nodes/common.py
        in_yaml = set(launch.node_parameters(name))
        assert declared and declared <= in_yaml, (name, declared - in_yaml)


@pytest.mark.parametrize(
    "options, problem",
    [
        ("--walk 4 --duration 2.0", "--duration must be in [0.9, 1.5] s per half-step for the dynamic gait"),
        ("--walk 2 --change-after 1 --new-duration 2.0", "--new-duration must be in [0.9, 1.5]"),
        (
            "--walk 2 --gait static --duration 0.5",
            "--duration must be in [2.5, 15] s per half-step for the static gait",
        ),
        ("--walk 2 --change-after 2 --new-intensity 0.5", "--change-after must be in [0, --walk), got 2"),
        ("--walk 2 --change-after 1", "--change-after needs --new-intensity or --new-duration"),
        ("--walk 2 --new-intensity 0.5", "need --change-after"),
        ("--walk 2 --intensity 0", "--intensity must be in (0, 1]"),
        ("--walk 0", "--walk must be in [1, 10000]"),
        ("--walk 2 --stand-after 3", "--stand-after must be in [0, --walk)"),
        ("--walk 2 --timeout -5", "--timeout must be a positive number of seconds, got -5"),
        ("--walk 4 --change-after 2 --new-intensity 0.5 --stand-after 3", None),
    ],
)
def test_a_walk_scenario_the_planner_would_refuse_is_refused_before_anything_starts(options, problem):
    """In the options' own terms, so that no change is rejected (or never sent) mid-walk
    with the run still exiting 0."""
    parser = argparse.ArgumentParser()
    launch.add_arguments(parser)
    found = launch.scenario_problem(parser.parse_args(options.split()))
    assert found == problem if problem is None else problem in found


@pytest.mark.slow
def test_the_walk_scenario_prints_a_summary_and_writes_a_report_a_recording_and_figures(tmp_path):
    from humanoid_primitives.recording import read_recording

    report = tmp_path / "walk.json"
    started = time.monotonic()
    launcher = start_launcher(
        "--walk",
        "1",
        "--gait",
        "static",
        "--duration",
        "2.5",
        "--report",
        str(report),
        "--output",
        str(tmp_path),
        *HELD_PELVIS,
    )
    output, _ = launcher.communicate(timeout=240)
    assert launcher.returncode == 0, output[-3000:]
    summary = json.loads(report.read_text())
    assert summary["outcome"] == "finished" and summary["steps_completed"] == 1 and not summary["fell"]
    assert summary["primitives_finished"] == summary["primitives_started"] >= 5
    assert summary["executor_loop"]["ticks"] > 1000
    assert "[summary] steps_completed: 1" in output
    assert time.monotonic() - started < 240
    run = read_recording(summary["recording"])
    assert run.t[-1] - run.t[0] >= summary["duration_s"] and run.q.shape[1] == 32
    started_ids = {s["id"] for s in run.statuses if s["status"] == "started"}
    assert len(started_ids) == summary["primitives_started"]  # nothing lost on the command topics
    for figure in ("stick.png", "joints.png", "walk.gif"):
        assert (tmp_path / figure).stat().st_size > 10_000, output[-2000:]


def walk_on_the_ground(tmp_path, steps: int, gait: str, *options: str) -> dict:
    """The ``--walk`` scenario through the launched graph, without figures: its report."""
    report = tmp_path / "walk.json"
    launcher = start_launcher("--walk", str(steps), "--gait", gait, "--report", str(report), "--output", str(tmp_path),
                              "--no-figures", *options)  # fmt: skip
    output, _ = launcher.communicate(timeout=300)
    assert launcher.returncode == 0, output[-3000:]
    return json.loads(report.read_text())


@pytest.mark.slow
def test_two_half_steps_on_the_ground_through_the_launched_graph(tmp_path):
    """The paper's walk (section IV.C): two half-steps on the ground, all torques from the
    executor's primitives, nothing holding the robot up."""
    summary = walk_on_the_ground(tmp_path, 2, "static")
    assert summary["outcome"] == "finished" and summary["steps_completed"] == 2 and not summary["fell"]
    assert summary["touchdowns"] == ["left", "right"], "the feet alternate"
    assert summary["distance_m"] > 0.1, "the pelvis moves forward"
    assert abs(summary["lateral_drift_m"]) < 0.05
    assert summary["torque_shares"]["learned"] > 0


@pytest.mark.slow
def test_the_dynamic_walk_through_the_launched_graph(tmp_path):
    """Four dynamic half-steps, timed by the planner one step ahead, on the executor's
    pendulum reference: no fall, the feet alternate, 0.3 m a step, and the closing step
    brings the rear foot beside the front one."""
    summary = walk_on_the_ground(tmp_path, 4, "dynamic")
    assert summary["outcome"] == "finished" and summary["steps_completed"] == 4 and not summary["fell"]
    assert summary["touchdowns"] == ["left", "right", "left", "right", "left"]
    assert summary["distance_m"] > 1.0 and summary["step_length_m"] > 0.28
    assert abs(summary["lateral_drift_m"]) < 0.08


@pytest.mark.slow
def test_a_stand_in_the_dynamic_walk_through_the_launched_graph(tmp_path):
    """``--stand-after 2``: the stand comes as the third half-step lifts its foot. Whether
    the planner has seen that step start (the fourth becomes the closing step, its arm
    swing cancelled) or not (the third is due: it runs and the closing step follows it),
    three steps land, then the closing one, and the walk ends ``stopped`` (the scenario's
    expected outcome: exit 0) without a fall."""
    summary = walk_on_the_ground(tmp_path, 6, "dynamic", "--stand-after", "2")
    assert summary["outcome"] == "stopped" and summary["steps_completed"] == 3 and not summary["fell"]
    assert summary["touchdowns"] == ["left", "right", "left", "right"], "three steps and the closing one"
    assert summary["primitives_aborted"] <= 1, "at most the arm swing of a step made the closing one"


@pytest.mark.slow
def test_a_users_push_script_against_the_launched_graph():
    """examples/push_client.py, as docs/walk.md runs it, against `hp launch` (no scenario):
    the pushed walk finishes, and the pushed step's foothold moved out to catch the push."""
    launcher = start_launcher()
    client = [sys.executable, os.path.join(os.path.dirname(__file__), "..", "examples", "push_client.py"),
              "--steps", "6", "--push-step", "5", "--phase", "0.1", "--force", "0", "100", "0"]  # fmt: skip
    try:
        result = subprocess.run(client, capture_output=True, text=True, timeout=240)
    finally:
        launcher.send_signal(signal.SIGINT)
        launcher.communicate(timeout=60)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "'status': 'finished'" in result.stdout and "'steps_completed': 6" in result.stdout, result.stdout
    moved = [line for line in result.stdout.splitlines() if "foothold moved" in line]
    assert len(moved) == 1 and "step5" in moved[0], result.stdout
    adjustment = json.loads(moved[0].split("moved ")[1].split(" m")[0])
    assert adjustment[1] > 0.03, "the left foot stepped out to catch a push to the left"
