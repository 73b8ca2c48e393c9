"""The balance reflex of the walk: centre-of-mass servo by contact forces, leg postures by
inverse kinematics (no rclpy here).

Every refresh, :class:`ContactForceBalance` asks the supporting feet for the ground wrench
that gives the centre of mass its wanted acceleration and keeps the pelvis upright (the
passivity-based contact-force control of Hyon, Hale and Cheng, "Full-body compliant
human-humanoid interaction", IEEE T-RO 23(5), 2007):

* wanted horizontal acceleration of the centre of mass: the target's plus
  ``ω²·(c_target − c) + 2ζω·(v_target − v)``, bounded to what friction gives;
* wanted vertical force: the weight, less a damping of the pelvis's vertical speed (the
  height itself is the posture PD's, below);
* wanted moment: PD on the pelvis attitude towards upright;
* that wrench (plus gravity's) is split into forces at the four sole corners of every
  support foot, each inside a linearized friction cone, by non-negative least squares
  (:func:`scipy.optimize.nnls`); a foot that has just touched down is loaded gradually;
* the joint torques that make the feet push so: ``τ = g_joints − Σ J_soleᵀ W_sole``.

On top, PD holds a reference posture: the legs from :class:`LegKinematics` (a support
foot flat where it stands, a swing foot along its :class:`FootPath`), every other joint
as given. The support legs' knee and ankle PD is softened so that it does not fight the
contact forces. In the static gait a swing leg also gets the computed torque of its path
(feedforward, :attr:`FootPath.computed_torque`): the leg's joint-space inertia (standing,
the pelvis held) times the joint acceleration the path asks for (the inverse kinematics
at ±:data:`SWING_FEEDFORWARD_STEP_S`, a central difference), fading out as the knee
straightens; without it the foot lagged its path and landed 1.5–2.7 cm beyond its
target. The dynamic gait's swings go without it: there it helped the short steps (I =
0.3: landings 3 mm from the foothold instead of 2 cm) but made the default 0.35 m steps
land further off (0.7–3.8 cm against 0.6–1.4 cm) and fewer pushes caught (35 of 48
against 39), docs/walk.md. The gains are bounded for explicit stability like every PD here
(:class:`PostureController`); the attitude gains are kept low because the contact
forces are refreshed only every few ticks (1000 and 100 N·m·s/rad oscillated).

:class:`WalkReflex` turns the walk primitives (weight transfer, leg bending, leg
stretching for the quasi-static walk; the dynamic step for the dynamic one) into the
targets of the reflex: where the centre of mass goes, which feet carry the robot, and the
swing foot's path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import nnls
from scipy.spatial import ConvexHull

from humanoid_primitives.core.control import PostureController
from humanoid_primitives.core.dynamics import GRAVITY_MPS2, RigidBodyDynamics, rotation_matrix, skew
from humanoid_primitives.core.leg import LegKinematics
from humanoid_primitives.core.lipm import Footstep, LipmPattern, next_foothold
from humanoid_primitives.core.primitives import dynamic_single_support_s, s_profile
from humanoid_primitives.core.robot_model import SIDES, RobotModel, other_side
from humanoid_primitives.core.simulator import SimState


@dataclass
class BalanceGains:
    """Gains of :class:`ContactForceBalance` (SI units)."""

    com_frequency: float = 6.0  # rad/s, ω of the centre-of-mass servo (5: 10 of 20 dynamic walks fell)
    com_damping_ratio: float = 1.0
    friction: float = 0.6  # friction coefficient the force split assumes (the ground's is 0.9)
    max_horizontal_share: float = 0.15  # |F_xy| ≤ this · m g
    attitude_stiffness: float = 300.0  # N·m/rad on the pelvis attitude
    attitude_damping: float = 10.0  # N·m·s/rad
    yaw_share: float = 1.0  # of the attitude gains about the vertical (0.3: the dynamic walk yawed and drifted)
    moment_weight: float = 2.0  # weight of the moment rows against the force rows in the split
    regularization: float = 0.01  # on the corner forces (N²)
    touchdown_ramp_s: float = 0.05  # a foot's load share grows over this after touchdown (0.3 outlast the
    # dynamic walk's 0.2 s of double support)
    velocity_filter: float = 0.1  # low-pass factor per refresh of the centre-of-mass velocity
    vertical_damping: float = 12.0  # 1/s: the wanted vertical force damps the pelvis's vertical speed by this
    # times the mass (2ζω of the horizontal servo; without it the body bounced ±2.4 cm at about 3 Hz in the
    # 1.4 s half-steps' single support, its feet unloading, and the 1.4 s walk fell at its closing step)
    support_pd_share: float = 0.15  # of the posture PD on a support leg's knee and ankle
    foot_press_m: float = 0.003  # a support foot's reference is this far below where it stands
    pelvis_filter: float = 0.05  # low-pass factor per tick of the pelvis position the support legs follow


@dataclass
class FootPath:
    """One segment of a swing foot's ankle path (world, m) from ``t0`` over ``duration`` s:
    horizontally from ``start`` to ``end`` along a minimum-jerk curve over the
    ``horizontal_window`` of the segment (fractions of it), its height above that line
    going from ``lift_from_m`` to ``lift_to_m`` over the ``vertical_window``. After its end
    the ankle keeps reaching down at ``descent_mps`` (a foot that has not met the ground
    yet looks for it)."""

    t0: float
    duration: float
    start: np.ndarray
    end: np.ndarray
    lift_from_m: float = 0.0
    lift_to_m: float = 0.0
    descent_mps: float = 0.0
    horizontal_window: tuple[float, float] = (0.0, 1.0)
    vertical_window: tuple[float, float] = (0.0, 1.0)
    computed_torque: bool = False  # the swing leg also gets this path's computed torque (the static gait's)

    def at(self, t: float) -> np.ndarray:
        """(3,) m: the ankle's place at time ``t`` (s)."""
        u = (t - self.t0) / self.duration

        def progress(window):
            return float(s_profile((u - window[0]) / (window[1] - window[0]))[0])

        point = self.start + progress(self.horizontal_window) * (self.end - self.start)
        point[2] += self.lift_from_m + progress(self.vertical_window) * (self.lift_to_m - self.lift_from_m)
        point[2] -= self.descent_mps * max(t - self.t0 - self.duration, 0.0)
        return point

    def reaimed(self, t: float, end_xy: np.ndarray) -> FootPath:
        """The same segment towards ``end_xy`` ((2,) m) instead, through the same point at
        ``t``: its start moves so that the reference does not jump."""
        u = (t - self.t0) / self.duration
        window = self.horizontal_window
        done = float(s_profile((u - window[0]) / (window[1] - window[0]))[0])
        start, end = self.start.copy(), self.end.copy()
        end[:2] = end_xy
        if done < 1.0:
            here = self.start[:2] + done * (self.end[:2] - self.start[:2])
            start[:2] = (here - done * end[:2]) / (1.0 - done)
        return replace(self, start=start, end=end)


@dataclass
class BalanceTarget:
    """What the balance holds at one instant: the centre-of-mass target (world, m, m/s,
    m/s²), the feet carrying the robot, and the swing foot's path (None in double support)."""

    com: np.ndarray
    com_velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))
    com_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(2))
    support: tuple[str, ...] = SIDES
    swing: tuple[str, FootPath] | None = None


class ContactForceBalance:
    """The balance reflex (see the module text) on a floating-base ``dynamics`` model."""

    def __init__(
        self,
        dynamics: RigidBodyDynamics,
        posture: np.ndarray,
        time_step: float,
        feedback_delay: float = 0.0,
        gains: BalanceGains | None = None,
    ) -> None:
        if dynamics.fixed_base:
            raise ValueError("the balance reflex needs a floating-base dynamics model")
        self.dynamics = dynamics
        self.model: RobotModel = dynamics.model
        self.gains = gains or BalanceGains()
        self.posture = np.asarray(posture, float).copy()
        self.legs = {side: LegKinematics(self.model, side) for side in SIDES}
        self.time_step = time_step
        self.controller = PostureController(dynamics, self.posture, time_step + feedback_delay)
        self.mass = self.model.total_mass
        self.corners = {  # side -> (4, 3) m, the foot-body contact spheres in the foot frame
            side: np.array([offset for _, parent, offset in self.model.contact_points if parent == f"{side}_foot"])
            for side in SIDES
        }
        mu = self.gains.friction
        edges = [(mu, 0), (-mu, 0), (0, mu), (0, -mu)]
        self._edges = np.array([[ex, ey, 1.0] for ex, ey in edges]) / np.sqrt(1 + mu * mu)  # (4, 3)
        # a corner's lever r (row) times this is r × e for every edge e, side by side: (3, 12)
        self._edge_moments = np.hstack([skew(edge) for edge in self._edges])
        self._corner_directions = np.tile(self._edges, (4, 1))  # (16, 3): each corner's edges
        self._soles = {side: self.dynamics.sole_point(side) for side in SIDES}  # foot link, sole point
        self.anchors: dict[str, np.ndarray] = {}  # side -> (3,) m, ankle position of a foot on the ground
        self.touchdown_time: dict[str, float] = {}
        self.com = np.zeros(3)
        self.com_velocity = np.zeros(2)
        self._last_com_time: float | None = None
        self.wrench_torque = np.zeros(self.model.n_joints)
        self.foot_wrenches: dict[str, np.ndarray] = {}
        self._leg_pd_scale: dict[tuple[str, ...], np.ndarray] = {}  # support feet -> (n_joints,) PD factor
        for support in ((side,) for side in SIDES):
            scale = np.ones(self.model.n_joints)
            for joint in ("knee", "ankle_y", "ankle_x"):
                scale[self.model.joint_index[f"{support[0]}_{joint}"]] = self.gains.support_pd_share
            self._leg_pd_scale[support] = scale
        self._leg_pd_scale[SIDES] = np.minimum(*(self._leg_pd_scale[(side,)] for side in SIDES))
        self._pelvis_xy: np.ndarray | None = None  # (2,) m, low-passed
        # side -> (6, 6) kg·m²: a leg's joint-space inertia (the pelvis held), standing; the swing's feedforward
        inertia = dynamics.mass_matrix(self.posture, (0.0, 0.0, 0.9), (0.0, 0.0, 0.0, 1.0))
        self._leg_inertia = {side: inertia[np.ix_(6 + leg.indices, 6 + leg.indices)] for side, leg in self.legs.items()}
        # N·m: the swing leg's inertia times its path's q̈ (the executor scales it down where a learned model drives)
        self.swing_feedforward = np.zeros(self.model.n_joints)
        self._height_from = self._height_to = 0.0
        self._crouch = (0.0, 1.0)

    # ---------------------------------------------------------------- state
    def reset(self, state: SimState, crouch_s: float = 1.0) -> None:
        """Take the feet where they stand as anchors; the pelvis goes down (or up) to the
        height of :attr:`posture` over ``crouch_s`` s."""
        for side in SIDES:
            self.anchors[side] = self.ankle(side, state)
        self.touchdown_time.clear()  # a new run's clock starts again
        self.foot_wrenches = {}
        self._height_from = float(state.base_position[2])
        self._height_to = self._height_from + self._hip_height(self.posture) - self._hip_height(state.q)
        self._crouch = (state.time_s, max(crouch_s, 1e-3))
        self._pelvis_xy = np.asarray(state.base_position[:2], float).copy()
        self.com = self.dynamics.center_of_mass(state.q, state.base_position, state.base_orientation)
        self.com_velocity = np.zeros(2)
        self._last_com_time = state.time_s

    def pelvis_height(self, t: float) -> float:
        """m: the support legs' pelvis height at time ``t`` (s)."""
        start, duration = self._crouch
        progress = float(s_profile((t - start) / duration)[0])
        return self._height_from + progress * (self._height_to - self._height_from)

    def _hip_height(self, q: np.ndarray) -> float:
        """m: the pelvis above the ankles (their mean) in posture ``q``, the trunk upright."""
        ankles = [self.dynamics.link_pose(f"{side}_foot", q, (0, 0, 0), (0, 0, 0, 1))[0][2] for side in SIDES]
        return -float(np.mean(ankles))

    def ankle(self, side: str, state: SimState) -> np.ndarray:
        """(3,) m: where a foot's ankle (the foot link's origin) is in the world."""
        leg = self.legs[side]
        return leg.ankle(state.q[leg.indices], state.base_position, rotation_matrix(state.base_orientation))

    def touchdown(self, side: str, state: SimState) -> None:
        """A swing foot has landed: it stands where it is (at the nominal ankle height)."""
        anchor = self.ankle(side, state)
        anchor[2] = self.anchors[side][2] if side in self.anchors else anchor[2]
        self.anchors[side] = anchor
        self.touchdown_time[side] = state.time_s

    def sole_centre(self, side: str) -> np.ndarray:
        """(3,) m: the sole centre of a foot standing flat at its anchor."""
        _, point = self.dynamics.sole_point(side)
        return self.anchors[side] + point

    def capture_point(self) -> np.ndarray:
        """(2,) m: where the centre of mass would come to rest over a point foot, from the
        last refresh: ``c + ċ/ω₀`` with ``ω₀ = √(g/h)`` and ``h`` its height above the soles
        (ċ is low-passed, :attr:`BalanceGains.velocity_filter`: it lags by about 0.1 s)."""
        if not self.anchors:
            raise RuntimeError("no capture point before reset(): no foot stands anywhere yet")
        ground = min(self.sole_centre(side)[2] for side in self.anchors)
        height = max(float(self.com[2]) - ground, 0.1)
        return self.com[:2] + self.com_velocity / np.sqrt(GRAVITY_MPS2 / height)

    # ------------------------------------------------------------ wrenches
    def update_wrenches(self, state: SimState, target: BalanceTarget) -> np.ndarray:
        """Refresh the contact-force torques (n_joints,) N·m for ``target`` (the costly part:
        a few dynamics queries and one small NNLS)."""
        g = self.gains
        q, position, orientation = state.q, state.base_position, state.base_orientation
        terms = self.dynamics.contact_terms(q, position, orientation, [self._soles[side] for side in target.support])
        com = terms.com
        if self._last_com_time is not None and state.time_s > self._last_com_time:
            raw = (com[:2] - self.com[:2]) / (state.time_s - self._last_com_time)
            self.com_velocity += g.velocity_filter * (raw - self.com_velocity)
        self.com, self._last_com_time = com, state.time_s
        omega, zeta = g.com_frequency, g.com_damping_ratio
        acceleration = (
            target.com_acceleration
            + omega * omega * (target.com[:2] - com[:2])
            + 2 * zeta * omega * (target.com_velocity - self.com_velocity)
        )
        force = np.zeros(3)
        force[:2] = self.mass * acceleration
        force[2] = -g.vertical_damping * self.mass * float(state.base_linear_velocity[2])
        limit = g.max_horizontal_share * self.mass * GRAVITY_MPS2
        norm = np.linalg.norm(force[:2])
        if norm > limit:
            force[:2] *= limit / norm
        rotation = rotation_matrix(orientation)
        attitude_error = -0.5 * np.array([rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0],
                                          rotation[1, 0] - rotation[0, 1]])  # fmt: skip
        weights = np.array([1.0, 1.0, g.yaw_share])
        moment = weights * (g.attitude_stiffness * attitude_error - g.attitude_damping * state.base_angular_velocity)
        gravity = terms.gravity
        wanted = gravity[:6] + np.concatenate([force, skew(com - position) @ force + moment])

        columns, regularization = [], []
        directions = self._corner_directions
        for k, side in enumerate(target.support):
            foot_position, foot_rotation = terms.link_positions[k], terms.link_rotations[k]
            since = state.time_s - self.touchdown_time.get(side, -np.inf)
            ramp = min(max(since / g.touchdown_ramp_s, 0.0), 1.0)
            levers = foot_position + self.corners[side] @ foot_rotation.T - position  # (4, 3) corners from the pelvis
            moments = (levers @ self._edge_moments).reshape(-1, 3)  # (16, 3): lever × edge, corner by corner
            columns.append(np.hstack([directions, moments]))
            regularization += [g.regularization * (1.0 + 100.0 * (1.0 - ramp))] * len(directions)
        A = np.vstack(columns).T  # (6, k): the base wrench of a unit force along each cone edge
        row_weights = np.array([1, 1, 1, g.moment_weight, g.moment_weight, g.moment_weight], float)
        system = np.vstack([row_weights[:, None] * A, np.diag(np.sqrt(regularization))])
        rhs = np.concatenate([row_weights * wanted, np.zeros(len(regularization))])
        magnitudes, _ = nnls(system, rhs, maxiter=50 * len(regularization))
        tau = gravity[6:].copy()
        per_foot = 4 * len(self._edges)
        self.foot_wrenches = {}
        for k, side in enumerate(target.support):
            forces = magnitudes[k * per_foot : (k + 1) * per_foot]
            block = A[:, k * per_foot : (k + 1) * per_foot] @ forces  # the foot's wrench about the pelvis
            wrench = np.concatenate([block[:3], block[3:] - skew(terms.points[k] - position) @ block[:3]])
            self.foot_wrenches[side] = wrench
            tau -= terms.jacobians[k][:, 6:].T @ wrench
        self.wrench_torque = tau
        return tau

    # ------------------------------------------------------------- posture
    def reference(self, state: SimState, target: BalanceTarget, posture: np.ndarray | None = None) -> np.ndarray:
        """(n_joints,) rad: the posture the PD holds: the legs by inverse kinematics, every
        other joint from ``posture`` (default :attr:`posture`)."""
        q_ref = (self.posture if posture is None else posture).copy()
        measured = np.asarray(state.base_position, float)
        if self._pelvis_xy is None:
            self._pelvis_xy = measured[:2].copy()
        self._pelvis_xy += self.gains.pelvis_filter * (measured[:2] - self._pelvis_xy)
        upright = np.eye(3)
        for side in target.support:
            pelvis = np.array([*self._pelvis_xy, self.pelvis_height(state.time_s)])
            foot = self.anchors[side] - np.array([0.0, 0.0, self.gains.foot_press_m])
            leg = self.legs[side]
            q_ref[leg.indices] = leg.solve(pelvis, upright, foot, upright)
        self.swing_feedforward[:] = 0.0
        if target.swing is None:
            return q_ref
        side, path = target.swing
        leg = self.legs[side]
        rotation = rotation_matrix(state.base_orientation)
        t, h = state.time_s, SWING_FEEDFORWARD_STEP_S
        here = leg.solve(measured, rotation, path.at(t), upright)
        q_ref[leg.indices] = here
        if path.computed_torque:
            before = leg.solve(measured, rotation, path.at(t - h), upright)
            after = leg.solve(measured, rotation, path.at(t + h), upright)
            feedforward = self._leg_inertia[side] @ ((after - 2.0 * here + before) / (h * h))
            knee = min(before[3], here[3], after[3])  # rad, flexion
            low, high = SWING_FEEDFORWARD_KNEE_RAD
            fade = min(max((knee - low) / (high - low), 0.0), 1.0)
            limit = SWING_FEEDFORWARD_LIMIT_NM
            self.swing_feedforward[leg.indices] = fade * np.clip(feedforward, -limit, limit)
        return q_ref

    def torques(self, state: SimState, target: BalanceTarget, q_ref: np.ndarray, dq_ref: np.ndarray) -> np.ndarray:
        """(n_joints,) N·m: the last contact-force torques plus PD towards ``q_ref``."""
        kp, kd = self.controller.gains(target.support)
        scale = self._leg_pd_scale[target.support]
        return self.wrench_torque + scale * (kp * (q_ref - state.q) + kd * (dq_ref - state.dq)) + self.swing_feedforward


SWING_FEEDFORWARD_STEP_S = 0.01  # s: the swing path's joint acceleration as a central difference over this
SWING_FEEDFORWARD_KNEE_RAD = (0.1, 0.3)  # the feedforward fades out as the knee reference straightens below these
SWING_FEEDFORWARD_LIMIT_NM = 50.0  # N·m per joint: near a stretched knee the inverse kinematics' q̈ grows without bound
MAX_REFERENCE_SPEED_RAD_S = 10.0  # the reference velocity (a finite difference) is clipped to this


class ReferenceVelocity:
    """The velocity (n_joints,) rad/s of a posture reference given every ``time_step`` s:
    its finite difference, clipped to :data:`MAX_REFERENCE_SPEED_RAD_S`, and zero on a leg
    (``legs``: side -> :class:`LegKinematics`) whose reference changed its source this
    tick (support, a swing path, ...): that is a jump, not a motion."""

    def __init__(self, legs: dict[str, LegKinematics], time_step: float) -> None:
        self.legs, self.time_step = legs, time_step
        self.reset()

    def reset(self) -> None:
        """Forget the previous reference (a new run: the next velocity is zero)."""
        self._previous: np.ndarray | None = None
        self._sources: dict[str, object] = {}

    def __call__(self, q_ref: np.ndarray, sources: dict[str, object]) -> np.ndarray:
        """``sources``: side -> anything comparable that names where its leg's reference
        comes from this tick."""
        previous, self._previous = self._previous, q_ref
        dq_ref = np.zeros_like(q_ref) if previous is None else (q_ref - previous) / self.time_step
        for side, source in sources.items():
            if source != self._sources.get(side):
                dq_ref[self.legs[side].indices] = 0.0
        self._sources = dict(sources)
        np.clip(dq_ref, -MAX_REFERENCE_SPEED_RAD_S, MAX_REFERENCE_SPEED_RAD_S, out=dq_ref)
        return dq_ref


STEP_LENGTH_PER_INTENSITY_M = 0.15  # leg_stretching: the foot lands this far ahead of the support foot at intensity 1
LIFT_PER_INTENSITY_M = 0.05  # leg_bending: the foot rises this high at intensity 1
INWARD_MARGIN_M = 0.015  # a weight transfer stops this far inside the support foot's sole centre
# A weight transfer's path is slowed down (its duration stretched) until its centre of
# pressure stays this far inside the feet (WalkReflex.shortest_transfer_s). Intensity 0.5
# from standing: 0.86 s at 0 m (a point mass is conservative: the reflex followed 0.8 s on
# time and 0.7 s 0.05 s late; 0.65 s ran 0.9 s over and 0.62 s and shorter tipped the robot
# over sideways), 0.95 s at 0.01 m.
TRANSFER_PRESSURE_MARGIN_M = 0.0
DYNAMIC_STEP_LENGTH_PER_INTENSITY_M = 0.35  # dynamic_step: the foot lands this far ahead of the support foot at I = 1
DYNAMIC_SWING_LIFT_M = 0.04  # a dynamic step's swing foot at mid-swing
# The set-down's forward motion ends at this share of it (interpolated over the single
# support, s): with the whole set-down, single supports of 0.8 s (half-steps of 1.1 s and
# more) landed about 0.1 s early and 5-9 cm short of the foothold; ending it earlier at 0.7 s
# single supports made the 0.9 and 1.0 s walks fall.
DYNAMIC_SET_DOWN_REACH = ((0.7, 0.8), (1.0, 0.65))
LANDING_TOLERANCE_M = 0.15  # a dynamic step landing farther than this from its foothold failed
# Step adjustment (see WalkReflex.adjust_step): once a push is detected (the DCM offset it
# gave beyond STEP_ADJUSTMENT_DETECTION_M, x and y), the flying foot's foothold moves by the
# DCM error it would meet at touchdown beyond what the support foot's centre of pressure can
# absorb (STEP_ADJUSTMENT_ZMP_MARGIN_M from the sole centre: the sole reaches 9 cm forward
# and back, 3.8 cm to the sides), within these bounds (m), until STEP_ADJUSTMENT_FREEZE_S
# before touchdown.
STEP_ADJUSTMENT_DETECTION_M = np.array([0.06, 0.025])
STEP_ADJUSTMENT_ZMP_MARGIN_M = np.array([0.06, 0.025])
STEP_ADJUSTMENT_MEMORY_S = 0.5
STEP_ADJUSTMENT_OBSERVATION_S = 0.009  # at least this between observations (the refreshes come every 10 ms)
STEP_ADJUSTMENT_FORWARD_M = (-0.25, 0.20)  # back, forward of the planned foothold
STEP_ADJUSTMENT_OUTWARD_M = 0.15  # away from the support foot's line
STEP_MIN_WIDTH_M = 0.12  # inwards at most to this distance from the support foot's line
STEP_ADJUSTMENT_FREEZE_S = 0.1
# The walk reflex's crouch, both gaits: with the kinematic walk's 0.5 rad the dynamic walk's
# legs ran out of length in long double supports (at 1.2-2.0 s per half-step it fell within
# a few steps; with 0.7 rad it walked 20 of 20 at every duration tried).
CROUCH_KNEE_FLEXION_RAD = 0.7
SUPPORT_LOAD_N = 30.0  # N: a foot with more normal force carries the robot (a stretching swing foot: has landed)
DESCENT_MPS = 0.05  # a swing foot still in the air after stretching keeps going down at this speed
OVERDUE_S = 0.1  # a dynamic step's foot still in the air this long after its touchdown time has missed its foothold


@dataclass(frozen=True)
class DynamicStep:
    """A scheduled ``dynamic_step`` primitive: ``key`` (its command id); the ``side`` foot
    lifts at ``start`` (s) and lands ``length_m`` ahead of the other foot at
    :attr:`touchdown`, :func:`dynamic_single_support_s` of its ``duration`` (s) later;
    double support for the rest."""

    key: str
    side: str
    start: float
    duration: float
    length_m: float

    @property
    def touchdown(self) -> float:
        return self.start + dynamic_single_support_s(self.duration)

    @property
    def end(self) -> float:
        return self.start + self.duration


class WalkReflex:
    """The walk primitives as targets of the balance reflex (see the module text).

    * ``weight_transfer`` (side, intensity I): the centre of mass moves along a
      minimum-jerk curve from its current target sideways by I times the distance between
      the feet towards the ``side`` foot, at most to :data:`INWARD_MARGIN_M` inside that
      foot's sole centre, and forwards to it.
    * ``leg_bending`` (side, I): that foot leaves the ground (single support on the other)
      and rises ``I`` times :data:`LIFT_PER_INTENSITY_M` while it comes forward to beside
      the support foot.
    * ``leg_stretching`` (side, I): the foot goes forward to ``I`` times
      :data:`STEP_LENGTH_PER_INTENSITY_M` ahead of the support foot, at the step width the
      feet had at the start, and down to the ground; touchdown (more than
      :data:`SUPPORT_LOAD_N` on it) ends the swing and the foot stands where it landed.
    * ``dynamic_step`` (:class:`DynamicStep`): :meth:`plan` makes the centre-of-mass
      reference the linear inverted pendulum's over all scheduled dynamic steps
      (:class:`~humanoid_primitives.core.lipm.LipmPattern`), going on from the current
      reference without a jump; :meth:`step_off` lifts the foot
      :data:`DYNAMIC_SWING_LIFT_M` on its way to the foothold (the first half of its
      single support, phase "bending") and sets it down there (the second half,
      "stretching"); touchdown as for leg stretching.
    """

    def __init__(self, balance: ContactForceBalance, step_adjustment: bool = True) -> None:
        self.balance = balance
        self.adjusts_steps = step_adjustment  # see adjust_step
        self.com_path = (0.0, 1.0, np.zeros(2), np.zeros(2))  # t0, duration, start, end
        self.support: tuple[str, ...] = SIDES
        self.swing: tuple[str, str, FootPath] | None = None  # side, "bending" | "stretching", path
        self.step_width_m = 0.0
        self._transfer_origin = np.zeros(2)  # (2,) m, where the last weight transfer started
        self.pattern: LipmPattern | None = None  # the dynamic walk's reference (None: com_path's)
        self.footsteps: dict[str, Footstep] = {}  # dynamic step key -> its footstep in the pattern
        self._swing_key: str | None = None  # the dynamic step whose foot is in the air
        self._set_down: FootPath | None = None  # its second half
        self._landed: set[str] = set()  # dynamic steps whose foot has landed
        self._planned_foothold = np.zeros(2)  # (2,) m, the flying step's foothold before adjustment
        self.step_adjustment = np.zeros(2)  # (2,) m, how far adjust_step moved it
        self._reference_shift = np.zeros(2)  # (2,) m, the landed step's adjustment: the next plan moves with it
        self._observed: tuple | None = None  # t, centre of mass, DCM, pressure at the last observation
        self.disturbance_dcm = np.zeros(2)  # (2,) m, what a push added to the DCM (see adjust_step)
        self.pushed = False  # a push was detected and not yet caught by a step
        self._catching = True  # false after a halt: the foot in the air is not moved any more
        self._filtered_reference_velocity: np.ndarray | None = None  # (2,) m/s, low-passed as the measured one

    def reset(self, state: SimState) -> None:
        """Stand where the robot is: the feet as they stand, the centre of mass held."""
        balance = self.balance
        balance.reset(state)
        com = balance.com[:2].copy()
        self.com_path = (state.time_s, 1.0, com, com)
        self.support, self.swing = SIDES, None
        self.step_width_m = float(abs(balance.anchors["left"][1] - balance.anchors["right"][1]))
        self._end_dynamic()

    def com_target(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Centre-of-mass target position (2,) m, velocity m/s, acceleration m/s² at ``t``."""
        if self.pattern is not None:
            return self.pattern.at(t)
        t0, duration, start, end = self.com_path
        s, ds, dds = s_profile((t - t0) / duration)
        change = end - start
        return start + float(s) * change, float(ds) / duration * change, float(dds) / duration**2 * change

    def target(self, t: float) -> BalanceTarget:
        if self._set_down is not None and t >= self._set_down.t0:  # a dynamic step's swing: the second half
            self.swing, self._set_down = (self.swing[0], "stretching", self._set_down), None
        position, velocity, acceleration = self.com_target(t)
        swing = None if self.swing is None else (self.swing[0], self.swing[2])
        return BalanceTarget(position, velocity, acceleration, self.support, swing)

    # ------------------------------------------------------------ primitives
    def transfer(self, side: str, intensity: float, t0: float, duration: float, retarget: bool = False) -> float:
        """Start a weight transfer at ``t0``; ``retarget``: change the running one (its end
        is computed from where it started, its path goes on from where it is now). Returns
        the path's duration, s: ``duration``, or longer where the feet cannot carry that
        (:meth:`shortest_transfer_s`)."""
        start = self.com_target(t0)[0]
        self._end_dynamic()
        origin = self._transfer_origin if retarget else start
        self._transfer_origin = origin
        to = self.balance.sole_centre(side)[:2]
        away = self.balance.sole_centre(other_side(side))[:2]
        inward = np.sign(away[1] - to[1])
        limit = to[1] + inward * INWARD_MARGIN_M
        wanted = origin[1] + intensity * (to[1] - away[1])
        end_y = max(wanted, limit) if inward > 0 else min(wanted, limit)
        end = np.array([to[0], end_y])
        shortest = self.shortest_transfer_s(start, end)
        if math.isfinite(shortest):  # (none is: the capture point's wait and abort guard it)
            duration = max(duration, shortest)
        self.com_path = (t0, duration, start, end)
        return duration

    def shortest_transfer_s(self, start: np.ndarray, end: np.ndarray) -> float:
        """s: the shortest duration of a weight transfer's minimum-jerk centre-of-mass path
        from ``start`` to ``end`` (2,) m whose centre of pressure stays
        :data:`TRANSFER_PRESSURE_MARGIN_M` inside the supporting feet's soles (their convex
        hull, the feet flat at their anchors). The pressure is the linear inverted
        pendulum's, ``p = c − c̈·h/g`` (h: the centre of mass above the soles); along the path
        ``c̈ = Δ·s''(τ)/d²``, so each instant and each edge of the hull bound ``h/(g·d²)``.
        ``inf`` when no duration does (the path itself runs along or outside the hull)."""
        balance = self.balance
        feet = [side for side in SIDES if side in self.support and side in balance.anchors]
        corners = np.vstack([balance.anchors[side][:2] + balance.corners[side][:, :2] for side in feet])
        hull = ConvexHull(corners).equations  # (edges, 3): n·p + offset <= 0 inside (n a unit normal)
        normals, offsets = hull[:, :2], hull[:, 2]
        s, _, dds = s_profile(np.linspace(0.0, 1.0, 101))
        change = np.asarray(end, float) - np.asarray(start, float)
        slack = -((start + s[:, None] * change) @ normals.T + offsets + TRANSFER_PRESSURE_MARGIN_M)  # (τ, edges) m
        push = -(dds[:, None] * change) @ normals.T  # (τ, edges): how c̈·d² moves p across each edge
        outward = push > 1e-12
        if not outward.any():
            return 0.0
        bound = float((slack[outward] / push[outward]).min())  # h/(g·d²) at most
        if bound <= 0.0:
            return math.inf
        height = max(float(balance.com[2]) - min(balance.sole_centre(side)[2] for side in feet), 0.1)
        return math.sqrt(height / GRAVITY_MPS2 / bound)

    def bend(self, side: str, intensity: float, t0: float, duration: float) -> None:
        anchors = self.balance.anchors
        start = anchors[side].copy()
        end = np.array([anchors[other_side(side)][0], start[1], start[2]])
        self.support = (other_side(side),)
        self.swing = (
            side,
            "bending",
            FootPath(
                t0,
                duration,
                start,
                end,
                0.0,
                intensity * LIFT_PER_INTENSITY_M,
                horizontal_window=(0.3, 1.0),
                vertical_window=(0.0, 0.7),
                computed_torque=True,
            ),
        )

    def stretch(self, side: str, intensity: float, t0: float, duration: float, ankle: np.ndarray | None = None) -> None:
        """``ankle``: (3,) m, where the ankle is now (default: where the bending path put it)."""
        if self.swing is None or self.swing[0] != side:
            return  # the foot is on the ground (no bending before): nothing to stretch
        bending = self.swing[2]
        ground = self.balance.anchors[side][2]  # a foot stands at its anchor's height
        start = bending.at(t0) if ankle is None else np.asarray(ankle, float).copy()
        lift = float(start[2] - ground)
        start[2] = ground
        support = self.balance.anchors[other_side(side)]
        lateral = 1.0 if side == "left" else -1.0
        end = np.array([support[0] + intensity * STEP_LENGTH_PER_INTENSITY_M,
                        support[1] + lateral * self.step_width_m, ground])  # fmt: skip
        self.swing = (
            side,
            "stretching",
            FootPath(t0, duration, start, end, lift, 0.0, DESCENT_MPS, (0.0, 0.7), computed_torque=True),
        )

    def halt(self, t: float, ankle: np.ndarray | None = None) -> None:
        """Everything stops at ``t`` (a cancel or ``stand``). Quasi-static: the centre of
        mass stays where its path is now, and a swinging foot goes straight down from
        ``ankle`` ((3,) m, where it is) until it touches the ground. Dynamic (a body in
        motion cannot stop dead): a foot on its way goes on to its foothold and the
        reference comes to rest between the feet after it (also a foot due to land within
        :data:`OVERDUE_S`: the stand at a step's touchdown time fell when it was taken as
        overdue); a foot overdue goes straight down and the reference comes to rest where
        the feet are."""
        if self.pattern is not None:
            self._forget_push()
            self._catching = False  # the foot on its way lands where it is sent now; the reference rests there
            footstep = self.footsteps.get(self._swing_key) if self._swing_key is not None else None
            overdue = footstep is None or t >= footstep.touchdown + OVERDUE_S
            if overdue:
                self._swing_key, self._set_down = None, None
            self.plan(t, [])  # (a foot in the air on time stays in the plan)
            if not overdue:
                return
        else:
            here = self.com_target(t)[0]
            self.com_path = (t, 1.0, here, here)
        if self.swing is not None and ankle is not None:
            side = self.swing[0]
            path = self._set_down_path(side, ankle, t, 0.5)
            self.swing = (side, "stretching", replace(path, computed_torque=self.swing[2].computed_torque))

    def _set_down_path(self, side: str, ankle: np.ndarray, t: float, duration: float,
                       end: np.ndarray | None = None) -> FootPath:  # fmt: skip
        """A swing foot's path from ``ankle`` ((3,) m, where it is at ``t``) down to the
        ground at ``end`` ((3,) m; default: straight below) in ``duration`` s, then on
        down until it lands."""
        ground = self.balance.anchors[side][2]
        start = np.array([ankle[0], ankle[1], ground])
        lift = max(float(ankle[2] - ground), 0.0)
        return FootPath(t, duration, start, start.copy() if end is None else end.copy(), lift, 0.0, DESCENT_MPS)

    def touched_down(self, state: SimState) -> str | None:
        """The side of a stretching foot that has just landed (it then stands), else None."""
        if self.swing is None or self.swing[1] != "stretching":
            return None
        side = self.swing[0]
        if state.foot_loads[SIDES.index(side)] <= SUPPORT_LOAD_N:
            return None
        self.balance.touchdown(side, state)
        self.support, self.swing = SIDES, None
        if self._swing_key is not None:
            self._landed.add(self._swing_key)
            self._swing_key = None
            self._reference_shift = self.step_adjustment.copy() if self._catching else np.zeros(2)
            self._forget_push()  # caught by this step, or left to the next one to detect again
        return side

    # ------------------------------------------------------------ dynamic walk
    def plan(self, t: float, steps: list[DynamicStep]) -> None:
        """(Re-)plan the dynamic walk at ``t`` (s) over ``steps`` (the scheduled dynamic
        steps, running or pending, in the order of their starts): a step in the air keeps
        its foothold (and stays in the plan, scheduled or not: the foot is on its way), a
        landed one has it where it landed, the others are placed from the feet before them
        (:func:`~humanoid_primitives.core.lipm.next_foothold`)."""
        flying = self.footsteps.get(self._swing_key) if self._swing_key is not None else None
        if flying is not None and all(step.key != self._swing_key for step in steps):
            duration = flying.end - flying.lift_off
            steps = [DynamicStep(self._swing_key, flying.side, flying.lift_off, duration, 0.0), *steps]
        balance = self.balance
        position, velocity, _ = self.com_target(t)
        if self.pattern is not None:
            height, dcm = self.pattern.com_height_m, self.pattern.dcm_at(t)
        else:
            height = float(balance.com[2] - min(balance.sole_centre(side)[2] for side in SIDES))
            dcm = position + velocity / np.sqrt(GRAVITY_MPS2 / height)
        position, dcm = position + self._reference_shift, dcm + self._reference_shift  # (an adjusted step landed)
        self._reference_shift = np.zeros(2)
        feet = {side: balance.sole_centre(side)[:2].copy() for side in SIDES}
        soles = {side: sole.copy() for side, sole in feet.items()}
        self._landed &= {step.key for step in steps}  # (a later step may reuse a finished one's key)
        footsteps = {}
        for step in steps:
            if step.key == self._swing_key:
                foothold = self.footsteps[step.key].foothold
            elif step.key in self._landed:
                foothold = feet[step.side].copy()
            else:
                foothold = next_foothold(feet, step.side, step.length_m)
            feet[step.side] = foothold
            footsteps[step.key] = Footstep(step.side, step.start, step.touchdown, step.end, foothold)
        self.pattern = LipmPattern(soles, position, height, t, footsteps.values(), dcm, time_step=balance.time_step)
        self.footsteps = footsteps

    def step_off(self, key: str) -> None:
        """The dynamic step ``key`` of the pattern begins: its foot leaves the ground."""
        balance, footstep = self.balance, self.footsteps[key]
        side = footstep.side
        start = balance.anchors[side].copy()
        end = start.copy()
        end[:2] = footstep.foothold - (balance.sole_centre(side)[:2] - start[:2])  # the ankle over that sole centre
        middle, half = (start + end) / 2, (footstep.touchdown - footstep.lift_off) / 2
        lift = FootPath(footstep.lift_off, half, start, middle, 0.0, DYNAMIC_SWING_LIFT_M)
        reach = float(np.interp(2 * half, *DYNAMIC_SET_DOWN_REACH))
        self._set_down = FootPath(footstep.lift_off + half, half, middle, end, DYNAMIC_SWING_LIFT_M, 0.0, DESCENT_MPS,
                                  horizontal_window=(0.0, reach))  # fmt: skip
        self.support, self.swing, self._swing_key = (other_side(side),), (side, "bending", lift), key
        self._planned_foothold, self.step_adjustment, self._catching = footstep.foothold.copy(), np.zeros(2), True

    def adjust_step(self, t: float, state: SimState) -> None:
        """Move the flying foot's foothold to catch a push (call it when the measured
        centre of mass is refreshed, ``state`` the state it was measured in).

        *Detection.* Between refreshes the DCM ``ξ = c + ċ/ω`` should go as
        ``ξ' = p + (ξ − p)·exp(ω Δt)`` over the measured centre of pressure ``p``; what it
        does beyond that, summed (forgotten over :data:`STEP_ADJUSTMENT_MEMORY_S`), is the
        offset ``d`` an external force gave the DCM. The walk's own model errors keep it
        within :data:`STEP_ADJUSTMENT_DETECTION_M`; beyond, a push is taken as detected
        (:attr:`pushed`) until the next touchdown. The DCM error against the reference
        alone cannot tell: the undisturbed walk's own reaches several cm at some
        half-step durations, and stepping on it made the walk fall.

        *The step.* Once a push is detected: in single support, with the pressure on the
        support foot, an error ``e`` of the measured DCM against the reference's grows as
        ``e·g − u·(g − 1)``, ``g = exp(ω (T − t))``, until touchdown at ``T`` with the
        pressure ``u`` off its reference (at most :data:`STEP_ADJUSTMENT_ZMP_MARGIN_M`).
        Landing the foot that much further puts the DCM where the plan has it relative to
        the new foot, and at touchdown the reference moves with the foot (the next
        :meth:`plan`). Within :data:`STEP_ADJUSTMENT_FORWARD_M`,
        :data:`STEP_ADJUSTMENT_OUTWARD_M` and :data:`STEP_MIN_WIDTH_M` of the support
        foot's line, until :data:`STEP_ADJUSTMENT_FREEZE_S` before touchdown; the swing
        path is re-aimed from where its reference is (in the lift, only the set-down after
        it). Every touchdown ends the detection: what one step did not catch is caught by
        the next only if the observer sees it again."""
        if not self.adjusts_steps or self.pattern is None or not any(f.end > t for f in self.footsteps.values()):
            self._forget_push()  # (no step ahead: nothing to catch a push with)
            self._filtered_reference_velocity = None
            return
        balance, omega = self.balance, self.pattern.omega
        # The measured velocity is low-passed (it lags by about 0.1 s): compare it with the
        # reference's through the same filter, or the lag alone reads as an error of a few cm.
        position, velocity, _ = self.pattern.at(t)
        if self._filtered_reference_velocity is None:
            self._filtered_reference_velocity = velocity.copy()
        filtered = self._filtered_reference_velocity
        filtered += balance.gains.velocity_filter * (velocity - filtered)
        loads = state.foot_loads
        if loads.sum() <= SUPPORT_LOAD_N:
            return  # in the air: no pressure to predict from
        self._observe_push(t, state, omega)
        key = self._swing_key
        if not (self.pushed and self._catching) or key is None:
            return
        footstep = self.footsteps[key]
        remaining = footstep.touchdown - t
        if remaining < STEP_ADJUSTMENT_FREEZE_S:
            return
        error = balance.com[:2] - position + (balance.com_velocity - filtered) / omega
        growth = math.exp(omega * remaining)
        excess = np.maximum(np.abs(error) * growth - STEP_ADJUSTMENT_ZMP_MARGIN_M * (growth - 1.0), 0.0)
        wanted = np.sign(error) * excess
        planned = self._planned_foothold
        support_y = balance.sole_centre(other_side(footstep.side))[1]
        outward = 1.0 if footstep.side == "left" else -1.0  # +y is left
        width = outward * (planned[1] + wanted[1] - support_y)
        width = min(max(width, STEP_MIN_WIDTH_M), outward * (planned[1] - support_y) + STEP_ADJUSTMENT_OUTWARD_M)
        foothold = np.array([planned[0] + float(np.clip(wanted[0], *STEP_ADJUSTMENT_FORWARD_M)),
                             support_y + outward * width])  # fmt: skip
        moved = foothold - footstep.foothold
        if not np.any(np.abs(moved) > 1e-4):
            return
        self.step_adjustment = foothold - planned
        self.footsteps[key] = replace(footstep, foothold=foothold)
        side, phase, path = self.swing
        if phase == "bending":  # the lift goes on as it was, the set-down carries the change
            self._set_down = self._set_down.reaimed(self._set_down.t0, self._set_down.end[:2] + moved)
        else:  # (before the freeze its progress is at most 0.9: the start moves at most 9 × the change)
            self.swing = (side, phase, path.reaimed(t, path.end[:2] + moved))

    def _observe_push(self, t: float, state: SimState, omega: float) -> None:
        """The detection of :meth:`adjust_step`: the DCM against the pendulum over the
        measured centre of pressure (both feet's, by load), every
        :data:`STEP_ADJUSTMENT_OBSERVATION_S` at least."""
        loads = state.foot_loads
        pressure = (np.nan_to_num(state.cop[:, :2]) * loads[:, None]).sum(axis=0) / loads.sum()
        com = self.balance.com[:2].copy()
        if self._observed is None:
            self._observed = (t, com, None, pressure)
            return
        then, com_then, dcm_then, pressure_then = self._observed
        dt = t - then
        if dt < STEP_ADJUSTMENT_OBSERVATION_S:
            return
        dcm = com + (com - com_then) / dt / omega
        if dcm_then is not None:
            predicted = pressure_then + (dcm_then - pressure_then) * math.exp(omega * dt)
            self.disturbance_dcm = self.disturbance_dcm * math.exp(-dt / STEP_ADJUSTMENT_MEMORY_S) + dcm - predicted
            self.pushed |= bool(np.any(np.abs(self.disturbance_dcm) > STEP_ADJUSTMENT_DETECTION_M))
        self._observed = (t, com, dcm, pressure)

    @property
    def swing_key(self) -> str | None:
        """The dynamic step whose foot is in the air."""
        return self._swing_key

    def set_down_from(self, ankle: np.ndarray, t: float) -> None:
        """The dynamic swing's set-down goes on from ``ankle`` ((3,) m, where the foot is
        at ``t``) to its foothold in the time left (a learned bending hands the leg over)."""
        if self.swing is None or self.swing[1] != "stretching":
            return
        side, _, path = self.swing
        remaining = max(path.t0 + path.duration - t, 1e-3)
        self.swing = (side, "stretching", self._set_down_path(side, ankle, t, remaining, path.end))

    def landing_error_m(self, key: str) -> float:
        """m: a landed dynamic step's sole centre from its foothold."""
        side = self.footsteps[key].side
        return float(np.linalg.norm(self.balance.sole_centre(side)[:2] - self.footsteps[key].foothold))

    def _end_dynamic(self) -> None:
        self.pattern, self.footsteps, self._swing_key, self._set_down = None, {}, None, None
        self._landed = set()
        self.step_adjustment, self._reference_shift, self._filtered_reference_velocity = np.zeros(2), np.zeros(2), None
        self._forget_push()

    def _forget_push(self) -> None:
        """The push observer starts afresh (no push detected)."""
        self.pushed, self.disturbance_dcm, self._observed = False, np.zeros(2), None
