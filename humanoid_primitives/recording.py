"""Recording a run as MCAP (the ROS 2 profile: CDR messages with ``ros2msg`` schemas), which
Foxglove, ``ros2 bag`` (with the MCAP storage plugin) and the ``mcap`` tools open, and
reading one back for :mod:`humanoid_primitives.plots`.

The recorder subscribes to the graph's topics with ``raw=True``: the serialized messages go
to the file untouched (no deserialization in Python at 1 kHz). ``log_time`` is the wall
time of receipt (ns); each message's own sim time is in its header stamp (state topics)
or its ``"t"`` field (JSON statuses).
"""

from __future__ import annotations

import json
import os
import re
import struct
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

SEPARATOR = "=" * 80
PRIMITIVE_TYPES = {
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
}  # fmt: skip


def _share_directories() -> list[Path]:
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return [Path(p) / "share" for p in prefixes] + [Path(sys.prefix) / "share"]


def _definition_text(package: str, name: str) -> str:
    for share in _share_directories():
        path = share / package / "msg" / f"{name}.msg"
        if path.is_file():
            return path.read_text()
    raise FileNotFoundError(f"no message definition {package}/msg/{name}.msg under {_share_directories()}")


def _field_types(package: str, text: str) -> list[tuple[str, str]]:
    """(package, name) of the message types a .msg text's fields use, in order."""
    used = []
    for line in text.splitlines():
        tokens = line.split("#", 1)[0].split()
        if len(tokens) < 2:
            continue
        base = re.sub(r"(\[.*\]|<=\d+)$", "", tokens[0])  # drop array bounds and string bounds
        if base in PRIMITIVE_TYPES:
            continue
        if base == "Header":
            used.append(("std_msgs", "Header"))
        elif "/" in base:
            parts = base.split("/")
            used.append((parts[0], parts[-1]))
        else:
            used.append((package, base))
    return used


def message_definition(type_name: str) -> str:
    """The ``ros2msg`` schema text of ``type_name`` (``"sensor_msgs/msg/JointState"``): its
    .msg file, then each message type it uses (depth first, once each) after a separator
    line and ``MSG: package/Name``, the layout rosbag2 writes and MCAP readers parse."""
    package, _, name = type_name.split("/")
    dependencies: list[tuple[str, str]] = []

    def visit(package: str, name: str) -> None:
        for dependency in _field_types(package, _definition_text(package, name)):
            if dependency not in dependencies:
                dependencies.append(dependency)
                visit(*dependency)

    visit(package, name)
    parts = [_definition_text(package, name).rstrip("\n")]
    for dep_package, dep_name in dependencies:
        text = _definition_text(dep_package, dep_name).rstrip("\n")
        parts.append(f"{SEPARATOR}\nMSG: {dep_package}/{dep_name}\n{text}")
    return "\n".join(parts) + "\n"


def recorded_topics():
    """Topic -> (message type, subscription QoS): what a run's recording holds. State streams
    are taken best-effort (whatever arrives), commands and diagnostics reliably, statuses
    also from the publishers' history (transient local: none lost to late discovery)."""
    from nav_msgs.msg import Odometry
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, String

    from humanoid_primitives.nodes.common import STATUS_QOS

    def subscription_qos(reliability):
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=reliability, durability=DurabilityPolicy.VOLATILE
        )

    state, reliable = subscription_qos(ReliabilityPolicy.BEST_EFFORT), subscription_qos(ReliabilityPolicy.RELIABLE)
    topics = {"/joint_states": (JointState, state), "/effort_commands": (JointState, state)}
    topics["/base_state"] = (Odometry, state)
    topics["/foot_contacts"] = (Float64MultiArray, state)
    topics.update({topic: (String, reliable) for topic in ("/primitive_commands", "/walk_commands", "/push")})
    topics.update({topic: (String, STATUS_QOS) for topic in ("/primitive_status", "/walk_status")})
    topics.update({topic: (String, reliable) for topic in ("/executor_diagnostics", "/simulator_diagnostics")})
    return topics


def type_name(msg_type: type) -> str:
    """``"sensor_msgs/msg/JointState"`` for the class of that message."""
    package = msg_type.__module__.split(".")[0]
    return f"{package}/msg/{msg_type.__name__}"


class McapRecorder:
    """Records the :func:`recorded_topics` seen by ``node`` into ``path`` until :meth:`close`
    (the file is written as ``path.partial`` and renamed when complete)."""

    def __init__(self, node, path: str | Path) -> None:
        from mcap.writer import CompressionType, Writer

        self.path = Path(path)
        self._partial = self.path.with_name(self.path.name + ".partial")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._stream = open(self._partial, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._stream, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="humanoid_primitives")
        self.counts: dict[str, int] = {}
        self._closed = False
        schemas: dict[str, int] = {}
        for topic, (msg_type, qos) in recorded_topics().items():
            name = type_name(msg_type)
            if name not in schemas:
                schemas[name] = self._writer.register_schema(
                    name=name, encoding="ros2msg", data=message_definition(name).encode()
                )
            channel = self._writer.register_channel(topic=topic, message_encoding="cdr", schema_id=schemas[name])
            node.create_subscription(msg_type, topic, self._writer_for(topic, channel), qos, raw=True)

    def _writer_for(self, topic: str, channel: int):
        def write(data: bytes) -> None:
            if self._closed:
                return
            now = time.time_ns()
            self._writer.add_message(channel, log_time=now, data=data, publish_time=now)
            self.counts[topic] = self.counts.get(topic, 0) + 1

        return write

    def close(self) -> Path:
        """Finish the file; returns its path."""
        if not self._closed:
            self._closed = True
            self._writer.finish()
            self._stream.close()
            os.replace(self._partial, self.path)
        return self.path


@dataclass
class RecordedRun:
    """What :func:`read_recording` gives back. Times in s of sim time.

    t, q: (k,), (k, n_joints) from /joint_states (in the model's joint order);
    base_t, base_position, base_orientation: (m,), (m, 3), (m, 4) xyzw from /base_state;
    statuses: the /primitive_status JSON documents; walk_statuses: those of /walk_status.
    """

    joint_names: tuple[str, ...]
    t: np.ndarray
    q: np.ndarray
    base_t: np.ndarray
    base_position: np.ndarray
    base_orientation: np.ndarray
    statuses: list[dict] = field(default_factory=list)
    walk_statuses: list[dict] = field(default_factory=list)

    def base_at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pelvis position (len(t), 3) and orientation (len(t), 4) at the joint-state times:
        the latest base state at or before each (the first one before it arrives)."""
        rows = np.clip(np.searchsorted(self.base_t, t, side="right") - 1, 0, len(self.base_t) - 1)
        return self.base_position[rows], self.base_orientation[rows]


def _stamp(header) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def read_recording(path: str | Path, joint_names: tuple[str, ...] | None = None) -> RecordedRun:
    """Decode a recording written by :class:`McapRecorder` (or any MCAP with those topics).
    Joint states are reordered into ``joint_names`` (default: those of the first message).
    Raises ValueError when it is not an MCAP file or holds no joint or base states."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    t, q, base_t, base_p, base_o, statuses, walk = [], [], [], [], [], [], []
    order = None
    topics = ["/joint_states", "/base_state", "/primitive_status", "/walk_status"]
    with open(path, "rb") as stream:
        try:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            decoded = list(reader.iter_decoded_messages(topics=topics))
        except (McapError, struct.error, EOFError) as error:  # (a file too short for MCAP's magic: struct)
            raise ValueError(f"{path}: not a readable MCAP recording ({type(error).__name__}: {error})") from None
    for _, channel, _, message in decoded:
        topic = channel.topic
        if topic == "/joint_states":
            names = tuple(message.name)
            if joint_names is None:
                joint_names = names
            if order is None or len(order) != len(joint_names):
                index = {name: k for k, name in enumerate(names)}
                if not set(joint_names) <= set(index):
                    continue
                order = np.array([index[name] for name in joint_names])
            t.append(_stamp(message.header))
            q.append(np.asarray(message.position, float)[order])
        elif topic == "/base_state":
            pose = message.pose.pose
            base_t.append(_stamp(message.header))
            base_p.append((pose.position.x, pose.position.y, pose.position.z))
            base_o.append((pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w))
        else:
            try:
                document = json.loads(message.data)
            except ValueError:
                continue
            if isinstance(document, dict):
                (statuses if topic == "/primitive_status" else walk).append(document)
    if not t or not base_t:
        raise ValueError(f"{path}: no /joint_states or no /base_state messages")
    return RecordedRun(
        tuple(joint_names), np.array(t), np.array(q), np.array(base_t), np.array(base_p), np.array(base_o),
        statuses, walk,
    )  # fmt: skip
