"""Motion primitives: the s profile, intensity scaling, superposition, on-line changes, the
library's validation, the walk schedule and its replay in the simulator."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml

from humanoid_primitives import paths
from humanoid_primitives.core.gait import kinematic_walk, knee_for_leg_angle, replay_with_servo
from humanoid_primitives.core.primitives import (
    MIN_RETARGET_TIME_S,
    Activation,
    LibraryError,
    PrimitiveLibrary,
    Schedule,
    duration_from_speed,
    s_profile,
    speed_from_duration,
)
from humanoid_primitives.core.simulator import HumanoidSim, SimConfig


@pytest.fixture(scope="module")
def library(robot_model):
    return PrimitiveLibrary.load(model=robot_model)


def test_s_profile_boundary_conditions():
    s, ds, dds = s_profile(np.array([0.0, 1.0]))
    np.testing.assert_allclose(s, [0.0, 1.0])
    np.testing.assert_allclose(ds, [0.0, 0.0])
    np.testing.assert_allclose(dds, [0.0, 0.0])
    tau = np.linspace(0, 1, 1001)
    s, ds, dds = s_profile(tau)
    assert np.all(np.diff(s) >= 0), "monotonic"
    np.testing.assert_allclose(np.gradient(s, tau), ds, atol=2e-3)
    np.testing.assert_allclose(np.gradient(ds, tau), dds, atol=5e-2)


def test_activation_boundary_conditions_in_time():
    activation = Activation(start=1.0, duration=0.5, intensity=0.8)
    u, du, ddu = activation.evaluate(np.array([0.5, 1.0, 1.5, 2.0]))
    np.testing.assert_allclose(u, [0.0, 0.0, 0.8, 0.8])
    np.testing.assert_allclose(du, 0.0, atol=1e-12)
    np.testing.assert_allclose(ddu, 0.0, atol=1e-12)


def test_contribution_scales_linearly_with_intensity(robot_model, library):
    t = np.linspace(0, 1.5, 151)
    schedules = []
    for intensity in (0.25, 0.5, 1.0):
        schedule = Schedule(robot_model, library)
        schedule.add("leg_bending", "left", intensity, 0.2, 0.8)
        schedules.append(schedule.instances[0].contribution(t)[0])
    np.testing.assert_allclose(schedules[1], 2 * schedules[0], atol=1e-12)
    np.testing.assert_allclose(schedules[2], 4 * schedules[0], atol=1e-12)
    knee = robot_model.joint_index["left_knee"]
    assert schedules[2][-1, knee] == pytest.approx(library["leg_bending"].amplitudes(robot_model, "left")[knee])


def test_superposition_is_exact(robot_model, library):
    schedule = Schedule(robot_model, library)
    schedule.add("weight_transfer", "right", 0.5, 0.0, 1.0)
    schedule.add("leg_bending", "left", 0.6, 0.5, 0.8)
    schedule.add("leg_stretching", "left", 0.4, 1.1, 0.6)
    schedule.add("inclination", None, 0.35, 0.9, 1.0)
    t = np.linspace(0, 2.5, 251)
    q, dq, ddq = schedule.evaluate(t)
    parts = [instance.contribution(t) for instance in schedule.instances]
    np.testing.assert_allclose(q, schedule.q0 + sum(p[0] for p in parts), atol=1e-12)
    np.testing.assert_allclose(dq, sum(p[1] for p in parts), atol=1e-12)
    np.testing.assert_allclose(ddq, sum(p[2] for p in parts), atol=1e-12)
    assert {i.definition.name for i in schedule.active(1.2)} == {"leg_bending", "leg_stretching", "inclination"}


@pytest.mark.parametrize(
    "change",
    [{"intensity": 0.3}, {"intensity": 1.0}, {"duration": 2.0}, {"duration": 0.3}, {"intensity": 0.9, "duration": 1.5}],
)
def test_mid_execution_change_is_smooth(change):
    activation = Activation(start=0.0, duration=1.0, intensity=0.6)
    dt = 1e-4
    before = [np.asarray(v, float) for v in activation.evaluate(0.4 - dt)]
    at = [float(v) for v in activation.evaluate(0.4)]
    activation.retarget(0.4, **change)
    after = [float(v) for v in activation.evaluate(0.4)]
    np.testing.assert_allclose(after, at, atol=1e-12), "position, velocity, acceleration continuous"
    assert abs(before[0] - after[0]) < 1e-3
    end = activation.end
    u, du, ddu = (float(v) for v in activation.evaluate(end + 0.1))
    assert u == pytest.approx(change.get("intensity", 0.6)) and du == 0.0 and ddu == 0.0
    assert end >= 0.4 + MIN_RETARGET_TIME_S - 1e-12
    t = np.linspace(0.3, end + 0.2, 4001)
    u, du, _ = activation.evaluate(t)
    assert np.max(np.abs(np.diff(u))) < 0.01, "no jump anywhere"


def test_retarget_before_start_replaces_the_parameters():
    activation = Activation(start=1.0, duration=1.0, intensity=0.5)
    activation.retarget(0.5, intensity=0.8, duration=0.5)
    assert activation.end == 1.5
    assert float(activation.evaluate(2.0)[0]) == pytest.approx(0.8)


@pytest.mark.parametrize(
    "bad", [{"intensity": 1.5}, {"intensity": -0.1}, {"duration": 0.0}, {"intensity": float("nan")}]
)
def test_bad_parameters_are_refused(bad):
    with pytest.raises(ValueError):
        Activation(0.0, bad.get("duration", 1.0), bad.get("intensity", 0.5))


def test_speed_maps_to_duration_like_the_paper():
    assert duration_from_speed(0.45) == pytest.approx(0.69, abs=1e-9)
    assert duration_from_speed(0.70) == pytest.approx(0.46, abs=1e-9)
    assert speed_from_duration(duration_from_speed(0.3)) == pytest.approx(0.3)
    with pytest.raises(ValueError):
        duration_from_speed(1.2)


def test_both_sides_come_from_one_definition(robot_model, library):
    left = library["weight_transfer"].amplitudes(robot_model, "left")
    right = library["weight_transfer"].amplitudes(robot_model, "right")
    for joint in ("hip_x", "ankle_x"):
        assert right[robot_model.joint_index[f"right_{joint}"]] == -left[robot_model.joint_index[f"left_{joint}"]]
    bending_left = library["leg_bending"].amplitudes(robot_model, "left")
    bending_right = library["leg_bending"].amplitudes(robot_model, "right")
    assert bending_right[robot_model.joint_index["right_knee"]] == bending_left[robot_model.joint_index["left_knee"]]
    assert bending_right[robot_model.joint_index["left_knee"]] == 0.0


def test_library_has_the_walking_primitives(library):
    for name in ("leg_bending", "leg_stretching", "support_stretching", "inclination", "weight_transfer", "arm_swing"):
        assert name in library
    assert "leg_bending" in library["leg_stretching"].follows


def _document():
    return yaml.safe_load(paths.config_path("primitives.yaml").read_text())


@pytest.mark.parametrize(
    "edit, message",
    [
        (
            lambda d: d["primitives"]["leg_bending"]["joints"].update({"{side}_kneee": 0.3}),
            "leg_bending.*joints.{side}_kneee.*unknown joint",
        ),
        (
            lambda d: d["primitives"]["leg_bending"]["joints"].update({"{side}_knee": "big"}),
            "leg_bending.*joints.{side}_knee.*amplitude",
        ),
        (lambda d: d["primitives"]["leg_bending"]["joints"].update({"{side}_knee": 9.0}), "leg_bending.*amplitude"),
        (lambda d: d["primitives"]["leg_bending"].update({"follows": ["flying"]}), "leg_bending.*'follows'.*flying"),
        (lambda d: d["primitives"]["leg_bending"].update({"speeed": 1}), "leg_bending.*unknown field.*speeed"),
        (lambda d: d["primitives"]["inclination"]["joints"].update({"{side}_knee": 0.1}), "inclination.*not sided"),
        (lambda d: d["primitives"]["arm_swing"].update({"joints": {}}), "arm_swing.*'joints'"),
        (
            lambda d: d["primitives"]["arm_swing"]["joints"].update({"{side}_elbow": {"amplitude": 0.1, "mirror": 2}}),
            "arm_swing.*mirror",
        ),
        (lambda d: d["primitives"]["arm_swing"].update({"default_duration": -1}), "arm_swing.*default_duration"),
    ],
)
def test_library_rejects_bad_definitions_naming_primitive_and_field(robot_model, edit, message):
    document = copy.deepcopy(_document())
    edit(document)
    with pytest.raises(LibraryError, match=message):
        PrimitiveLibrary.from_document(document, robot_model)


def test_walk_schedule_sequence(robot_model, library):
    plan = kinematic_walk(
        robot_model, library, n_steps=3, step_intensity=0.8, swing_duration=1.0, transfer_duration=1.5
    )
    names = [(i.definition.name, i.side) for i in sorted(plan.schedule.instances, key=lambda i: i.activation.start)]
    assert names[0] == ("weight_transfer", "right"), "first the weight onto the right leg"
    assert ("leg_bending", "left") in names and ("leg_stretching", "left") in names
    first_bend = next(i for i in plan.schedule.instances if i.definition.name == "leg_bending")
    first_stretch = next(i for i in plan.schedule.instances if i.definition.name == "leg_stretching")
    assert first_stretch.activation.start == pytest.approx(first_bend.activation.end), "stretching follows bending"
    swings = [i.side for i in plan.schedule.instances if i.definition.name == "leg_bending"]
    assert swings == ["left", "right", "left"]
    assert [p.support for p in plan.phases[:4]] == [("left", "right"), ("right",), ("left", "right"), ("left",)]
    assert plan.duration == pytest.approx(4 * 1.5 + 3 * 1.0)


def test_walk_keeps_the_hips_level_in_double_support(robot_model):
    """The knee of a turned leg is chosen so that the hip stays at the standing height."""
    knee = knee_for_leg_angle(robot_model, 0.5, 0.1)
    assert 0.4 < knee < 0.5
    with pytest.raises(ValueError):
        knee_for_leg_angle(robot_model, 0.2, 0.3)


def test_kinematic_walk_replayed_in_the_simulator_walks(robot_model, library):
    """Stiff joint position servo (test scaffold): the feet alternate contact and the pelvis
    moves forward; nothing else holds the robot up."""
    plan = kinematic_walk(robot_model, library, n_steps=4, step_intensity=1.0)
    with HumanoidSim(SimConfig.from_yaml(), robot_model) as sim:
        replay = replay_with_servo(plan, sim, sample_every=10)
    assert not replay.fell, f"fell at {replay.fell_at}"
    weight = robot_model.total_mass * 9.81
    single = [p for p in plan.phases if len(p.support) == 1]
    assert [p.support[0] for p in single] == ["right", "left", "right", "left"]
    for phase in single:
        inside = (replay.t > phase.start + 0.2 * (phase.end - phase.start)) & (
            replay.t < phase.end - 0.2 * (phase.end - phase.start)
        )
        stance = 0 if phase.support == ("left",) else 1
        assert np.all(replay.foot_loads[inside, 1 - stance] < 0.02 * weight), "swing foot off the ground"
        assert np.all(replay.foot_loads[inside, stance] > 0.9 * weight), "the stance foot carries the robot"
    progress = replay.base_position[-1, 0] - replay.base_position[0, 0]
    assert progress > 0.25, f"pelvis moved {progress:.3f} m"
    assert abs(replay.base_position[-1, 1]) < 0.05, "ends between the feet"
