"""Kinematics and dynamics of one swing leg with the pelvis held (the learned leg-bending
primitive's model, paper section IV).

The leg-bending primitive drives three joints — hip about x, hip about y, knee — and moves
the ankle (the origin of the foot link) along a straight line to a target set by the
bending intensity. Every other joint keeps the posture it is given. The pelvis is held
(a fixed-base copy of the robot), as in the paper's data generation.
"""

from __future__ import annotations

import math

import numpy as np

from humanoid_primitives.core.dynamics import RigidBodyDynamics
from humanoid_primitives.core.robot_model import RobotModel

LEG_JOINTS = ("hip_x", "hip_y", "knee")


class SwingLeg:
    """One leg's learned joints on a fixed-base model (a learned chain, see
    :mod:`humanoid_primitives.core.chains`; its task point is the ankle).

    ``posture``: (n_joints,) rad, the angles of all other joints. Leg vectors ``q_leg``,
    ``dq_leg``, ``ddq_leg`` are (3,) in :data:`LEG_JOINTS` order (rad, rad/s, rad/s²).
    Positions are in the pelvis frame (m).
    """

    JOINTS = LEG_JOINTS
    SIDED = True
    TASK = "ankle"
    TASK_UNIT = "m"
    INPUT_NAMES = ("intensity", "speed", "v_ankle_x", "v_ankle_y", "v_ankle_z", "q_hip_x", "q_hip_y", "q_knee",
                   "dq_hip_x", "dq_hip_y", "dq_knee")  # fmt: skip
    OUTPUT_NAMES = ("tau_hip_x", "tau_hip_y", "tau_knee")
    MIRROR_Q = np.array([-1.0, 1.0, 1.0])  # hip_x, hip_y, knee: roll changes sign on the other side
    MIRROR_TASK = np.array([1.0, -1.0, 1.0])  # the ankle: sideways changes sign

    def __init__(
        self,
        model: RobotModel,
        side: str,
        posture: np.ndarray | None = None,
        dynamics: RigidBodyDynamics | None = None,
    ) -> None:
        self.model = model
        self.side = side
        self.joint_names = tuple(f"{side}_{j}" for j in LEG_JOINTS)
        self.indices = np.array([model.joint_index[n] for n in self.joint_names])
        self.posture = model.standing_posture() if posture is None else np.asarray(posture, float).copy()
        self.lower = model.lower_limits[self.indices]
        self.upper = model.upper_limits[self.indices]
        if dynamics is not None and not dynamics.fixed_base:
            raise ValueError("SwingLeg needs a fixed-base dynamics model (the pelvis held)")
        self._owns_dynamics = dynamics is None
        self.dynamics = RigidBodyDynamics(model, fixed_base=True) if dynamics is None else dynamics
        self.ankle_link = f"{side}_foot"

    def full(self, q_leg: np.ndarray) -> np.ndarray:
        q = self.posture.copy()
        q[self.indices] = q_leg
        return q

    def ankle_position(self, q_leg: np.ndarray) -> np.ndarray:
        """(3,) m: the ankle in the pelvis frame."""
        return self.dynamics.link_pose(self.ankle_link, self.full(q_leg))[0]

    task_position = ankle_position

    def jacobian(self, q_leg: np.ndarray) -> np.ndarray:
        """(3, 3): d(ankle position) / d(q_leg)."""
        full = self.dynamics.point_jacobian(self.ankle_link, self.full(q_leg))
        return full[:3, 6 + self.indices]

    def torques(self, q_leg: np.ndarray, dq_leg: np.ndarray, ddq_leg: np.ndarray) -> np.ndarray:
        """(3,) N·m at the learned joints that realize the motion (inverse dynamics, paper
        eq. 3; with the pelvis held and the foot in the air there is no contact term)."""
        n = self.model.n_joints
        dq, ddq = np.zeros(n), np.zeros(n)
        dq[self.indices], ddq[self.indices] = dq_leg, ddq_leg
        return self.dynamics.inverse_dynamics(self.full(q_leg), dq, ddq)[6 + self.indices]

    @staticmethod
    def inputs(intensity: float, speed: float, q_leg: np.ndarray, dq_leg: np.ndarray, velocity: np.ndarray):
        """(11,) ``[I, S, v_ankle (3), q_leg (3), q̇_leg (3)]``; ``velocity`` = J q̇ (m/s)."""
        return np.concatenate([[intensity, speed], velocity, q_leg, dq_leg])

    def valid(self, q_leg: np.ndarray, min_knee: float) -> bool:
        """Within the joint range and the knee bent at least ``min_knee`` rad (a straighter
        knee makes the Jacobian singular)."""
        return bool(q_leg[2] >= min_knee and np.all(q_leg >= self.lower) and np.all(q_leg <= self.upper))

    @staticmethod
    def training_frame(q_leg: np.ndarray, dq_leg: np.ndarray, state) -> tuple[np.ndarray, np.ndarray]:
        """The leg's joint vectors as the model saw them: unchanged (the swing leg's
        state relative to the pelvis)."""
        return q_leg, dq_leg

    def close(self) -> None:
        if self._owns_dynamics:
            self.dynamics.close()


# ------------------------------------------------------------------ whole-leg kinematics
WHOLE_LEG_JOINTS = ("hip_z", "hip_x", "hip_y", "knee", "ankle_y", "ankle_x")


class LegKinematics:
    """Closed-form inverse kinematics of one six-joint leg (hip yaw-roll-pitch about one
    point, knee pitch, ankle pitch-roll about one point), as for the HRP legs in Kajita et
    al., *Introduction to Humanoid Robotics* (2014), section 2.5.

    The URDF is checked for that structure when the object is built. Poses are in the world
    frame: positions (3,) m, rotations (3, 3). The ankle is the foot link's origin. Angles
    come back in :data:`WHOLE_LEG_JOINTS` order (rad, signs as in the README: pitch positive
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
