"""The dynamic walk's centre-of-mass reference (the linear inverted pendulum over the
footholds), without the simulator."""

from __future__ import annotations

import numpy as np
import pytest

from humanoid_primitives.core import lipm
from humanoid_primitives.core.balance import FootPath
from humanoid_primitives.core.robot_model import other_side

SOLES = {"left": np.array([0.04, 0.09]), "right": np.array([0.04, -0.09])}


def regular_footsteps(soles, first_swing, start, n_steps, length_m, single_support_s, double_support_s):
    """``n_steps`` half-steps of ``length_m``, the sides alternating from ``first_swing``."""
    feet = {side: np.asarray(sole, float).copy() for side, sole in soles.items()}
    planned, t, side = [], start, first_swing
    for _ in range(n_steps):
        foothold = lipm.next_foothold(feet, side, length_m)
        end = t + single_support_s + double_support_s
        planned.append(lipm.Footstep(side, t, t + single_support_s, end, foothold))
        feet[side], t, side = foothold, end, other_side(side)
    return planned


def steps(start: float = 2.0, n: int = 4, length: float = 0.3) -> list[lipm.Footstep]:
    return regular_footsteps(SOLES, "left", start, n, length, 0.8, 0.2)


def pattern(**overrides) -> lipm.LipmPattern:
    arguments = dict(soles=SOLES, com=np.array([0.03, 0.0]), com_height_m=0.96, start=1.0, footsteps=steps())
    return lipm.LipmPattern(**(arguments | overrides))


def test_the_footsteps_alternate_each_one_step_length_ahead_of_the_other_foot():
    planned = steps()
    assert [s.side for s in planned] == ["left", "right", "left", "right"]
    assert [round(float(s.foothold[0]), 3) for s in planned] == [0.34, 0.64, 0.94, 1.24]
    assert all(s.foothold[1] == SOLES[s.side][1] for s in planned), "each foot on its own line"
    assert [s.lift_off for s in planned] == pytest.approx([2.0, 3.0, 4.0, 5.0])


def test_the_reference_obeys_the_pendulum_and_ends_at_rest_between_the_feet():
    plan = pattern()
    dt = plan.time_step
    acceleration = np.gradient(plan.com_velocity, dt, axis=0)
    inner = slice(5, -5)  # away from the ends of the finite differences
    assert np.allclose(acceleration[inner], plan.com_acceleration[inner], atol=0.02)
    assert np.allclose(np.gradient(plan.com, dt, axis=0)[inner], plan.com_velocity[inner], atol=1e-4)
    middle = (plan.footholds["left"] + plan.footholds["right"]) / 2
    position, velocity, _ = plan.at(plan.end + 2.0)
    assert np.allclose(position, middle, atol=0.005) and np.linalg.norm(velocity) < 0.01


def test_the_pressure_stays_on_the_support_feet():
    plan = pattern()
    feet = {side: sole.copy() for side, sole in SOLES.items()}
    for step in plan.footsteps:  # single support: the ZMP on the support foot's sole centre
        for t in np.linspace(step.lift_off + 0.01, step.touchdown - 0.01, 5):
            assert np.allclose(plan.zmp_at(t), feet[other_side(step.side)], atol=1e-9)
        feet[step.side] = step.foothold


def test_the_reference_starts_at_rest():
    plan = pattern()
    position, velocity, _ = plan.at(plan.start)
    assert np.allclose(position, [0.03, 0.0]) and np.linalg.norm(velocity) < 1e-9


def test_a_re_plan_goes_on_from_the_old_reference_without_a_jump():
    """Mid-swing, two more steps become known: the new reference starts where the old one
    is, at the same velocity, and then differs (it no longer comes to rest)."""
    old = pattern(footsteps=steps(n=2))
    t = 3.4  # in the second step's single support
    position, velocity, _ = old.at(t)
    new = lipm.LipmPattern(SOLES, position, 0.96, t, steps(n=4), dcm=old.dcm_at(t))
    new_position, new_velocity, _ = new.at(t)
    assert np.allclose(new_position, position) and np.allclose(new_velocity, velocity, atol=1e-6)
    assert np.linalg.norm(new.at(t + 1.5)[0] - old.at(t + 1.5)[0]) > 0.1, "the walk goes on"


def test_without_steps_the_reference_comes_to_rest_between_the_feet():
    plan = pattern(footsteps=[], com=np.array([0.0, 0.05]), dcm=np.array([0.0, 0.08]))
    position, velocity, _ = plan.at(plan.end + 2.0)
    assert np.allclose(position, [0.04, 0.0], atol=0.005) and np.linalg.norm(velocity) < 0.01


@pytest.mark.parametrize(
    ("field", "value"),
    [("com_height_m", 0.0), ("settle_s", float("nan")), ("start", float("inf")), ("time_step", -1.0)],
)
def test_a_bad_pattern_is_refused_by_name(field, value):
    with pytest.raises(ValueError, match=field):
        pattern(**{field: value})


def test_footsteps_out_of_order_are_refused():
    first, second = steps(n=2)
    with pytest.raises(ValueError, match=r"footsteps\[1\]"):
        pattern(footsteps=[second, first])
    with pytest.raises(ValueError, match=r"footsteps\[0\].side"):
        pattern(footsteps=[lipm.Footstep("middle", 2.0, 2.8, 3.0, np.zeros(2))])


def test_a_reaimed_swing_path_goes_on_from_where_its_reference_is():
    path = FootPath(1.0, 0.4, np.array([0.0, 0.1, 0.07]), np.array([0.3, 0.1, 0.07]), 0.04, 0.0)
    reaimed = path.reaimed(1.1, np.array([0.2, 0.2]))
    np.testing.assert_allclose(reaimed.at(1.1), path.at(1.1), atol=1e-12)
    np.testing.assert_allclose(reaimed.at(1.4), [0.2, 0.2, 0.07], atol=1e-12)


@pytest.fixture(scope="module")
def walk_reflex():
    from humanoid_primitives.core.executor import ExecutorCore
    from humanoid_primitives.core.primitives import PrimitiveLibrary
    from humanoid_primitives.core.simulator import HumanoidSim, SimConfig

    with HumanoidSim(SimConfig.from_yaml()) as sim:
        sim.reset(sim.model.standing_posture())
        for _ in range(20):  # the feet settle on the ground: the observer needs a centre of pressure
            sim.step(np.zeros(sim.model.n_joints))
        state = sim.read_state()
        core = ExecutorCore(sim.model, PrimitiveLibrary.load(model=sim.model), None, sim.time_step)
        yield core.walk, state
        core.close()


@pytest.mark.parametrize("side, push_y, moved_y", [("left", 1.0, 0.15), ("right", -1.0, -0.15), ("left", -1.0, None)])
def test_a_detected_push_moves_the_flying_foot_within_its_bounds(walk_reflex, side, push_y, moved_y):
    """Out by at most 15 cm; inwards no closer than 12 cm to the support foot's line; in
    the lift only the set-down after it changes."""
    from humanoid_primitives.core.balance import STEP_MIN_WIDTH_M, DynamicStep

    walk, state = walk_reflex
    walk.reset(state)
    walk.plan(0.0, [DynamicStep("s", side, 0.5, 1.0, 0.35)])
    walk.step_off("s")
    lift, set_down, planned = walk.swing[2], walk._set_down, walk.footsteps["s"].foothold.copy()
    walk.adjust_step(0.55, state)  # (the observer's first look)
    walk.pushed = True
    walk.balance.com_velocity[1] = push_y  # 1 m/s sideways: far beyond what a step catches
    walk.adjust_step(0.56, state)
    foothold = walk.footsteps["s"].foothold
    support_y = walk.balance.sole_centre("right" if side == "left" else "left")[1]
    if moved_y is not None:
        assert foothold[1] - planned[1] == pytest.approx(moved_y)
    else:
        assert abs(foothold[1] - support_y) == pytest.approx(STEP_MIN_WIDTH_M)
    assert walk.swing[2] is lift, "the lift goes on as it was"
    np.testing.assert_allclose(walk._set_down.end[:2] - set_down.end[:2], foothold - planned, atol=1e-12)
    np.testing.assert_allclose(walk._set_down.start, set_down.start)


@pytest.mark.parametrize(
    "end_dx, t, expected",
    [(0.3, 0.1, "forward"), (0.3, 0.4, "back"), (0.0, 0.6, "none"), (0.9, 0.25, "none")],
    ids=["accelerating", "decelerating", "still", "out-of-reach"],
)
def test_the_swing_legs_feedforward_pushes_it_along_its_path(walk_reflex, end_dx, t, expected):
    """The swing leg's computed torque (the static gait's paths): its hip pitch flexes (negative) to speed the foot
    up forward, extends to slow it down, is zero for a foot at rest and for a path the
    stretched leg cannot follow (there the inverse kinematics' acceleration is not the
    leg's), and nothing else gets any."""
    import dataclasses

    from humanoid_primitives.core.balance import BalanceTarget

    walk, state = walk_reflex
    balance = walk.balance
    balance.reset(state)
    ankle = balance.ankle("left", state)
    lift = 0.05 if end_dx < 0.5 else 0.0
    path = FootPath(0.0, 0.5, ankle, ankle + np.array([end_dx, 0.0, 0.0]), 0.0, lift, computed_torque=True)
    target = BalanceTarget(com=balance.com.copy(), support=("right",), swing=("left", path))
    later = dataclasses.replace(state, time_s=t)
    balance.reference(later, target)
    leg = balance.legs["left"].indices
    hip_pitch = balance.swing_feedforward[leg[2]]
    assert {"forward": hip_pitch < -5.0, "back": hip_pitch > 2.0, "none": hip_pitch == 0.0}[expected], hip_pitch
    assert not np.delete(balance.swing_feedforward, leg).any()
    balance.reference(
        later, dataclasses.replace(target, swing=("left", dataclasses.replace(path, computed_torque=False)))
    )
    assert not balance.swing_feedforward.any(), "a path without it (the dynamic gait's): none"
    balance.reference(state, dataclasses.replace(target, swing=None))
    assert not balance.swing_feedforward.any(), "no swing, no feedforward"
