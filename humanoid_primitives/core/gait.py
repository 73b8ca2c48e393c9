"""The kinematic walk of the paper's section III.B as a schedule of library primitives.

Start standing in double support; shift the weight onto the right leg; bend then stretch the
left leg and set it down in front (single support on the right); incline the whole body
forward; then, in double support, move the body forward over the front foot while the
weight shifts onto it (weight acceptance of the front leg, support stretching of the rear
one); and the same with the sides swapped, for as many half-steps as asked; a last double
support centres the pelvis between the feet.

The walk is quasi-static: the body moves forward only in double support and the stance leg
stays vertical in single support, so the centre of mass is always over the supporting
foot or feet and a stiff joint servo can replay it without a balance controller. With β the
leg angle of a step (0.10 rad at step intensity 1), the front leg lands β in front of the
vertical and the rear leg ends β behind it; the knee of a leg turned by α from the vertical
extends so that the hip stays at the standing height (``knee_for_leg_angle``). The first
half-step starts with the feet side by side: its swing covers half the angle and its
bending and stretching intensities are solved from the library's amplitudes so that the
swing leg lands with that knee (intensities are relative changes, see
``config/primitives.yaml``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from humanoid_primitives.core.primitives import PrimitiveLibrary, Schedule, check_number
from humanoid_primitives.core.robot_model import SIDES, RobotModel, other_side

# Walking needs bent knees: a leg turned from the vertical must still reach the ground, and a
# nearly straight leg (0.2 rad, the quiet-standing posture) has almost no length to spare.
WALK_KNEE_FLEXION_RAD = 0.5
FULL_STEP_LEG_ANGLE_RAD = 0.10  # β at step intensity 1, matching config/primitives.yaml


def leg_lengths(model: RobotModel, side: str = "left") -> tuple[float, float]:
    """Thigh (hip to knee) and shank (knee to ankle) lengths in m, from the URDF."""
    return (
        float(np.linalg.norm(model.joint_origin[f"{side}_knee"])),
        float(np.linalg.norm(model.joint_origin[f"{side}_ankle_y"])),
    )


def knee_for_leg_angle(model: RobotModel, knee_flexion: float, leg_angle: float) -> float:
    """Knee flexion (rad) that keeps the hip at the height of a vertical leg flexed by
    ``knee_flexion`` when the leg is turned by ``leg_angle`` (rad) from the vertical."""
    thigh, shank = leg_lengths(model)
    hip_height = math.sqrt(thigh**2 + shank**2 + 2 * thigh * shank * math.cos(knee_flexion))
    needed = hip_height / math.cos(leg_angle)
    cosine = (needed**2 - thigh**2 - shank**2) / (2 * thigh * shank)
    if cosine > 1.0:
        raise ValueError(f"a leg flexed {knee_flexion:.2f} rad cannot reach the ground at {leg_angle:.2f} rad")
    return math.acos(cosine)


@dataclass(frozen=True)
class SupportPhase:
    """Which feet carry the robot from ``start`` to ``end`` (s)."""

    start: float
    end: float
    support: tuple[str, ...]


@dataclass
class WalkPlan:
    schedule: Schedule
    phases: list[SupportPhase]

    def support_at(self, t: float) -> tuple[str, ...]:
        """The feet planned to be on the ground at time ``t`` (both before and after the walk)."""
        for phase in self.phases:
            if phase.start <= t < phase.end:
                return phase.support
        return SIDES

    @property
    def duration(self) -> float:
        return max(self.schedule.end, self.phases[-1].end if self.phases else 0.0)


def kinematic_walk(
    model: RobotModel,
    library: PrimitiveLibrary,
    n_steps: int = 2,
    step_intensity: float = 1.0,
    swing_duration: float = 1.4,
    transfer_duration: float = 2.0,
    first_swing: str = "left",
    inclination: float = 0.35,
    knee_flexion: float = WALK_KNEE_FLEXION_RAD,
) -> WalkPlan:
    """A walk of ``n_steps`` half-steps. ``step_intensity`` ∈ (0, 1] scales the step length
    (about 0.15 m at 1); ``swing_duration`` (s) is the single support from lift-off to
    touchdown (half bending, half stretching); ``transfer_duration`` (s) the double support
    in which the body moves forward and the weight onto the next support leg; ``inclination``
    the intensity of the forward lean in the first double support after a touchdown (the
    paper's Fig. 4 uses 0.35); ``knee_flexion`` (rad) that of the start posture."""
    if not isinstance(n_steps, int) or isinstance(n_steps, bool) or n_steps < 1:
        raise ValueError(f"n_steps must be a positive integer, got {n_steps!r}")
    check_number("step_intensity", step_intensity, low=1e-3, high=1.0)
    check_number("swing_duration", swing_duration, low=0.1)
    check_number("transfer_duration", transfer_duration, low=0.1)
    check_number("inclination", inclination, low=0.0, high=1.0)
    if first_swing not in SIDES:
        raise ValueError(f"first_swing must be one of {SIDES}, got {first_swing!r}")
    schedule = Schedule(model, library, model.standing_posture(knee_flexion))
    beta = FULL_STEP_LEG_ANGLE_RAD * step_intensity
    first_bend, first_stretch = _first_swing_intensities(model, library, knee_flexion, beta)
    phases: list[SupportPhase] = []
    t = 0.0
    swing = first_swing
    half = swing_duration / 2
    for step in range(n_steps):
        support = other_side(swing)
        # Double support: the weight moves onto the coming support leg and, after the first
        # touchdown, the body moves forward over the front foot.
        schedule.add("weight_transfer", support, 0.5 if step == 0 else 1.0, t, transfer_duration)
        if step > 0:
            schedule.add("weight_acceptance", support, step_intensity, t, transfer_duration)
            schedule.add("support_stretching", swing, step_intensity, t, transfer_duration)
        if step == 1 and inclination > 0:
            schedule.add("inclination", None, inclination, t, transfer_duration)
        phases.append(SupportPhase(t, t + transfer_duration, SIDES))
        t += transfer_duration
        # Single support: the swing leg moves from behind (or beside) the stance foot to in front.
        bend, stretch = (first_bend, first_stretch) if step == 0 else (step_intensity, step_intensity)
        schedule.add("leg_bending", swing, bend, t, half)
        schedule.add("leg_stretching", swing, stretch, t + half, half)
        schedule.add("arm_swing", support, 0.5 * step_intensity if step == 0 else step_intensity, t, swing_duration)
        phases.append(SupportPhase(t, t + swing_duration, (support,)))
        t += swing_duration
        swing = support
    # Last double support: the pelvis to the middle between the feet, sideways and forward.
    front = other_side(swing)
    schedule.add("weight_transfer", front, 0.5, t, transfer_duration)
    schedule.add("weight_acceptance", front, 0.5 * step_intensity, t, transfer_duration)
    schedule.add("support_stretching", swing, 0.5 * step_intensity, t, transfer_duration)
    phases.append(SupportPhase(t, t + transfer_duration, SIDES))
    return WalkPlan(schedule, phases)


def _first_swing_intensities(model: RobotModel, library: PrimitiveLibrary, knee_flexion: float, beta: float):
    """Bending and stretching intensities that take a leg from beside the stance foot to β in
    front of the vertical, landing with the knee of that leg angle."""
    side = "left"
    hip, knee = model.joint_index[f"{side}_hip_y"], model.joint_index[f"{side}_knee"]
    bend = library["leg_bending"].amplitudes(model, side)
    stretch = library["leg_stretching"].amplitudes(model, side)
    matrix = np.array([[bend[hip], stretch[hip]], [bend[knee], stretch[knee]]])
    wanted = np.array([-beta, knee_for_leg_angle(model, knee_flexion, beta) - knee_flexion])
    intensities = np.linalg.solve(matrix, wanted)
    if np.any(intensities < 0) or np.any(intensities > 1):
        raise ValueError(f"the first half-step needs intensities {intensities.round(3)} outside [0, 1]")
    return float(intensities[0]), float(intensities[1])


@dataclass
class Replay:
    """A schedule replayed in the simulator, sampled every ``sample_every`` steps.

    t: (k,) s; q: (k, n) rad; base_position: (k, 3) m; base_orientation: (k, 4) xyzw;
    foot_loads: (k, 2) N (left, right); fell: whether (and ``fell_at`` when) it fell.
    """

    t: np.ndarray
    q: np.ndarray
    base_position: np.ndarray
    base_orientation: np.ndarray
    foot_loads: np.ndarray
    fell: bool
    fell_at: float | None


def replay_with_servo(plan: WalkPlan, sim, sample_every: int = 10, settle: float = 0.5) -> Replay:
    """Replay ``plan`` in ``sim`` (a :class:`HumanoidSim`) with the stiff joint position servo
    (:meth:`HumanoidSim.step_position_servo`, a test scaffold: it checks that the schedule is
    a plausible walk before any learning), then hold the last posture for ``settle`` s."""
    state = sim.reset(plan.schedule.q0)
    steps = int(round((plan.duration + settle) / sim.time_step))
    samples: list[tuple] = []
    fell_at = None
    for k in range(steps):
        t = k * sim.time_step
        q_ref, dq_ref, _ = plan.schedule.evaluate(min(t, plan.duration))
        sim.step_position_servo(q_ref, dq_ref if t < plan.duration else np.zeros_like(dq_ref))
        state = sim.read_state()
        if k % sample_every == 0:
            samples.append((state.time_s, state.q, state.base_position, state.base_orientation, state.foot_loads))
        if sim.has_fallen(state):
            fell_at = state.time_s
            break
    t, q, position, orientation, loads = (np.array(column) for column in zip(*samples))
    return Replay(t, q, position, orientation, loads, fell_at is not None, fell_at)
