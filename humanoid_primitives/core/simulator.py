"""The physics: a pybullet humanoid stepped at a fixed 1 ms in torque mode (no rclpy here).

:class:`HumanoidSim` owns one pybullet physics client. It loads the URDF on a ground plane,
disables pybullet's default velocity motors, applies joint torques clamped to the URDF effort
limits (pybullet itself does not clamp), rejects non-finite torques before they reach the
engine, and reads out everything the rest of the product needs in :class:`SimState`.

Contact follows the paper's model: each foot touches the ground only through its six contact
spheres, whose visco-elastic contact (stiffness, damping, friction) is set from
:class:`ContactParams` (values in ``config/simulator.yaml``). The URDF's fixed contact-point
links are merged into the foot and toe links on loading (a third fewer bodies for the
physics to step); each contact pybullet reports is assigned to the nearest sphere.
"""

from __future__ import annotations

import contextlib
import functools
import math
import numbers
import os
import sys
import tempfile
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np
import pybullet
import pybullet_data
import yaml

from humanoid_primitives import paths
from humanoid_primitives.core.robot_model import RobotModel

HELD_FOOT_CLEARANCE_M = 0.005  # m between a held foot's sole and the ground (hold_foot_flat)
GRAVITY_MPS2 = 9.81


def _require(condition: bool, message: str, value) -> None:
    """Raise ValueError(message) unless ``condition`` holds (NaN fails every comparison)."""
    if not condition:
        raise ValueError(f"{message}, got {value!r}")


@dataclass(frozen=True)
class ContactParams:
    """Visco-elastic foot-ground contact of each contact sphere.

    stiffness: N/m, damping: N·s/m, friction coefficients dimensionless. pybullet turns
    stiffness and damping into the contact constraint's ERP and CFM for the time step.
    """

    stiffness: float = 1.0e6
    damping: float = 3.0e3
    lateral_friction: float = 0.9
    spinning_friction: float = 0.005
    rolling_friction: float = 0.0

    def __post_init__(self) -> None:
        _require(self.stiffness > 0, "contact stiffness must be positive", self.stiffness)
        for name in ("damping", "lateral_friction", "spinning_friction", "rolling_friction"):
            _require(getattr(self, name) >= 0, f"contact {name.replace('_', ' ')} must be >= 0", getattr(self, name))


@dataclass(frozen=True)
class SimConfig:
    """Settings of the physics. ``time_step`` in s, ``fall_pelvis_height`` in m."""

    time_step: float = 0.001
    solver_iterations: int = 50
    solver_residual_threshold: float = 1e-4  # N·s; pybullet's default 1e-7 costs 25 % more per step
    cone_friction: bool = False  # pyramid (Bullet's classic) friction: 15 % faster than the cone
    fixed_base: bool = False  # pelvis held in place (the learned primitives' data-generation setup)
    base_lift: float = 0.0  # m above the standing height at which a fixed pelvis is held
    fall_pelvis_height: float = 0.6
    contact: ContactParams = field(default_factory=ContactParams)

    def __post_init__(self) -> None:
        _require(self.time_step > 0, "time_step must be positive", self.time_step)
        _require(
            isinstance(self.solver_iterations, int) and self.solver_iterations >= 1,
            "solver_iterations must be a positive integer",
            self.solver_iterations,
        )
        _require(
            self.solver_residual_threshold > 0,
            "solver_residual_threshold must be positive",
            self.solver_residual_threshold,
        )
        _require(0 <= self.fall_pelvis_height < 2, "fall_pelvis_height must be in [0, 2) m", self.fall_pelvis_height)
        _require(self.base_lift >= 0, "base_lift must be >= 0", self.base_lift)

    @classmethod
    def from_parameters(cls, params: dict) -> SimConfig:
        """Build from a flat dict of node parameters (``contact_stiffness`` etc.); unknown keys
        are ignored so that one YAML block can serve both the node and this class."""
        contact = {
            f.name: float(params[f"contact_{f.name}"]) for f in fields(ContactParams) if f"contact_{f.name}" in params
        }
        own = {f.name: params[f.name] for f in fields(cls) if f.name != "contact" and f.name in params}
        return cls(contact=ContactParams(**contact), **own)

    @classmethod
    def from_yaml(cls, path: str | Path | None = None, node_name: str = "simulator") -> SimConfig:
        """Read the ``node_name.ros__parameters`` block of ``config/simulator.yaml``."""
        path = Path(path) if path is not None else paths.config_path("simulator.yaml")
        document = yaml.safe_load(Path(path).read_text()) or {}
        return cls.from_parameters(document.get(node_name, {}).get("ros__parameters", {}))


@dataclass
class SimState:
    """One read-out of the simulation. World frame: x forward, y left, z up.

    time_s: s since reset
    q, dq: (n_joints,) rad, rad/s, in :attr:`RobotModel.joint_names` order
    tau: (n_joints,) N·m actually applied in the last step (after clamping)
    base_position: (3,) m; base_orientation: (4,) quaternion x, y, z, w
    base_linear_velocity, base_angular_velocity: (3,) m/s, rad/s, world frame
    contact_forces: (12,) N, normal force at each contact point (contact_point_names order)
    cop: (2, 3) m, centre of pressure of the left and right foot on the ground; NaN where a
        foot carries no load
    foreign_ground_contacts: names of links other than the feet touching the ground
    """

    time_s: float
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    base_position: np.ndarray
    base_orientation: np.ndarray
    base_linear_velocity: np.ndarray
    base_angular_velocity: np.ndarray
    contact_forces: np.ndarray
    cop: np.ndarray
    foreign_ground_contacts: tuple[str, ...] = ()

    @property
    def foot_loads(self) -> np.ndarray:
        """(2,) N: total normal force on the left and right foot."""
        return self.contact_forces.reshape(2, -1).sum(axis=1)


class HumanoidSim:
    """A pybullet humanoid on flat ground, torque controlled at a fixed time step."""

    def __init__(
        self,
        config: SimConfig | None = None,
        model: RobotModel | None = None,
        gui: bool = False,
    ) -> None:
        self.config = config or SimConfig()
        self.model = model or RobotModel.load()
        self._client = pybullet.connect(pybullet.GUI if gui else pybullet.DIRECT)
        if self._client < 0:
            raise RuntimeError("pybullet could not connect (GUI needs a display)")
        self._pb = _ClientBound(self._client)
        self._n = self.model.n_joints
        self._tau = np.zeros(self._n)
        self._steps = 0
        self._kinematics_stale = True
        self._push: tuple[np.ndarray, float] | None = None  # force (3,) N, until (s)
        self._foot_weld: int | None = None  # the constraint of hold_foot_flat, until the next reset
        try:
            self._load_world()
            self.reset()
        except BaseException:
            pybullet.disconnect(self._client)  # no physics server left behind by a failed start
            raise

    # ----------------------------------------------------------------- set-up
    def _load_world(self) -> None:
        pb = self._pb
        pb.setGravity(0, 0, -GRAVITY_MPS2)
        pb.setTimeStep(self.config.time_step)
        pb.setPhysicsEngineParameter(
            numSolverIterations=self.config.solver_iterations,
            solverResidualThreshold=self.config.solver_residual_threshold,
            enableConeFriction=int(self.config.cone_friction),
            numSubSteps=0,
        )
        pb.setAdditionalSearchPath(pybullet_data.getDataPath())
        self.ground_id = pb.loadURDF("plane.urdf")
        self.robot_id = load_robot(pb, self.model, fixed_base=self.config.fixed_base)
        self._joint_ids, link_index = robot_indices(pb, self.robot_id, self.model)
        self._link_index = link_index
        self._link_name = {i: name for name, i in link_index.items()}
        # Contact points: parent link (pybullet index) and sphere centre in that link's frame.
        self._contact_parent = np.array([link_index[parent] for _, parent, _ in self.model.contact_points])
        self._contact_local = np.array([offset for _, _, offset in self.model.contact_points])
        self._foot_link_ids = sorted({int(i) for i in self._contact_parent})
        self._slots_of_link = {link: np.flatnonzero(self._contact_parent == link) for link in self._foot_link_ids}
        self._contact_parent_row = np.searchsorted(self._foot_link_ids, self._contact_parent)
        self._contact_radius = min(
            shape[3][0] for shape in pb.getCollisionShapeData(self.robot_id, self._foot_link_ids[0])
        )
        # No hidden drag: pybullet's default per-link velocity damping (0.04) is switched off.
        for link in link_index.values():
            pb.changeDynamics(self.robot_id, link, linearDamping=0.0, angularDamping=0.0)
        contact = self.config.contact
        for link in self._foot_link_ids:
            pb.changeDynamics(
                self.robot_id,
                link,
                contactStiffness=contact.stiffness,
                contactDamping=contact.damping,
                lateralFriction=contact.lateral_friction,
                spinningFriction=contact.spinning_friction,
                rollingFriction=contact.rolling_friction,
            )
        pb.changeDynamics(self.ground_id, -1, lateralFriction=1.0)
        self._disable_motors()

    def contact_point_positions(self, update_kinematics: bool = True) -> np.ndarray:
        """(12, 3) m: world positions of the contact-sphere centres. Right after a step the
        link poses are current and ``update_kinematics=False`` saves the recomputation."""
        states = self._pb.getLinkStates(self.robot_id, self._foot_link_ids, computeForwardKinematics=update_kinematics)
        rows = self._contact_parent_row
        origins = np.array([state[4] for state in states])[rows]
        rotations = np.array([pybullet.getMatrixFromQuaternion(state[5]) for state in states]).reshape(-1, 3, 3)[rows]
        return origins + np.einsum("kij,kj->ki", rotations, self._contact_local)

    def _lowest_contact_height(self) -> float:
        """m: height of the lowest contact-sphere bottom in the current configuration."""
        return float(self.contact_point_positions()[:, 2].min()) - self._contact_radius

    # ----------------------------------------------------------------- properties
    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.model.joint_names

    @property
    def effort_limits(self) -> np.ndarray:
        """(n_joints,) N·m"""
        return self.model.effort_limits

    @property
    def time_s(self) -> float:
        return self._steps * self.config.time_step

    @property
    def time_step(self) -> float:
        return self.config.time_step

    @property
    def client_id(self) -> int:
        return self._client

    # ----------------------------------------------------------------- control
    def reset(self, q: np.ndarray | None = None) -> SimState:
        """Stand still in double support in posture ``q`` ((n_joints,) rad; default zeros)."""
        q = np.zeros(self._n) if q is None else np.asarray(q, dtype=float)
        if q.shape != (self._n,) or not np.all(np.isfinite(q)):
            raise ValueError(f"reset posture must be {self._n} finite angles, got shape {q.shape}")
        pb = self._pb
        base = np.array([0.0, 0.0, 1.0])
        pb.resetBasePositionAndOrientation(self.robot_id, base.tolist(), [0, 0, 0, 1])
        for joint, angle in zip(self._joint_ids, q):
            pb.resetJointState(self.robot_id, joint, float(angle), 0.0)
        # Lower the robot so that its lowest contact sphere just touches the ground (a fixed
        # pelvis is held base_lift above that).
        base[2] -= self._lowest_contact_height() - (self.config.base_lift if self.config.fixed_base else 0.0)
        pb.resetBasePositionAndOrientation(self.robot_id, base.tolist(), [0, 0, 0, 1])
        pb.resetBaseVelocity(self.robot_id, [0, 0, 0], [0, 0, 0])
        if self._foot_weld is not None:
            pb.removeConstraint(self._foot_weld)
            self._foot_weld = None
        if self._servo_active:
            self._disable_motors()
        self._tau = np.zeros(self._n)
        self._steps = 0
        self._push = None
        self._kinematics_stale = True  # poses were set by hand: link frames need updating
        self._pb.performCollisionDetection()  # contacts of the new pose, not the old one
        return self.read_state()

    def hold_foot_flat(self, foot_link: str) -> SimState:
        """Turn the robot, in the posture it has, so that ``foot_link`` is flat with its sole
        :data:`HELD_FOOT_CLEARANCE_M` above the ground (a contact would fight the weld), and
        weld the foot there (a fixed constraint, until the next
        :meth:`reset`): a support leg's data-generation setup, for the closed-loop
        evaluation of a learned support leg (:mod:`humanoid_primitives.learning.evaluate`),
        as ``fixed_base`` holds the pelvis for a swing leg's. Nothing in the walk uses it."""
        if foot_link not in self._link_index or self._link_index[foot_link] not in self._slots_of_link:
            feet = sorted(self._link_name[i] for i in self._slots_of_link)
            raise ValueError(f"no foot link {foot_link!r}; the feet: {feet}")
        if self.config.fixed_base:
            raise ValueError("the pelvis is held already (fixed_base): a foot cannot be held too")
        if self._foot_weld is not None:
            raise ValueError("a foot is held already (until the next reset)")
        pb, link = self._pb, self._link_index[foot_link]
        foot = pb.getLinkState(self.robot_id, link, computeForwardKinematics=True)[4:6]
        base = pb.getBasePositionAndOrientation(self.robot_id)
        base_in_foot = pb.multiplyTransforms(*pb.invertTransform(*foot), *base)
        base = pb.multiplyTransforms(foot[0], [0, 0, 0, 1], *base_in_foot)  # the foot turned flat where it is
        pb.resetBasePositionAndOrientation(self.robot_id, *base)
        sole = self.contact_point_positions()[self._slots_of_link[link], 2].min() - self._contact_radius
        position = np.array(base[0]) - [0.0, 0.0, sole - HELD_FOOT_CLEARANCE_M]
        pb.resetBasePositionAndOrientation(self.robot_id, position.tolist(), base[1])
        # the constraint's frame on a link is its centre of mass frame (getLinkState's first pose)
        foot_inertial = pb.getLinkState(self.robot_id, link, computeForwardKinematics=True)[:2]
        self._foot_weld = pb.createConstraint(
            self.robot_id, link, -1, -1, pybullet.JOINT_FIXED, [0, 0, 0], [0, 0, 0], foot_inertial[0],
            [0, 0, 0, 1], foot_inertial[1],
        )  # fmt: skip
        pb.changeConstraint(self._foot_weld, maxForce=1e6)
        self._kinematics_stale = True
        pb.performCollisionDetection()
        return self.read_state()

    def clamp(self, tau: np.ndarray) -> np.ndarray:
        """Validate ``tau`` ((n_joints,) N·m) and clamp it to the effort limits.

        Raises ValueError for a wrong shape or any non-finite value (nothing is applied).
        """
        tau = np.asarray(tau, dtype=float)
        if tau.shape != (self._n,):
            raise ValueError(f"expected {self._n} joint torques, got shape {tau.shape}")
        if not np.all(np.isfinite(tau)):
            bad = [self.joint_names[i] for i in np.flatnonzero(~np.isfinite(tau))]
            raise ValueError(f"non-finite torque at {', '.join(bad)}")
        return np.clip(tau, -self.effort_limits, self.effort_limits)

    def push(self, force_n, duration_s: float) -> None:
        """A disturbance: ``force_n`` ((3,) N, world frame) on the pelvis at its centre of
        mass for ``duration_s`` s from now, on every step that starts within it (a push
        shorter than a step acts for one step), replacing any push still going on. For
        tests and benchmarks of disturbance rejection."""
        force = np.asarray(force_n, dtype=float)
        finite = force.shape == (3,) and bool(np.all(np.isfinite(force)))
        _require(finite, "push force must be 3 finite values (N)", force_n)
        real = isinstance(duration_s, numbers.Real) and not isinstance(duration_s, bool)
        _require(real and 0 < duration_s < math.inf, "push duration must be a positive number of seconds", duration_s)
        self._push = (force, self.time_s + float(duration_s))

    def step(self, tau: np.ndarray) -> np.ndarray:
        """Apply ``tau`` ((n_joints,) N·m) for one time step and advance the physics
        (and a :meth:`push` going on).

        Returns the torques actually applied (clamped to the effort limits).
        """
        applied = self.clamp(tau)
        if self._servo_active:  # back from the position servo: switch its motors off again
            self._disable_motors()
        self._pb.setJointMotorControlArray(
            self.robot_id, self._joint_ids, pybullet.TORQUE_CONTROL, forces=applied.tolist()
        )
        push = self._push  # (read once, never written here: a node thread may set a new one meanwhile)
        if push is not None and self.time_s < push[1] - 1e-9:  # pybullet clears external forces every step
            position = self._pb.getBasePositionAndOrientation(self.robot_id)[0]
            self._pb.applyExternalForce(self.robot_id, -1, push[0].tolist(), position, pybullet.WORLD_FRAME)
        self._pb.stepSimulation()
        self._tau = applied
        self._steps += 1
        self._kinematics_stale = False
        return applied

    def step_position_servo(
        self, q_target: np.ndarray, dq_target: np.ndarray, position_gain: float = 0.3, velocity_gain: float = 1.0
    ) -> np.ndarray:
        """Test scaffold for kinematic checks, not a control path of the product: one step
        with pybullet's implicit joint position servo tracking ``q_target`` (rad) and
        ``dq_target`` (rad/s), its torques capped at the effort limits. Returns the torques
        the servo applied. The next :meth:`step` returns to torque control."""
        q_target, dq_target = (np.asarray(v, dtype=float) for v in (q_target, dq_target))
        if q_target.shape != (self._n,) or dq_target.shape != (self._n,):
            raise ValueError(f"servo targets must have {self._n} entries")
        if not (np.all(np.isfinite(q_target)) and np.all(np.isfinite(dq_target))):
            raise ValueError("servo targets must be finite")
        self._pb.setJointMotorControlArray(
            self.robot_id,
            self._joint_ids,
            pybullet.POSITION_CONTROL,
            targetPositions=q_target.tolist(),
            targetVelocities=dq_target.tolist(),
            forces=self.effort_limits.tolist(),
            positionGains=[position_gain] * self._n,
            velocityGains=[velocity_gain] * self._n,
        )
        self._servo_active = True
        self._pb.stepSimulation()
        self._tau = np.array([s[3] for s in self._pb.getJointStates(self.robot_id, self._joint_ids)])
        self._steps += 1
        self._kinematics_stale = False
        return self._tau.copy()

    def _disable_motors(self) -> None:
        """Torque control needs pybullet's default velocity motors disabled (force 0)."""
        self._pb.setJointMotorControlArray(
            self.robot_id, self._joint_ids, pybullet.VELOCITY_CONTROL, forces=[0.0] * len(self._joint_ids)
        )
        self._servo_active = False

    # ----------------------------------------------------------------- read-out
    def read_state(self) -> SimState:
        pb = self._pb
        joint_states = pb.getJointStates(self.robot_id, self._joint_ids)
        q = np.fromiter((s[0] for s in joint_states), float, self._n)
        dq = np.fromiter((s[1] for s in joint_states), float, self._n)
        position, orientation = pb.getBasePositionAndOrientation(self.robot_id)
        linear, angular = pb.getBaseVelocity(self.robot_id)
        forces = np.zeros(len(self._contact_parent))
        moments = np.zeros((len(self._contact_parent), 2))
        foreign = set()
        feet = []  # (link, point on robot, point on ground, normal force) of foot contacts
        for contact in pb.getContactPoints(bodyA=self.robot_id, bodyB=self.ground_id):
            if contact[3] in self._slots_of_link:
                feet.append((contact[3], *contact[5], *contact[6][:2], contact[9]))
            else:
                foreign.add(self._link_name[contact[3]])
        if feet:
            table = np.array(feet)  # columns: link, robot x y z, ground x y, force
            centres = self.contact_point_positions(update_kinematics=self._kinematics_stale)
            distance = np.sum((table[:, None, 1:4] - centres[None]) ** 2, axis=2)
            distance[table[:, :1] != self._contact_parent[None]] = np.inf  # only the contact's own link
            slot = np.argmin(distance, axis=1)
            forces = np.bincount(slot, weights=table[:, 6], minlength=len(forces))
            moments[:, 0] = np.bincount(slot, weights=table[:, 6] * table[:, 4], minlength=len(forces))
            moments[:, 1] = np.bincount(slot, weights=table[:, 6] * table[:, 5], minlength=len(forces))
        cop = np.full((2, 3), np.nan)
        per_foot = len(forces) // 2
        for side in range(2):
            part = slice(side * per_foot, (side + 1) * per_foot)
            load = forces[part].sum()
            if load > 1e-6:
                cop[side, :2] = moments[part].sum(axis=0) / load
                cop[side, 2] = 0.0
        return SimState(
            time_s=self.time_s,
            q=q,
            dq=dq,
            tau=self._tau.copy(),
            base_position=np.asarray(position),
            base_orientation=np.asarray(orientation),
            base_linear_velocity=np.asarray(linear),
            base_angular_velocity=np.asarray(angular),
            contact_forces=forces,
            cop=cop,
            foreign_ground_contacts=tuple(sorted(foreign)),
        )

    def has_fallen(self, state: SimState | None = None) -> bool:
        """True when the pelvis is below ``fall_pelvis_height`` or a link other than a foot
        touches the ground."""
        state = state or self.read_state()
        return bool(state.base_position[2] < self.config.fall_pelvis_height or state.foreign_ground_contacts)

    def link_position(self, link_name: str) -> np.ndarray:
        """(3,) m: world position of a link frame (contact points included)."""
        if link_name in self.model.contact_point_names:
            return self.contact_point_positions()[self.model.contact_point_names.index(link_name)]
        index = self._link_index[link_name]
        if index < 0:
            return np.asarray(self._pb.getBasePositionAndOrientation(self.robot_id)[0])
        return np.asarray(self._pb.getLinkState(self.robot_id, index, computeForwardKinematics=True)[4])

    def show_pose(self, q: np.ndarray, base_position, base_orientation) -> None:
        """Put the robot in a pose without simulating (for rendering a recorded run):
        ``q`` (n_joints,) rad, pelvis position (3,) m and orientation (4,) xyzw."""
        self._pb.resetBasePositionAndOrientation(self.robot_id, list(base_position), list(base_orientation))
        self._pb.resetJointStatesMultiDof(self.robot_id, [int(j) for j in self._joint_ids], [[float(a)] for a in q])

    def render(
        self, width: int = 640, height: int = 480, target: np.ndarray | None = None, yaw_deg: float = 60.0
    ) -> np.ndarray:
        """(height, width, 3) uint8 RGB picture (TinyRenderer, no display needed); the default
        camera looks at the robot from its front left."""
        pb = self._pb
        if target is None:
            target = np.asarray(pb.getBasePositionAndOrientation(self.robot_id)[0]) * np.array([1, 1, 0]) + [0, 0, 0.85]
        view = pb.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=list(target), distance=3.0, yaw=yaw_deg, pitch=-12.0, roll=0.0, upAxisIndex=2
        )
        projection = pb.computeProjectionMatrixFOV(fov=45.0, aspect=width / height, nearVal=0.1, farVal=20.0)
        _, _, rgba, _, _ = pb.getCameraImage(
            width, height, view, projection, renderer=pybullet.ER_TINY_RENDERER, lightDirection=[1, 1, 2]
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]

    def close(self) -> None:
        if self._client is not None and self._client >= 0:
            try:
                pybullet.disconnect(self._client)
            except pybullet.error:
                pass
            self._client = -1

    def __enter__(self) -> HumanoidSim:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def load_robot(pb: _ClientBound, model: RobotModel, fixed_base: bool) -> int:
    """Load the model's URDF into a client: inertias from the file (not recomputed from the
    collision shapes) and fixed links merged into their parents. Returns the body id. The
    model's own text is loaded (it may have been read from text, e.g.
    :meth:`RobotModel.rooted_at`, or its file changed since), through a temporary file:
    pybullet loads URDF from files only."""
    with tempfile.TemporaryDirectory(prefix="humanoid_urdf_") as directory:
        source = Path(directory) / "robot.urdf"
        source.write_text(model.urdf_text)
        with _quiet_stdout():  # pybullet prints every merged link to stdout
            return pb.loadURDF(
                str(source),
                basePosition=[0, 0, 0],
                useFixedBase=fixed_base,
                flags=pybullet.URDF_USE_INERTIA_FROM_FILE | pybullet.URDF_MERGE_FIXED_LINKS,
            )


def robot_indices(pb: _ClientBound, body: int, model: RobotModel) -> tuple[list[int], dict[str, int]]:
    """pybullet joint indices of the model's actuated joints (canonical order) and the
    pybullet index of every link by name (the base is -1)."""
    link_index = {model.base_link: -1}
    joint_index = {}
    for i in range(pb.getNumJoints(body)):
        info = pb.getJointInfo(body, i)
        joint_index[info[1].decode()] = i
        link_index[info[12].decode()] = i
    missing = [n for n in model.joint_names if n not in joint_index]
    if missing:
        raise ValueError(f"URDF loaded by pybullet lacks joints {missing}")
    return [joint_index[n] for n in model.joint_names], link_index


@contextlib.contextmanager
def _quiet_stdout():
    """Silence C-level writes to file descriptor 1 for the duration of the block."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "wb") as devnull:
            os.dup2(devnull.fileno(), 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


class _ClientBound:
    """pybullet's module functions with ``physicsClientId`` bound, so that several simulators
    (and dynamics models) can live in one process."""

    def __init__(self, client: int) -> None:
        self._client = client

    def __getattr__(self, name: str):
        bound = functools.partial(getattr(pybullet, name), physicsClientId=self._client)
        setattr(self, name, bound)  # cached: __getattr__ runs once per function
        return bound
