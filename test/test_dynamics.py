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


@pytest.mark.parametrize("side", ["left", "right"])
def test_leg_forward_kinematics_and_jacobian_agree_with_the_model(dynamics, robot_model, side):
    """The closed-form ankle and its Jacobian (the 1 kHz loop's) against pybullet's, for
    any pelvis pose."""
    from humanoid_primitives.core.leg import LegKinematics

    leg = LegKinematics(robot_model, side)
    rng = np.random.default_rng(5)
    for _ in range(20):
        q = robot_model.standing_posture(0.5) + rng.uniform(-0.5, 0.5, robot_model.n_joints)
        base_position = rng.normal(0, 0.5, 3)
        base_orientation = rng.normal(0, 1, 4)
        base_orientation /= np.linalg.norm(base_orientation)
        ankle, jacobian = leg.ankle_jacobian(q[leg.indices], base_position, _rotation(base_orientation))
        expected = dynamics.point_jacobian(f"{side}_foot", q, (0, 0, 0), base_position, base_orientation)
        np.testing.assert_allclose(ankle, dynamics.link_pose(f"{side}_foot", q, base_position, base_orientation)[0],
                                   atol=1e-6)  # fmt: skip
        np.testing.assert_allclose(jacobian, expected[:3, 6 + leg.indices], atol=1e-6)


def test_leg_inverse_kinematics_stretches_towards_an_out_of_reach_target(robot_model):
    from humanoid_primitives.core.leg import LegKinematics

    leg = LegKinematics(robot_model, "left")
    solved = leg.solve((0, 0, 0.9), np.eye(3), (0.0, 0.09, -0.5), np.eye(3))  # 1.4 m below the hip
    assert np.all(np.isfinite(solved))
    assert solved[3] == pytest.approx(robot_model.lower_limits[leg.indices[3]], abs=1e-3)


@pytest.mark.parametrize(
    "original, changed",
    [
        ('<origin xyz="0 0 -0.42875"', '<origin xyz="0.02 0 -0.42875"'),  # the knee off the thigh's axis
        ('<origin xyz="0 0 -0.42875" rpy="0 0 0"', '<origin xyz="0 0 -0.42875" rpy="0 0 0.3"'),  # a turned knee frame
    ],
)
def test_leg_kinematics_refuses_another_leg_structure(robot_model, original, changed):
    from humanoid_primitives.core.leg import LegKinematics
    from humanoid_primitives.core.robot_model import RobotModel

    assert original in robot_model.urdf_text
    with pytest.raises(ValueError, match="not a yaw-roll-pitch"):
        LegKinematics(RobotModel(robot_model.urdf_text.replace(original, changed, 1)), "left")


def test_contact_terms_are_the_separate_queries_answers(dynamics, robot_model):
    q = robot_model.standing_posture(0.5) + np.random.default_rng(2).uniform(-0.3, 0.3, robot_model.n_joints)
    position, orientation = np.array([0.1, -0.2, 0.85]), np.array([0.05, -0.1, 0.2, 0.97])
    orientation /= np.linalg.norm(orientation)
    points = [dynamics.sole_point(side) for side in ("left", "right")]
    dynamics.generalized_gravity(q, position, orientation)  # (leaves the model turned upright)
    terms = dynamics.contact_terms(q, position, orientation, points)
    np.testing.assert_allclose(terms.com, dynamics.center_of_mass(q, position, orientation), atol=1e-12)
    np.testing.assert_allclose(terms.gravity, dynamics.generalized_gravity(q, position, orientation), atol=1e-9)
    for k, (link, point) in enumerate(points):
        link_position, link_orientation = dynamics.link_pose(link, q, position, orientation)
        np.testing.assert_allclose(terms.link_positions[k], link_position, atol=1e-12)
        np.testing.assert_allclose(terms.link_rotations[k], _rotation(link_orientation), atol=1e-12)
        side = ("left", "right")[k]
        np.testing.assert_allclose(terms.points[k], dynamics.sole_centre(side, q, position, orientation), atol=1e-12)
        np.testing.assert_allclose(terms.jacobians[k], dynamics.point_jacobian(link, q, point, position, orientation),
                                   atol=1e-12)  # fmt: skip


# ------------------------------------------------------------- a foot held on the ground
@pytest.fixture(scope="module")
def foot_held(robot_model):
    """The robot rooted at its left foot, the foot fixed: a support leg's dynamics."""
    model = RigidBodyDynamics(robot_model.rooted_at("left_foot"), fixed_base=True)
    yield model
    model.close()


def _foot_flat(dynamics, q):
    """The pelvis pose (position, quaternion) that puts the left foot flat at the origin."""
    position, orientation = dynamics.link_pose("left_foot", q)
    return pybullet.invertTransform(position.tolist(), orientation.tolist())


def _random_postures(robot_model, count, seed):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = robot_model.standing_posture() + rng.normal(0.0, 0.3, robot_model.n_joints)
        yield np.clip(q, robot_model.lower_limits, robot_model.upper_limits)


def test_a_model_rooted_at_a_foot_is_the_same_robot(robot_model, dynamics, foot_held):
    """Same joints in the same order with the same limits and mass; with the foot where the
    floating robot has it, the same centre of mass and the same poses of every link off
    the way from the foot to the pelvis (those on it take their joint's frame)."""
    rooted = foot_held.model
    assert rooted.base_link == "left_foot" and rooted.joint_names == robot_model.joint_names
    np.testing.assert_array_equal(rooted.lower_limits, robot_model.lower_limits)
    np.testing.assert_array_equal(rooted.upper_limits, robot_model.upper_limits)
    assert rooted.total_mass == pytest.approx(robot_model.total_mass)
    assert list(foot_held._to_pybullet) != list(range(robot_model.n_joints)), "pybullet walks this tree otherwise"
    with pytest.raises(ValueError, match="no link 'tail'"):
        robot_model.rooted_at("tail")
    for q in _random_postures(robot_model, 3, seed=5):
        base = _foot_flat(dynamics, q)
        np.testing.assert_allclose(foot_held.center_of_mass(q, (0, 0, 0), (0, 0, 0, 1)),
                                   dynamics.center_of_mass(q, *base), atol=1e-6)  # fmt: skip
        for link in ("right_foot", "right_hand", "left_hand", "head", "left_toes"):
            held_position, held_orientation = foot_held.link_pose(link, q)
            position, orientation = dynamics.link_pose(link, q, *base)
            np.testing.assert_allclose(held_position, position, atol=1e-6)
            assert abs(np.dot(held_orientation, orientation)) == pytest.approx(1.0, abs=1e-6)


def test_a_joint_without_an_axis_is_turned_round_about_urdfs_default_one(robot_model):
    """URDF's default axis is x: a turned-round joint that had none gets -x written out."""
    import re

    from humanoid_primitives.core.robot_model import RobotModel

    block = re.search(r'<joint name="left_ankle_x".*?</joint>', robot_model.urdf_text, re.S).group(0)
    assert '<axis xyz="1 0 0" />' in block
    trimmed = RobotModel(robot_model.urdf_text.replace(block, block.replace('<axis xyz="1 0 0" />', "")))
    assert trimmed.joints[trimmed.joint_index["left_ankle_x"]].axis == (1.0, 0.0, 0.0), "read as the default"
    rooted = trimmed.rooted_at("left_foot")
    assert rooted.joints[rooted.joint_index["left_ankle_x"]].axis == (-1.0, 0.0, 0.0)


def test_the_foot_held_model_carries_the_body_as_the_floating_one_on_that_foot(robot_model, dynamics, foot_held):
    """At rest, its joint torques are the floating robot's gravity torques less the foot's
    reaction (the wrench that balances the floating base), posture by posture."""
    zeros = np.zeros(robot_model.n_joints)
    for q in _random_postures(robot_model, 3, seed=3):
        base = _foot_flat(dynamics, q)
        gravity = dynamics.generalized_gravity(q, *base)
        foot = dynamics.point_jacobian("left_foot", q, (0, 0, 0), *base)
        reaction = np.linalg.solve(foot[:, :6].T, gravity[:6])
        assert reaction[2] == pytest.approx(robot_model.total_mass * GRAVITY_MPS2, rel=1e-6)
        expected = gravity[6:] - foot[:, 6:].T @ reaction
        np.testing.assert_allclose(foot_held.inverse_dynamics(q, zeros, zeros)[6:], expected, atol=1e-3)


def test_the_foot_held_models_mass_matrix_agrees_with_its_inverse_dynamics(robot_model, foot_held):
    rng = np.random.default_rng(8)
    q = next(_random_postures(robot_model, 1, seed=8))
    ddq = rng.normal(0.0, 1.0, robot_model.n_joints)
    zeros = np.zeros(robot_model.n_joints)
    inertial = foot_held.inverse_dynamics(q, zeros, ddq) - foot_held.inverse_dynamics(q, zeros, zeros)
    np.testing.assert_allclose(foot_held.mass_matrix(q) @ np.r_[np.zeros(6), ddq], inertial, atol=1e-6)


def test_the_foot_held_models_torques_move_the_body_over_a_welded_foot_as_planned(robot_model, dynamics, foot_held):
    """The floating robot with its left foot welded to the ground (a fixed constraint),
    driven by the foot-held model's inverse dynamics for a minimum-jerk motion of the six
    leg joints (every other joint kept still), follows that motion within 1°."""
    from humanoid_primitives.core.primitives import s_profile
    from humanoid_primitives.core.simulator import _ClientBound, load_robot, robot_indices

    n, dt, duration = robot_model.n_joints, 1e-3, 0.4
    leg = [robot_model.joint_index[f"left_{j}"] for j in ("hip_z", "hip_x", "hip_y", "knee", "ankle_y", "ankle_x")]
    start = robot_model.standing_posture()
    change = np.zeros(n)
    change[leg] = [0.0, 0.1, -0.5, 0.7, -0.2, -0.1]
    client = pybullet.connect(pybullet.DIRECT)
    try:
        pb = _ClientBound(client)
        pb.setGravity(0, 0, -GRAVITY_MPS2)
        pb.setTimeStep(dt)
        body = load_robot(pb, robot_model, fixed_base=False)
        joints, links = robot_indices(pb, body, robot_model)
        pb.resetBasePositionAndOrientation(body, *_foot_flat(dynamics, start))
        pb.resetJointStatesMultiDof(body, joints, [[angle] for angle in start])
        pb.setJointMotorControlArray(body, joints, pybullet.VELOCITY_CONTROL, forces=[0.0] * n)
        foot = pb.getLinkState(body, links["left_foot"])
        weld = pb.createConstraint(body, links["left_foot"], -1, -1, pybullet.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
                                   foot[0], [0, 0, 0, 1], foot[1])  # fmt: skip
        pb.changeConstraint(weld, maxForce=1e6)
        worst = 0.0
        for k in range(int(duration / dt)):
            q, dq = (np.array(values) for values in zip(*[s[:2] for s in pb.getJointStates(body, joints)]))
            moving = np.zeros(n)
            moving[leg] = dq[leg]
            ddq = change * s_profile(k * dt / duration)[2] / duration**2
            tau = foot_held.inverse_dynamics(q, moving, ddq)[6:]
            pb.setJointMotorControlArray(body, joints, pybullet.TORQUE_CONTROL, forces=tau.tolist())
            pb.stepSimulation()
            reached = np.array([s[0] for s in pb.getJointStates(body, joints)])
            worst = max(worst, float(np.abs(reached - start - change * s_profile((k + 1) * dt / duration)[0]).max()))
    finally:
        pybullet.disconnect(client)
    assert worst < np.radians(1.0), f"largest joint error {np.degrees(worst):.2f} deg"
