"""The ``--walk N`` scenario of the launcher: a client node that sends one walk command,
follows the walk, and summarizes it.

The client is an ordinary ROS 2 participant in the launcher's process (its own rclpy
context): it waits until the simulator publishes and the planner listens, sends
``{"op": "walk", "steps": N}`` on /walk_commands, and records /walk_status,
/primitive_status and the nodes' diagnostics (with the pelvis position, once a second)
until the walk finishes, stops, aborts, the robot falls, a node dies, or the timeout
passes. Meanwhile every message of the graph's topics goes, still serialized, into
``OUTPUT/run.mcap`` (:mod:`humanoid_primitives.recording`); afterwards the figures of the
run are drawn from that file (``hp plot run`` draws them again).

Without a scenario, ``hp launch --record`` only records (:func:`record_until_stopped`).
"""

from __future__ import annotations

import contextlib
import itertools
import json
import os
import threading
import time
from pathlib import Path

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String

from humanoid_primitives import paths
from humanoid_primitives.core import protocol
from humanoid_primitives.core.planner import NOT_READY_REASON, is_closing_step
from humanoid_primitives.nodes.common import COMMAND_QOS, STATUS_QOS
from humanoid_primitives.recording import McapRecorder

STARTUP_TIMEOUT_S = 60.0
ANSWER_TIMEOUT_S = 2.0  # s of wall time for the planner's first /walk_status
RETRY_PAUSE_S = 0.5  # s of wall time before asking again a planner not yet matched to the executor
END_STATUSES = ("finished", "stopped", "aborted", "rejected")


class WalkRecord:
    """What a walk reported: the /walk_status and /primitive_status documents, the
    nodes' last diagnostics (topic -> document), the pelvis (t s, x, y, z m) as sampled,
    and whether the robot fell."""

    def __init__(self) -> None:
        self.walk_statuses: list[dict] = []
        self.primitive_statuses: list[dict] = []
        self.pelvis: list[tuple[float, float, float, float]] = []  # t, x, y, z
        self.diagnostics: dict[str, dict] = {}
        self.fallen = False

    def steps_completed(self) -> int:
        counts = [s.get("steps_completed") for s in self.walk_statuses]
        return max((int(c) for c in counts if isinstance(c, int | float) and not isinstance(c, bool)), default=0)

    def walk_end(self) -> dict | None:
        """The status that ended the walk (a rejection only if the walk was never accepted:
        a repeated command is rejected while the first one walks)."""
        accepted = any(s["status"] == "accepted" for s in self.walk_statuses)
        ends = (s for s in self.walk_statuses if s["status"] in END_STATUSES)
        return next((s for s in ends if not (accepted and s["status"] == "rejected")), None)


class WalkObserver(WalkRecord, Node):
    """Sends walk commands and records what the graph reports."""

    def __init__(self, **node_kwargs) -> None:
        Node.__init__(self, "walk_scenario", **node_kwargs)
        WalkRecord.__init__(self)
        self.walk_pub = self.create_publisher(String, "/walk_commands", COMMAND_QOS)
        self.create_subscription(String, "/walk_status", self._on(self.walk_statuses), STATUS_QOS)
        self.create_subscription(String, "/primitive_status", self._on(self.primitive_statuses), STATUS_QOS)
        for topic in ("/simulator_diagnostics", "/executor_diagnostics"):
            self.create_subscription(String, topic, self._on_diagnostics(topic), 10)

    @staticmethod
    def _document(msg: String) -> dict | None:
        """The JSON object of a message (anyone may publish on these topics), else None."""
        try:
            document = json.loads(msg.data)
        except ValueError:
            return None
        return document if isinstance(document, dict) and isinstance(document.get("status", ""), str) else None

    def _on(self, store: list):
        def append(msg: String) -> None:
            document = self._document(msg)
            if document is not None and "status" in document:
                store.append(document)

        return append

    def _on_diagnostics(self, topic: str):
        def store(msg: String) -> None:
            document = self._document(msg)
            if document is None:
                return
            self.diagnostics[topic] = document
            pelvis, t = document.get("pelvis_m"), document.get("t")
            if isinstance(pelvis, list) and len(pelvis) == 3 and isinstance(t, int | float):
                self.fallen = self.fallen or bool(document.get("fallen"))
                self.pelvis.append((t, *pelvis))

        return store

    def send(self, document: dict) -> None:
        self.walk_pub.publish(String(data=json.dumps(document)))


def touchdowns(statuses: list[dict]) -> list[tuple[str, float, bool]]:
    """(side, x of the landed ankle in m, whether it was the dynamic walk's closing step:
    issued as one, or made one by an update to intensity 0, as a ``stand`` does) of every
    swing that ended at touchdown, in order."""
    sides = {s.get("id"): s.get("side") for s in statuses if s.get("status") == "started"}
    zeroed = {s.get("id") for s in statuses if s.get("status") == "accepted" and s.get("op") == "update"
              and s.get("intensity") == 0}  # fmt: skip
    landed = []
    for status in statuses:
        result, identifier = status.get("result"), status.get("id")
        if status.get("status") == "finished" and isinstance(result, dict) and result.get("touched_down"):
            position = result.get("landed_at_m")
            if isinstance(position, list) and len(position) == 3 and sides.get(identifier) in ("left", "right"):
                closing = is_closing_step(identifier) or identifier in zeroed
                landed.append((sides[identifier], float(position[0]), closing))
    return landed


def summarize(observer: WalkRecord, steps_planned: int, fall_height_m: float = 0.6) -> dict:
    """The walk's figures (JSON-ready): distance and drift of the pelvis from the walk's
    start (the last 1 Hz pelvis sample at or before it: the robot stood still then) to its
    end (the first sample at or after it), or, after a fall, to the last sample before the
    fall (the fall itself is no distance walked); falls, timing of the executor, primitive
    counts."""
    started = next((s for s in observer.walk_statuses if s["status"] == "started"), None)
    end = observer.walk_end()
    simulator = observer.diagnostics.get("/simulator_diagnostics", {})
    executor = observer.diagnostics.get("/executor_diagnostics", {})
    t0 = started["t"] if started else (observer.pelvis[0][0] if observer.pelvis else 0.0)
    t1 = end["t"] if end and end.get("t") is not None else (observer.pelvis[-1][0] if observer.pelvis else t0)
    before = [k for k, p in enumerate(observer.pelvis) if p[0] <= t0]
    samples = observer.pelvis[before[-1] if before else 0 :]
    fallen_at = simulator.get("fallen_at_s")
    if isinstance(fallen_at, int | float) and not isinstance(fallen_at, bool) and t0 <= fallen_at < t1:
        pelvis = np.array([p for p in samples if p[0] <= fallen_at]).reshape(-1, 4)
        t1 = float(pelvis[-1, 0]) if len(pelvis) else t0  # distance and time up to the same sample
    else:  # pelvis samples (1 Hz) from the walk's start up to the first one at or after its end
        after_end = next((k for k, p in enumerate(samples) if p[0] >= t1), len(samples) - 1)
        pelvis = np.array(samples[: after_end + 1]).reshape(-1, 4)
    fell = observer.fallen or (len(pelvis) > 0 and float(pelvis[:, 3].min()) < fall_height_m)
    distance = float(pelvis[-1, 1] - pelvis[0, 1]) if len(pelvis) else 0.0
    duration = max(float(t1 - t0), 0.0)
    kinds = [s["status"] for s in observer.primitive_statuses]
    landings = touchdowns(observer.primitive_statuses)
    forward = np.diff([x for _, x, closing in landings if not closing])  # (the closing step is half of one)
    completed = observer.steps_completed()
    return {
        "steps_planned": steps_planned,
        "steps_completed": completed,
        "outcome": end["status"] if end else ("fell" if fell else "timeout"),
        "reason": end.get("reason") if end else None,
        "fell": fell,
        "distance_m": round(distance, 4),
        "speed_mps": round(distance / duration, 4) if duration > 0 else 0.0,
        "lateral_drift_m": round(float(pelvis[-1, 2] - pelvis[0, 2]), 4) if len(pelvis) else 0.0,
        "duration_s": round(duration, 3),
        "touchdowns": [side for side, _, _ in landings],
        "step_length_m": round(float(forward.mean()), 4) if len(forward) else None,
        "learned_torque_share": executor.get("learned_torque_share"),
        "torque_shares": executor.get("torque_shares"),
        "primitives_started": kinds.count("started"),
        "primitives_finished": kinds.count("finished"),
        "primitives_aborted": kinds.count("aborted"),
        "learned_fallbacks": kinds.count("fallback"),
        "parameter_changes": [
            {k: s.get(k) for k in ("t", "intensity", "duration", "steps_completed")}
            for s in observer.walk_statuses
            if s.get("status") == "accepted" and s.get("op") == "set"
        ],
        "executor_loop": executor.get("loop"),
        "simulator_round_trip_p50_ms": simulator.get("round_trip_p50_ms"),
    }


def _wait(executor, predicate, timeout_s: float, give_up) -> bool:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline or give_up():
            return False
        executor.spin_once(timeout_sec=0.05)
    return True


def client_context(launcher) -> rclpy.Context:
    """An rclpy context of the launcher's process on the launched graph's domain."""
    for name in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        if name in launcher.env:
            os.environ[name] = launcher.env[name]
    context = rclpy.Context()
    rclpy.init(args=[], context=context)  # not the launcher's argv: rcl would read NODE:NAME:=VALUE as a remap
    return context


@contextlib.contextmanager
def recording_client(launcher, make_node, path: Path):
    """(node, executor, recorder): a node of ``make_node(context)`` in the launcher's
    process, spun by its own executor, recording the graph into ``path``; all of it torn
    down on leaving (also when a part of it could not be made)."""
    with contextlib.ExitStack() as cleanup:
        context = client_context(launcher)
        cleanup.callback(context.try_shutdown)
        node = make_node(context)
        cleanup.callback(node.destroy_node)
        executor = SingleThreadedExecutor(context=context)
        cleanup.callback(executor.shutdown)
        executor.add_node(node)
        recorder = McapRecorder(node, path)
        cleanup.callback(recorder.close)
        yield node, executor, recorder


def record_until_stopped(launcher, path: Path, stop: threading.Event) -> None:
    """Without a scenario (``hp launch --record``): record the graph's topics into ``path``
    until ``stop`` is set or a node dies (then remember which)."""
    with recording_client(launcher, lambda context: Node("launch_recorder", context=context), path) as client:
        _, executor, recorder = client
        launcher.say("record", f"recording to {path}")
        while not stop.is_set() and not launcher.node_died():
            executor.spin_once(timeout_sec=0.05)
    counts = ", ".join(f"{topic} {count}" for topic, count in sorted(recorder.counts.items()))
    launcher.say("record", f"wrote {path} ({counts or 'no messages'})")


def walk_scenario(launcher, args, stop: threading.Event) -> int:
    """Run the walk of ``args.walk`` half-steps on the launched graph; 0 if it finished
    without a fall."""
    output = Path(args.output)
    with recording_client(launcher, lambda context: WalkObserver(context=context), output / "run.mcap") as client:
        return _walk(launcher, args, stop, client, output)


def _walk(launcher, args, stop: threading.Event, client, output: Path) -> int:
    """The scenario on a ``(observer, executor, recorder)`` client (see :func:`walk_scenario`)."""
    observer, executor, recorder = client

    def give_up() -> bool:
        return stop.is_set() or launcher.node_died()

    ready = _wait(
        executor,
        lambda: observer.pelvis
        and observer.walk_pub.get_subscription_count() > 0
        and observer.count_publishers("/primitive_status") > 0
        and observer.count_publishers("/walk_status") > 0,
        STARTUP_TIMEOUT_S,
        give_up,
    )  # fmt: skip
    if not ready:
        launcher.say("scenario", "the nodes did not come up" if not stop.is_set() else "stopped")
        return 1
    command = {"v": protocol.PROTOCOL_VERSION, "op": "walk", "id": "scenario", "steps": args.walk}
    if getattr(args, "gait", None) is not None:
        command["gait"] = args.gait
    if args.intensity is not None:
        command["intensity"] = args.intensity
    if args.duration is not None:
        command["duration"] = args.duration
    # A reliable, volatile topic can still lose the first message when the planner has
    # not finished matching this publisher, and the planner refuses a walk while it has
    # not matched the executor: send again until the planner accepts or the time is up.
    deadline = time.monotonic() + STARTUP_TIMEOUT_S
    for attempt in itertools.count(1):
        observer.send(command)
        launcher.say("scenario", f"sent {json.dumps(command)}" + (f" (attempt {attempt})" if attempt > 1 else ""))
        answered = _wait(executor, lambda: observer.walk_statuses, ANSWER_TIMEOUT_S, give_up)
        # forget "not yet" answers only: an acceptance may come together with them
        observer.walk_statuses[:] = [s for s in observer.walk_statuses if s.get("reason") != NOT_READY_REASON]
        if observer.walk_statuses:
            break
        if answered:
            _wait(executor, lambda: False, RETRY_PAUSE_S, give_up)
        if give_up() or time.monotonic() > deadline:
            launcher.say("scenario", f"the planner did not accept the walk in {attempt} attempts")
            return 1
    half_step = (
        args.duration or protocol.DEFAULT_HALF_STEP_DURATION_S[getattr(args, "gait", None) or protocol.DEFAULT_GAIT]
    )
    # lockstep runs at about a quarter of real time on this machine (the round trip per step)
    timeout = args.timeout or 60.0 + 10.0 * half_step * (args.walk + 1)
    fall_height = 0.6
    change = None
    if getattr(args, "change_after", None) is not None:
        change = {"v": protocol.PROTOCOL_VERSION, "op": "set", "id": "scenario-set"}
        for key, value in (("intensity", args.new_intensity), ("duration", args.new_duration)):
            if value is not None:
                change[key] = value

    stand_after = getattr(args, "stand_after", None)
    to_send = []  # (after this many half-steps, the walk command to send then)
    if change is not None:
        to_send.append((args.change_after, change))
    if stand_after is not None:
        to_send.append((stand_after, {"v": protocol.PROTOCOL_VERSION, "op": "stand", "id": "scenario-stand"}))
    sent_ids: set[str] = set()
    refused: list[dict] = []  # the planner's rejections of the change or the stand
    looked_at = len(observer.walk_statuses)  # statuses before this index were looked at

    def ended() -> bool:
        nonlocal looked_at
        for entry in [e for e in to_send if observer.steps_completed() >= e[0]]:
            observer.send(entry[1])
            launcher.say("scenario", f"sent {json.dumps(entry[1])}")
            sent_ids.add(entry[1]["id"])
            to_send.remove(entry)
        for status in observer.walk_statuses[looked_at:]:
            if status.get("status") == "rejected" and status.get("id") in sent_ids:
                refused.append(status)
                what = f"{status['id']}: {status.get('field')}: {status.get('reason')}"
                launcher.say("scenario", f"the planner rejected {what}")
        looked_at = len(observer.walk_statuses)
        return observer.walk_end() is not None or observer.fallen

    _wait(executor, ended, timeout, give_up)
    _wait(executor, lambda: False, 1.2, give_up)  # one more round of diagnostics
    summary = summarize(observer, args.walk, fall_height)
    summary["recording"] = str(recorder.close())
    for key, value in summary.items():
        launcher.say("summary", f"{key}: {json.dumps(value)}")
    if args.report:
        paths.write_atomically(args.report, (json.dumps(summary, indent=2) + "\n").encode())
        launcher.say("summary", f"wrote {args.report}")
    if not args.no_figures:
        from humanoid_primitives import plots  # matplotlib: only when drawing

        try:
            for path in plots.figures_from_recording(recorder.path, output):
                launcher.say("figures", f"wrote {path}")
        except (OSError, ValueError) as error:
            launcher.say("figures", f"failed: {error}")
    expected = "finished" if stand_after is None else "stopped"
    return 0 if summary["outcome"] == expected and not summary["fell"] and not refused else 1
