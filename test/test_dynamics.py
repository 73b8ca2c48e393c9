"""Rigid-body model queries (Jacobians, inverse dynamics, standing equilibrium) and the
posture controller built on them."""

from __future__ import annotations

import numpy as np
import pybullet
import pytest

from humanoid_primitives.core.control import PostureController, bounded_gains, gains_by_pattern
from humanoid_primitives.core.dynamics import RigidBodyDynamics
from humanoid_primitives.core.simulator import GRAVITY_MPS2, HumanoidSim


@pytest.fixture(scope="module")
def dynamics(robot_model):
    model = RigidBodyDynamics(robot_model)
    yield model
    model.close()


def _point(dynamics, link, q, local, base_position, base_orientation):
    position, orientation = dynamics.link_pose(link, q, base_position, base_orientation)
    rotation = np.reshape(pybullet.getMatrixFromQuaternion(orientation.tolist()), (3, 3))
    return position + rotation @ local


def test_point_jacobian_matches_finite_differences(dynamics):
    rng = np.random.default_rng(3)
    q = rng.uniform(-0.3, 0.3, dynamics.n)
    base_position = np.array([0.1, -0.2, 0.9])
    base_orientation = np.array(pybullet.getQuaternionFromEuler([0.2, -0.1, 0.7]))
    local = np.array([0.05, 0.01, -0.06])
    jacobian = dynamics.point_jacobian("left_foot", q, local, base_position, base_orientation)
    eps = 1e-3  # pybullet keeps URDF offsets in float32: a smaller step only adds noise
    numeric = np.zeros((3, 6 + dynamics.n))
    for j in range(dynamics.n):
        dq = np.zeros(dynamics.n)
        dq[j] = eps
        numeric[:, 6 + j] = (
            _point(dynamics, "left_foot", q + dq, local, base_position, base_orientation)
            - _point(dynamics, "left_foot", q - dq, local, base_position, base_orientation)
        ) / (2 * eps)
    for k in range(3):
        shift = np.zeros(3)
        shift[k] = eps
        numeric[:, k] = (
            _point(dynamics, "left_foot", q, local, base_position + shift, base_orientation)
            - _point(dynamics, "left_foot", q, local, base_position - shift, base_orientation)
        ) / (2 * eps)
        axis = np.zeros(3)
        axis[k] = 1.0
        turned = [
            pybullet.multiplyTransforms(
                [0, 0, 0], pybullet.getQuaternionFromAxisAngle(axis, sign * eps), [0, 0, 0], base_orientation
            )[1]
            for sign in (1, -1)
        ]
        numeric[:, 3 + k] = (
            _point(dynamics, "left_foot", q, local, base_position, turned[0])
            - _point(dynamics, "left_foot", q, local, base_position, turned[1])
        ) / (2 * eps)
    np.testing.assert_allclose(jacobian[:3], numeric, atol=2e-4)


def test_angular_jacobian_matches_finite_differences(dynamics):
    rng = np.random.default_rng(4)
    q = rng.uniform(-0.3, 0.3, dynamics.n)
    base_position = np.array([0.0, 0.0, 0.9])
    base_orientation = np.array(pybullet.getQuaternionFromEuler([0.1, 0.2, -0.5]))
    jacobian = dynamics.point_jacobian("right_toes", q, (0, 0, 0), base_position, base_orientation)
    eps = 1e-3
    for j in range(dynamics.n):
        dq = np.zeros(dynamics.n)
        dq[j] = eps
        before = _rotation(dynamics.link_pose("right_toes", q - dq, base_position, base_orientation)[1])
        after = _rotation(dynamics.link_pose("right_toes", q + dq, base_position, base_orientation)[1])
        delta = after @ before.T  # world-frame rotation; small: I + skew(rotation vector)
        rotation_vector = 0.5 * np.array(
            [delta[2, 1] - delta[1, 2], delta[0, 2] - delta[2, 0], delta[1, 0] - delta[0, 1]]
        )
        np.testing.assert_allclose(jacobian[3:, 6 + j], rotation_vector / (2 * eps), atol=2e-4)


def _rotation(quaternion) -> np.ndarray:
    return np.reshape(pybullet.getMatrixFromQuaternion(list(quaternion)), (3, 3))


def test_generalized_gravity_carries_the_weight(dynamics, robot_model):
    gravity = dynamics.generalized_gravity(np.zeros(dynamics.n), (0, 0, 0.9), (0, 0, 0, 1))
    np.testing.assert_allclose(gravity[:3], [0, 0, robot_model.total_mass * GRAVITY_MPS2], atol=1e-6)


@pytest.mark.parametrize("orientation", [(0.0, 0.0, 0.05, 1.0), (0.01, 0.01, 0.0, 1.0), (0.05, 0.03, 0.4, 1.0)])
def test_generalized_gravity_is_the_gradient_of_the_potential_energy_for_any_pelvis_attitude(
    dynamics, robot_model, orientation
):
    """Yawed and tilted pelvis too (pybullet's own floating-base inverse dynamics gets the
    base wrench and, tilted further, the joint torques wrong there)."""
    q = robot_model.standing_posture() + np.random.default_rng(1).normal(0.0, 0.1, dynamics.n)
    position, orientation = np.array([0.1, 0.2, 0.9]), np.array(orientation) / np.linalg.norm(orientation)
    weight = robot_model.total_mass * GRAVITY_MPS2

    def potential(q_):
        return weight * dynamics.center_of_mass(q_, position, orientation)[2]

    h = 1e-6
    gradient = [(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(dynamics.n)]
    gravity = dynamics.generalized_gravity(q, position, orientation)
    com = dynamics.center_of_mass(q, position, orientation)
    np.testing.assert_allclose(gravity[6:], gradient, atol=1e-5)
    np.testing.assert_allclose(gravity[:3], [0.0, 0.0, weight], atol=1e-6)  # world frame
    np.testing.assert_allclose(gravity[3:6], np.cross(com - position, [0.0, 0.0, weight]), atol=1e-6)


def test_standing_torques_balance_gravity(dynamics, robot_model):
    q = robot_model.standing_posture(0.4)
    q[robot_model.joint_index["lumbar_y"]] = 0.2  # lean forward: real load on hips and trunk
    tau, wrenches = dynamics.standing_torques(q, (0, 0, 0.9), (0, 0, 0, 1))
    assert wrenches[:, 2].sum() == pytest.approx(robot_model.total_mass * GRAVITY_MPS2)
    assert abs(tau[robot_model.joint_index["lumbar_y"]]) > 5.0
    # Equilibrium: with these torques and foot wrenches, the generalized forces cancel.
    gravity = dynamics.generalized_gravity(q, (0, 0, 0.9), (0, 0, 0, 1))
    residual = gravity.copy()
    residual[6:] -= tau
    for side, wrench in zip(("left", "right"), wrenches):
        link, point = dynamics.sole_point(side)
        residual -= dynamics.point_jacobian(link, q, point, (0, 0, 0.9), (0, 0, 0, 1)).T @ wrench
    np.testing.assert_allclose(residual, 0.0, atol=1e-6)


def test_gain_bounds_follow_the_effective_inertia(dynamics, robot_model):
    inertia = dynamics.effective_joint_inertia(robot_model.standing_posture())
    assert np.all(inertia > 0)
    kp, kd = gains_by_pattern(robot_model)
    kp_b, kd_b = bounded_gains(kp, kd, inertia, 0.001)
    assert np.all(kd_b <= 0.5 * inertia / 0.001 + 1e-12) and np.all(kp_b <= kp) and np.all(kd_b <= kd)
    toe = robot_model.joint_index["left_toe"]
    assert kd_b[toe] < kd[toe], "the light toes need a smaller damping gain"


def test_posture_controller_holds_the_robot_standing(dynamics, robot_model):
    with HumanoidSim(model=robot_model) as sim:
        q_ref = robot_model.standing_posture()
        state = sim.reset(q_ref)
        start = state.base_position.copy()
        controller = PostureController(dynamics, q_ref, sim.time_step)
        for _ in range(1500):
            sim.step(controller.torques(state.q, state.dq, state.base_position, state.base_orientation))
            state = sim.read_state()
        assert not sim.has_fallen(state)
        assert np.linalg.norm(state.base_position - start) < 0.01
        assert state.contact_forces.sum() == pytest.approx(robot_model.total_mass * GRAVITY_MPS2, rel=0.02)


@pytest.mark.parametrize("side", ["left", "right"])
def test_leg_inverse_kinematics_inverts_the_forward_kinematics(dynamics, robot_model, side):
    from humanoid_primitives.core.leg import LegKinematics

    leg = LegKinematics(robot_model, side)
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = robot_model.standing_posture(0.5)
        q[leg.indices] += rng.uniform(-0.3, 0.3, 6)
        q[leg.indices[3]] = rng.uniform(0.2, 1.5)  # knee flexed: the solution is unique
        base_position = rng.normal(0, 0.1, 3) + [0, 0, 0.9]
        base_orientation = rng.normal(0, 0.1, 4) + [0, 0, 0, 1]
        base_orientation /= np.linalg.norm(base_orientation)
        ankle, foot = dynamics.link_pose(f"{side}_foot", q, base_position, base_orientation)
        solved = leg.solve(base_position, _rotation(base_orientation), ankle, _rotation(foot))
        np.testing.assert_allclose(solved, q[leg.indices], atol=1e-6)


def test_leg_inverse_kinematics_stretches_towards_an_out_of_reach_target(robot_model):
    from humanoid_primitives.core.leg import LegKinematics

    leg = LegKinematics(robot_model, "left")
    solved = leg.solve((0, 0, 0.9), np.eye(3), (0.0, 0.09, -0.5), np.eye(3))  # 1.4 m below the hip
    assert np.all(np.isfinite(solved))
    assert solved[3] == pytest.approx(robot_model.lower_limits[leg.indices[3]], abs=1e-3)


def test_leg_inverse_kinematics_refuses_another_leg_structure(robot_model):
    from humanoid_primitives.core.leg import LegKinematics
    from humanoid_primitives.core.robot_model import RobotModel

    text = robot_model.urdf_text.replace('<origin xyz="0 0 -0.42875"', '<origin xyz="0.02 0 -0.42875"', 1)
    with pytest.raises(ValueError, match="not a yaw-roll-pitch"):
        LegKinematics(RobotModel(text), "left")
