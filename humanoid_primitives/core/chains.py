"""The joint chains the learned primitives drive, with the pelvis held (the paper's data
generation setup), behind one interface for the dataset, the closed-loop evaluation and
the executor.

A chain has a few joints and a *task point* whose motion a primitive's intensity sets:

* :class:`SwingLeg` (leg bending, leg stretching): hip about
  x, hip about y, knee; the task point is the ankle (m, in the pelvis frame), inputs
  ``[I, S, v_ankle (3), q (3), q̇ (3)]``.
* :class:`TrunkLean` (inclination, the trunk's part of it): the spine's lumbar pitch joint,
  which leans the whole upper body (the spine's other joints hold their posture); the task
  point is the upper body's lean (rad: the inclination's target is a lean, not a place),
  inputs ``[I, S, lean, lean rate]``.

The data are generated with the pelvis held upright and still, so the pelvis frame is an
inertial one there. A chain's ``training_frame(q, dq, state)`` gives the joint vectors as
the model saw them: for a leg the joint angles themselves; for the trunk the lumbar angle
plus the pelvis's pitch (and rates), i.e. the upper body's lean in the world, which is what
its torque depends on (its weight's moment) and what it should damp. Fed the relative angle
on the ground, the learned damping (about 58 N·m·s/rad, the upper body's 4.5 kg·m² on a
held pelvis) acted on a joint whose effective inertia on the free pelvis is 0.028 kg·m²:
beyond the bound of an explicit 1 ms step, the lumbar chattered at about 110 Hz.

Both (on :class:`HeldPelvisChain`) expose ``joint_names``, ``indices``, ``lower``, ``upper``
(rad), ``full(q)`` (the whole posture), ``task_position(q)``
(n,), ``jacobian(q)`` (n, n), ``torques(q, dq, ddq)`` (n,) N·m by inverse dynamics,
``inputs(intensity, speed, q, dq, velocity[, out])`` (the model's input vector), ``valid(q,
min_knee)``, ``training_frame(q, dq, state)`` and the class attributes ``JOINTS``,
``SIDED``, ``TASK`` (the name of the task point), ``TASK_UNIT``, ``INPUT_NAMES``,
``OUTPUT_NAMES``, ``MIRROR_Q`` and ``MIRROR_TASK`` (the signs that map the trained side's
vectors onto the other side).
"""

from __future__ import annotations

import numpy as np

from humanoid_primitives.core.dynamics import RigidBodyDynamics, rotation_matrix
from humanoid_primitives.core.primitives import PrimitiveLibrary
from humanoid_primitives.core.robot_model import RobotModel
from humanoid_primitives.core.svr_model import LEARNED_PRIMITIVES

LEG_JOINTS = ("hip_x", "hip_y", "knee")
TRUNK_JOINTS = ("lumbar_y",)


class HeldPelvisChain:
    """A chain's joints ``joint_names`` on a fixed-base model (the pelvis held).
    ``posture``: (n_joints,) rad, the angles of every other joint, held still; chain
    vectors are (n,) in ``joint_names`` order (rad, rad/s, rad/s²)."""

    def __init__(
        self,
        model: RobotModel,
        joint_names: tuple[str, ...],
        posture: np.ndarray | None = None,
        dynamics: RigidBodyDynamics | None = None,
    ) -> None:
        self.model = model
        self.joint_names = joint_names
        self.indices = np.array([model.joint_index[n] for n in joint_names])
        self.posture = model.standing_posture() if posture is None else np.asarray(posture, float).copy()
        self.lower = model.lower_limits[self.indices]
        self.upper = model.upper_limits[self.indices]
        if dynamics is not None and not dynamics.fixed_base:
            raise ValueError(f"{type(self).__name__} needs a fixed-base dynamics model (the pelvis held)")
        self._owns_dynamics = dynamics is None
        self.dynamics = RigidBodyDynamics(model, fixed_base=True) if dynamics is None else dynamics

    def full(self, q: np.ndarray) -> np.ndarray:
        """(n_joints,) rad: the posture with the chain at ``q``."""
        full = self.posture.copy()
        full[self.indices] = q
        return full

    def torques(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """(n,) N·m at the chain's joints that realize the motion (inverse dynamics, paper
        eq. 3; with the pelvis held and the chain in the air there is no contact term)."""
        n = self.model.n_joints
        dq_full, ddq_full = np.zeros(n), np.zeros(n)
        dq_full[self.indices], ddq_full[self.indices] = dq, ddq
        return self.dynamics.inverse_dynamics(self.full(q), dq_full, ddq_full)[6 + self.indices]

    def close(self) -> None:
        if self._owns_dynamics:
            self.dynamics.close()


class SwingLeg(HeldPelvisChain):
    """One leg's hip about x, hip about y and knee (:data:`LEG_JOINTS`); the task point is
    the ankle (the origin of the foot link), positions in the pelvis frame (m)."""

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
        super().__init__(model, tuple(f"{side}_{j}" for j in LEG_JOINTS), posture, dynamics)
        self.side = side
        self.ankle_link = f"{side}_foot"

    def ankle_position(self, q_leg: np.ndarray) -> np.ndarray:
        """(3,) m: the ankle in the pelvis frame."""
        return self.dynamics.link_pose(self.ankle_link, self.full(q_leg))[0]

    task_position = ankle_position

    def jacobian(self, q_leg: np.ndarray) -> np.ndarray:
        """(3, 3): d(ankle position) / d(q_leg)."""
        full = self.dynamics.point_jacobian(self.ankle_link, self.full(q_leg))
        return full[:3, 6 + self.indices]

    @staticmethod
    def inputs(intensity: float, speed: float, q_leg: np.ndarray, dq_leg: np.ndarray, velocity: np.ndarray,
               out: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
        """(11,) ``[I, S, v_ankle (3), q_leg (3), q̇_leg (3)]``; ``velocity`` = J q̇ (m/s);
        written into ``out`` when given (the executor's buffer)."""
        return np.concatenate([[intensity, speed], velocity, q_leg, dq_leg], out=out)

    def valid(self, q_leg: np.ndarray, min_knee: float) -> bool:
        """Within the joint range and the knee bent at least ``min_knee`` rad (a straighter
        knee makes the Jacobian singular)."""
        return bool(q_leg[2] >= min_knee and np.all(q_leg >= self.lower) and np.all(q_leg <= self.upper))

    @staticmethod
    def training_frame(q_leg: np.ndarray, dq_leg: np.ndarray, state) -> tuple[np.ndarray, np.ndarray]:
        """The leg's joint vectors as the model saw them: unchanged (the swing leg's
        state relative to the pelvis)."""
        return q_leg, dq_leg


class TrunkLean(HeldPelvisChain):
    """The spine's lumbar pitch joint (:data:`TRUNK_JOINTS`); the task point is its angle
    (q, rad), so the Jacobian is the identity. Vectors are (1,).

    (The spine's three pitch joints as one chain, the task point their angles, was tried:
    the upper two carry so little inertia that the SVR's ε = 0.1 N·m tube is several
    degrees of their attractor, and in closed loop they drifted to their limits.)"""

    JOINTS = TRUNK_JOINTS
    SIDED = False
    TASK = "trunk"
    TASK_UNIT = "rad"
    INPUT_NAMES = ("intensity", "speed", "lean", "lean_rate")  # the upper body's, in the world (training_frame)
    OUTPUT_NAMES = tuple(f"tau_{j}" for j in TRUNK_JOINTS)
    MIRROR_Q = np.ones(1)  # a pitch joint on the body's plane of symmetry: nothing to mirror
    MIRROR_TASK = np.ones(1)

    def __init__(
        self,
        model: RobotModel,
        side: str | None = None,
        posture: np.ndarray | None = None,
        dynamics: RigidBodyDynamics | None = None,
    ) -> None:
        if side is not None:
            raise ValueError(f"the trunk has no side, got {side!r}")
        super().__init__(model, TRUNK_JOINTS, posture, dynamics)
        self.side = None

    def task_position(self, q: np.ndarray) -> np.ndarray:
        return np.array(q, dtype=float)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        return np.eye(1)

    @staticmethod
    def inputs(intensity: float, speed: float, q: np.ndarray, dq: np.ndarray, velocity: np.ndarray,
               out: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
        """(4,) ``[I, S, q, q̇]`` (``velocity`` is q̇ itself here); into ``out`` when given."""
        return np.concatenate([[intensity, speed], q, dq], out=out)

    def valid(self, q: np.ndarray, min_knee: float) -> bool:
        return bool(np.all(q >= self.lower) and np.all(q <= self.upper))

    @staticmethod
    def training_frame(q: np.ndarray, dq: np.ndarray, state) -> tuple[np.ndarray, np.ndarray]:
        """The upper body's lean (1,) rad and its rate (1,) rad/s in the world: the lumbar
        angle plus the pelvis's pitch (its rotation about its own y axis: the ZYX Euler
        pitch, and the angular velocity along that axis). With the pelvis held upright, as
        in the data, that is the lumbar angle itself."""
        rotation = rotation_matrix(state.base_orientation)
        pitch = np.arctan2(-rotation[2, 0], np.hypot(rotation[2, 1], rotation[2, 2]))
        pitch_rate = float(rotation[:, 1] @ state.base_angular_velocity)
        return q + pitch, dq + pitch_rate


CHAIN_OF_PRIMITIVE = {"leg_bending": SwingLeg, "leg_stretching": SwingLeg, "inclination": TrunkLean}
assert tuple(CHAIN_OF_PRIMITIVE) == LEARNED_PRIMITIVES, "a learned primitive without its chain"


def chain_class(primitive: str) -> type:
    """The chain class a learned primitive drives (KeyError naming the known ones)."""
    try:
        return CHAIN_OF_PRIMITIVE[primitive]
    except KeyError:
        raise KeyError(f"no learned primitive {primitive!r}; learned: {', '.join(LEARNED_PRIMITIVES)}") from None


def primitive_target(chain, library: PrimitiveLibrary, intensity: float, reference, primitive: str) -> np.ndarray:
    """(n,) the task-point target of a learned primitive at ``intensity``: where the
    library's ``primitive`` at that intensity takes the chain from the ``reference``
    posture of its joints (n,) rad. A larger bending puts the ankle higher (and further
    forward); a larger stretching, from the bent leg, further forward and lower; a larger
    inclination leans the trunk further forward."""
    amplitudes = library[primitive].amplitudes(chain.model, chain.side)[chain.indices]
    return chain.task_position(np.asarray(reference, float) + intensity * amplitudes)
