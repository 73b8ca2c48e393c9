"""Closed-form kinematics of a whole six-joint leg: the inverse (the balance reflex's leg
postures) and the forward kinematics of the ankle with its Jacobian (what the 1 kHz loop
asks of a leg; pybullet's answer to the same questions costs ten times as much). The swing
leg of the learned primitives, with the pelvis held, is
:class:`humanoid_primitives.core.chains.SwingLeg`."""

from __future__ import annotations

import math

import numpy as np

from humanoid_primitives.core.robot_model import RobotModel

WHOLE_LEG_JOINTS = ("hip_z", "hip_x", "hip_y", "knee", "ankle_y", "ankle_x")


class LegKinematics:
    """Closed-form inverse kinematics of one six-joint leg (hip yaw-roll-pitch about one
    point, knee pitch, ankle pitch-roll about one point), as for the HRP legs in Kajita et
    al., *Introduction to Humanoid Robotics* (2014), section 2.5.

    The URDF is checked for that structure when the object is built. Poses are in the world
    frame: positions (3,) m, rotations (3, 3). The ankle is the foot link's origin. Angles
    come back in :data:`WHOLE_LEG_JOINTS` order (rad, signs as in docs/robot_and_simulator.md: pitch positive
    is hip extension, knee flexion, ankle plantarflexion), with ``indices`` their positions
    in the robot's joint vector. Out-of-reach targets are clamped to the stretched leg (the
    knee at its lower limit), so the answer is always finite.
    """

    def __init__(self, model: RobotModel, side: str) -> None:
        names = [f"{side}_{j}" for j in WHOLE_LEG_JOINTS]
        self.side = side
        self.indices = np.array([model.joint_index[n] for n in names])
        origin = model.joint_origin
        between = [origin[n] for n in names[1:3] + names[5:6]]
        axes = [model.joints[i].axis for i in self.indices]
        expected = [(0, 0, 1), (1, 0, 0), (0, 1, 0), (0, 1, 0), (0, 1, 0), (1, 0, 0)]
        thigh, shank = origin[names[3]], origin[names[4]]
        joints = [model.joints[i] for i in self.indices]
        links = [model.base_link] + [joint.child for joint in joints]  # pelvis, ..., foot: one chain
        if (
            any(np.linalg.norm(v) > 1e-9 for v in between)
            or [tuple(a) for a in axes] != expected
            or np.linalg.norm(thigh[:2]) > 1e-9
            or np.linalg.norm(shank[:2]) > 1e-9
            or any(np.any(model.joint_origin_rpy[n] != 0.0) for n in names)  # no turned joint frames
            or [joint.parent for joint in joints] != links[:-1]
            or links[-1] != f"{side}_foot"
        ):
            raise ValueError(f"the {side} leg of {model.source} is not a yaw-roll-pitch / pitch / pitch-roll leg")
        self.hip_offset = origin[names[0]].copy()  # (3,) m, the hip in the pelvis frame
        self._hip_offset = self.hip_offset.tolist()
        self.thigh_m = float(-thigh[2])
        self.shank_m = float(-shank[2])
        self.knee_lower = float(model.lower_limits[self.indices[3]])
        a, b = self.thigh_m, self.shank_m
        self._shortest_reach = abs(a - b) + 1e-6  # m, hip to ankle
        self._longest_reach = math.sqrt(a * a + b * b + 2 * a * b * math.cos(self.knee_lower))

    def solve(
        self, pelvis_position, pelvis_rotation: np.ndarray, ankle_position, foot_rotation: np.ndarray
    ) -> np.ndarray:
        """(6,) rad that put the ankle at ``ankle_position`` with the foot turned
        ``foot_rotation``, the pelvis at ``pelvis_position`` turned ``pelvis_rotation``.
        (Scalar work in :mod:`math`: the balance reflex solves two legs every tick.)"""
        hip = np.asarray(pelvis_position, float) + pelvis_rotation @ self.hip_offset
        rx, ry, rz = (foot_rotation.T @ (hip - np.asarray(ankle_position, float))).tolist()  # hip from the ankle
        a, b = self.thigh_m, self.shank_m
        reach = min(max(math.sqrt(rx * rx + ry * ry + rz * rz), self._shortest_reach), self._longest_reach)
        knee = math.acos(min(max((reach * reach - a * a - b * b) / (2 * a * b), -1.0), 1.0))
        alpha = math.asin(min(max(a * math.sin(knee) / reach, -1.0), 1.0))
        ankle_x = math.atan2(ry, rz)
        ankle_y = -math.atan2(rx, ((rz > 0) - (rz < 0)) * math.hypot(ry, rz)) - alpha
        # The hip's rotation is (pelvis⁻¹ · foot) · Rx(φ) · Ry(θ); only five of its entries are needed.
        m = (pelvis_rotation.T @ foot_rotation).tolist()
        phi, theta = -ankle_x, -(knee + ankle_y)
        cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
        h01 = m[0][1] * cf + m[0][2] * sf
        h11 = m[1][1] * cf + m[1][2] * sf
        h21 = m[2][1] * cf + m[2][2] * sf
        h20 = m[2][0] * ct + (m[2][1] * sf - m[2][2] * cf) * st
        h22 = m[2][0] * st - (m[2][1] * sf - m[2][2] * cf) * ct
        hip_z = math.atan2(-h01, h11)
        hip_x = math.atan2(h21, -h01 * math.sin(hip_z) + h11 * math.cos(hip_z))
        hip_y = math.atan2(-h20, h22)
        return np.array([hip_z, hip_x, hip_y, knee, ankle_y, ankle_x])

    def ankle(self, q_leg, pelvis_position=(0.0, 0.0, 0.0), pelvis_rotation: np.ndarray | None = None) -> np.ndarray:
        """(3,) m: the ankle for the leg's angles ``q_leg`` (6,) rad (:data:`WHOLE_LEG_JOINTS`
        order) with the pelvis at ``pelvis_position`` turned ``pelvis_rotation`` (default
        upright)."""
        return np.array(self._chain(q_leg, pelvis_position, pelvis_rotation)[0])

    def ankle_jacobian(
        self, q_leg, pelvis_position=(0.0, 0.0, 0.0), pelvis_rotation: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """The ankle (3,) m, as :meth:`ankle`, and its Jacobian (3, 6) m/rad: the ankle's
        velocity per unit speed of each of the leg's joints, the pelvis still (the ankle
        joints' columns are zero: they turn about the ankle)."""
        ankle, hip, knee_point, (yaw_axis, roll_axis, pitch_axis) = self._chain(q_leg, pelvis_position, pelvis_rotation)
        from_hip, from_knee = _sum(1.0, ankle, -1.0, hip), _sum(1.0, ankle, -1.0, knee_point)
        jacobian = np.zeros((3, 6))
        jacobian[:, :4] = np.array([_cross(yaw_axis, from_hip), _cross(roll_axis, from_hip),
                                    _cross(pitch_axis, from_hip), _cross(pitch_axis, from_knee)]).T  # fmt: skip
        return np.array(ankle), jacobian

    def _chain(self, q_leg, pelvis_position, pelvis_rotation: np.ndarray | None) -> tuple:
        """The forward kinematics down to the ankle, as 3-vectors in lists (scalar work, as in
        :meth:`solve`): the ankle, the hip, the knee, and the hip's yaw, roll and pitch axes
        (the knee turns about the pitch axis too)."""
        hz, hx, hy, knee = (float(angle) for angle in q_leg[:4])
        pelvis = np.eye(3) if pelvis_rotation is None else np.asarray(pelvis_rotation, float)
        x, y, z = pelvis.T.tolist()  # the pelvis's axes
        # each joint's frame as its three axes: about z, then x, then y (hip), then y (knee)
        c, s = math.cos(hz), math.sin(hz)
        roll_axis, y1 = _sum(c, x, s, y), _sum(-s, x, c, y)
        c, s = math.cos(hx), math.sin(hx)
        pitch_axis, z2 = _sum(c, y1, s, z), _sum(-s, y1, c, z)
        c, s = math.cos(hy), math.sin(hy)
        x3, z3 = _sum(c, roll_axis, -s, z2), _sum(s, roll_axis, c, z2)
        c, s = math.cos(knee), math.sin(knee)
        shank_axis = _sum(s, x3, c, z3)
        ox, oy, oz = self._hip_offset
        px, py, pz = (float(v) for v in pelvis_position)
        hip = [px + ox * x[0] + oy * y[0] + oz * z[0], py + ox * x[1] + oy * y[1] + oz * z[1],
               pz + ox * x[2] + oy * y[2] + oz * z[2]]  # fmt: skip
        knee_point = _sum(1.0, hip, -self.thigh_m, z3)
        ankle = _sum(1.0, knee_point, -self.shank_m, shank_axis)
        return ankle, hip, knee_point, (z, roll_axis, pitch_axis)


def _sum(a: float, u: list[float], b: float, v: list[float]) -> list[float]:
    """a u + b v for two 3-vectors as lists."""
    return [a * u[0] + b * v[0], a * u[1] + b * v[1], a * u[2] + b * v[2]]


def _cross(a: list[float], b: list[float]) -> list[float]:
    """a × b for two 3-vectors as lists."""
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
