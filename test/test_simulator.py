"""The pybullet simulator core: torque mode, clamping, read-out, contact and fall detection."""

from __future__ import annotations

import math

import numpy as np
import pybullet
import pytest

from humanoid_primitives.core.simulator import (
    GRAVITY_MPS2,
    HELD_FOOT_CLEARANCE_M,
    ContactParams,
    HumanoidSim,
    SimConfig,
)


@pytest.fixture(scope="module")
def sim():
    with HumanoidSim() as simulator:
        yield simulator


def test_config_file_sets_the_contact_parameters():
    config = SimConfig.from_yaml()
    assert config.time_step == 0.001
    assert config.contact == ContactParams(
        stiffness=config.contact.stiffness,
        damping=config.contact.damping,
        lateral_friction=config.contact.lateral_friction,
        spinning_friction=config.contact.spinning_friction,
        rolling_friction=config.contact.rolling_friction,
    )
    assert config.contact.stiffness > 0 and config.contact.damping > 0


def test_contact_parameters_reach_pybullet():
    contact = ContactParams(stiffness=2.0e5, damping=1.5e3, lateral_friction=0.7)
    with HumanoidSim(SimConfig(contact=contact)) as sim:
        link = sim._foot_link_ids[0]
        info = pybullet.getDynamicsInfo(sim.robot_id, link, physicsClientId=sim.client_id)
        assert info[1] == pytest.approx(0.7)  # lateral friction
        assert info[9] == pytest.approx(2.0e5) and info[8] == pytest.approx(1.5e3)  # stiffness, damping


def test_read_out_shapes_and_standing_reset(sim):
    state = sim.reset(sim.model.standing_posture())
    n = sim.model.n_joints
    assert state.q.shape == state.dq.shape == state.tau.shape == (n,)
    assert state.contact_forces.shape == (12,) and state.cop.shape == (2, 3)
    assert state.time_s == 0.0
    np.testing.assert_allclose(state.q, sim.model.standing_posture(), atol=1e-12)
    assert state.base_position[2] == pytest.approx(0.92, abs=0.02)


def test_torques_are_clamped_to_effort_limits(sim):
    sim.reset()
    applied = sim.step(np.full(sim.model.n_joints, 1e6))
    np.testing.assert_array_equal(applied, sim.effort_limits)
    np.testing.assert_array_equal(sim.read_state().tau, sim.effort_limits)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_torque_is_rejected_before_the_engine(sim, bad):
    sim.reset()
    tau = np.zeros(sim.model.n_joints)
    tau[3] = bad
    with pytest.raises(ValueError, match="non-finite torque at left_knee"):
        sim.step(tau)
    assert sim.time_s == 0.0, "nothing was stepped"
    assert np.all(np.isfinite(sim.read_state().q))


def test_wrong_torque_shape_is_rejected(sim):
    with pytest.raises(ValueError, match="expected 32 joint torques"):
        sim.step(np.zeros(5))


def test_default_motors_are_disabled(sim):
    """With zero torque nothing holds the joints: a raised arm falls under gravity."""
    q = sim.model.standing_posture()
    q[sim.model.joint_index["left_shoulder_y"]] = -1.2  # arm forward
    sim.reset(q)
    for _ in range(200):
        sim.step(np.zeros(sim.model.n_joints))
    assert sim.read_state().q[sim.model.joint_index["left_shoulder_y"]] > -1.0


def test_standing_robot_loads_its_twelve_contact_points(sim):
    """Straight legs rest on the knee stops, so the robot stands a moment with zero torque."""
    sim.reset()
    for _ in range(100):
        sim.step(np.zeros(sim.model.n_joints))
    state = sim.read_state()
    corners = state.contact_forces.reshape(2, 6)[:, :4]
    assert np.all(corners > 0), "the four foot-body corners of each foot carry load (toes may rest unloaded)"
    weight = sim.model.total_mass * GRAVITY_MPS2
    assert state.contact_forces.sum() == pytest.approx(weight, rel=0.05)
    for side, foot in enumerate(("left", "right")):
        heel = sim.link_position(f"{foot}_contact_heel_inner")
        ball = sim.link_position(f"{foot}_contact_ball_outer")
        assert min(heel[0], ball[0]) <= state.cop[side, 0] <= max(heel[0], ball[0])
    assert not sim.has_fallen(state)


def test_fall_detector(sim):
    sim.reset(sim.model.standing_posture())
    for _ in range(3000):  # no torques: the robot collapses
        sim.step(np.zeros(sim.model.n_joints))
    state = sim.read_state()
    assert sim.has_fallen(state)
    assert state.base_position[2] < sim.config.fall_pelvis_height or state.foreign_ground_contacts


def test_foreign_contact_counts_as_fall(sim):
    sim.reset(sim.model.standing_posture())
    pybullet.resetBasePositionAndOrientation(
        sim.robot_id, [0, 0, 0.95], pybullet.getQuaternionFromEuler([math.pi / 2, 0, 0]), physicsClientId=sim.client_id
    )
    sim.step(np.zeros(sim.model.n_joints))
    state = sim.read_state()
    for _ in range(400):
        sim.step(np.zeros(sim.model.n_joints))
        state = sim.read_state()
        if state.foreign_ground_contacts:
            break
    assert state.foreign_ground_contacts and sim.has_fallen(state)


def test_reset_restores_time_and_posture(sim):
    sim.step(np.zeros(sim.model.n_joints))
    state = sim.reset()
    assert state.time_s == 0.0 and np.allclose(state.q, 0.0) and np.allclose(state.dq, 0.0)
    with pytest.raises(ValueError):
        sim.reset(np.full(sim.model.n_joints, np.nan))


def test_torque_control_resumes_after_the_position_servo(sim):
    sim.reset()
    for _ in range(5):
        sim.step_position_servo(np.zeros(sim.model.n_joints), np.zeros(sim.model.n_joints))
    for _ in range(300):  # zero torque: nothing holds the knees any more
        sim.step(np.zeros(sim.model.n_joints))
    assert np.abs(sim.read_state().q).max() > 0.1


@pytest.mark.parametrize(
    "settings, message",
    [({"time_step": 0.0}, "time_step"), ({"solver_iterations": 0}, "solver_iterations"),
     ({"fall_pelvis_height": math.nan}, "fall_pelvis_height"),
     ({"contact_stiffness": -1.0}, "stiffness"), ({"contact_damping": -1.0}, "damping"),
     ({"base_lift": -0.1}, "base_lift")],
)  # fmt: skip
def test_bad_physics_settings_are_refused(settings, message):
    with pytest.raises(ValueError, match=message):
        SimConfig.from_parameters(settings)


@pytest.mark.parametrize("module_name", ["simulator", "dynamics"])
def test_a_failed_start_leaves_no_physics_server_behind(monkeypatch, module_name):
    import importlib

    module = importlib.import_module(f"humanoid_primitives.core.{module_name}")
    clients, real_connect = [], pybullet.connect

    def connect(*args, **kwargs):
        clients.append(real_connect(*args, **kwargs))
        return clients[-1]

    def broken_robot(*args, **kwargs):
        raise ValueError("the URDF does not load")

    monkeypatch.setattr(module.pybullet, "connect", connect)
    monkeypatch.setattr(module, "load_robot", broken_robot)
    with pytest.raises(ValueError, match="does not load"):
        HumanoidSim() if module_name == "simulator" else module.RigidBodyDynamics()
    assert len(clients) == 1 and not pybullet.getConnectionInfo(clients[0])["isConnected"]


def _momentum_x(sim) -> float:
    """kg·m/s: the robot's total momentum along x (the sum over its links)."""
    pb, body = sim._pb, sim.robot_id
    links = list(range(pb.getNumJoints(body)))
    momentum = pb.getDynamicsInfo(body, -1)[0] * pb.getBaseVelocity(body)[0][0]
    for i, link in zip(links, pb.getLinkStates(body, links, computeLinkVelocity=1)):
        momentum += pb.getDynamicsInfo(body, i)[0] * link[6][0]
    return momentum


def test_a_push_gives_its_impulse_and_then_stops(sim):
    sim.reset(sim.model.standing_posture())
    pybullet.resetBasePositionAndOrientation(sim.robot_id, [0, 0, 3.0], [0, 0, 0, 1], physicsClientId=sim.client_id)
    zeros = np.zeros(sim.model.n_joints)
    sim.step(zeros)
    before = _momentum_x(sim)  # in the air: only the push changes the horizontal momentum
    sim.push([70.0, 0.0, 0.0], 0.1)
    for _ in range(100):
        sim.step(zeros)
    assert _momentum_x(sim) - before == pytest.approx(7.0, rel=1e-3), "70 N for 0.1 s"
    for _ in range(100):
        sim.step(zeros)
    assert _momentum_x(sim) - before == pytest.approx(7.0, rel=1e-3), "and nothing after"


@pytest.mark.parametrize("force, duration", [([1.0, 2.0], 0.1), ([np.nan, 0, 0], 0.1), ([1, 0, 0], 0.0),
                                             ([1, 0, 0], math.inf), ([1, 0, 0], True)])  # fmt: skip
def test_a_bad_push_is_refused(sim, force, duration):
    with pytest.raises(ValueError, match="push"):
        sim.push(force, duration)


def test_a_foot_held_flat_stays_put_and_a_reset_lets_it_go(sim):
    """hold_foot_flat turns the robot so that the foot is flat with its sole just above the
    ground and welds it there: with no torques the body slumps about it but the foot stays; the
    next reset removes the weld."""
    q = sim.model.standing_posture()
    q[sim.model.joint_index["left_knee"]] = 0.7
    q[sim.model.joint_index["right_hip_y"]], q[sim.model.joint_index["right_knee"]] = -0.75, 1.3
    sim.reset(q)
    state = sim.hold_foot_flat("left_foot")
    start = sim.link_position("left_foot")
    rotation = np.reshape(pybullet.getMatrixFromQuaternion(sim._pb.getLinkState(sim.robot_id,
                          sim._link_index["left_foot"])[5]), (3, 3))  # fmt: skip
    np.testing.assert_allclose(rotation, np.eye(3), atol=1e-6)
    soles = sim.contact_point_positions()[:4, 2] - sim._contact_radius  # the left heel's and ball's
    np.testing.assert_allclose(soles, HELD_FOOT_CLEARANCE_M, atol=1e-6)
    assert state.contact_forces.sum() == 0.0, "the held foot clear of the ground"
    with pytest.raises(ValueError, match="a foot is held already"):
        sim.hold_foot_flat("right_foot")
    for _ in range(300):
        sim.step(np.zeros(sim.model.n_joints))
    assert np.linalg.norm(sim.link_position("left_foot") - start) < 1e-3
    assert sim._pb.getNumConstraints() == 1
    sim.reset()
    assert sim._pb.getNumConstraints() == 0
    with pytest.raises(ValueError, match="no foot link 'pelvis'"):
        sim.hold_foot_flat("pelvis")
