"""A dynamic walk on the balance reflex: the centre of mass planned by the linear inverted
pendulum from the footholds (no rclpy here; **in-process only so far**, not yet issued by
the planner through the node graph).

The quasi-static walk of :mod:`humanoid_primitives.core.gait` stops the centre of mass over
every support foot, and stopping it is what bounds its pace: a transfer of ``d`` metres in
``T`` seconds along a minimum-jerk path needs ``5.77 d / T²`` of deceleration at its end,
that is a centre of pressure ``5.77 d h / (g T²)`` beyond the centre of mass (``h`` its
height, 0.96 m): for the transfer's 0.15 m sideways 3.8 cm in 1.5 s, 5.9 cm in 1.2 s and
0.9 m in 0.3 s, while the sole's outer edge is 5.3 cm beyond the transfer's target.
Here the centre of mass never stops: the centre of pressure (ZMP) is planned to stay at
the support foot's sole centre in single support and to move to the next foot's in double
support, and the centre of mass is the bounded solution of the pendulum
``c̈ = ω² (c − p)``, ``ω = √(g/h)``, computed through its divergent component of motion
(DCM, Englsberger et al., "Three-dimensional bipedal walking control based on divergent
component of motion", IEEE T-RO 31(2), 2015) ``ξ = c + ċ/ω``, which obeys
``ξ̇ = ω (ξ − p)``: ``ξ`` backwards in time from its rest at the end, then ``c`` forwards
from the start (``ċ = ω (ξ − c)``, stable that way). :class:`ContactForceBalance` tracks
that reference (its acceleration as the feed-forward term) with the contact forces.

:class:`LipmWalk` runs such a walk tick by tick: the swing foot lifts and goes to its
foothold along two :class:`FootPath` segments, touchdown (load over
:data:`SUPPORT_LOAD_N` in the second half of the swing) or the end of the single support
starts the double support.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.signal import lfilter

from humanoid_primitives.core.balance import (
    DESCENT_MPS,
    SUPPORT_LOAD_N,
    BalanceGains,
    BalanceTarget,
    ContactForceBalance,
    FootPath,
    ReferenceVelocity,
)
from humanoid_primitives.core.dynamics import GRAVITY_MPS2, RigidBodyDynamics
from humanoid_primitives.core.gait import WALK_KNEE_FLEXION_RAD
from humanoid_primitives.core.robot_model import SIDES, other_side
from humanoid_primitives.core.simulator import HumanoidSim, SimState

SWING_LIFT_M = 0.04  # the swing foot's height at mid-swing
# The quasi-static walk's gains but the full attitude gains about the vertical (the faster
# swing twisted the pelvis up to 0.3 rad with 0.3 of them, and the robot fell) and a landed
# foot loaded within 50 ms (0.3 s outlast the 0.2 s double support: the other foot lifts
# before the new one carries; more of the benchmark's walks hold with 50 ms).
LIPM_GAINS = BalanceGains(yaw_share=1.0, touchdown_ramp_s=0.05)
FEEDBACK_DELAY_S = 0.008  # the PD gains are bounded for the time step plus this (the executor node's default)
LANDING_TOLERANCE_M = 0.08  # a touchdown farther than this from its foothold is no step: the walk failed
# (at 0.3 m steps feet land 1-6 cm short: touchdown comes before the end of the path)


@dataclass(frozen=True)
class Phase:
    """From ``start`` to ``end`` (s): single support on ``support`` with ``swing`` going to
    ``foothold`` ((2,) m, its sole centre), or double support (``swing`` None)."""

    start: float
    end: float
    support: tuple[str, ...]
    swing: str | None = None
    foothold: np.ndarray | None = None


class LipmPattern:
    """The centre-of-mass reference of a walk of ``n_steps`` half-steps (see the module text).

    ``soles``: side -> (2,) m, the sole centres where the feet stand at ``start`` (s);
    ``com``: (2,) m, the centre of mass then, at rest, ``com_height_m`` above the soles.
    Each half-step's swing foot lands ``step_length_m`` ahead of the support foot, at its
    own side; the first swing is ``first_swing``. ``first_transfer_s`` of double support
    shift the pressure onto the first support foot; each half-step is ``single_support_s``
    of swing then ``double_support_s`` of transfer; after the last one the pressure goes to
    the middle of the feet in ``settle_s``. Sampled every ``time_step`` s.
    """

    def __init__(
        self,
        soles: dict[str, np.ndarray],
        com: np.ndarray,
        com_height_m: float,
        start: float,
        n_steps: int,
        step_length_m: float,
        single_support_s: float,
        double_support_s: float,
        first_swing: str = "left",
        first_transfer_s: float = 1.0,
        settle_s: float = 0.8,
        time_step: float = 0.001,
    ) -> None:
        if isinstance(n_steps, bool) or not isinstance(n_steps, int | np.integer) or n_steps < 1:
            raise ValueError(f"n_steps must be a positive integer, got {n_steps!r}")
        n_steps = int(n_steps)
        for name, value in (("com_height_m", com_height_m), ("step_length_m", step_length_m),
                            ("single_support_s", single_support_s), ("double_support_s", double_support_s),
                            ("first_transfer_s", first_transfer_s), ("settle_s", settle_s),
                            ("time_step", time_step)):  # fmt: skip
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value <= 0:
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        if not (isinstance(start, int | float) and math.isfinite(start)):
            raise ValueError(f"start must be a finite time, got {start!r}")
        if first_swing not in SIDES:
            raise ValueError(f"first_swing must be one of {SIDES}, got {first_swing!r}")
        self.omega = math.sqrt(GRAVITY_MPS2 / com_height_m)
        self.start = float(start)
        feet = {side: np.asarray(soles[side], float)[:2].copy() for side in SIDES}
        self.phases: list[Phase] = [Phase(start, start + first_transfer_s, SIDES)]
        t, swing = start + first_transfer_s, first_swing
        keys = [(start, np.asarray(com, float)[:2].copy()), (t, feet[other_side(swing)].copy())]
        for _ in range(n_steps):
            support = other_side(swing)
            foothold = np.array([feet[support][0] + step_length_m, feet[swing][1]])
            self.phases.append(Phase(t, t + single_support_s, (support,), swing, foothold))
            t += single_support_s
            keys.append((t, feet[support].copy()))
            feet[swing] = foothold
            self.phases.append(Phase(t, t + double_support_s, SIDES))
            t += double_support_s
            keys.append((t, foothold.copy()))
            swing = support
        self.end = t + settle_s
        keys.append((self.end, (feet["left"] + feet["right"]) / 2))
        self.phases.append(Phase(t, self.end, SIDES))
        # The ZMP reference on a grid, ξ backwards from rest, c forwards from the start. ξ is
        # linear in the first ZMP key; that key is moved so that ξ starts at the centre of
        # mass: the reference starts at rest (a small shift of the pressure away from the
        # first support foot, as people do).
        self.time_step = float(time_step)
        grid = np.arange(start, self.end + 3.0 / self.omega + 1.0, time_step)
        key_t = np.array([k[0] for k in keys])
        key_p = np.array([k[1] for k in keys])
        zmp = np.stack([np.interp(grid, key_t, key_p[:, i]) for i in range(2)], axis=1)
        first = np.interp(grid, key_t, np.eye(len(keys))[0])  # the first key's share of the ZMP
        dcm, first_dcm = self._dcm(zmp), self._dcm(first[:, None])  # ξ is linear in the ZMP
        shift = (np.asarray(com, float)[:2] - dcm[0]) / first_dcm[0, 0]
        self.zmp = zmp + first[:, None] * shift
        self.dcm = dcm + first_dcm * shift
        # c forwards from the centre of mass, ξ taken at the middle of each sample
        middle = 0.5 * (self.dcm[:-1] + self.dcm[1:])
        decay = math.exp(-self.omega * time_step)
        position = np.empty_like(self.zmp)
        position[0] = np.asarray(com, float)[:2]
        position[1:] = lfilter([1.0 - decay], [1.0, -decay], middle, axis=0, zi=decay * position[:1])[0]
        self.com = position
        self.com_velocity = self.omega * (self.dcm - position)
        self.com_acceleration = self.omega**2 * (position - self.zmp)
        self.footholds = {side: feet[side].copy() for side in SIDES}  # where the feet end

    def _dcm(self, zmp: np.ndarray) -> np.ndarray:
        """(k, m) m: ξ backwards from rest over a ZMP reference (k, m) sampled every
        :attr:`time_step`, exact for a ZMP held over each sample
        (``ξ[i] = p[i] + (ξ[i+1] − p[i]) e^(−ω dt)``, ``ξ[-1] = p[-1]``)."""
        decay = math.exp(-self.omega * self.time_step)
        backwards = zmp[::-1]
        return lfilter([1.0 - decay], [1.0, -decay], backwards, axis=0, zi=decay * backwards[:1])[0][::-1]

    def _row(self, t: float) -> int:
        return min(max(int(round((t - self.start) / self.time_step)), 0), len(self.zmp) - 1)

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Centre-of-mass position (2,) m, velocity m/s, acceleration m/s² at ``t`` (s);
        before the start as at the start (at rest), after the grid as at its end."""
        row = self._row(t)
        return self.com[row].copy(), self.com_velocity[row].copy(), self.com_acceleration[row].copy()

    def zmp_at(self, t: float) -> np.ndarray:
        """(2,) m: the planned centre of pressure at ``t``."""
        return self.zmp[self._row(t)].copy()

    def phase_at(self, t: float) -> Phase | None:
        """The phase that holds ``t`` (None before the start and after the end)."""
        return next((phase for phase in self.phases if phase.start <= t < phase.end), None)


class LipmWalk:
    """A :class:`LipmPattern` walk on ``balance`` (a :class:`ContactForceBalance` whose
    :meth:`~ContactForceBalance.reset` has been called), tick by tick (:meth:`torques`):
    before :meth:`begin` it holds the centre of mass where it is. ``failure`` becomes
    (time s, reason) when the walk cannot go on: a swing foot still in the air when the next
    swing is due, or a touchdown more than :data:`LANDING_TOLERANCE_M` from its foothold."""

    def __init__(self, balance: ContactForceBalance, time_step: float, refresh_ticks: int = 10) -> None:
        if isinstance(refresh_ticks, bool) or not isinstance(refresh_ticks, int) or refresh_ticks < 1:
            raise ValueError(f"refresh_ticks must be a positive integer, got {refresh_ticks!r}")
        self.balance, self.refresh_ticks = balance, refresh_ticks
        self.pattern: LipmPattern | None = None
        self.support: tuple[str, ...] = SIDES
        self.touchdowns: list[tuple[str, float, float]] = []  # (side, time s, m from its foothold)
        self.failure: tuple[float, str] | None = None
        self._held: np.ndarray | None = None
        self._swing: tuple[str, FootPath, FootPath, np.ndarray] | None = None  # side, lift, set down, foothold
        self._phase: Phase | None = None
        self._reference_velocity = ReferenceVelocity(balance.legs, time_step)
        self._ticks = 0

    def begin(self, pattern: LipmPattern) -> None:
        """Walk ``pattern`` from now on (its start should be now or later)."""
        self.pattern = pattern

    def _enter(self, phase: Phase | None, state: SimState) -> None:
        """Start ``phase``: a swing's paths from where the foot stands to its foothold. A
        foot still in the air when its single support ends goes on down until it lands; if
        it has not landed when the next swing is due, the walk has failed."""
        self._phase = phase
        if phase is None or phase.swing is None:
            return
        if self._swing is not None:
            self.failure = (state.time_s, f"the {self._swing[0]} foot had not landed when the next swing was due")
            return
        balance, side = self.balance, phase.swing
        start = balance.anchors[side].copy()
        end = start.copy()
        end[:2] = phase.foothold - (balance.sole_centre(side)[:2] - start[:2])  # the ankle over that sole centre
        middle, half = (start + end) / 2, (phase.end - phase.start) / 2
        lift = FootPath(phase.start, half, start, middle, 0.0, SWING_LIFT_M)
        set_down = FootPath(phase.start + half, half, middle, end, SWING_LIFT_M, 0.0, DESCENT_MPS)
        self._swing = (side, lift, set_down, phase.foothold)
        self.support = phase.support

    def _land(self, side: str, foothold: np.ndarray, state: SimState) -> None:
        balance = self.balance
        balance.touchdown(side, state)
        error = float(np.linalg.norm(balance.sole_centre(side)[:2] - foothold))
        self.touchdowns.append((side, state.time_s, error))
        if error > LANDING_TOLERANCE_M:
            self.failure = (state.time_s, f"the {side} foot landed {error:.2f} m from its foothold")
        self._swing, self.support = None, SIDES

    def target(self, state: SimState) -> BalanceTarget:
        """What the balance holds now; phases change and the swing foot lands here."""
        if self.pattern is None:
            if self._held is None:
                self._held = self.balance.com[:2].copy()
            return BalanceTarget(self._held.copy())
        t = state.time_s
        phase = self.pattern.phase_at(t)
        if phase is not self._phase:
            self._enter(phase, state)
        swing = None
        if self._swing is not None:
            side, lift, set_down, foothold = self._swing
            lowering = t >= set_down.t0
            if lowering and state.foot_loads[SIDES.index(side)] > SUPPORT_LOAD_N:
                self._land(side, foothold, state)
            else:
                swing = (side, set_down if lowering else lift)
        position, velocity, acceleration = self.pattern.at(t)
        return BalanceTarget(position, velocity, acceleration, self.support, swing)

    def torques(self, state: SimState) -> np.ndarray:
        """(n_joints,) N·m for ``state``: contact forces (refreshed every ``refresh_ticks``
        ticks and when the support changes) plus PD towards the leg postures."""
        support = self.support
        target = self.target(state)
        balance = self.balance
        if self._ticks % self.refresh_ticks == 0 or target.support != support:
            balance.update_wrenches(state, target)
        self._ticks += 1
        q_ref = balance.reference(state, target)
        # lift-off and touchdown change a leg's reference from standing to the swing path or
        # back (a jump); the two halves of the swing path meet where they join
        dq_ref = self._reference_velocity(q_ref, {side: side in target.support for side in SIDES})
        return balance.torques(state, target, q_ref, dq_ref)


@dataclass(frozen=True)
class WalkRun:
    """What :func:`walk_in_simulator` measured (pelvis displacements in m, x forward, y to
    the left; times in s of sim time).

    ``touchdowns``: (side, time, m between the landed sole centre and its foothold) of every
    landing. ``failed_at``, ``failure``: when and why the run ended early ("fell", or the
    :attr:`LipmWalk.failure` reason), else None. ``distance_m``, ``lateral_drift_m``,
    ``duration_s``: from the pattern's start to its end, or after a failure to the last
    landing before it (the fall itself is no distance walked). ``stride_speed_mps``: the
    pelvis between the first and the last landing over that time (None for fewer than two).
    With ``sample_every`` ticks, ``samples`` holds the motion from the reset on: t (k,) s,
    q (k, n_joints) rad, base_position (k, 3) m, base_orientation (k, 4) xyzw."""

    steps_planned: int
    touchdowns: tuple[tuple[str, float, float], ...]
    failed_at: float | None
    failure: str | None
    distance_m: float
    lateral_drift_m: float
    duration_s: float
    stride_speed_mps: float | None
    samples: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def failed(self) -> bool:
        return self.failure is not None

    @property
    def speed_mps(self) -> float:
        """m/s: ``distance_m`` over ``duration_s``."""
        return self.distance_m / self.duration_s if self.duration_s > 0 else 0.0


def walk_in_simulator(
    sim: HumanoidSim,
    n_steps: int,
    step_length_m: float,
    single_support_s: float,
    double_support_s: float,
    gains: BalanceGains = LIPM_GAINS,
    stand_s: float = 1.5,
    after_s: float = 2.0,
    sample_every: int = 0,
) -> WalkRun:
    """Reset ``sim``, stand (and crouch to :data:`WALK_KNEE_FLEXION_RAD`) for ``stand_s``,
    walk a :class:`LipmPattern` of ``n_steps`` half-steps from the posture reached on a
    :class:`ContactForceBalance` with ``gains``, then stand ``after_s`` more (a fall then is
    a failure too); the run stops at a failure. ``sample_every`` > 0 keeps every so many
    ticks' state (:attr:`WalkRun.samples`)."""
    dynamics = RigidBodyDynamics(sim.model)
    try:
        posture = sim.model.standing_posture(WALK_KNEE_FLEXION_RAD)
        balance = ContactForceBalance(dynamics, posture, sim.time_step, FEEDBACK_DELAY_S, gains)
        walk = LipmWalk(balance, sim.time_step)
        return _walk(sim, walk, n_steps, step_length_m, single_support_s, double_support_s, stand_s, after_s,
                     sample_every)  # fmt: skip
    finally:
        dynamics.close()


def _walk(
    sim: HumanoidSim,
    walk: LipmWalk,
    n_steps: int,
    step_length_m: float,
    single_support_s: float,
    double_support_s: float,
    stand_s: float,
    after_s: float,
    sample_every: int,
) -> WalkRun:
    """:func:`walk_in_simulator` on a fresh ``walk``."""
    balance = walk.balance
    state = sim.reset(sim.model.standing_posture())
    balance.reset(state)
    samples: list[tuple] = []
    ticks = 0

    def step(state: SimState) -> SimState:
        nonlocal ticks
        if sample_every and ticks % sample_every == 0:
            samples.append((state.time_s, state.q, state.base_position, state.base_orientation))
        ticks += 1
        sim.step(walk.torques(state))
        return sim.read_state()

    while state.time_s < stand_s:
        state = step(state)
    soles = {side: balance.sole_centre(side)[:2] for side in SIDES}
    height = float(balance.com[2] - min(balance.sole_centre(side)[2] for side in SIDES))
    pattern = LipmPattern(soles, balance.com[:2], height, state.time_s, n_steps, step_length_m,
                          single_support_s, double_support_s, time_step=sim.time_step)  # fmt: skip
    walk.begin(pattern)
    start, t0 = state.base_position.copy(), state.time_s
    at_touchdown: list[tuple[float, np.ndarray]] = []  # (time, pelvis) at each landing
    at_end: tuple[float, np.ndarray] | None = None
    failed_at, failure = None, None
    while state.time_s < pattern.end + after_s:
        state = step(state)
        if len(walk.touchdowns) > len(at_touchdown):
            at_touchdown.append((state.time_s, state.base_position.copy()))
        if at_end is None and state.time_s >= pattern.end:
            at_end = (state.time_s, state.base_position.copy())
        if walk.failure is not None or sim.has_fallen(state):
            failed_at, failure = walk.failure if walk.failure is not None else (state.time_s, "fell")
            break
    landings = at_touchdown[:-1] if walk.failure is not None and "landed" in walk.failure[1] else at_touchdown
    if failure is None:
        end_t, end = at_end
    else:
        end_t, end = landings[-1] if landings else (t0, start)
    stride = None
    if len(landings) >= 2:
        (first_t, first), (last_t, last) = landings[0], landings[-1]
        stride = float(last[0] - first[0]) / (last_t - first_t)
    recorded = {}
    if samples:
        names = ("t", "q", "base_position", "base_orientation")
        recorded = {name: np.array(column) for name, column in zip(names, zip(*samples))}
    return WalkRun(n_steps, tuple(walk.touchdowns), failed_at, failure, float(end[0] - start[0]),
                   float(end[1] - start[1]), end_t - t0, stride, recorded)  # fmt: skip
