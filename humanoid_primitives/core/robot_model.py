"""The robot description as the rest of the code sees it: one place for URDF loading and for
the canonical ordering of joints and contact points.

Every array indexed by joint (``q``, ``dq``, ``tau``, limits) uses :attr:`RobotModel.joint_names`
order, which is the order of the actuated joints in the URDF. Contact-point arrays use
:attr:`RobotModel.contact_point_names` order: the left foot's six points, then the right's, each
foot as heel inner, heel outer, ball inner, ball outer, toe inner, toe outer (the paper's
points 1-6, Fig. 2).
"""

from __future__ import annotations

import hashlib
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from humanoid_primitives import paths

SIDES = ("left", "right")
CONTACT_POINTS_PER_FOOT = ("heel_inner", "heel_outer", "ball_inner", "ball_outer", "toe_inner", "toe_outer")
ACTUATED_TYPES = ("revolute", "continuous", "prismatic")
STANDING_KNEE_FLEXION_RAD = 0.2
STANDING_ELBOW_FLEXION_RAD = -0.3  # relaxed arms: the elbow's straight end is its joint limit


def other_side(side: str) -> str:
    """'left' <-> 'right'."""
    return SIDES[1 - SIDES.index(side)]


@dataclass(frozen=True)
class Joint:
    """An actuated 1-DOF joint of the URDF (angles in rad, effort in N·m, speed in rad/s)."""

    name: str
    parent: str
    child: str
    axis: tuple[float, float, float]
    lower: float
    upper: float
    effort: float
    velocity: float


@dataclass(frozen=True)
class Link:
    """A URDF link: mass in kg."""

    name: str
    mass: float


class RobotModel:
    """Structure of the humanoid read from its URDF (no physics engine involved)."""

    def __init__(self, urdf_text: str, source: str = "<string>") -> None:
        self.urdf_text = urdf_text
        self.source = source
        root = ET.fromstring(urdf_text)
        self.name = root.get("name", "")
        self.links: dict[str, Link] = {}
        for element in root.findall("link"):
            mass_el = element.find("inertial/mass")
            mass = float(mass_el.get("value", 0.0)) if mass_el is not None else 0.0
            self.links[element.get("name")] = Link(element.get("name"), mass)
        joints = []
        self.parent_of: dict[str, str] = {}
        self.fixed_offset: dict[str, np.ndarray] = {}
        self.joint_origin: dict[str, np.ndarray] = {}  # joint name -> xyz (m) in the parent link frame
        self.joint_origin_rpy: dict[str, np.ndarray] = {}  # joint name -> its frame's roll, pitch, yaw (rad) there
        for element in root.findall("joint"):
            parent = element.find("parent").get("link")
            child = element.find("child").get("link")
            self.parent_of[child] = parent
            origin = element.find("origin")
            self.joint_origin[element.get("name")] = np.array(
                _triple(origin.get("xyz") if origin is not None else None)
            )
            self.joint_origin_rpy[element.get("name")] = np.array(
                _triple(origin.get("rpy") if origin is not None else None)
            )
            if element.get("type") == "fixed":
                self.fixed_offset[child] = self.joint_origin[element.get("name")]
            if element.get("type") not in ACTUATED_TYPES:
                continue
            limit = element.find("limit")
            if limit is None:
                raise ValueError(f"{source}: joint {element.get('name')} has no <limit>")
            joints.append(
                Joint(
                    name=element.get("name"),
                    parent=parent,
                    child=child,
                    axis=_triple(element.find("axis").get("xyz") if element.find("axis") is not None else "1 0 0"),
                    lower=float(limit.get("lower", "-inf")),
                    upper=float(limit.get("upper", "inf")),
                    effort=float(limit.get("effort")),
                    velocity=float(limit.get("velocity", "inf")),
                )
            )
        self.joints: tuple[Joint, ...] = tuple(joints)
        roots = set(self.links) - set(self.parent_of)
        if len(roots) != 1:
            raise ValueError(f"{source}: expected one root link, found {sorted(roots)}")
        self.base_link = roots.pop()
        missing = [n for n in self.contact_point_names if n not in self.fixed_offset]
        if missing:
            raise ValueError(f"{source}: contact point links missing (each a fixed child of a foot link): {missing}")

    @classmethod
    def load(cls, path: str | Path | None = None) -> RobotModel:
        """Load the URDF at ``path`` (default: the package's ``urdf/humanoid.urdf``)."""
        path = Path(path) if path is not None else paths.urdf_path()
        return cls(path.read_text(), source=str(path))

    def rooted_at(self, link: str) -> RobotModel:
        """The same robot with ``link`` as its root (e.g. a support foot): the joints on the
        way from it to the present root turn round (parent and child swapped, the axis
        negated, so that every joint angle, limit and the joint order stay as they are),
        and the links on that way take the frame of the joint towards the new root, their
        inertial, visual and collision origins and their other joints' origins expressed in
        it. Loaded with a fixed base, its inverse dynamics gives the torques that move the
        body with ``link`` held in place: a support leg's, a foot on the ground."""
        if link not in self.links:
            raise ValueError(f"no link {link!r} in {self.source}")
        root = ET.fromstring(self.urdf_text)
        joints = {element.find("child").get("link"): element for element in root.findall("joint")}
        path, below = [], link  # the joints from the new root up to the present one
        while below in joints:
            path.append(joints[below])
            below = joints[below].find("parent").get("link")
        # each link on the way but the new root -> its new frame in its old one (4, 4): the
        # frame of its joint towards the new root
        to_new_frame = {joint.find("parent").get("link"): _origin_matrix(joint) for joint in path}
        on_path = {id(joint) for joint in path}
        for element in root.findall("link"):
            shift = to_new_frame.get(element.get("name"))
            if shift is None:
                continue
            for part in element:
                if part.tag in ("inertial", "visual", "collision"):
                    _set_origin(part, np.linalg.inv(shift) @ _origin_matrix(part))
        for joint in root.findall("joint"):
            parent = joint.find("parent").get("link")
            if id(joint) not in on_path and parent in to_new_frame:
                _set_origin(joint, np.linalg.inv(to_new_frame[parent]) @ _origin_matrix(joint))
        for joint in path:
            parent, child = joint.find("parent"), joint.find("child")
            new_parent = child.get("link")  # its origin: from the new parent's new frame to the old joint frame
            _set_origin(joint, np.linalg.inv(to_new_frame.get(new_parent, np.eye(4))))
            parent_name = parent.get("link")
            parent.set("link", new_parent)
            child.set("link", parent_name)
            if joint.get("type") != "fixed":
                axis = joint.find("axis")
                if axis is None:  # URDF's default axis, written out to be turned round
                    axis = ET.SubElement(joint, "axis", xyz="1 0 0")
                axis.set("xyz", " ".join(f"{0.0 - v:.12g}" for v in _triple(axis.get("xyz"))))
        text = ET.tostring(root, encoding="unicode")
        return RobotModel(text, source=f"{self.source} rooted at {link}")

    @cached_property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    @cached_property
    def joint_index(self) -> dict[str, int]:
        return {name: i for i, name in enumerate(self.joint_names)}

    @cached_property
    def lower_limits(self) -> np.ndarray:
        """(n_joints,) rad"""
        return np.array([j.lower for j in self.joints])

    @cached_property
    def upper_limits(self) -> np.ndarray:
        """(n_joints,) rad"""
        return np.array([j.upper for j in self.joints])

    @cached_property
    def effort_limits(self) -> np.ndarray:
        """(n_joints,) N·m"""
        return np.array([j.effort for j in self.joints])

    @cached_property
    def contact_point_names(self) -> tuple[str, ...]:
        return tuple(f"{side}_contact_{point}" for side in SIDES for point in CONTACT_POINTS_PER_FOOT)

    @cached_property
    def contact_points(self) -> tuple[tuple[str, str, np.ndarray], ...]:
        """(name, parent link, sphere centre (3,) m in the parent's frame) of each contact
        point, in :attr:`contact_point_names` order."""
        return tuple((n, self.parent_of[n], self.fixed_offset[n]) for n in self.contact_point_names)

    @property
    def total_mass(self) -> float:
        """kg"""
        return sum(link.mass for link in self.links.values())

    @cached_property
    def sha256(self) -> str:
        """Hash of the URDF text, recorded beside datasets and models trained on this robot."""
        return hashlib.sha256(self.urdf_text.encode()).hexdigest()

    def standing_posture(self, knee_flexion: float = STANDING_KNEE_FLEXION_RAD) -> np.ndarray:
        """(n_joints,) rad: upright double-support stance with the knees flexed by
        ``knee_flexion`` and hip and ankle pitch sharing the opposite angle, so that the feet
        stay flat and the trunk upright (a straight knee sits on its joint limit), and the
        elbows a little flexed."""
        q = np.zeros(self.n_joints)
        for side in SIDES:
            q[self.joint_index[f"{side}_hip_y"]] = -knee_flexion / 2
            q[self.joint_index[f"{side}_knee"]] = knee_flexion
            q[self.joint_index[f"{side}_ankle_y"]] = -knee_flexion / 2
            q[self.joint_index[f"{side}_elbow"]] = STANDING_ELBOW_FLEXION_RAD
        return q


def _origin_matrix(element: ET.Element) -> np.ndarray:
    """(4, 4): the homogeneous transform of an element's ``<origin>`` (identity without one)."""
    origin = element.find("origin")
    matrix = np.eye(4)
    if origin is not None:
        matrix[:3, :3] = Rotation.from_euler("xyz", _triple(origin.get("rpy"))).as_matrix()  # URDF rpy: fixed axes
        matrix[:3, 3] = _triple(origin.get("xyz"))
    return matrix


def _set_origin(element: ET.Element, matrix: np.ndarray) -> None:
    origin = element.find("origin")
    if origin is None:
        origin = ET.Element("origin")
        element.insert(0, origin)
    turned = not np.allclose(matrix[:3, :3], np.eye(3))
    rpy = Rotation.from_matrix(matrix[:3, :3]).as_euler("xyz") if turned else (0.0, 0.0, 0.0)
    origin.set("xyz", " ".join(f"{v + 0.0:.12g}" for v in matrix[:3, 3]))
    origin.set("rpy", " ".join(f"{v + 0.0:.12g}" for v in rpy))


def _triple(text: str | None) -> tuple[float, float, float]:
    if not text:
        return (0.0, 0.0, 0.0)
    x, y, z = (float(v) for v in text.split())
    return (x, y, z)
