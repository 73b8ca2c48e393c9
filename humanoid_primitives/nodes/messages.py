"""Message conversion and QoS for the package's topics: one place for msg <-> numpy.

Topics of the simulator (all stamps are sim time):

============== ============================ ===================================================
topic          type                         content
============== ============================ ===================================================
/joint_states  sensor_msgs/JointState       name, position (rad), velocity (rad/s), effort (N·m
                                            actually applied) of every actuated joint
/clock         rosgraph_msgs/Clock          sim time, every ``clock_period`` s (default 10 ms)
/base_state    nav_msgs/Odometry            pelvis pose in ``world``; twist of the pelvis in the
                                            ``pelvis`` frame (REP 105 convention)
/foot_contacts std_msgs/Float64MultiArray   2 × 9 table, rows left and right foot; columns the
                                            normal forces (N) at the six contact points (heel
                                            inner, heel outer, ball inner, ball outer, toe inner,
                                            toe outer), then the centre of pressure x, y (m,
                                            world; 0 when the foot is unloaded) and the foot's
                                            total normal force (N). It has no stamp: it belongs
                                            to the /base_state published just before it.
============== ============================ ===================================================

QoS: the simulator publishes state reliably with depth 1 so that any subscriber, best-effort
or reliable, matches; the package's own subscribers to 1 kHz streams are best-effort depth 1
(latest value wins).
"""

from __future__ import annotations

import array

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Quaternion
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from humanoid_primitives.core.dynamics import rotation_matrix
from humanoid_primitives.core.robot_model import CONTACT_POINTS_PER_FOOT
from humanoid_primitives.core.simulator import SimState

STATE_PUBLISH_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
LATEST_VALUE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)

FOOT_CONTACT_COLUMNS = tuple(f"fz_{p}" for p in CONTACT_POINTS_PER_FOOT) + ("cop_x", "cop_y", "fz_total")


def stamp(seconds: float) -> Time:
    """builtin_interfaces/Time for ``seconds`` ≥ 0."""
    nanoseconds = int(round(seconds * 1e9))
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def seconds(time_msg: Time) -> float:
    return time_msg.sec + time_msg.nanosec * 1e-9


def float64_array(values: np.ndarray) -> array.array:
    """A float64 sequence field value; rosidl accepts ``array('d')`` without a per-element
    type check, which matters at 1 kHz."""
    return array.array("d", np.ascontiguousarray(values, dtype=np.float64).tobytes())


def joint_state_message(names: list[str], state: SimState) -> JointState:
    msg = JointState()
    msg.header.stamp = stamp(state.time_s)
    msg.name = names
    msg.position = float64_array(state.q)
    msg.velocity = float64_array(state.dq)
    msg.effort = float64_array(state.tau)
    return msg


def effort_message(names: list[str], tau: np.ndarray, time_s: float) -> JointState:
    """An /effort_commands message: ``tau`` (n,) N·m for ``names``, stamped with the time of
    the state it was computed from (the simulator measures the round trip with it)."""
    msg = JointState()
    msg.header.stamp = stamp(time_s)
    msg.name = names
    msg.effort = float64_array(tau)
    return msg


def clock_message(time_s: float) -> Clock:
    return Clock(clock=stamp(time_s))


def odometry_message(state: SimState) -> Odometry:
    msg = Odometry()
    msg.header.stamp = stamp(state.time_s)
    msg.header.frame_id = "world"
    msg.child_frame_id = "pelvis"
    p = msg.pose.pose.position
    p.x, p.y, p.z = (float(v) for v in state.base_position)
    x, y, z, w = (float(v) for v in state.base_orientation)
    msg.pose.pose.orientation = Quaternion(x=x, y=y, z=z, w=w)
    rotation = rotation_matrix(state.base_orientation)
    linear = rotation.T @ state.base_linear_velocity
    angular = rotation.T @ state.base_angular_velocity
    t = msg.twist.twist
    t.linear.x, t.linear.y, t.linear.z = (float(v) for v in linear)
    t.angular.x, t.angular.y, t.angular.z = (float(v) for v in angular)
    return msg


def foot_contact_table(state: SimState) -> np.ndarray:
    """(2, 9) table of :data:`FOOT_CONTACT_COLUMNS` for the left and right foot."""
    forces = state.contact_forces.reshape(2, len(CONTACT_POINTS_PER_FOOT))
    cop = np.nan_to_num(state.cop[:, :2], nan=0.0)
    return np.hstack([forces, cop, forces.sum(axis=1, keepdims=True)])


def foot_contacts_message(state: SimState) -> Float64MultiArray:
    table = foot_contact_table(state)
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label="foot", size=2, stride=table.size),
        MultiArrayDimension(label=",".join(FOOT_CONTACT_COLUMNS), size=table.shape[1], stride=table.shape[1]),
    ]
    msg.data = float64_array(table.ravel())
    return msg


def parse_foot_contacts(msg: Float64MultiArray) -> np.ndarray:
    """(2, 9) table from a /foot_contacts message; ValueError if the shape is wrong."""
    data = np.asarray(msg.data, dtype=float)
    if data.size != 2 * len(FOOT_CONTACT_COLUMNS):
        raise ValueError(f"/foot_contacts has {data.size} values, expected {2 * len(FOOT_CONTACT_COLUMNS)}")
    return data.reshape(2, len(FOOT_CONTACT_COLUMNS))


class StateSynchronizer:
    """Assembles one :class:`SimState` per simulator step from /joint_states and /base_state
    (matched by stamp), with the latest /foot_contacts table, for controllers that need the
    whole state. Feed every message in; :meth:`add_joint_state` and :meth:`add_base_state`
    return the state once, when both parts of the newest step are in, else None. Parts of
    older steps are dropped; a stamp more than a second older than the newest starts afresh
    (after a reset of the simulator), and so does the newest stamp sent again (a lockstep
    simulator republishes its state while it waits for a command that was lost)."""

    def __init__(self, joint_names: tuple[str, ...]) -> None:
        self.joint_names = tuple(joint_names)
        self._order: tuple[list[str], np.ndarray] | None = None
        self._time: float | None = None
        self._joints: JointState | None = None
        self._base: Odometry | None = None
        self._emitted = False
        self._contacts = np.zeros((2, len(FOOT_CONTACT_COLUMNS)))

    def _accept(self, time_s: float) -> bool:
        """Start a new step for a newer stamp, or for an older one by more than a second
        (the simulator was reset)."""
        again = time_s == self._time and self._emitted
        if self._time is None or time_s > self._time or time_s < self._time - 1.0 or again:
            self._time, self._joints, self._base, self._emitted = time_s, None, None, False
        return time_s == self._time

    def add_joint_state(self, msg: JointState) -> SimState | None:
        if self._accept(seconds(msg.header.stamp)):
            self._joints = msg
        return self._complete()

    def add_base_state(self, msg: Odometry) -> SimState | None:
        if self._accept(seconds(msg.header.stamp)):
            self._base = msg
        return self._complete()

    def add_foot_contacts(self, msg: Float64MultiArray) -> None:
        self._contacts = parse_foot_contacts(msg)

    def _complete(self) -> SimState | None:
        if self._joints is None or self._base is None or self._emitted:
            return None
        self._emitted = True
        return self._assemble(self._time, self._joints, self._base, self._contacts)

    def _assemble(self, time_s: float, joints: JointState, base: Odometry, contacts: np.ndarray) -> SimState:
        pose, twist = base.pose.pose, base.twist.twist
        orientation = np.array([pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w])
        rotation = rotation_matrix(orientation)
        cop = np.full((2, 3), np.nan)
        loaded = contacts[:, -1] > 0
        cop[loaded, :2] = contacts[loaded, 6:8]
        cop[loaded, 2] = 0.0
        order = self._reorder(list(joints.name))
        n = len(joints.name)
        if len(joints.position) != n or len(joints.velocity) != n:
            raise ValueError(f"/joint_states has {n} names but {len(joints.position)} positions, "
                             f"{len(joints.velocity)} velocities")  # fmt: skip
        q, dq = np.asarray(joints.position, float)[order], np.asarray(joints.velocity, float)[order]
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
            raise ValueError("/joint_states has non-finite positions or velocities")
        return SimState(
            time_s=time_s,
            q=q,
            dq=dq,
            tau=np.asarray(joints.effort, float)[order],
            base_position=np.array([pose.position.x, pose.position.y, pose.position.z]),
            base_orientation=orientation,
            base_linear_velocity=rotation @ np.array([twist.linear.x, twist.linear.y, twist.linear.z]),
            base_angular_velocity=rotation @ np.array([twist.angular.x, twist.angular.y, twist.angular.z]),
            contact_forces=contacts[:, :6].ravel(),
            cop=cop,
        )

    def _reorder(self, names: list[str]) -> np.ndarray:
        """Indices that put a message's joints into :attr:`joint_names` order (cached)."""
        if self._order is None or self._order[0] != names:
            position = {name: i for i, name in enumerate(names)}
            missing = [n for n in self.joint_names if n not in position]
            if missing:
                raise ValueError(f"/joint_states lacks joints {missing[:5]}")
            self._order = (names, np.array([position[n] for n in self.joint_names]))
        return self._order[1]


class LatestBaseSynchronizer(StateSynchronizer):
    """One :class:`SimState` per /joint_states message, with the latest /base_state and
    /foot_contacts however old (for a simulator that publishes those two at a lower rate,
    see its ``base_state_period``); None until a base state has arrived."""

    def add_joint_state(self, msg: JointState) -> SimState | None:
        if self._base is None:
            return None
        return self._assemble(seconds(msg.header.stamp), msg, self._base, self._contacts)

    def add_base_state(self, msg: Odometry) -> None:
        self._base = msg
