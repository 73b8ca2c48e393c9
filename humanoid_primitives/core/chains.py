"""The joint chains the learned primitives drive, with the pelvis held (the paper's data
generation setup), behind one interface for the dataset, the closed-loop evaluation and
the executor.

A chain has a few joints and a *task point* whose motion a primitive's intensity sets:

* :class:`~humanoid_primitives.core.leg.SwingLeg` (leg bending, leg stretching): hip about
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

Both expose ``joint_names``, ``indices``, ``lower``, ``upper`` (rad), ``task_position(q)``
(n,), ``jacobian(q)`` (n, n), ``torques(q, dq, ddq)`` (n,) N·m by inverse dynamics,
``inputs(intensity, speed, q, dq, velocity)`` (the model's input vector), ``valid(q,
min_knee)``, ``training_frame(q, dq, state)`` and the class attributes ``JOINTS``,
``SIDED``, ``TASK`` (the name of the task point), ``TASK_UNIT``, ``INPUT_NAMES``,
``OUTPUT_NAMES``, ``MIRROR_Q`` and ``MIRROR_TASK`` (the signs that map the trained side's
vectors onto the other side).
"""

from __future__ import annotations

import numpy as np

from humanoid_primitives.core.dynamics import RigidBodyDynamics, rotation_matrix
from humanoid_primitives.core.leg import SwingLeg
from humanoid_primitives.core.primitives import PrimitiveLibrary
from humanoid_primitives.core.robot_model import RobotModel
from humanoid_primitives.core.svr_model import LEARNED_PRIMITIVES

TRUNK_JOINTS = ("lumbar_y",)


class TrunkLean:
    """The spine's lumbar pitch joint on a fixed-base model; the task point is its angle
    (q, rad), so the Jacobian is the identity. ``posture``: (n_joints,) rad, every other
    joint (held still in the inverse dynamics). Vectors are (1,).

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
        self.model = model
        self.side = None
        self.joint_names = TRUNK_JOINTS
        self.indices = np.array([model.joint_index[n] for n in TRUNK_JOINTS])
        self.posture = model.standing_posture() if posture is None else np.asarray(posture, float).copy()
        self.lower = model.lower_limits[self.indices]
        self.upper = model.upper_limits[self.indices]
        if dynamics is not None and not dynamics.fixed_base:
            raise ValueError("TrunkLean needs a fixed-base dynamics model (the pelvis held)")
        self._owns_dynamics = dynamics is None
        self.dynamics = RigidBodyDynamics(model, fixed_base=True) if dynamics is None else dynamics

    def task_position(self, q: np.ndarray) -> np.ndarray:
        return np.array(q, dtype=float)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        return np.eye(1)

    def torques(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """(1,) N·m at the lumbar joint that realizes the motion, the pelvis held."""
        n = self.model.n_joints
        full, dq_full, ddq_full = self.posture.copy(), np.zeros(n), np.zeros(n)
        full[self.indices], dq_full[self.indices], ddq_full[self.indices] = q, dq, ddq
        return self.dynamics.inverse_dynamics(full, dq_full, ddq_full)[6 + self.indices]

    @staticmethod
    def inputs(intensity: float, speed: float, q: np.ndarray, dq: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """(4,) ``[I, S, q, q̇]`` (``velocity`` is q̇ itself here)."""
        return np.concatenate([[intensity, speed], q, dq])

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

    def close(self) -> None:
        if self._owns_dynamics:
            self.dynamics.close()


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
