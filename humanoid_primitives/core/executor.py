"""The primitive executor: active primitives + current state -> joint torques, every tick.

No rclpy here; :mod:`humanoid_primitives.nodes.executor_node` feeds it commands (parsed by
:mod:`humanoid_primitives.core.protocol`) and states, and publishes what it returns.

Torque laws:

* **With a held pelvis** (``fixed_base``, the learned primitives' data-generation setup):
  every joint holds its reference posture by gravity compensation plus PD with gains
  bounded for explicit stability (:class:`PostureController`); the gravity term is
  refreshed every ``hold_refresh_ticks`` ticks.
* **On the ground** the **balance reflex** of :mod:`humanoid_primitives.core.balance`
  carries the robot: contact forces for the centre of mass and trunk attitude (refreshed
  every ``hold_refresh_ticks`` ticks and whenever the measured contacts change) plus PD
  towards a posture whose legs come from inverse kinematics. Both refreshes are done
  after the tick's torques are out (:meth:`ExecutorCore.refresh`) and apply from the next
  tick. The walk primitives set its
  targets (:class:`WalkReflex`): ``weight_transfer`` moves the centre of mass over a foot,
  ``leg_bending`` lifts the other foot (single support), ``leg_stretching`` places it
  ahead and ends at **touchdown** (the foot carrying more than 30 N). A bending or a
  stretching that would lift a foot still carrying more than
  :data:`MAX_LIFTED_LOAD_SHARE` of the load (no weight transfer before it, and no dynamic
  step to ride on) is ``aborted`` when it is due, naming the load: lifting it would drop
  the robot. If the foot has not
  landed after three times its duration it is ``aborted`` (the foot goes straight down,
  the centre of mass is held, and the planner stops the walk). A weight transfer ends
  only once the **capture point** (:meth:`ContactForceBalance.capture_point`) is within
  :data:`CAPTURE_POINT_ARRIVAL_M` of its target, so that no foot lifts off while the body still
  moves towards the other one (``overrun_s`` in ``finished`` says how long that took
  beyond its duration); after three times its duration it is ``aborted``. A transfer
  faster than the feet can carry is slowed down when it starts
  (:meth:`WalkReflex.shortest_transfer_s`; ``duration`` and ``stretched`` in ``started``). At the start the
  reflex crouches to :data:`~humanoid_primitives.core.balance.CROUCH_KNEE_FLEXION_RAD` of
  knee flexion over one second. The legs' part of other kinematic primitives (weight
  acceptance, support stretching, inclination) is subsumed by
  the reflex, which places the legs itself; their other joints (trunk, arms) follow them.
* **Kinematic primitives** (those not run by a learned model): their minimum-jerk
  contribution is added to the reference posture and its velocity to the reference
  velocity, so they superpose as in the paper's Fig. 4. A finished one leaves its final
  contribution in the reference.
* **Learned primitives** (leg bending; leg stretching with a held pelvis; the trunk's part
  of the inclination): the SVR model gives the torques of its chain's joints
  (:mod:`~humanoid_primitives.core.chains`) from ``[I, S, v_ankle, q_leg, q̇_leg]`` (the
  model is trained on the left leg; the right leg uses it mirrored), or for the
  inclination from ``[I, S, q, q̇]`` of the lumbar joint, which leans the upper body (the
  kinematic inclination's hips and ankles are the reflex's on the ground; with the pelvis
  held they do not move); these replace the other laws on those joints, and on the
  ground a swing leg's remaining joints keep the foot flat where it is. On the ground a
  ``leg_stretching`` command is the reflex's placement of the foot (its learned target is
  a point in the pelvis frame; the walk's swing ends at touchdown); with
  ``learned_set_down`` the learned stretching swings each dynamic step of
  0.2 m or more forward from mid-swing (:meth:`ExecutorCore._learned_set_down`). When an
  input is outside the training domain, that tick counts as a **fallback** tick: with
  a held pelvis the hold law towards the chain's posture that defines the intensity's
  target, on the ground the balance reflex's own torques on those joints (status
  ``fallback`` once per primitive, and the share of fallback ticks in ``finished``; for a
  learned set-down in its dynamic step's result, without a status). The model and its
  fallback are blended: the model's share of the torques moves by 1/20 a tick
  (:data:`~humanoid_primitives.core.learned.MODEL_BLEND_S`, 20 ms from one to the other), up while the input is in its
  domain, down outside, and on the ground it starts at 0 (from the reflex that drove the
  joints), so that neither the start nor a run of ticks in and out of the domain makes
  the torques jump (switched tick by tick, a learned bending's first
  50 ms in the static walk swung its hip by 100-160 N·m a tick); on the ground the swing
  leg's other joints keep its foot flat by the same share (the rest: the reflex's swing
  path). Not blended: the end of a learned primitive (the reflex takes the joints at
  once; in four static half-steps the largest torque change at an end was 18 N·m), the learned
  set-down and the learned support leg (both options, off by default). A learned primitive
  finishes once its duration has passed and its task point is slower than 2 cm/s (the
  trunk: 0.02 rad/s), or after three times its duration; a leg's joints then hold where
  they are (with a held pelvis; on the ground the reflex's swing path takes the leg on).
  A finished inclination's lean is then
  **held by its model** (the model at its target: the torque it learned to hold the lean
  still, ``held_by_model`` in ``finished``), as a kinematic one leaves its lean in the
  reference, until the next inclination starts; ticks outside the training domain take
  the fallback law, and a reset, a stale state or the start of a dynamic step end the
  hold (the posture hold takes the trunk where it is: held in the world through the
  pendulum walk, the lean fed the pelvis's pitch back onto it, and the 0.9 s walk of the
  envelope fell after 6 half-steps, 2 of 20 walks at 1.0 s from other start times fell;
  without the hold none); a cancel leaves it, as it leaves a kinematic lean. With the
  pelvis held two learned primitives of one leg may follow each other (not overlap in
  their scheduled times, also after an ``update``): the one that starts takes the leg from
  one still settling (``superseded_by`` in the earlier one's ``finished``), so that a
  learned bending and a learned stretching make the paper's swing. On the ground a leg
  (and the trunk) has at most one learned primitive scheduled at a time.

With a **learned support leg** (``support_model``: the executor node's ``learned_support``,
off by default: in the walk its torques chatter from tick to tick), the static gait's
single support leg is driven by the learned support-leg stretching (trained with its
foot held) on its ankle pitch, knee and hip pitch, limited to what the foot carries (the
ankle's torque to a pressure inside the sole), the reflex keeping its roll and yaw, the
swing leg and the trunk; on ticks outside the model's training domain those joints keep
the reflex's torques
(:meth:`ExecutorCore._learned_support`).

Whenever the set of feet carrying load changes (a foot with more than
:data:`SUPPORT_LOAD_N`), a ``contact`` status names the feet now on the ground: the
planner times touchdown by it without subscribing to the 1 kHz contact stream.

When the pelvis comes down below ``fall_pelvis_height_m`` (the simulator's fall height;
a non-foot link on the ground, which the simulator also counts, is not seen here) a
``fallen`` status (``"id": null``, with the pelvis's height) says the robot fell, and
every primitive running or scheduled is ``aborted`` ("the robot fell"); a new primitive
or schedule is then ``rejected`` (:data:`~protocol.FALLEN_REASON`) until the simulation is
reset (its clock goes back: the robot stands anew), as the planner refuses walks till then.

Statuses are JSON texts (:func:`protocol.status_message`) collected in :attr:`outbox`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import partial
from typing import NamedTuple

import numpy as np

from humanoid_primitives.core import protocol
from humanoid_primitives.core.balance import (
    CROUCH_KNEE_FLEXION_RAD,
    DYNAMIC_STEP_LENGTH_PER_INTENSITY_M,
    LANDING_TOLERANCE_M,
    SUPPORT_LOAD_N,
    BalanceTarget,
    ContactForceBalance,
    DynamicStep,
    ReferenceVelocity,
    WalkReflex,
)
from humanoid_primitives.core.chains import SupportLeg
from humanoid_primitives.core.control import PostureController
from humanoid_primitives.core.dynamics import RigidBodyDynamics, rotation_matrix
from humanoid_primitives.core.learned import LearnedPrimitive, ModelBlend
from humanoid_primitives.core.primitives import (
    Activation,
    PrimitiveInstance,
    PrimitiveLibrary,
    speed_from_duration,
)
from humanoid_primitives.core.robot_model import SIDES, RobotModel, other_side
from humanoid_primitives.core.simulator import SimConfig, SimState
from humanoid_primitives.core.svr_model import LEARNED_PRIMITIVES, SvrModel

# a weight transfer whose path was slowed down (started, or the accepted of an update):
STRETCHED_TRANSFER = "slowed down until the centre of pressure stays inside the feet"
SET_DOWN_INTENSITY = 1.0  # the learned stretching's, swinging a dynamic step's leg forward (learned_set_down):
# its ankle target is then 16.5 cm ahead of the hip, at the sole's height in the walk's crouch
SET_DOWN_MIN_STEP_M = 0.2  # shorter dynamic steps (and the closing one) are set down by the reflex
SET_DOWN_TURN_BACK_M = 0.01  # a learned set-down's ankle this much further from its foothold than it came: the reflex's
SET_DOWN_LOWEST_M = 0.015  # a learned set-down's ankle this high above where it stands
SET_DOWN_EARLY_S = 0.1  # this long or longer before the set-down's planned end: the reflex's, to land on time
SET_DOWN_DRIVEN = ("hip_y", "knee")  # the model's joints it drives; its hip roll places the foot sideways by the reflex
# The learned support leg (support_model): its intensity puts its hip target 5.3 cm ahead of the ankle, where the
# static walk's single support ends (measured: 5.0-5.7 cm); its speed that of the walk's 1.0 s of single support
SUPPORT_INTENSITY = 0.8
SUPPORT_DURATION_S = 1.0
SETTLED_TASK_SPEED = 0.02  # m/s (the ankle), rad/s (the trunk): a learned primitive has arrived
LEARNED_TIMEOUT_FACTOR = 3.0
CAPTURE_POINT_ARRIVAL_M = 0.03  # a weight transfer ends once its capture point is this close to its target
# A bending or stretching due on the ground may lift a foot carrying at most this share of the load on the feet
# (the static gait's bendings start at 7-17 %; standing on both feet each carries about half)
MAX_LIFTED_LOAD_SHARE = 0.35
LIFTING_PRIMITIVES = ("leg_bending", "leg_stretching")
STATIC_WALK_PRIMITIVES = ("weight_transfer", "leg_bending", "leg_stretching")  # the quasi-static walk's
WALK_PRIMITIVES = (*STATIC_WALK_PRIMITIVES, "dynamic_step")  # the walk reflex's targets on the ground
MAX_START_AHEAD_S = 600.0
DYNAMIC_MAX_AHEAD_S = 10.0  # a dynamic step starts at most this far ahead (each plan spans it)
DYNAMIC_FIRST_LEAD_S = 0.5  # the first dynamic step of a walk starts at least this far ahead
TIME_TOLERANCE_S = 1e-4  # dynamic steps overlapping by less are none (the planner's rounding)


class _SetDownTick(NamedTuple):
    """A tick of a learned set-down: its leg, its ankle (3,) m in the world, the model's
    joints (3,) (indices), the joints it drives (indices) and their torques N·m (None on a
    fallback tick: the reflex's)."""

    side: str
    ankle: np.ndarray
    joints: np.ndarray
    driven: np.ndarray
    torques: np.ndarray | None


@dataclass
class _LearnedSetDown:
    """A dynamic step's set-down driven by the learned leg stretching (``key``: the
    step's command id) and its ticks so far."""

    key: str
    side: str
    intensity: float
    speed: float
    ticks: int = 0
    fallback_ticks: int = 0
    handed_back: str | None = None  # why the reflex took the leg back before the set-down's end
    closest_m: float = np.inf  # the ankle's closest horizontal approach to its end at the foothold so far

    def result(self) -> dict:
        result = {"intensity": self.intensity, "ticks": self.ticks,
                  "fallback_share": round(self.fallback_ticks / max(self.ticks, 1), 4)}  # fmt: skip
        return result if self.handed_back is None else {**result, "handed_back": self.handed_back}


@dataclass(frozen=True)
class _LearnedHold:
    """A finished learned inclination whose model goes on holding its lean."""

    primitive: str
    intensity: float
    speed: float
    joints: np.ndarray


@dataclass
class _Run:
    """A started or pending primitive."""

    command: protocol.StartCommand
    start: float
    joints: np.ndarray  # indices of the joints it drives
    learned: bool
    instance: PrimitiveInstance | None = None  # kinematic primitives
    intensity: float = 0.0  # learned primitives: current I, duration
    duration: float = 0.0
    started: bool = False
    ticks: int = 0
    fallback_ticks: int = 0
    fallback_reported: bool = False
    landing: dict | None = None  # a dynamic step on the ground: where its foot landed, once it has
    riding: bool = False  # a leg bending started while dynamic steps were scheduled: it rides on their swing

    @property
    def end(self) -> float:
        return self.start + self.duration

    def overlap_s(self, start: float, duration: float) -> float:
        """s its scheduled time shares with ``duration`` s from ``start`` (negative: apart)."""
        return min(self.end, start + duration) - max(self.start, start)

    @property
    def step_length_m(self) -> float:
        """A dynamic step's: m ahead of the other foot (its intensity's)."""
        return self.instance.activation.intensity * DYNAMIC_STEP_LENGTH_PER_INTENSITY_M

    @property
    def label(self) -> str:
        return self.command.primitive + (f" ({self.command.side})" if self.command.side else "")


class ExecutorCore:
    """Turns primitive commands and states into torques (see the module text).

    ``learned``: the learned primitives' models (:func:`~humanoid_primitives.core.svr_model.load_learned`;
    None or empty: every primitive by the laws of the kinematic ones).
    ``fixed_base``: the pelvis is held in the simulator (as in the data generation): the
    hold law compensates gravity only.
    ``step_adjustment``: the dynamic walk moves a flying foot's foothold to catch a
    push (:meth:`WalkReflex.adjust_step`).
    ``learned_set_down``: the learned leg stretching sets a dynamic step's foot down
    (:meth:`_learned_set_down`; without its model: the reflex).
    ``support_model``: the learned support-leg stretching
    (:func:`~humanoid_primitives.core.svr_model.load_model`); with it the static gait's
    single support leg is driven by it (:meth:`_learned_support`).
    """

    def __init__(
        self,
        model: RobotModel,
        library: PrimitiveLibrary,
        learned: Iterable[SvrModel] | None,
        time_step: float,
        fixed_base: bool = False,
        hold_refresh_ticks: int = 10,
        feedback_delay: float = 0.0,
        step_adjustment: bool = True,
        learned_set_down: bool = False,
        support_model: SvrModel | None = None,
        fall_pelvis_height_m: float = SimConfig.fall_pelvis_height,
    ) -> None:
        if not (isinstance(hold_refresh_ticks, int) and hold_refresh_ticks >= 1):
            raise ValueError(f"hold_refresh_ticks must be a positive integer, got {hold_refresh_ticks!r}")
        self.model = model
        self.library = library
        self.time_step = time_step
        self.fixed_base = fixed_base
        self.hold_refresh_ticks = hold_refresh_ticks
        self.feedback_delay = feedback_delay
        self.step_adjustment = bool(step_adjustment)
        self.learned_set_down = bool(learned_set_down)
        self.fall_pelvis_height_m = float(fall_pelvis_height_m)
        self.fallen = False  # the pelvis came down below the fall height (until the simulation is reset)
        if support_model is not None and support_model.meta.get("primitive") != "support_stretching":
            raise ValueError(f"the support model is one of {support_model.meta.get('primitive')!r}")
        self.dynamics = RigidBodyDynamics(model, fixed_base=fixed_base)
        self._fixed = self.dynamics if fixed_base else RigidBodyDynamics(model, fixed_base=True)
        self.learned: dict[str, LearnedPrimitive] = {}
        for svr in learned or ():
            primitive = svr.meta.get("primitive")
            if primitive not in LEARNED_PRIMITIVES:
                raise ValueError(f"a learned model of {primitive!r}: only {', '.join(LEARNED_PRIMITIVES)} are learned")
            if primitive in self.learned:
                raise ValueError(f"two learned models of {primitive}")
            self.learned[primitive] = LearnedPrimitive(svr, model, library, self._fixed)
        stretching = self.learned.get("leg_stretching")  # a learned set-down's driven joints, per side, of its chain
        self._set_down_driven = {} if stretching is None else {
            side: np.isin(chain.joint_names, [f"{side}_{joint}" for joint in SET_DOWN_DRIVEN])
            for side, chain in stretching.chains.items()
        }  # fmt: skip
        self.support_model = support_model
        self._support_legs = {} if support_model is None or fixed_base else {
            side: SupportLeg(model, side) for side in SIDES
        }  # fmt: skip
        if support_model is not None:
            low, high = support_model.meta["recipe"]["speed_range"]
            self._support_speed = float(np.clip(speed_from_duration(SUPPORT_DURATION_S), low, high))
        # Gains are bounded for the step plus the state-to-command delay of the loop (a
        # torque computed from an old state acts like a longer explicit step).
        self.walk = None if fixed_base else self._new_walk_reflex()
        self.controller = PostureController(self.dynamics, model.standing_posture(), time_step + feedback_delay)
        self.hold_posture: np.ndarray | None = None
        self.runs: dict[str, _Run] = {}
        self.outbox: list[str] = []
        self.now = 0.0
        self.ticks = 0
        self.model_blend = ModelBlend(time_step)
        self.torque_sums = {"learned": 0.0, "fallback": 0.0, "reflex": 0.0, "hold": 0.0}
        # the learned support leg's ticks: its torques as they are, limited to what the foot carries, outside its domain
        self.support_ticks = {"learned": 0, "limited": 0, "outside": 0}
        self._hold_torque = np.zeros(model.n_joints)
        self._hold_support: tuple[str, ...] = SIDES
        self._last_state: SimState | None = None
        self._reference_velocity = ReferenceVelocity(self.walk.balance.legs, time_step) if self.walk else None
        self._walk_started = False
        self._deferred: Callable[[], None] | None = None  # the refresh command() left to refresh()
        self._planned_landing: dict[str, np.ndarray] = {}  # side -> (3,) m, where a stretching foot is sent
        self._held_lean: _LearnedHold | None = None  # the trunk's lean, held by its model after it finished
        self._set_down: _LearnedSetDown | None = None  # the last dynamic step set down by the learned stretching
        self._leg_joints = np.concatenate([self.walk.balance.legs[s].indices for s in SIDES]) if self.walk else []

    @property
    def model_driven(self) -> tuple[str, ...]:
        """The primitives a learned model drives as commands here: on the ground not the leg
        stretching (the reflex places the foot on the ground; a model's target is a point in
        the pelvis frame; ``learned_set_down`` uses it inside the dynamic step instead)."""
        return tuple(primitive for primitive in self.learned if self.walk is None or primitive != "leg_stretching")

    def _new_walk_reflex(self) -> WalkReflex:
        posture = self.model.standing_posture(CROUCH_KNEE_FLEXION_RAD)
        balance = ContactForceBalance(self.dynamics, posture, self.time_step, self.feedback_delay)
        return WalkReflex(balance, self.step_adjustment)

    # ---------------------------------------------------------------- commands
    def submit(self, command: protocol.PrimitiveCommand, now: float | None = None) -> None:
        """Validate and apply one command at sim time ``now`` (default: the last state's).
        Raises ProtocolError (naming the field) and changes nothing when it is rejected
        (a primitive or a schedule after a fall, too: :data:`~protocol.FALLEN_REASON`, until
        the simulation is reset); otherwise ``accepted`` statuses go to the outbox."""
        now = self.now if now is None else now
        steps_before = self._dynamic_steps()
        if self.fallen and isinstance(command, protocol.StartCommand | protocol.ScheduleCommand):
            single = isinstance(command, protocol.StartCommand)
            identifier = command.id if single else next((c.id for c in command.commands), None)
            raise protocol.ProtocolError("primitive" if single else "commands", protocol.FALLEN_REASON, identifier)
        if isinstance(command, protocol.StartCommand):
            self.outbox.append(self._accept([self._prepare(command, now)], now)[0])
        elif isinstance(command, protocol.ScheduleCommand):
            runs = []
            for k, entry in enumerate(command.commands):
                try:
                    runs.append(self._prepare(entry, now, others=runs))
                except protocol.ProtocolError as error:
                    raise protocol.ProtocolError(f"commands[{k}].{error.field}", error.reason, entry.id) from None
            self.outbox.extend(self._accept(runs, now))
        elif isinstance(command, protocol.UpdateCommand):
            self._update(command, now)
        elif isinstance(command, protocol.CancelCommand):
            if command.id is None:
                self.outbox.append(protocol.status_message("accepted", None, now, op="cancel", all=True))
                self._end_all("cancelled (all)")
            else:
                run = self._running(command.id)
                self.outbox.append(protocol.status_message("accepted", command.id, now, op="cancel"))
                self._end(run, "aborted", reason="cancelled")
        else:
            raise TypeError(f"not a primitive command: {command!r}")
        steps = self._dynamic_steps()
        planned = self.walk is not None and self._walk_started and (steps or self.walk.pattern is not None)
        if steps != steps_before and planned:  # (no step left: the reference comes to rest)
            self.walk.plan(now, steps)

    def _end_all(self, reason: str) -> None:
        for run in list(self.runs.values()):
            if run.command.id in self.runs:  # (ending a dynamic step may end the later ones)
                self._end(run, "aborted", reason=reason)

    def _dynamic_steps(self) -> list[DynamicStep]:
        """The scheduled dynamic steps (running or pending), in the order of their starts."""
        runs = sorted((r for r in self.runs.values() if r.command.primitive == "dynamic_step"), key=lambda r: r.start)
        return [DynamicStep(r.command.id, r.command.side, r.start, r.duration, r.step_length_m) for r in runs]

    def _running(self, identifier: str) -> _Run:
        try:
            return self.runs[identifier]
        except KeyError:
            raise protocol.ProtocolError("id", f"no running or pending primitive {identifier}", identifier) from None

    def _prepare(self, command: protocol.StartCommand, now: float, others: list[_Run] = ()) -> _Run:
        def error(name, reason):
            return protocol.ProtocolError(name, reason, command.id)

        if command.id in self.runs or any(r.command.id == command.id for r in others):
            raise error("id", f"{command.id} is already in use by a running or pending primitive")
        if command.primitive not in self.library:
            known = ", ".join(self.library.definitions)
            raise error("primitive", f"unknown primitive {command.primitive!r}; known: {known}")
        definition = self.library[command.primitive]
        if definition.sided and command.side is None:
            raise error("side", f"missing: {command.primitive} needs left or right")
        if not definition.sided and command.side is not None:
            raise error("side", f"{command.primitive} has no side")
        start = now if command.start is None else command.start
        if start < now - protocol.PAST_TOLERANCE_S:
            raise error("start", f"{start:g} s is in the past (now {now:.3f} s)")
        if start > now + MAX_START_AHEAD_S:
            raise error("start", f"more than {MAX_START_AHEAD_S:g} s ahead (now {now:.3f} s)")
        duration = definition.default_duration if command.duration is None else command.duration
        if self.walk is not None and command.primitive in WALK_PRIMITIVES:
            self._check_walk_compatible(command, start, duration, [*self.runs.values(), *others], now)
        amplitudes = definition.amplitudes(self.model, command.side)
        if command.primitive in self.model_driven:
            self._check_learned_domain(command.primitive, command.intensity, duration, command.id)
            joints = self.learned[command.primitive].chains[command.side].indices
            self._check_leg_free(command, start, duration, [*self.runs.values(), *others], "primitive")
            return _Run(command, start, joints, True, intensity=command.intensity, duration=duration)
        activation = Activation(start, duration, command.intensity)
        instance = PrimitiveInstance(definition, command.side, activation, amplitudes)
        return _Run(command, start, np.flatnonzero(amplitudes), False, instance=instance, duration=duration)

    def _check_walk_compatible(
        self, command: protocol.StartCommand, start: float, duration: float, runs: list[_Run], now: float
    ) -> None:
        """On the ground the quasi-static walk's primitives and dynamic steps exclude each
        other (a leg bending scheduled with dynamic steps rides on their swing), dynamic
        steps follow each other without overlapping (by more than :data:`TIME_TOLERANCE_S`),
        the first of a walk starts at least :data:`DYNAMIC_FIRST_LEAD_S` ahead (the
        pressure moves onto the support foot meanwhile) and none more than
        :data:`DYNAMIC_MAX_AHEAD_S` ahead."""

        def error(name, reason):
            return protocol.ProtocolError(name, reason, command.id)

        dynamic = command.primitive == "dynamic_step"
        steps = [run for run in runs if run.command.primitive == "dynamic_step"]
        rides = command.primitive == "leg_bending" and bool(steps)
        for run in runs:
            if rides and run.command.primitive == "dynamic_step":
                continue
            if dynamic and run.command.primitive == "leg_bending" and not (run.started and not run.riding):
                continue  # a bending that will ride on the step
            if dynamic and run.command.primitive in STATIC_WALK_PRIMITIVES:
                raise error("primitive", f"{run.label} ({run.command.id}) of the quasi-static walk is scheduled")
            if not dynamic and run.command.primitive == "dynamic_step":
                raise error("primitive", f"the dynamic step {run.command.id} is scheduled")
            overlapping = run.overlap_s(start, duration) > TIME_TOLERANCE_S
            if dynamic and run.command.primitive == "dynamic_step" and overlapping:
                raise error("start", f"overlaps the dynamic step {run.command.id} ({run.start:.3f} to {run.end:.3f} s)")
        if dynamic:
            protocol.check_half_step_duration("dynamic", duration, command.id)
            if start > now + DYNAMIC_MAX_AHEAD_S:
                raise error("start", f"a dynamic step starts at most {DYNAMIC_MAX_AHEAD_S:g} s ahead (now {now:.3f} s)")
            if not steps and start < now + DYNAMIC_FIRST_LEAD_S - TIME_TOLERANCE_S:
                raise error("start", f"the first dynamic step starts at least {DYNAMIC_FIRST_LEAD_S:g} s ahead "
                                     f"(now {now:.3f} s)")  # fmt: skip
        pattern = self.walk.pattern
        if not dynamic and not rides and pattern is not None and now < pattern.end:
            raise error("primitive", f"the dynamic walk comes to rest until {pattern.end:.3f} s")

    def _check_leg_free(self, command, start: float, duration: float, runs: list[_Run], field: str) -> None:
        """A learned primitive of ``command``'s leg from ``start`` for ``duration`` s: with
        the pelvis held another learned one of that leg may come before or after it but not
        overlap its scheduled time; on the ground none may be scheduled (a bending riding on
        a dynamic step keeps the leg until the lift ends, whatever its duration)."""
        for run in runs:
            if not run.learned or run.command.side != command.side or run.command.id == command.id:
                continue
            if self.walk is not None:
                raise protocol.ProtocolError(field, f"{run.label} ({run.command.id}) already drives these joints",
                                             command.id)  # fmt: skip
            if run.overlap_s(start, duration) > TIME_TOLERANCE_S:
                raise protocol.ProtocolError(field, f"{run.label} ({run.command.id}) drives these joints from "
                                                    f"{run.start:.3f} to {run.end:.3f} s", command.id)  # fmt: skip

    def _check_learned_domain(self, primitive: str, intensity: float, duration: float, identifier: str) -> None:
        """The learned model was trained on a range of intensities and speeds: refuse others."""
        learned = self.learned[primitive]
        low, high = learned.intensity_range
        if not low <= intensity <= high:
            raise protocol.ProtocolError(
                "intensity", f"the learned {primitive} knows [{low:g}, {high:g}], got {intensity:g}", identifier
            )
        shortest, longest = learned.duration_range
        if not shortest - 1e-9 <= duration <= longest + 1e-9:
            raise protocol.ProtocolError(
                "duration",
                f"the learned {primitive} knows [{shortest:.3f}, {longest:.3f}] s, got {duration:g}",
                identifier,
            )

    def _accept(self, runs: list[_Run], now: float) -> list[str]:
        for run in runs:
            self.runs[run.command.id] = run
        return [protocol.status_message("accepted", r.command.id, now, start=round(r.start, 6)) for r in runs]

    def _update(self, command: protocol.UpdateCommand, now: float) -> None:
        run = self._running(command.id)
        stretched = {}  # a running weight transfer's path slowed down to what the feet carry
        if run.learned:
            intensity = run.intensity if command.intensity is None else command.intensity
            duration = run.duration if command.duration is None else command.duration
            self._check_learned_domain(run.command.primitive, intensity, duration, command.id)
            self._check_leg_free(run.command, run.start, duration, list(self.runs.values()), "duration")
            run.intensity, run.duration = intensity, duration
        elif run.command.primitive == "dynamic_step" and self.walk is not None:
            if run.started:
                raise protocol.ProtocolError("id", f"{command.id} has lifted its foot: a dynamic step cannot change "
                                                   "once it has started", command.id)  # fmt: skip
            activation = run.instance.activation
            duration = activation.duration if command.duration is None else command.duration
            others = [r for r in self.runs.values() if r is not run]
            self._check_walk_compatible(run.command, run.start, duration, others, now)
            activation.retarget(now, command.intensity, duration)
            run.duration = activation.duration
        else:
            activation = run.instance.activation
            if run.started and now >= activation.end:  # a weight transfer waiting for its capture point
                raise protocol.ProtocolError("id", f"{command.id} has run its duration: nothing left to change",
                                             command.id)  # fmt: skip
            activation.retarget(max(now, 0.0), command.intensity, command.duration)
            run.duration = activation.duration
            if self.walk is not None and run.started and run.command.primitive == "weight_transfer":
                # the centre of mass goes on from where its path is now to the new end
                remaining = max(activation.end - now, 1e-3)
                path_s = self.walk.transfer(run.command.side, activation.intensity, now, remaining, retarget=True)
                stretched = self._stretch_transfer(run, now, path_s, remaining)
        self.outbox.append(
            protocol.status_message("accepted", command.id, now, op="update", intensity=run.intensity
                                    if run.learned else run.instance.activation.intensity,
                                    **{"duration": run.duration, **stretched})
        )  # fmt: skip

    @staticmethod
    def _stretch_transfer(run: _Run, now: float, path_s: float, planned_s: float) -> dict:
        """A weight transfer whose centre-of-mass path from ``now`` takes ``path_s`` where
        ``planned_s`` was asked (the walk slowed it down to what the feet carry) ends that
        much later; the status fields that say so (empty when it was not slowed)."""
        if path_s <= planned_s + 1e-9:
            return {}
        activation = run.instance.activation  # (its duration counts from its start)
        activation.retarget(now, None, now + path_s - activation.start)
        run.duration = activation.duration
        return {"duration": round(run.duration, 3), "stretched": STRETCHED_TRANSFER}

    # -------------------------------------------------------------------- loop
    def step(self, state: SimState) -> np.ndarray:
        """One whole tick, as the in-process runs take it: :meth:`command` for ``state``,
        then :meth:`refresh`."""
        tau = self.command(state)
        self.refresh()
        return tau

    def command(self, state: SimState) -> np.ndarray:
        """(n_joints,) N·m for ``state``; statuses of what started or ended go to the outbox.
        A state older than the last one means the simulation was reset: every primitive is
        aborted and the new posture is held.

        The slow part of a tick, the model-based terms refreshed every
        ``hold_refresh_ticks`` ticks and when the measured contacts change (the contact
        forces, about 0.7 ms; the held pelvis's gravity term), is left to :meth:`refresh`,
        to be done once the torques are out: they apply from the next tick on (on the tick
        a contact changes, the torques still have the forces of the support before). Only a
        walk's first tick, and a held pelvis's first after a start or a reset, compute them
        before their torques."""
        self._deferred = None
        if self.ticks and state.time_s < self.now - 1e-6:
            self._restart(state.time_s)
        self.now = t = state.time_s
        q, dq = state.q, state.dq
        self._last_state = state
        first_hold = self.hold_posture is None  # the first tick, or the first after a reset
        if first_hold:
            self.hold_posture = q.copy()
        fresh = self.walk is not None and not self._walk_started
        if fresh:  # before any walk primitive starts
            self.walk.reset(state)
            self._walk_started = True
            steps = self._dynamic_steps()
            if steps:
                self.walk.plan(t, steps)
        for run in list(self.runs.values()):  # a dynamic step ends before the next one starts
            if run.started and run.command.primitive == "dynamic_step" and self.walk is not None and t >= run.end:
                self._end_dynamic_step(run)
        self._check_fall(state)
        for run in list(self.runs.values()):
            if run.command.id in self.runs and not run.started and run.start <= t + 1e-9:
                if self._dynamic_step_blocked(run) or self._lifts_a_loaded_foot(run, state):
                    continue
                run.started = True
                if run.learned:
                    self._supersede(run, state)
                    if run.command.side is None:  # a new inclination takes the trunk from the held lean
                        self._held_lean = None
                details = {"primitive": run.command.primitive, "side": run.command.side, "learned": run.learned}
                if run.learned:
                    learned = self.learned[run.command.primitive]
                    target = learned.target(run.command.side, run.intensity)
                    details[f"{learned.task}_target_{learned.unit}"] = target.round(4).tolist()
                if self.walk is not None:
                    details.update(self._start_walk_primitive(run, state))
                self.outbox.append(protocol.status_message("started", run.command.id, t, **details))
        q_ref, dq_ref = self.hold_posture.copy(), np.zeros_like(q)
        for run in self.runs.values():
            if run.started and not run.learned:
                delta, delta_velocity, _ = run.instance.contribution(t)
                q_ref += delta
                dq_ref += delta_velocity
        support = self._support(state)
        if support != self._hold_support or self.ticks == 0:
            self.outbox.append(protocol.status_message("contact", None, t, feet=list(support)))
        refresh = fresh or self.ticks % self.hold_refresh_ticks == 0 or support != self._hold_support
        self._hold_support = support
        modelled: list[tuple[float, float, bool]] = []  # the models' this tick: Σ|τ| N·m, model's share, a leg's
        if self.walk is None:  # a held pelvis: gravity and PD
            if refresh:
                self._defer(partial(self._refresh_hold, q), now=first_hold)
            kp, kd = self.controller.gains(())
            tau = self._hold_torque + kp * (q_ref - q) + kd * (dq_ref - dq)
        else:
            tau, set_down = self._walk_torques(state, q_ref, refresh, fresh)
            if set_down is not None:
                modelled.append(set_down)
            support_leg = self._learned_support(state, support, tau)
            if support_leg is not None:
                modelled.append(support_leg)
        held = self._held_lean  # (an inclination finishing this tick holds its lean from the next one)
        for run in list(self.runs.values()):
            if not run.started or run.command.id not in self.runs:
                continue
            if run.learned and run.riding and not self._riding(run):
                self._hand_over(run, state)
                continue
            if run.learned:
                torques, share = self._learned_torques(run, state, tau[run.joints])
                tau[run.joints] = torques
                modelled.append((float(np.abs(torques).sum()), share, run.command.side is not None))
            elif run.command.primitive == "dynamic_step" and self.walk is not None:
                continue  # it ends before the starts
            elif t >= run.instance.activation.end and not self._awaits_completion(run, t):  # (kinematic)
                if self._still_swinging(run):  # waited three durations: no touchdown will come
                    self._end(run, "aborted", reason=f"no touchdown within {LEARNED_TIMEOUT_FACTOR:g} × its duration")
                    continue
                if self._capture_point_away(run):
                    error = self._capture_error_m()
                    self._end(run, "aborted", reason=f"capture point still {error:.3f} m from its target "
                                                     f"after {LEARNED_TIMEOUT_FACTOR:g} × its duration")  # fmt: skip
                    continue
                self.hold_posture += run.instance.contribution(t)[0]
                self._end(run, "finished", result=self._kinematic_result(run, state, q_ref))
        if held is not None:
            torques, share, *_ = self._model_torques(
                held.primitive, None, held.intensity, held.speed, state, tau[held.joints]
            )
            tau[held.joints] = torques
            modelled.append((float(np.abs(torques).sum()), share, False))
        learned_sum = sum(applied * share for applied, share, _ in modelled)
        fallback_sum = sum(applied * (1.0 - share) for applied, share, _ in modelled)
        learned_on_legs = sum(applied for applied, _, on_leg in modelled if on_leg)
        total = float(np.abs(tau).sum())
        reflex_sum = 0.0  # on the ground the legs' torques (those not learned) are the balance reflex's
        if self.walk is not None:
            reflex_sum = float(np.abs(tau[self._leg_joints]).sum()) - learned_on_legs
        self.torque_sums["learned"] += learned_sum
        self.torque_sums["fallback"] += fallback_sum
        self.torque_sums["reflex"] += reflex_sum
        self.torque_sums["hold"] += max(total - learned_sum - fallback_sum - reflex_sum, 0.0)
        self.ticks += 1
        return tau

    def refresh(self) -> None:
        """The refresh the last :meth:`command` left to be done after its torques (none
        on most ticks)."""
        work, self._deferred = self._deferred, None
        if work is not None:
            work()

    def _defer(self, work: Callable[[], None], now: bool) -> None:
        """Do ``work`` now, or leave it to :meth:`refresh`."""
        if now:
            work()
        else:
            self._deferred = work

    def _refresh_hold(self, q: np.ndarray) -> None:
        self._hold_torque = self.dynamics.generalized_gravity(q)[6:]

    def _refresh_walk(self, state: SimState, target: BalanceTarget) -> None:
        """The contact forces for ``state`` and ``target``, and the step adjustment's look
        at the centre of mass just measured."""
        self.walk.balance.update_wrenches(state, target)
        self.walk.adjust_step(state.time_s, state)

    def _walk_torques(
        self, state: SimState, q_ref: np.ndarray, refresh: bool, first: bool
    ) -> tuple[np.ndarray, tuple[float, float, bool] | None]:
        """The balance reflex's torques (n_joints,) N·m on the floating base (``q_ref``
        holds every joint but the legs), with a learned set-down's on its leg; and while
        one runs, its Σ|τ| N·m, the model's share (1.0, or 0.0 on the reflex's fallback), True (a leg's).
        ``refresh``: the contact forces are refreshed for this tick's state (before these
        torques on the ``first`` tick of a walk, after them otherwise)."""
        walk, t = self.walk, state.time_s
        landed = walk.touched_down(state)
        if landed is not None:
            refresh = True
            for run in list(self.runs.values()):
                if run.command.id not in self.runs:
                    continue  # (ended by a landing before it)
                if run.started and run.command.primitive == "leg_stretching" and run.command.side == landed:
                    self._end(run, "finished", result=self._landing(landed))
                if run.started and run.command.primitive == "dynamic_step" and run.landing is None:
                    self._dynamic_landing(run, state)
        target = walk.target(t)
        balance = walk.balance
        if refresh:
            self._defer(partial(self._refresh_walk, state, target), now=first)
        q_ref = balance.reference(state, target, q_ref)
        set_down = self._learned_set_down(state)
        swinging = "" if walk.swing is None else walk.swing[0]  # (the trunk's side is None)
        learned_swing = {  # side -> (the model's joints, its share of them on the tick before)
            run.command.side: (run.joints, self.model_blend.last(run.command.side, self.ticks))
            for run in self.runs.values()
            if run.started and run.learned and run.command.side == swinging
        }
        if set_down is not None and set_down.torques is not None:
            learned_swing[set_down.side] = (set_down.joints, 1.0)
        for side, (joints, share) in learned_swing.items():
            # a learned swing: its other joints keep the foot flat where it is, blended with
            # the reflex's swing path (and that path's computed torque) as the model's torques
            # are with the reflex's
            leg = balance.legs[side]
            rotation = rotation_matrix(state.base_orientation)
            ankle = set_down.ankle if set_down is not None and side == set_down.side else balance.ankle(side, state)
            flat = leg.solve(state.base_position, rotation, ankle, np.eye(3))
            others = ~np.isin(leg.indices, joints)
            q_ref[leg.indices[others]] = share * flat[others] + (1.0 - share) * q_ref[leg.indices[others]]
            balance.swing_feedforward[leg.indices[others]] *= 1.0 - share
        sources = {side: self._reference_source(side, target, side in learned_swing) for side in SIDES}
        tau = balance.torques(state, target, q_ref, self._reference_velocity(q_ref, sources))
        if set_down is None:
            return tau, None
        if set_down.torques is not None:
            tau[set_down.driven] = set_down.torques
        return tau, (float(np.abs(tau[set_down.driven]).sum()), float(set_down.torques is not None), True)

    def _learned_set_down(self, state: SimState) -> _SetDownTick | None:
        """With ``learned_set_down``, a dynamic step's swing leg is swung forward by the
        learned leg stretching from mid-swing (the reflex lifts the foot): the model (its
        inputs hip roll, hip pitch and knee) drives hip pitch and knee
        (:data:`SET_DOWN_DRIVEN`; the hip roll follows the reflex's path, which places the
        foot sideways at its foothold) at intensity :data:`SET_DOWN_INTENSITY` and the speed
        of the set-down's duration, until the reflex takes the foot to set it down from
        where it is onto its foothold, on time: once the foot is past its closest approach
        (the ankle :data:`SET_DOWN_TURN_BACK_M` further from its foothold than it came: it
        turns back, or passes over the foothold) or comes down to :data:`SET_DOWN_LOWEST_M`
        above the ground :data:`SET_DOWN_EARLY_S` or more before the set-down's planned
        end, whichever is first; or at that end (then the reflex's path reaches down from
        the foothold), if the foot has not landed.
        The model's movement carries the foot forward, then back as it descends to its
        target (16.5 cm ahead of the hip), at times past the foothold or down early; the
        hand-back lands it where and when the walk planned (docs/walk.md gives what each
        rule mended). Steps shorter than :data:`SET_DOWN_MIN_STEP_M` (a closing step) are
        the reflex's. The model ignores the foothold, so a detected push (the step
        adjustment moves the foothold) or a stale state hands the leg back to the reflex
        too. Each hand-back gives its reason in the step's result (``handed_back``). While
        it runs, this tick's :class:`_SetDownTick` (its torques None on a fallback tick: an
        input outside the training domain, the reflex's torques along its own path); None
        when the reflex sets the foot down."""
        walk, learned = self.walk, self.learned.get("leg_stretching")
        swing, key = walk.swing, walk.swing_key
        if not self.learned_set_down or learned is None or swing is None or swing[1] != "stretching" or key is None:
            return None
        side, path, step = swing[0], swing[2], self.runs.get(key)
        length_m = 0.0 if step is None else step.step_length_m
        leg_taken = any(run.started and run.learned and run.command.side == side for run in self.runs.values())
        end_s = path.t0 + path.duration
        if length_m < SET_DOWN_MIN_STEP_M or leg_taken or state.time_s >= end_s:
            return None
        if self._set_down is None or self._set_down.key != key:
            low, high = learned.speed_range
            speed = min(max(speed_from_duration(path.duration), low), high)
            self._set_down = _LearnedSetDown(key, side, SET_DOWN_INTENSITY, round(speed, 4))
        record = self._set_down
        if record.handed_back is None and (walk.pushed or np.any(walk.step_adjustment != 0.0)):
            self._hand_back_set_down("a push: the step adjustment moves the foothold", state)
        if record.handed_back is None:
            ankle = walk.balance.ankle(side, state)
            miss_m = float(np.linalg.norm(ankle[:2] - path.end[:2]))
            record.closest_m = min(record.closest_m, miss_m)
            if miss_m > record.closest_m + SET_DOWN_TURN_BACK_M:
                reason = f"the foot past its closest approach, {record.closest_m:.3f} m from its foothold"
                self._hand_back_set_down(reason, state)
            elif (
                ankle[2] < walk.balance.anchors[side][2] + SET_DOWN_LOWEST_M and state.time_s < end_s - SET_DOWN_EARLY_S
            ):
                self._hand_back_set_down(f"the foot {SET_DOWN_LOWEST_M:g} m above the ground early", state)
        if record.handed_back is not None:
            return None
        joints = learned.chains[side].indices
        torques, in_domain, _, _ = learned.evaluate(side, record.intensity, record.speed, state.q[joints],
                                                    state.dq[joints], state)  # fmt: skip
        record.ticks += 1
        record.fallback_ticks += not in_domain
        driven = self._set_down_driven[side]
        return _SetDownTick(side, ankle, joints, joints[driven], torques[driven] if in_domain else None)

    def _learned_support(
        self, state: SimState, support: tuple[str, ...], tau: np.ndarray
    ) -> tuple[float, float, bool] | None:
        """With ``support_model``, in the static gait's single support (a swing running, no
        dynamic step, one foot carrying load: ``support``, this tick's :meth:`_support`)
        the support leg's ankle pitch, knee and hip pitch get the learned support-leg
        stretching's torques, written into ``tau``, at :data:`SUPPORT_INTENSITY` and the
        speed of :data:`SUPPORT_DURATION_S`, limited to what the foot carries
        (:meth:`~humanoid_primitives.core.chains.SupportLeg.carried`: the effort limits, the
        ankle's torque to a pressure inside the sole); on ticks outside its training domain
        they keep the reflex's (the fallback). Ticks are counted in :attr:`support_ticks`.
        The reflex keeps the rest: the leg's roll and yaw, the swing leg, the trunk. Returns
        (Σ|τ| N·m of those joints, the model's share: 1.0 in domain, else 0.0, True: a
        leg's), or None when it does not drive the leg."""
        if not self._support_legs or self.walk is None or self.walk.swing is None:
            return None
        dynamic = any(run.started and run.command.primitive == "dynamic_step" for run in self.runs.values())
        if len(support) != 1 or dynamic:
            return None
        leg = self._support_legs[support[0]]
        x, _ = leg.model_input(
            SUPPORT_INTENSITY, self._support_speed, state.q[leg.indices], state.dq[leg.indices], state
        )
        prediction = self.support_model.evaluate(x)  # (trained on the left: its vectors are the same on the right)
        if prediction.in_domain:
            carried = leg.carried(prediction.outputs)
            tau[leg.indices] = carried
            self.support_ticks["limited" if np.any(carried != prediction.outputs) else "learned"] += 1
        else:
            self.support_ticks["outside"] += 1
        return float(np.abs(tau[leg.indices]).sum()), float(prediction.in_domain), True

    def _hand_back_set_down(self, reason: str, state: SimState) -> None:
        """The learned set-down running now ends before its time: the reflex sets the foot
        down from where it is (to the foothold, moved by a step adjustment)."""
        record, walk = self._set_down, self.walk
        if record is None or record.handed_back is not None or walk.swing_key != record.key:
            return
        record.handed_back = reason
        walk.set_down_from(walk.balance.ankle(record.side, state), state.time_s)

    def _reference_source(self, side: str, target, learned: bool) -> tuple:
        """What a leg's reference comes from this tick (support, swing phase, ``learned``:
        a learned model drives it)."""
        if side in target.support:
            return ("support",)
        swing = self.walk.swing
        phase = swing[1] if swing is not None and swing[0] == side else None
        return ("swing", phase, id(swing[2]) if swing is not None else None, learned)

    def _dynamic_step_blocked(self, run: _Run) -> bool:
        """A dynamic step due while the other foot is still in the air cannot lift its own:
        it is aborted (and with it the dynamic walk)."""
        swing = None if self.walk is None else self.walk.swing
        if run.command.primitive != "dynamic_step" or swing is None:
            return False
        run.started = True  # it was due: ending it halts the walk
        self._end(run, "aborted", reason=f"the {swing[0]} foot had not landed when this step was due")
        return True

    def _lifts_a_loaded_foot(self, run: _Run, state: SimState) -> bool:
        """A leg bending or stretching due on the ground, with no dynamic step to ride on,
        whose foot still carries more than :data:`MAX_LIFTED_LOAD_SHARE` of the load on the
        feet (the weight was not transferred to the other foot first): lifting it would
        drop the robot, so it is aborted instead of started."""
        if self.walk is None or run.command.primitive not in LIFTING_PRIMITIVES or self._dynamic_steps():
            return False
        loads = dict(zip(SIDES, state.foot_loads))
        total = sum(loads.values())
        side, other = run.command.side, other_side(run.command.side)
        if total <= 0.0:  # no contact data yet (or the robot in the air): the lift's load is unknown
            reason = f"no foot carries load (no /foot_contacts yet?): the {other} foot must carry the robot first"
        elif loads[side] / total > MAX_LIFTED_LOAD_SHARE:
            reason = (f"the {side} foot carries {loads[side] / total:.0%} of the load, more than "
                      f"{MAX_LIFTED_LOAD_SHARE:.0%}: transfer the weight to the {other} foot first "
                      f"(weight_transfer, side {other})")  # fmt: skip
        else:
            return False
        self._end(run, "aborted", reason=reason)
        return True

    def _check_fall(self, state: SimState) -> None:
        """The robot fell (its pelvis below the fall height): ``fallen``, once, and every
        primitive aborted; after a reset (:meth:`_restart`) it may fall again."""
        height = float(state.base_position[2])
        if self.fallen or self.fixed_base or height >= self.fall_pelvis_height_m:
            return
        self.fallen = True
        self.outbox.append(protocol.status_message("fallen", None, state.time_s, pelvis_height_m=round(height, 4)))
        self._end_all(protocol.FELL)
        self._release_lean(state)
        self._hand_back_set_down(protocol.FELL, state)

    def _riding(self, run: _Run) -> bool:
        """A learned leg bending in the dynamic gait drives its leg while a dynamic step of
        that side lifts it (the first half of its single support)."""
        swing = self.walk.swing
        return swing is not None and swing[0] == run.command.side and swing[1] == "bending"

    def _supersede(self, run: _Run, state: SimState) -> None:
        """A learned primitive that starts takes its leg from one still settling there (past
        its scheduled time: they may not overlap)."""
        for other in list(self.runs.values()):
            settling = other.started and state.time_s >= other.end - TIME_TOLERANCE_S
            if other is not run and other.learned and other.command.side == run.command.side and settling:
                self._end(other, "finished", result=self._learned_result(other, state, superseded_by=run.command.id))

    def _hand_over(self, run: _Run, state: SimState) -> None:
        """The dynamic swing's second half begins (or there was none of this side): the
        learned bending ends and the reflex sets the foot down from where it is."""
        side = run.command.side
        if run.ticks == 0:
            self._end(run, "aborted", reason=f"no dynamic step lifts the {side} foot to ride on")
            return
        swing = self.walk.swing
        if swing is not None and swing[0] == side:
            self.walk.set_down_from(self.walk.balance.ankle(side, state), state.time_s)
        self._end(run, "finished", result=self._learned_result(run, state, handed_over=True))

    def _learned_result(self, run: _Run, state: SimState, **extra) -> dict:
        """What a learned primitive reached: its task point from the target
        (``ankle_target_error_m``, ``trunk_target_error_rad``), time, fallback share."""
        learned = self.learned[run.command.primitive]
        error = learned.target_error(run.command.side, run.intensity, state.q[run.joints], state)
        return {f"{learned.task}_target_error_{learned.unit}": round(error, 5),
                "t_prim_s": round(state.time_s - run.start, 4), **extra,
                "fallback_share": round(run.fallback_ticks / max(run.ticks, 1), 4)}  # fmt: skip

    def _dynamic_landing(self, run: _Run, state: SimState) -> None:
        """A dynamic step's foot has landed: re-plan from the feet as they stand, or abort
        the step when it landed more than :data:`LANDING_TOLERANCE_M` from its foothold."""
        walk = self.walk
        error = walk.landing_error_m(run.command.id)
        run.landing = {**self._touchdown(run.command.side), "landing_error_m": round(error, 5),
                       "step_adjustment_m": walk.step_adjustment.round(4).tolist()}  # fmt: skip
        if self._set_down is not None and self._set_down.key == run.command.id:
            run.landing["learned_set_down"] = self._set_down.result()
        self._set_down = None
        if error > LANDING_TOLERANCE_M:
            self._end(run, "aborted", reason=f"landed {error:.3f} m from its foothold (over {LANDING_TOLERANCE_M:g} m)",
                      result=run.landing)  # fmt: skip
        else:
            walk.plan(state.time_s, self._dynamic_steps())

    def _end_dynamic_step(self, run: _Run) -> None:
        """The end of a dynamic step's double support: finished if its foot has landed."""
        if run.landing is None:
            self._end(run, "aborted", reason="its foot had not landed by the end of its double support")
            return
        reference = self.walk.com_target(self.now)[0]
        error = float(np.linalg.norm(self.walk.balance.com[:2] - reference))
        self._end(run, "finished", result={**run.landing, "com_error_m": round(error, 5)})

    def _start_walk_primitive(self, run: _Run, state: SimState) -> dict:
        """Hand a starting walk primitive to the balance reflex; what it aims at, for ``started``."""
        walk, side, primitive, t = self.walk, run.command.side, run.command.primitive, state.time_s
        intensity = run.intensity if run.learned else run.instance.activation.intensity
        if primitive == "dynamic_step":
            self._release_lean(state)
            self._set_down = None  # (a former step's record, whatever its id)
            if run.command.id not in walk.footsteps:
                walk.plan(t, self._dynamic_steps())
            walk.step_off(run.command.id)
            return {"foothold_m": walk.footsteps[run.command.id].foothold.round(4).tolist()}
        if primitive == "weight_transfer":
            path_s = walk.transfer(side, intensity, t, run.duration)
            return {"com_target_m": walk.com_path[3].round(4).tolist(),
                    **self._stretch_transfer(run, t, path_s, run.duration)}  # fmt: skip
        if primitive == "leg_bending" and self._dynamic_steps():
            run.riding = True  # (with no swing of its side to ride on, it is aborted this tick)
            return {"rides_on": walk.swing_key} if self._riding(run) else {}
        if primitive == "leg_bending":
            walk.bend(side, intensity, t, run.duration)
        elif primitive == "leg_stretching":
            ankle = walk.balance.ankle(side, state)
            walk.stretch(side, intensity, t, run.duration, ankle)
            if walk.swing is not None and walk.swing[0] == side:
                self._planned_landing[side] = walk.swing[2].end.copy()
                return {"landing_target_m": walk.swing[2].end.round(4).tolist()}
        return {}

    def _touchdown(self, side: str) -> dict:
        """A touchdown of ``side`` now, as a landing result reports it (both gaits)."""
        anchor = self.walk.balance.anchors[side]
        return {"touched_down": True, "touchdown_s": round(self.now, 4), "landed_at_m": anchor.round(4).tolist()}

    def _landing(self, side: str) -> dict:
        """What a leg stretching's touchdown reached: where the foot landed against where it
        was sent."""
        planned = self._planned_landing.pop(side, None)
        anchor = self.walk.balance.anchors[side]
        result = self._touchdown(side)
        if planned is not None:
            result["landing_error_m"] = round(float(np.linalg.norm((anchor - planned)[:2])), 5)
        return result

    def _kinematic_result(self, run: _Run, state: SimState, q_ref: np.ndarray) -> dict:
        """What a finished primitive without a model reached: on the ground a weight transfer
        the centre-of-mass target, otherwise its joints their reference."""
        if self.walk is not None and run.command.primitive == "weight_transfer":
            error = np.linalg.norm(self.walk.balance.com[:2] - self.walk.com_path[3])
            overrun = max(state.time_s - run.instance.activation.end, 0.0)  # waiting for the capture point
            return {"com_error_m": round(float(error), 5), "capture_point_error_m": round(self._capture_error_m(), 5),
                    "overrun_s": round(overrun, 3)}  # fmt: skip
        if self.walk is not None and run.command.primitive == "leg_stretching":
            return {"touched_down": False}
        joints = run.joints if self.walk is None else np.setdiff1d(run.joints, self._leg_joints)
        if len(run.joints) and not len(joints):
            return {"subsumed_by_reflex": True}  # only leg joints, which the balance reflex places
        error = float(np.abs(q_ref - state.q)[joints].max()) if len(joints) else 0.0
        return {"joint_error_rad": round(error, 5)}

    def _still_swinging(self, run: _Run) -> bool:
        """On the ground: ``run`` is a leg stretching whose foot is still in the air."""
        swing = None if self.walk is None else self.walk.swing
        return run.command.primitive == "leg_stretching" and swing is not None and swing[0] == run.command.side

    def _capture_error_m(self) -> float:
        """m: the capture point from the end of the weight transfer's path."""
        return float(np.linalg.norm(self.walk.balance.capture_point() - self.walk.com_path[3]))

    def _capture_point_away(self, run: _Run) -> bool:
        """On the ground: ``run`` is a weight transfer whose capture point has not reached
        its target yet (within :data:`CAPTURE_POINT_ARRIVAL_M`)."""
        return (
            self.walk is not None
            and run.command.primitive == "weight_transfer"
            and self._capture_error_m() > CAPTURE_POINT_ARRIVAL_M
        )

    def _awaits_completion(self, run: _Run, t: float) -> bool:
        """A stretching swing leg ends at touchdown, a weight transfer when its capture
        point has arrived; after three times its duration either is aborted (a foot in the
        air then goes straight down, and the walk stops)."""
        waiting = self._still_swinging(run) or self._capture_point_away(run)
        return waiting and t < run.start + LEARNED_TIMEOUT_FACTOR * run.duration

    def _support(self, state: SimState) -> tuple[str, ...]:
        if self.fixed_base:
            return ()
        loads = state.foot_loads
        return tuple(side for side, load in zip(SIDES, loads) if load > SUPPORT_LOAD_N)

    def _model_torques(
        self, primitive: str, side: str | None, intensity: float, speed: float, state: SimState, reflex: np.ndarray
    ) -> tuple[np.ndarray, float, bool, str, np.ndarray]:
        """(torques on the chain's joints, the model's share of them, in_domain, reason,
        task-point velocity): the model's torques blended with the fallback's, on the
        ground the walk reflex's own (``reflex``), with a held pelvis the hold law towards
        the target; the model's share as :class:`ModelBlend` moves it. A model that did not
        drive the chain on the tick before starts on the ground at 0, from the reflex that
        drove it; with a held pelvis at 1 (the hold law before it held another posture, so
        starting from its fallback would be no smoother). A stretching that takes the leg
        from a bending, and a lean held after its inclination, go on from that model's share."""
        learned = self.learned[primitive]
        joints = learned.chains[side].indices
        q_chain, dq_chain = state.q[joints], state.dq[joints]
        torques, in_domain, reason, velocity = learned.evaluate(side, intensity, speed, q_chain, dq_chain, state)
        share = self.model_blend.advance(side, self.ticks, in_domain, fresh=0.0 if self.walk is not None else 1.0)
        if share < 1.0:
            if self.walk is not None:
                fallback = reflex
            else:
                kp, kd = self.controller.gains(())
                target = learned.target_joint_posture(side, intensity)
                fallback = self._hold_torque[joints] + kp[joints] * (target - q_chain) - kd[joints] * dq_chain
            torques = share * torques + (1.0 - share) * fallback
        return torques, share, in_domain, reason, velocity

    def _learned_torques(self, run: _Run, state: SimState, reflex: np.ndarray) -> tuple[np.ndarray, float]:
        """The torques on ``run.joints`` and the model's share of them (blended with the
        fallback: :meth:`_model_torques`); ends the run once it has arrived."""
        side, joints, primitive = run.command.side, run.joints, run.command.primitive
        speed = speed_from_duration(run.duration)
        torques, share, in_domain, reason, velocity = self._model_torques(
            primitive, side, run.intensity, speed, state, reflex
        )
        run.ticks += 1
        if not in_domain:
            run.fallback_ticks += 1
            if not run.fallback_reported:
                run.fallback_reported = True
                self.outbox.append(protocol.status_message("fallback", run.command.id, state.time_s, reason=reason))
        elapsed = state.time_s - run.start
        settled = elapsed >= run.duration and float(np.linalg.norm(velocity)) < SETTLED_TASK_SPEED
        if settled or elapsed >= LEARNED_TIMEOUT_FACTOR * run.duration:
            self.hold_posture[joints] = state.q[joints]
            extra = {"settled": bool(settled)}
            if side is None:  # the trunk: its model holds the lean from now on
                self._held_lean = _LearnedHold(primitive, run.intensity, speed, joints)
                extra["held_by_model"] = True
            self._end(run, "finished", result=self._learned_result(run, state, **extra))
        return torques, share

    def _end(self, run: _Run, status: str, **fields) -> None:
        halted = (
            status == "aborted" and run.started and self.walk is not None and run.command.primitive in WALK_PRIMITIVES
        )
        if halted and run.riding:
            halted = False  # a bending riding on a dynamic step: the step goes on under the reflex
        if halted:
            swing = self.walk.swing
            ankle = None if swing is None else self.walk.balance.ankle(swing[0], self._last_state)
            self.walk.halt(self.now, ankle)
        if status == "aborted" and run.started:
            if run.learned:
                self.hold_posture[run.joints] = self._last_state.q[run.joints]
            else:
                self.hold_posture += run.instance.contribution(self.now)[0]
        del self.runs[run.command.id]
        self.outbox.append(protocol.status_message(status, run.command.id, self.now, **fields))
        if halted and run.command.primitive == "dynamic_step":  # the pattern is gone: no later step can go on
            for other in [r for r in self.runs.values() if r.command.primitive == "dynamic_step" or r.learned]:
                if other.command.id in self.runs:  # (ending a started one ends the rest itself)
                    self._end(other, "aborted", reason=f"the dynamic walk stopped with {run.command.id}")

    def _restart(self, t: float) -> None:
        """The simulation went back in time, to ``t`` (s)."""
        self._end_all("the simulation was reset")
        self.outbox.append(protocol.status_message("reset", None, t))
        self.fallen = False
        self.hold_posture = None
        self._held_lean = None
        self._set_down = None
        if self._reference_velocity is not None:
            self._reference_velocity.reset()
        self._walk_started = False  # the walk reflex starts again from the new standing state
        self._planned_landing.clear()

    def abort_learned(self, reason: str) -> None:
        """End every started learned primitive and a lean held by its model (e.g. the state
        went stale): the posture hold takes over."""
        for run in list(self.runs.values()):
            if run.learned and run.started:
                self._end(run, "aborted", reason=reason)
        if self._last_state is not None:
            self._release_lean(self._last_state)
            self._hand_back_set_down(reason, self._last_state)

    def _release_lean(self, state: SimState) -> None:
        """A lean held by its model goes to the posture hold, where the trunk is."""
        if self._held_lean is not None:
            self.hold_posture[self._held_lean.joints] = state.q[self._held_lean.joints]
            self._held_lean = None

    @property
    def lean_held_by_model(self) -> bool:
        """A finished learned inclination's model holds the trunk's lean now."""
        return self._held_lean is not None

    @property
    def torque_shares(self) -> dict[str, float]:
        """Shares of the summed |τ| so far: learned (the models' share of their blended
        torques), fallback (the rest of those), reflex (the balance reflex on the legs),
        hold (posture PD elsewhere)."""
        total = sum(self.torque_sums.values())
        return {name: (value / total if total > 0 else 0.0) for name, value in self.torque_sums.items()}

    @property
    def learned_torque_share(self) -> float:
        """Share of the summed |τ| that came from learned models (not their fallback)."""
        total = sum(self.torque_sums.values())
        return self.torque_sums["learned"] / total if total > 0 else 0.0

    def take_statuses(self) -> list[str]:
        statuses, self.outbox = self.outbox, []
        return statuses

    def close(self) -> None:
        for leg in self._support_legs.values():
            leg.close()
        if self._fixed is not self.dynamics:
            self._fixed.close()
        self.dynamics.close()
