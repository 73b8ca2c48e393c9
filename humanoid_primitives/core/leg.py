"""Kinematics and dynamics of one swing leg with the pelvis held (the learned leg-bending
primitive's model, paper section IV).

The leg-bending primitive drives three joints — hip about x, hip about y, knee — and moves
the ankle (the origin of the foot link) along a straight line to a target set by the
bending intensity. Every other joint keeps the posture it is given. The pelvis is held
(a fixed-base copy of the robot), as in the paper's data generation.
"""

from __future__ import annotations

import numpy as np

from humanoid_primitives.core.dynamics import RigidBodyDynamics
from humanoid_primitives.core.primitives import PrimitiveLibrary
from humanoid_primitives.core.robot_model import RobotModel

LEG_JOINTS = ("hip_x", "hip_y", "knee")


class SwingLeg:
    """One leg's learned joints on a fixed-base model.

    ``posture``: (n_joints,) rad, the angles of all other joints. Leg vectors ``q_leg``,
    ``dq_leg``, ``ddq_leg`` are (3,) in :data:`LEG_JOINTS` order (rad, rad/s, rad/s²).
    Positions are in the pelvis frame (m).
    """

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

    def close(self) -> None:
        if self._owns_dynamics:
            self.dynamics.close()


def bending_target(leg: SwingLeg, library: PrimitiveLibrary, intensity: float, reference: np.ndarray) -> np.ndarray:
    """(3,) m: the ankle target of leg bending at ``intensity``: where the library's
    leg_bending primitive at that intensity takes the ankle from the ``reference`` leg
    posture (3,) rad. A larger bending puts the target higher (and further forward)."""
    amplitudes = library["leg_bending"].amplitudes(leg.model, leg.side)[leg.indices]
    return leg.ankle_position(np.asarray(reference, float) + intensity * amplitudes)
