"""Rigid-body kinematics and dynamics of the humanoid (the paper's eq. 1 and 3), no contact.

:class:`RigidBodyDynamics` keeps a private pybullet client holding only the robot (no ground,
no stepping) and answers model questions for a given configuration: forward kinematics,
point Jacobians, the mass matrix, inverse dynamics, and the joint torques that hold a posture
still with given feet on the ground (static equilibrium, eq. 3 with Q̇ = Q̈ = 0).

Generalized coordinates follow pybullet's floating-base convention, re-ordered to one
layout used everywhere in this module: ``[base linear (3), base angular (3), joints (n)]``,
base velocities and forces in the world frame, base torques about the pelvis origin (which is
the pelvis centre of mass, see the URDF).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pybullet

from humanoid_primitives.core.robot_model import SIDES, RobotModel
from humanoid_primitives.core.simulator import GRAVITY_MPS2, _ClientBound, load_robot, robot_indices

IDENTITY_QUATERNION = np.array([0.0, 0.0, 0.0, 1.0])


class ContactTerms(NamedTuple):
    """One configuration's terms of :meth:`RigidBodyDynamics.contact_terms` (world frame)."""

    com: np.ndarray  # (3,) m: the whole robot's centre of mass
    gravity: np.ndarray  # (6 + n,): the generalized gravity, as generalized_gravity()
    link_positions: list[np.ndarray]  # (3,) m per point: its link frame's origin
    link_rotations: list[np.ndarray]  # (3, 3) per point: its link frame's rotation
    points: list[np.ndarray]  # (3,) m per point: where it is
    jacobians: list[np.ndarray]  # (6, 6 + n) per point, as point_jacobian()


def rotation_matrix(quaternion) -> np.ndarray:
    """(3, 3) rotation of a quaternion (x, y, z, w)."""
    return np.reshape(pybullet.getMatrixFromQuaternion(list(quaternion)), (3, 3))


def skew(v: np.ndarray) -> np.ndarray:
    """(3, 3) matrix of the cross product ``v × ·``."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class RigidBodyDynamics:
    """Model queries on the humanoid; ``fixed_base=True`` bolts the root link (the
    pelvis; a foot for a model :meth:`~RobotModel.rooted_at` it) to the world."""

    def __init__(self, model: RobotModel | None = None, fixed_base: bool = False) -> None:
        self.model = model or RobotModel.load()
        self.fixed_base = fixed_base
        self._client = pybullet.connect(pybullet.DIRECT)
        self._pb = _ClientBound(self._client)
        self._pb.setGravity(0, 0, -GRAVITY_MPS2)
        try:
            self.robot_id = load_robot(self._pb, self.model, fixed_base)
            self._joint_ids, self._link_index = robot_indices(self._pb, self.robot_id, self.model)
            self._all_links = list(range(self._pb.getNumJoints(self.robot_id)))
            masses = [self._pb.getDynamicsInfo(self.robot_id, i)[0] for i in [-1, *self._all_links]]
        except BaseException:
            pybullet.disconnect(self._client)  # no physics server left behind by a failed start
            raise
        if fixed_base:  # pybullet gives a fixed base no mass; it has the rest of the URDF's
            masses[0] = self.model.total_mass - sum(masses[1:])
        self._link_masses = np.array(masses)
        self._joint_id_list = [int(j) for j in self._joint_ids]
        # pybullet's calculate* calls take and give the joints in its own index order, which
        # is the URDF's joint order only while the tree is walked as written (not so for a
        # model re-rooted at a foot): q_pybullet = q[_to_pybullet], values = out[_from_pybullet]
        self._to_pybullet = np.argsort(self._joint_ids)
        self._from_pybullet = np.argsort(self._to_pybullet)
        self.n = self.model.n_joints
        self._base_key: tuple | None = None  # the base pose and the joint angles the client is at
        self._joints_key: bytes | None = None

    # ------------------------------------------------------------------ state
    def _set_configuration(self, q: np.ndarray, base_position, base_orientation) -> None:
        """Put the model at ``q`` and the base pose; the base and the joints are reset only
        when they change."""
        pb = self._pb
        base_key = (np.asarray(base_position, float).tobytes(), np.asarray(base_orientation, float).tobytes())
        if not self.fixed_base and base_key != self._base_key:
            pb.resetBasePositionAndOrientation(self.robot_id, list(base_position), list(base_orientation))
            self._base_key = base_key
        joints_key = q.tobytes()
        if joints_key != self._joints_key:
            # One call for all joints: a resetJointState per joint costs ten times as much.
            pb.resetJointStatesMultiDof(self.robot_id, self._joint_id_list, [[angle] for angle in q.tolist()])
            self._joints_key = joints_key

    def _check(self, q: np.ndarray, name: str = "q") -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n,) or not np.all(np.isfinite(q)):
            raise ValueError(f"{name} must be {self.n} finite values, got shape {q.shape}")
        return q

    # ------------------------------------------------------------ kinematics
    def link_pose(
        self, link: str, q: np.ndarray, base_position=(0, 0, 0), base_orientation=IDENTITY_QUATERNION
    ) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) m and orientation quaternion (4,) xyzw of a link frame."""
        self._set_configuration(self._check(q), base_position, base_orientation)
        index = self._link_index[link]
        if index < 0:
            position, orientation = self._pb.getBasePositionAndOrientation(self.robot_id)
            return np.asarray(position), np.asarray(orientation)
        state = self._pb.getLinkState(self.robot_id, index, computeForwardKinematics=True)
        return np.asarray(state[4]), np.asarray(state[5])

    def point_jacobian(
        self,
        link: str,
        q: np.ndarray,
        local_point=(0.0, 0.0, 0.0),
        base_position=(0, 0, 0),
        base_orientation=IDENTITY_QUATERNION,
    ) -> np.ndarray:
        """(6, 6 + n) Jacobian of a point fixed in ``link`` (``local_point`` in the link
        frame, m): rows linear (3) then angular (3) velocity in the world frame; columns
        ``[base linear, base angular, joints]`` (for a fixed base the base columns are 0)."""
        q = self._check(q)
        self._set_configuration(q, base_position, base_orientation)
        index = self._link_index[link]
        base = self._pb.getBasePositionAndOrientation(self.robot_id)  # (a fixed base: as loaded)
        return self._jacobian(index, local_point, q, self._world_point(index, local_point), base)

    def _jacobian(self, index: int, local_point, q: np.ndarray, world_point: np.ndarray, base) -> np.ndarray:
        """:meth:`point_jacobian` of link ``index`` at ``q``, the point at ``world_point``
        (3,) m and the base at ``base`` (position, quaternion)."""
        # pybullet 3.2.7 takes the point in the link (URDF) frame, whatever its docs say about
        # the centre of mass, and returns joint columns in the base frame; test_dynamics
        # checks both against finite differences.
        zeros = [0.0] * self.n
        linear, angular = self._pb.calculateJacobian(
            self.robot_id, index, list(local_point), q[self._to_pybullet].tolist(), zeros, zeros
        )
        # pybullet gives the joint columns in the base frame; rotate them into the world.
        base_position, base_orientation = base
        base_rotation = rotation_matrix(base_orientation)
        jacobian = np.zeros((6, 6 + self.n))
        columns = np.array((linear, angular))[:, :, -self.n :][:, :, self._from_pybullet]  # (2, 3, n)
        jacobian[:3, 6:] = base_rotation @ columns[0]
        jacobian[3:, 6:] = base_rotation @ columns[1]
        if not self.fixed_base:
            # Base columns for a world-frame base twist (v, ω) about the pelvis origin:
            # the point moves with v + ω × (p − p_base) and turns with ω.
            jacobian[:3, :3] = jacobian[3:, 3:6] = np.eye(3)
            jacobian[:3, 3:6] = -skew(world_point - np.asarray(base_position))
        return jacobian

    def _world_point(self, index: int, local_point) -> np.ndarray:
        if index < 0:
            position, orientation = self._pb.getBasePositionAndOrientation(self.robot_id)
        else:
            state = self._pb.getLinkState(self.robot_id, index, computeForwardKinematics=True)
            position, orientation = state[4], state[5]
        rotation = rotation_matrix(orientation)
        return np.asarray(position) + rotation @ np.asarray(local_point, float)

    def contact_terms(
        self, q: np.ndarray, base_position, base_orientation, points: list[tuple[str, np.ndarray]]
    ) -> ContactTerms:
        """What a contact-force balance needs of one configuration, the model set to it
        once and one forward kinematics for the centre of mass and every link frame: the
        centre of mass, the generalized gravity and, for each ``(link, local point)`` of
        ``points``, the link's frame, the point's place and its Jacobian (as :meth:`center_of_mass`,
        :meth:`generalized_gravity`, :meth:`link_pose` and :meth:`point_jacobian`)."""
        q = self._check(q)
        self._set_configuration(q, base_position, base_orientation)
        states = self._pb.getLinkStates(self.robot_id, self._all_links, computeForwardKinematics=True)
        base = self._pb.getBasePositionAndOrientation(self.robot_id)  # (a fixed base: as loaded)
        com = self._link_masses @ np.array([base[0], *(s[0] for s in states)]) / self._link_masses.sum()
        positions, rotations, world_points, jacobians = [], [], [], []
        for link, local_point in points:
            index = self._link_index[link]
            if index < 0:
                raise ValueError(f"contact_terms takes points on links other than the root, got {link!r}")
            position, rotation = np.asarray(states[index][4]), rotation_matrix(states[index][5])
            positions.append(position)
            rotations.append(rotation)
            world_points.append(position + rotation @ np.asarray(local_point))
            jacobians.append(self._jacobian(index, local_point, q, world_points[-1], base))
        gravity = self.generalized_gravity(q, base_position, base_orientation)
        return ContactTerms(com, gravity, positions, rotations, world_points, jacobians)

    # --------------------------------------------------------------- dynamics
    def inverse_dynamics(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        ddq: np.ndarray,
        base_position=(0, 0, 0),
        base_orientation=IDENTITY_QUATERNION,
    ) -> np.ndarray:
        """Generalized forces ``H Q̈ + h0`` with no contact and the base at rest (no twist,
        no acceleration), (6 + n,): base force N and torque N·m about the pelvis origin
        (world frame; zeros for a fixed base), then joint torques N·m.

        q, dq, ddq: (n,) rad, rad/s, rad/s².

        pybullet's floating-base inverse dynamics is right only with the base upright and
        unrotated: at another orientation its base wrench comes out in the pelvis frame (a
        1.6° tilt moved 14 N of the weight sideways) and, tilted further, its joint torques
        leave the gradient of the potential energy (by 7.5 N·m with the pelvis tilted 6°
        and turned 45°; test_dynamics checks against that gradient). So the floating base is
        evaluated unrotated, with gravity turned into the pelvis frame, and the base wrench
        turned back into the world. (A fixed base stays as loaded, upright.)
        """
        q, dq, ddq = self._check(q), self._check(dq, "dq"), self._check(ddq, "ddq")
        order = self._to_pybullet
        if self.fixed_base:
            self._set_configuration(q, base_position, base_orientation)
            forces = self._pb.calculateInverseDynamics(
                self.robot_id, q[order].tolist(), dq[order].tolist(), ddq[order].tolist()
            )
            return np.concatenate([np.zeros(6), np.asarray(forces)[self._from_pybullet]])
        rotation = rotation_matrix(base_orientation)
        # (pybullet's inverse dynamics takes the whole configuration as its arguments and does
        # not look at the body's state: measured equal with the body elsewhere, so it is not
        # moved there, which would cost a reset now and another at the next query)
        self._pb.setGravity(*(rotation.T @ np.array([0.0, 0.0, -GRAVITY_MPS2])).tolist())
        try:
            positions = list(base_position) + IDENTITY_QUATERNION.tolist() + q[order].tolist()
            forces = np.asarray(self._pb.calculateInverseDynamics(
                self.robot_id, positions, [0.0] * 6 + dq[order].tolist(), [0.0] * 6 + ddq[order].tolist()
            ))  # fmt: skip
        finally:
            self._pb.setGravity(0.0, 0.0, -GRAVITY_MPS2)
        forces[6:] = forces[6:][self._from_pybullet]
        forces[:3] = rotation @ forces[:3]
        forces[3:6] = rotation @ forces[3:6]
        return forces

    def generalized_gravity(
        self, q: np.ndarray, base_position=(0, 0, 0), base_orientation=IDENTITY_QUATERNION
    ) -> np.ndarray:
        """(6 + n,) generalized forces that hold the configuration against gravity when the
        pelvis is supported (the gravity part of h0)."""
        zeros = np.zeros(self.n)
        return self.inverse_dynamics(q, zeros, zeros, base_position, base_orientation)

    def mass_matrix(self, q: np.ndarray, base_position=(0, 0, 0), base_orientation=IDENTITY_QUATERNION) -> np.ndarray:
        """(6 + n, 6 + n) inertia matrix H at ``q`` (kg, kg·m², this module's layout: base
        linear and angular velocity in the world frame, about the pelvis origin); for a fixed
        base the base rows and columns are zero."""
        q = self._check(q)
        self._set_configuration(q, base_position, base_orientation)
        joints = self._from_pybullet
        if self.fixed_base:
            padded = np.zeros((6 + self.n, 6 + self.n))
            padded[6:, 6:] = np.asarray(self._pb.calculateMassMatrix(self.robot_id, q[self._to_pybullet].tolist()))[
                np.ix_(joints, joints)
            ]
            return padded
        # flags=1: world-frame base coordinates [linear, angular, (a dummy for the
        # quaternion's fourth entry), joints]; drop the dummy.
        positions = list(base_position) + list(base_orientation) + q[self._to_pybullet].tolist()
        full = np.asarray(self._pb.calculateMassMatrix(self.robot_id, positions, flags=1))
        keep = np.r_[0:6, 7 + joints]
        return full[np.ix_(keep, keep)]

    def effective_joint_inertia(
        self,
        q: np.ndarray,
        base_position=(0, 0, 0),
        base_orientation=IDENTITY_QUATERNION,
        support: tuple[str, ...] = (),
    ) -> np.ndarray:
        """(n,) kg·m²: 1 / (H⁻¹)_ii restricted to the motions the ``support`` feet allow (each
        held flat on the ground): the inertia a torque at joint i meets when every other
        joint is free. Explicit (torque-mode) feedback at time step dt stays stable for
        damping gains well below ``effective_joint_inertia / dt``. A joint the supports
        lock entirely gets ``inf``."""
        H = self.mass_matrix(q, base_position, base_orientation)
        if self.fixed_base:
            inverse = np.linalg.inv(H[6:, 6:])
        else:
            inverse = np.linalg.inv(H)
            if support:
                J = np.vstack([self._sole_jacobian(side, q, base_position, base_orientation) for side in support])
                coupling = inverse @ J.T
                inverse = inverse - coupling @ np.linalg.pinv(J @ coupling, rcond=1e-9) @ coupling.T
            inverse = inverse[6:, 6:]
        diagonal = np.diag(inverse)
        with np.errstate(divide="ignore"):
            return np.where(diagonal > 1e-12, 1.0 / np.maximum(diagonal, 1e-300), np.inf)

    def _sole_jacobian(self, side: str, q: np.ndarray, base_position, base_orientation) -> np.ndarray:
        link, point = self.sole_point(side)
        return self.point_jacobian(link, q, point, base_position, base_orientation)

    # ---------------------------------------------------- standing equilibrium
    def center_of_mass(self, q: np.ndarray, base_position, base_orientation) -> np.ndarray:
        """(3,) m: the whole robot's centre of mass in the world."""
        self._set_configuration(self._check(q), base_position, base_orientation)
        states = self._pb.getLinkStates(self.robot_id, self._all_links, computeForwardKinematics=True)
        positions = np.array([self._pb.getBasePositionAndOrientation(self.robot_id)[0], *(s[0] for s in states)])
        return self._link_masses @ positions / self._link_masses.sum()

    def sole_centre(self, side: str, q: np.ndarray, base_position, base_orientation) -> np.ndarray:
        """(3,) m: the world position of a foot's :meth:`sole_point`."""
        link, point = self.sole_point(side)
        self._set_configuration(self._check(q), base_position, base_orientation)
        return self._world_point(self._link_index[link], point)

    def sole_point(self, side: str) -> tuple[str, np.ndarray]:
        """The foot link and the point (m, in its frame) at the centre of the four foot-body
        contact spheres: where a foot's ground wrench is expressed."""
        link = f"{side}_foot"
        corners = [offset for _, parent, offset in self.model.contact_points if parent == link]
        return link, np.mean(corners, axis=0)

    def standing_torques(
        self,
        q: np.ndarray,
        base_position,
        base_orientation,
        support: tuple[str, ...] = SIDES,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Joint torques (n,) N·m that hold posture ``q`` still with the ``support`` feet on
        the ground, and the foot wrenches (len(support), 6) [force N, moment N·m] at the sole
        centres that go with them.

        Static equilibrium of the floating base: sum_f [F_f; r_f × F_f + M_f] equals the base
        part of the generalized gravity; each foot's wrench is the weighted least-norm split
        (horizontal forces cost more than foot moments, so the feet hold the body by shifting
        their centres of pressure rather than by friction). Then τ = g_joints − Σ J_fᵀ W_f.
        """
        gravity = self.generalized_gravity(q, base_position, base_orientation)
        base_wrench = gravity[:6]
        jacobians, columns = [], []
        for side in support:
            jac = self._sole_jacobian(side, q, base_position, base_orientation)
            jacobians.append(jac)
            # Base rows of Jᵀ map a foot wrench to the force/torque it exerts about the pelvis.
            columns.append(jac[:, :6].T)
        A = np.hstack(columns)  # (6, 6 k)
        weights = np.tile([3.0, 3.0, 1.0, 1.0, 1.0, 0.3], len(support))  # cost of Fx Fy Fz Mx My Mz
        W_inv = np.diag(1.0 / weights)
        wrenches = W_inv @ A.T @ np.linalg.solve(A @ W_inv @ A.T, base_wrench)
        tau = gravity[6:].copy()
        for k, jac in enumerate(jacobians):
            tau -= jac[:, 6:].T @ wrenches[6 * k : 6 * k + 6]
        return tau, wrenches.reshape(len(support), 6)

    def close(self) -> None:
        if self._client >= 0:
            try:
                pybullet.disconnect(self._client)
            except pybullet.error:
                pass
            self._client = -1
