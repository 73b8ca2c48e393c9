"""The joint chains the learned primitives drive, with the pelvis held (the paper's data
generation setup) or, for a support leg, its foot held, behind one interface for the
dataset, the closed-loop evaluation and the executor.

A chain has a few joints and a *task point* whose motion a primitive's intensity sets:

* :class:`SwingLeg` (leg bending, leg stretching): hip about
  x, hip about y, knee; the task point is the ankle (m, in the pelvis frame), inputs
  ``[I, S, v_ankle (3), q (3), q̇ (3)]``.
* :class:`TrunkLean` (inclination, the trunk's part of it): the spine's lumbar pitch joint,
  which leans the whole upper body (the spine's other joints hold their posture); the task
  point is the upper body's lean (rad: the inclination's target is a lean, not a place),
  inputs ``[I, S, lean, lean rate]``.
* :class:`SupportLeg` (support-leg stretching): one leg's ankle pitch, knee and hip pitch
  with that foot held flat on the ground (the robot :meth:`~RobotModel.rooted_at` the
  foot, which carries the whole body: single support); the task point is the hip, ``[x,
  z, pitch]``: the hip joint centre forward of and above the ankle (m) and the pelvis's
  pitch (rad), inputs ``[I, S, v_hip_x, v_hip_z, pitch rate, q (3), q̇ (3)]``. Trained and
  evaluated with its foot held; in the walk as the executor's ``support_model`` (the
  static gait's single support with ``learned_support``, off by default: there its torques
  chatter; otherwise the balance reflex places the support legs).

The data are generated with the pelvis (or the support foot) held still, so its frame is
an inertial one there. A chain's ``training_frame(q, dq, state)`` gives the joint vectors as
the model saw them: for a leg the joint angles themselves; for the trunk the lumbar angle
plus the pelvis's pitch (and rates), i.e. the upper body's lean in the world, which is what
its torque depends on (its weight's moment) and what it should damp. Fed the relative angle
on the ground, the learned damping (about 58 N·m·s/rad, the upper body's 4.5 kg·m² on a
held pelvis) acted on a joint whose effective inertia on the free pelvis is 0.028 kg·m²:
beyond the bound of an explicit 1 ms step, the lumbar chattered at about 110 Hz. Even in
the world frame, that damping (62-91 N·m·s/rad at the static walk's held lean) is more than
the free trunk and pelvis carry with a tick of delay between state and torque, so the
trunk's rate input is low-passed (:class:`RateFilter`, ``RATE_FILTER_S``).

All (on :class:`HeldChain`) expose ``joint_names``, ``indices``, ``lower``, ``upper``
(rad), ``held_link`` (the link bolted to the world), ``posture`` (the whole body's, the
other joints held there), ``full(q)`` (the whole posture), ``task_position(q)`` (n,),
``task_error(reached, target)`` (in ``TASK_UNIT``), ``jacobian(q)`` (n, n), ``torques(q,
dq, ddq)`` (n,) N·m by inverse dynamics, ``inputs(intensity, speed, q, dq, velocity[,
out])`` (the model's input vector), ``valid(q, min_knee)``, ``training_frame(q, dq,
state)`` and the class attributes ``JOINTS``, ``SIDED``, ``TASK`` (the name of the task
point), ``TASK_UNIT``, ``PLANE`` (the task components a figure plots against each other,
with their labels; None: the task against time), ``INPUT_NAMES``, ``OUTPUT_NAMES``,
``MIRROR_Q`` and ``MIRROR_TASK`` (the signs that map the trained side's vectors onto the
other side) and ``RATE_FILTER_S`` (the time constant of the low-pass its rate inputs get
before the model sees them, in the executor's :class:`~humanoid_primitives.core.learned.LearnedPrimitive`
and in the closed-loop evaluation alike; 0: none, as for the support leg, whose learned
model the executor evaluates unfiltered).
"""

from __future__ import annotations

import numpy as np

from humanoid_primitives.core.dynamics import RigidBodyDynamics, rotation_matrix
from humanoid_primitives.core.leg import LegKinematics
from humanoid_primitives.core.primitives import PrimitiveLibrary
from humanoid_primitives.core.robot_model import RobotModel, other_side
from humanoid_primitives.core.simulator import GRAVITY_MPS2
from humanoid_primitives.core.svr_model import TRAINED_PRIMITIVES

LEG_JOINTS = ("hip_x", "hip_y", "knee")
TRUNK_JOINTS = ("lumbar_y",)
SUPPORT_JOINTS = ("ankle_y", "knee", "hip_y")  # from the held foot up
# The other leg while a support leg is learned: bent, its foot well off the ground (the
# joint angles of leg_bending at intensity 1 from the walk's crouch)
LIFTED_LEG = {"hip_y": -0.75, "knee": 1.3, "ankle_y": -0.55}
SPINE_PITCH_JOINTS = ("lumbar_y", "thoracolumbar_y", "midthoracic_y")
SOLE_MARGIN_M = 0.01  # a support leg's centre of pressure at least this far inside its sole
# a support leg's movements start with the pelvis's pitch in this range (rad; negative: tilted back)
START_PITCH_RANGE_RAD = (-0.10, 0.15)
RATE_FILTER_GAP_S = 0.02  # s: a rate filter sampled after a longer pause starts again from the raw rates


class RateFilter:
    """A first-order low-pass of a chain's rate inputs (its ``training_frame`` q̇), time
    constant ``time_constant_s`` (0: the rates pass unchanged), sampled at sim times ``t``
    (s). It starts again from the raw rates when time goes back (a reset) or more than
    :data:`RATE_FILTER_GAP_S` passed since the last sample (the model did not run)."""

    def __init__(self, time_constant_s: float) -> None:
        if not time_constant_s >= 0:
            raise ValueError(f"a rate filter's time constant must be >= 0 s, got {time_constant_s!r}")
        self.time_constant_s = float(time_constant_s)
        self._last: tuple[float, np.ndarray] | None = None  # (t, filtered rates)

    def __call__(self, t: float, rates: np.ndarray) -> np.ndarray:
        """(n,) the filtered rates at time ``t`` for the raw ``rates`` (n,)."""
        if self.time_constant_s == 0.0:
            return rates
        rates = np.asarray(rates, dtype=float)
        if self._last is not None and t == self._last[0]:  # asked again for the same sample
            return self._last[1].copy()
        if self._last is not None and 0.0 < t - self._last[0] <= RATE_FILTER_GAP_S:
            dt = t - self._last[0]
            rates = self._last[1] + dt / (self.time_constant_s + dt) * (rates - self._last[1])
        self._last = (t, rates.copy())
        return rates


class HeldChain:
    """A chain's joints ``joint_names`` on a fixed-base model (its root link held: the
    pelvis, or a foot of a model rooted there). ``posture``: (n_joints,) rad, the angles of
    every other joint, held still; chain vectors are (n,) in ``joint_names`` order (rad,
    rad/s, rad/s²)."""

    PLANE: tuple | None = None
    RATE_FILTER_S = 0.0  # s: no low-pass on the rate inputs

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
            raise ValueError(f"{type(self).__name__} needs a fixed-base dynamics model (its root held)")
        self._owns_dynamics = dynamics is None
        self.dynamics = RigidBodyDynamics(model, fixed_base=True) if dynamics is None else dynamics
        self.held_link = model.base_link
        self.effort_limits = model.effort_limits[self.indices]  # (n,) N·m

    def full(self, q: np.ndarray) -> np.ndarray:
        """(n_joints,) rad: the posture with the chain at ``q``."""
        full = self.posture.copy()
        full[self.indices] = q
        return full

    def torques(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """(n,) N·m at the chain's joints that realize the motion (inverse dynamics, paper
        eq. 3; the held link takes every reaction, so there is no contact term)."""
        n = self.model.n_joints
        dq_full, ddq_full = np.zeros(n), np.zeros(n)
        dq_full[self.indices], ddq_full[self.indices] = dq, ddq
        return self.dynamics.inverse_dynamics(self.full(q), dq_full, ddq_full)[6 + self.indices]

    def accelerations(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """(n,) rad/s² of the chain's joints under torques ``tau`` (n,) N·m, the other
        joints held still (forward dynamics: the chain's block of the inertia matrix
        against ``tau`` less the gravity, Coriolis and centrifugal torques)."""
        inertia = self.dynamics.mass_matrix(self.full(q))[np.ix_(6 + self.indices, 6 + self.indices)]
        return np.linalg.solve(inertia, np.asarray(tau, float) - self.torques(q, dq, np.zeros(len(q))))

    def limited(self, tau: np.ndarray) -> np.ndarray:
        """(n,) N·m: ``tau`` with each torque saturated at its joint's effort limit, as
        the motors (and the simulator) apply it."""
        return np.clip(tau, -self.effort_limits, self.effort_limits)

    def task_error(self, reached: np.ndarray, target: np.ndarray) -> float:
        """How far the task point ended from its target, in ``TASK_UNIT``."""
        return float(np.linalg.norm(np.asarray(reached) - target))

    def feasible(self, tau: np.ndarray, margin_m: float | None = None) -> bool:
        """Whether a sample's torques (n,) N·m, within the effort limits
        (:meth:`limited`), can be realized where the chain is used (the dataset rejects a
        movement that has one that cannot): here always (a swing leg in the air, the
        trunk on a held pelvis)."""
        return True

    def can_start(self, q: np.ndarray) -> bool:
        """Whether a movement may start still at ``q`` (n,) rad: the chain can hold it
        (its torques at rest within the effort limits and :meth:`feasible`)."""
        zeros = np.zeros(len(q))
        tau = self.torques(q, zeros, zeros)
        return bool(np.all(np.abs(tau) <= self.effort_limits)) and self.feasible(tau)

    @staticmethod
    def training_frame(q: np.ndarray, dq: np.ndarray, state) -> tuple[np.ndarray, np.ndarray]:
        """The chain's joint vectors as the model saw them: unchanged (the joints' state
        relative to the held link)."""
        return q, dq

    def model_input(
        self,
        intensity: float,
        speed: float,
        q: np.ndarray,
        dq: np.ndarray,
        state,
        rate_filter: RateFilter | None = None,
        signs: tuple[np.ndarray, np.ndarray] | None = None,
        out: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(the model's input, the task point's velocity) for the chain's joints ``q``,
        ``dq`` (n,) in ``state``: the joint vectors in the training frame, their rates through
        ``rate_filter`` (None: as they are), the velocity ``J q̇`` in this chain's own frame,
        and ``signs`` (joint, task; None: the trained side's own) mapping the input onto the
        side the model was trained on; written into ``out`` when given."""
        q, dq = self.training_frame(q, dq, state)
        if rate_filter is not None:
            dq = rate_filter(state.time_s, dq)
        velocity = self.jacobian(q) @ dq
        if signs is None:
            return self.inputs(intensity, speed, q, dq, velocity, out=out), velocity
        joint_sign, task_sign = signs
        return self.inputs(intensity, speed, joint_sign * q, joint_sign * dq, task_sign * velocity, out=out), velocity

    def close(self) -> None:
        if self._owns_dynamics:
            self.dynamics.close()


def task_space_inputs(intensity: float, speed: float, q: np.ndarray, dq: np.ndarray, velocity: np.ndarray,
                      out: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
    """(11,) a leg's model inputs ``[I, S, task velocity (3), q (3), q̇ (3)]``; ``velocity``
    = J q̇; written into ``out`` when given (the executor's buffer)."""
    return np.concatenate([[intensity, speed], velocity, q, dq], out=out)


def knee_bent_in_range(chain: HeldChain, q: np.ndarray, min_knee: float) -> bool:
    """A leg within its joint range with the knee bent at least ``min_knee`` rad (a
    straighter knee makes its Jacobian singular)."""
    knee = chain.JOINTS.index("knee")
    return bool(q[knee] >= min_knee and np.all(q >= chain.lower) and np.all(q <= chain.upper))


def pelvis_pitch(orientation) -> float:
    """rad: the pitch of an orientation quaternion (x, y, z, w): its rotation about its own
    y axis, the ZYX Euler pitch."""
    rotation = rotation_matrix(orientation)
    return float(np.arctan2(-rotation[2, 0], np.hypot(rotation[2, 1], rotation[2, 2])))


class SwingLeg(HeldChain):
    """One leg's hip about x, hip about y and knee (:data:`LEG_JOINTS`); the task point is
    the ankle (the origin of the foot link), positions in the pelvis frame (m)."""

    JOINTS = LEG_JOINTS
    SIDED = True
    TASK = "ankle"
    TASK_UNIT = "m"
    INPUT_NAMES = ("intensity", "speed", "v_ankle_x", "v_ankle_y", "v_ankle_z", "q_hip_x", "q_hip_y", "q_knee",
                   "dq_hip_x", "dq_hip_y", "dq_knee")  # fmt: skip
    OUTPUT_NAMES = ("tau_hip_x", "tau_hip_y", "tau_knee")
    PLANE = ((0, "ankle x, forward of the pelvis (m)"), (2, "ankle z, relative to the pelvis (m)"))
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
        self._leg = LegKinematics(model, side)  # its columns 1-3 are LEG_JOINTS

    def ankle_position(self, q_leg: np.ndarray) -> np.ndarray:
        """(3,) m: the ankle in the pelvis frame."""
        return self._leg.ankle(self.full(q_leg)[self._leg.indices])

    task_position = ankle_position

    def jacobian(self, q_leg: np.ndarray) -> np.ndarray:
        """(3, 3): d(ankle position) / d(q_leg) (closed form: the executor asks every tick)."""
        return self._leg.ankle_jacobian(self.full(q_leg)[self._leg.indices])[1][:, 1:4]

    inputs = staticmethod(task_space_inputs)
    valid = knee_bent_in_range


class TrunkLean(HeldChain):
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
    # s: the lean rate's low-pass. Unfiltered, with one tick of delay between state and torque
    # (in-process, four static walks of 8 half-steps), the held lean's torque chattered by up to
    # 120-130 N·m a tick in single support (the walks' torque steps p99 111-150 N·m) and the learned
    # share of the torque went from 4 % to 19-21 %; filtered over 5 ms, p99 4-8 N·m and 3-4 % learned
    # (with a 2 ms time constant the lumbar still 14 N·m a tick); without delay three of the walks went
    # as far as unfiltered, to the centimetre (docs/primitives.md).
    RATE_FILTER_S = 0.005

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
        pitch = pelvis_pitch(state.base_orientation)
        pitch_rate = float(rotation_matrix(state.base_orientation)[:, 1] @ state.base_angular_velocity)
        return q + pitch, dq + pitch_rate


class SupportLeg(HeldChain):
    """One leg's ankle pitch, knee and hip pitch (:data:`SUPPORT_JOINTS`, from the foot up)
    with its foot held flat on the ground: the robot rooted at that foot, which carries the
    whole body (single support). The task point is the hip, ``[x, z, pitch]`` in the foot
    frame (its origin the ankle): the hip joint centre (the rooted model's pelvis frame)
    forward and up (m), and the pelvis's pitch (rad). The rest of the body is carried
    still: the other leg lifted (:data:`LIFTED_LEG`), the spine and arms in the standing
    posture. ``task_error`` is the hip centre's distance (m); the pitch's shows in the
    evaluation's residuals."""

    JOINTS = SUPPORT_JOINTS
    SIDED = True
    TASK = "hip"
    TASK_UNIT = "m"  # the error's: the hip centre's distance (the pitch is in rad)
    PLANE = ((0, "hip x, forward of the ankle (m)"), (1, "hip z, above the ankle (m)"))
    INPUT_NAMES = ("intensity", "speed", "v_hip_x", "v_hip_z", "pitch_rate", "q_ankle_y", "q_knee", "q_hip_y",
                   "dq_ankle_y", "dq_knee", "dq_hip_y")  # fmt: skip
    OUTPUT_NAMES = ("tau_ankle_y", "tau_knee", "tau_hip_y")
    MIRROR_Q = np.ones(3)  # pitch joints: the same on both sides
    MIRROR_TASK = np.ones(3)  # forward, up and pitch: the same on both sides
    _TASK_ROWS = [0, 2, 4]  # of a point Jacobian: linear x, linear z, angular y

    def __init__(
        self,
        model: RobotModel,
        side: str,
        posture: np.ndarray | None = None,
        dynamics: RigidBodyDynamics | None = None,
    ) -> None:
        foot = f"{side}_foot"
        if dynamics is not None and dynamics.model.base_link != foot:
            raise ValueError(f"a {side} support leg needs the robot rooted at {foot}, got {dynamics.model.base_link}")
        rooted = model.rooted_at(foot) if dynamics is None else dynamics.model
        lean = posture is None
        if lean:
            other = other_side(side)
            posture = model.standing_posture()
            for joint, angle in LIFTED_LEG.items():
                posture[model.joint_index[f"{other}_{joint}"]] = angle
        super().__init__(rooted, tuple(f"{side}_{j}" for j in SUPPORT_JOINTS), posture, dynamics)
        self.side = side
        self._spine = np.array([rooted.joint_index[joint] for joint in SPINE_PITCH_JOINTS])
        if lean:
            self._lean_over_the_foot()
        sole = [offset[0] for _, parent, offset in rooted.contact_points if parent == foot]
        self.sole_x = (min(sole), max(sole))  # m: the heel's and the ball's contact points forward of the ankle

    def _lean_over_the_foot(self) -> None:
        """Roll the body over the foot, as single support has it: the hip's and the
        ankle's roll by opposite angles (the pelvis stays level) so that the centre of
        mass is above the ankle sideways, in the posture's own leg angles (the centre of
        mass's sideways place hardly depends on the pitch joints). Without it the ankle's
        roll would carry the body's whole sideways moment, more than its effort limit."""
        hip_x, ankle_x = (self.model.joint_index[f"{self.side}_{joint}"] for joint in ("hip_x", "ankle_x"))

        def sideways(roll: float) -> float:
            posture = self.posture.copy()
            posture[hip_x], posture[ankle_x] = roll, -roll
            return float(self.dynamics.center_of_mass(posture, (0, 0, 0), (0, 0, 0, 1))[1])

        roll, step = 0.0, 0.01
        for _ in range(3):  # secant steps: sideways(roll) is nearly linear
            offset = sideways(roll)
            roll -= offset * step / (sideways(roll + step) - offset)
        self.posture[hip_x], self.posture[ankle_x] = roll, -roll

    def task_position(self, q: np.ndarray) -> np.ndarray:
        """(3,) the hip centre's x, z (m) and the pelvis's pitch (rad), in the foot frame."""
        position, orientation = self.dynamics.link_pose("pelvis", self.full(q))
        return np.array([position[0], position[2], pelvis_pitch(orientation)])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """(3, 3): d(task point) / d(q)."""
        full = self.dynamics.point_jacobian("pelvis", self.full(q))
        return full[self._TASK_ROWS][:, 6 + self.indices]

    def task_error(self, reached: np.ndarray, target: np.ndarray) -> float:
        return float(np.linalg.norm(np.asarray(reached)[:2] - target[:2]))

    def training_frame(self, q: np.ndarray, dq: np.ndarray, state) -> tuple[np.ndarray, np.ndarray]:
        """The leg's joint vectors as the model saw them: the hip's angle (and rate) less
        the spine's pitch joints' bend from the posture, so that the pitch the model
        feeds back is the upper body's, as in the data (the spine held straight there:
        the same). Fed the pelvis's own pitch, the learned hip damping (sized for the
        whole upper body) met the pelvis alone, 0.06 kg·m² on the spine's compliant hold,
        and the hip chattered at 500 Hz."""
        bend = float(np.sum(state.q[self._spine] - self.posture[self._spine]))
        bend_rate = float(np.sum(state.dq[self._spine]))
        hip = SUPPORT_JOINTS.index("hip_y")
        q, dq = np.array(q, dtype=float), np.array(dq, dtype=float)
        q[hip] -= bend
        dq[hip] -= bend_rate
        return q, dq

    def feasible(self, tau: np.ndarray, margin_m: float | None = None) -> bool:
        """Within the joints' effort limits, and the foot could carry it standing free:
        the centre of pressure the ankle's torque asks for, ``tau_ankle / (m g)`` forward
        of the ankle, at least ``margin_m`` (default :data:`SOLE_MARGIN_M`) inside the
        sole's heel and ball. An approximation: the body's weight is taken as the vertical
        load and the horizontal ground force's moment about the ankle (its height above
        the sole times the force) is left out; on four movements of the data the two
        together moved the pressure by up to 1.15 cm, about the margin."""
        low, high = self._ankle_band(SOLE_MARGIN_M if margin_m is None else margin_m)
        return bool(low <= tau[0] <= high and np.all(np.abs(tau) <= self.effort_limits))

    def carried(self, tau: np.ndarray) -> np.ndarray:
        """(3,) N·m: ``tau`` limited to what the foot carries, as :meth:`feasible` (without
        its margin) estimates it: every torque to its effort limit, the ankle's to the
        pressure at the heel or the ball (a saturated centre of pressure)."""
        limited = self.limited(tau)
        limited[0] = np.clip(limited[0], *self._ankle_band(0.0))
        return limited

    def _ankle_band(self, margin_m: float) -> tuple[float, float]:
        """N·m: the ankle torques whose pressure, ``tau_ankle / (m g)`` forward of the
        ankle, is at least ``margin_m`` inside the sole's heel and ball."""
        weight = self.model.total_mass * GRAVITY_MPS2
        heel, ball = self.sole_x
        return (heel + margin_m) * weight, (ball - margin_m) * weight

    def can_start(self, q: np.ndarray) -> bool:
        """Held still by the foot (:meth:`feasible`), with the pelvis's pitch in
        :data:`START_PITCH_RANGE_RAD`, near level as a support leg's starts in a walk.
        Tilted further back, the foot can hold few movements (their pressure goes behind
        the heel) and the model learned little. Drawn from the joint ranges alone, 11 of
        the 23 closed-loop trials (of 200) that started tilted back 0.15-0.35 rad fell
        about the held foot; with ±0.15 rad, 8 of the 20 that started
        0.10-0.15 rad back fell, none of the other 180 (2 ended more than 1 cm off)."""
        low, high = START_PITCH_RANGE_RAD
        return low <= self.task_position(q)[2] <= high and super().can_start(q)

    inputs = staticmethod(task_space_inputs)
    valid = knee_bent_in_range


CHAIN_OF_PRIMITIVE = {
    "leg_bending": SwingLeg,
    "leg_stretching": SwingLeg,
    "inclination": TrunkLean,
    "support_stretching": SupportLeg,
}
assert tuple(CHAIN_OF_PRIMITIVE) == TRAINED_PRIMITIVES, "a learned primitive without its chain"


def chain_class(primitive: str) -> type:
    """The chain class a learned primitive drives (KeyError naming the known ones)."""
    try:
        return CHAIN_OF_PRIMITIVE[primitive]
    except KeyError:
        raise KeyError(f"no learned primitive {primitive!r}; learned: {', '.join(TRAINED_PRIMITIVES)}") from None


def primitive_target(chain, library: PrimitiveLibrary, intensity: float, reference, primitive: str) -> np.ndarray:
    """(n,) the task-point target of a learned primitive at ``intensity``: where the
    library's ``primitive`` at that intensity takes the chain from the ``reference``
    posture of its joints (n,) rad. A larger bending puts the ankle higher (and further
    forward); a larger stretching, from the bent leg, further forward and lower; a larger
    inclination leans the trunk further forward."""
    amplitudes = library[primitive].amplitudes(chain.model, chain.side)[chain.indices]
    return chain.task_position(np.asarray(reference, float) + intensity * amplitudes)
