"""Closed-form inverse kinematics of a whole six-joint leg (the balance reflex's leg
postures). The swing leg of the learned primitives, with the pelvis held, is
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
        if (
            any(np.linalg.norm(v) > 1e-9 for v in between)
            or [tuple(a) for a in axes] != expected
            or np.linalg.norm(thigh[:2]) > 1e-9
            or np.linalg.norm(shank[:2]) > 1e-9
        ):
            raise ValueError(f"the {side} leg of {model.source} is not a yaw-roll-pitch / pitch / pitch-roll leg")
        self.hip_offset = origin[names[0]].copy()  # (3,) m, the hip in the pelvis frame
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
