"""The dynamic (linear-inverted-pendulum) walk, in-process: the pattern is the pendulum's,
and the balance reflex walks it at 0.3 m per half-step without a fall."""

from __future__ import annotations

import numpy as np
import pytest

from humanoid_primitives.core import lipm
from humanoid_primitives.core.simulator import HumanoidSim, SimConfig

SOLES = {"left": np.array([0.04, 0.09]), "right": np.array([0.04, -0.09])}


def pattern(**overrides) -> lipm.LipmPattern:
    arguments = dict(soles=SOLES, com=np.array([0.03, 0.0]), com_height_m=0.96, start=1.0, n_steps=4,
                     step_length_m=0.3, single_support_s=0.8, double_support_s=0.2)  # fmt: skip
    return lipm.LipmPattern(**(arguments | overrides))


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
    singles = [p for p in plan.phases if p.swing is not None]
    assert [p.swing for p in singles] == ["left", "right", "left", "right"]
    assert [round(float(p.foothold[0]), 3) for p in singles] == [0.34, 0.64, 0.94, 1.24], "0.3 m ahead each"
    feet = {side: sole.copy() for side, sole in SOLES.items()}
    for phase in singles:  # single support: the ZMP on the support foot's sole centre
        for t in np.linspace(phase.start + 0.01, phase.end - 0.01, 5):
            assert np.allclose(plan.zmp_at(t), feet[phase.support[0]], atol=1e-9)
        feet[phase.swing] = phase.foothold


@pytest.mark.parametrize(
    ("field", "value"),
    [("n_steps", 0), ("com_height_m", 0.0), ("single_support_s", float("nan")), ("first_swing", "middle")],
)
def test_a_bad_pattern_is_refused_by_name(field, value):
    with pytest.raises(ValueError, match=field):
        pattern(**{field: value})


def test_the_reference_starts_at_rest():
    plan = pattern()
    position, velocity, _ = plan.at(plan.start)
    assert np.allclose(position, [0.03, 0.0]) and np.linalg.norm(velocity) < 1e-9


def test_the_balance_reflex_walks_the_pattern_at_0_3_m_per_half_step():
    sim = HumanoidSim(SimConfig.from_yaml())
    try:
        run = lipm.walk_in_simulator(sim, 4, 0.3, 0.8, 0.2)
    finally:
        sim.close()
    assert not run.failed, run.failure
    assert [side for side, _, _ in run.touchdowns] == ["left", "right", "left", "right"]
    assert max(error for _, _, error in run.touchdowns) < 0.06, "each foot lands near its foothold (a little short)"
    assert run.distance_m > 0.9, "four half-steps of 0.3 m, less the first one's half"
    assert abs(run.lateral_drift_m) < 0.05
    assert run.stride_speed_mps > 0.25


def test_a_foot_that_never_lands_fails_the_walk_at_the_next_swing(monkeypatch):
    """No load ever counts as a landing here: the walk must not take the foot in the air
    for a support foot (it did: the robot fell, and that counted as a half-step)."""
    monkeypatch.setattr(lipm, "SUPPORT_LOAD_N", 1e9)
    sim = HumanoidSim(SimConfig.from_yaml())
    try:
        run = lipm.walk_in_simulator(sim, 4, 0.3, 0.8, 0.2)
    finally:
        sim.close()
    assert run.failure == "the left foot had not landed when the next swing was due"
    assert run.failed_at == pytest.approx(1.5 + 1.0 + 0.8 + 0.2, abs=2e-3), "when the second swing is due"
    assert run.touchdowns == () and run.distance_m == 0.0
