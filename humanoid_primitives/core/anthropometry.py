"""Build ``urdf/humanoid.urdf`` from an anthropometric table.

The model follows section II of Borovac, Raković, Nikolić: the pelvis is the floating base;
multi-DOF joints (hip, ankle, trunk, neck, shoulder) are chains of 1-DOF joints through
*fictitious links* of zero length, mass and inertia; each foot has two links (foot body and
toes joined by one DOF) and the paper's six contact points (four corners of the foot body,
two at the toe tips), each a small sphere on a fixed child link so that contact forces can be
read per point.

Segment masses, lengths, centre-of-mass positions and radii of gyration are taken from
D. A. Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed., Wiley 2009,
Table 4.1 (after Dempster 1955) and Fig. 4.1 (segment lengths as fractions of body height,
after Drillis & Contini 1966). Where the table is silent (longitudinal inertias, the split of
the foot and of the thorax, trunk depth) a uniform solid of the segment's size is used; every
such choice is commented in the generated file.

Frames: x forward, y left, z up; zero joint angles are upright standing, arms hanging.
Pitch joints all turn about +y (the left of the robot). Positive angles therefore mean: hip
extension (thigh backward), knee flexion, ankle plantarflexion (toes down), toe flexion,
trunk and head leaning forward, shoulder extension (arm backward), elbow *extension* (so
elbow flexion is negative, its range [-145°, 0°]) and wrist flexion.
Roll joints turn about +x: positive moves the distal end of a left limb outward (abduction)
and of a right limb inward.

Regenerate with ``hp urdf`` (writes the file atomically); ``test/test_urdf.py`` checks that
the committed file equals what this module builds.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

BODY_HEIGHT_M = 1.75
BODY_MASS_KG = 70.0

# Winter (2009) Table 4.1: segment mass / total body mass.
MASS_FRACTION = {
    "hand": 0.006,
    "forearm": 0.016,
    "upper_arm": 0.028,
    "foot": 0.0145,
    "shank": 0.0465,
    "thigh": 0.100,
    "thorax": 0.216,
    "abdomen": 0.139,
    "pelvis": 0.142,
    "head_neck": 0.081,
}
# Winter (2009) Table 4.1: centre of mass from the proximal end / segment length.
COM_FRACTION_PROXIMAL = {
    "hand": 0.506,
    "forearm": 0.430,
    "upper_arm": 0.436,
    "foot": 0.50,
    "shank": 0.433,
    "thigh": 0.433,
}
# Winter (2009) Table 4.1: radius of gyration about the centre of mass / segment length
# (transverse axes).
GYRATION_FRACTION = {
    "hand": 0.297,
    "forearm": 0.303,
    "upper_arm": 0.322,
    "foot": 0.475,
    "shank": 0.302,
    "thigh": 0.323,
    "head_neck": 0.495,
}
# Winter (2009) Fig. 4.1: heights and widths / body height.
HEIGHT_FRACTION = {
    "ankle": 0.039,
    "knee": 0.285,
    "hip": 0.530,
    "wrist": 0.485,
    "elbow": 0.630,
    "shoulder": 0.818,
}
FOOT_LENGTH_FRACTION = 0.152
FOOT_WIDTH_FRACTION = 0.055
HAND_LENGTH_FRACTION = 0.108
HIP_WIDTH_FRACTION = 0.191

# Trunk partition heights / body height. Winter gives the trunk from the greater trochanter
# (0.530 H) to the glenohumeral joint (0.818 H) and its three parts by mass only; the joint
# levels below (L4/L5, T12/L1, T6/T7, C7/T1) are placed at typical fractions of that span.
LUMBAR_HEIGHT_FRACTION = 0.575  # L4/L5
THORACOLUMBAR_HEIGHT_FRACTION = 0.665  # T12/L1
MIDTHORACIC_HEIGHT_FRACTION = 0.745  # T6/T7
NECK_HEIGHT_FRACTION = 0.835  # C7/T1

# Geometric choices the table does not give (metres).
HIP_JOINT_HALF_SPACING = 0.09  # hip joint centres, about half the bitrochanteric width
SHOULDER_JOINT_HALF_SPACING = 0.19  # glenohumeral centres, inside the bideltoid width
TRUNK_DEPTH = 0.20
HEEL_BEHIND_ANKLE = 0.06  # heel back edge behind the ankle axis
TOE_LENGTH_FRACTION_OF_FOOT = 0.25  # toes link length / foot length
TOE_MASS_FRACTION_OF_FOOT = 0.15
CONTACT_SPHERE_RADIUS = 0.01
HEAD_RADIUS = 0.10
LIMB_RADIUS = {"thigh": 0.075, "shank": 0.05, "upper_arm": 0.045, "forearm": 0.04, "hand": 0.03}


@dataclass(frozen=True)
class JointSpec:
    """One actuated 1-DOF joint: limits in rad, effort limit in N·m, velocity limit in rad/s."""

    lower: float
    upper: float
    effort: float
    velocity: float


def _deg(lower_deg: float, upper_deg: float, effort: float, velocity: float) -> JointSpec:
    return JointSpec(math.radians(lower_deg), math.radians(upper_deg), effort, velocity)


# Ranges of motion after the AAOS normal values (Greene & Heckman 1994), rounded; effort
# limits are about the peak isometric joint torques of an adult (Anderson et al. 2007) and
# velocity limits a little above peak joint speeds in walking and running.
HIP_Z = _deg(-40, 40, 80, 8)
HIP_ROLL_OUT = _deg(-30, 45, 150, 8)  # left: -adduction .. +abduction (mirrored on the right)
HIP_Y = _deg(-120, 30, 200, 10)  # -flexion .. +extension
KNEE = _deg(0, 140, 200, 12)  # flexion positive
ANKLE_Y = _deg(-25, 45, 150, 10)  # -dorsiflexion .. +plantarflexion
ANKLE_X = _deg(-25, 25, 60, 8)  # eversion/inversion
TOE = _deg(-50, 20, 30, 10)  # -extension (toes up) .. +flexion
TRUNK_X = _deg(-15, 15, 150, 4)
TRUNK_Y = _deg(-15, 30, 150, 4)
NECK_X = _deg(-30, 30, 30, 4)
NECK_Y = _deg(-40, 50, 30, 4)
SHOULDER_Y = _deg(-170, 50, 60, 8)  # -flexion (arm forward) .. +extension
SHOULDER_ROLL_OUT = _deg(-20, 170, 60, 8)  # left: -adduction .. +abduction (mirrored)
SHOULDER_Z = _deg(-70, 90, 30, 8)  # left: -external .. +internal rotation (mirrored)
ELBOW = _deg(-145, 0, 50, 10)  # flexion negative (forearm forward)
WRIST = _deg(-70, 80, 15, 10)


def _fmt(value: float) -> str:
    text = f"{value:.6f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _vec(*values: float) -> str:
    return " ".join(_fmt(v) for v in values)


def _visual_element(
    name: str, shape: str, attrs: dict[str, str], origin: tuple[float, float, float], rgba: str
) -> ET.Element:
    element = ET.Element("visual")
    ET.SubElement(element, "origin", xyz=_vec(*origin), rpy="0 0 0")
    geometry = ET.SubElement(element, "geometry")
    ET.SubElement(geometry, shape, **attrs)
    material = ET.SubElement(element, "material", name=f"{name}_colour")
    ET.SubElement(material, "color", rgba=rgba)
    return element


class _UrdfWriter:
    """Accumulates links and joints of the robot element in build order."""

    def __init__(self, name: str) -> None:
        self.robot = ET.Element("robot", name=name)
        self.total_mass = 0.0

    def comment(self, text: str) -> None:
        self.robot.append(ET.Comment(f" {text} "))

    def link(
        self,
        name: str,
        mass: float = 0.0,
        com: tuple[float, float, float] = (0.0, 0.0, 0.0),
        inertia: tuple[float, float, float] = (0.0, 0.0, 0.0),
        visual: tuple[str, dict[str, str], tuple[float, float, float], str] | None = None,
        extra_visuals: tuple[tuple[str, dict[str, str], tuple[float, float, float], str], ...] = (),
        collision: tuple[str, dict[str, str], tuple[float, float, float]] | None = None,
    ) -> None:
        link = ET.SubElement(self.robot, "link", name=name)
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "origin", xyz=_vec(*com), rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=_fmt(mass))
        ixx, iyy, izz = inertia
        ET.SubElement(inertial, "inertia", ixx=_fmt(ixx), ixy="0", ixz="0", iyy=_fmt(iyy), iyz="0", izz=_fmt(izz))
        for index, shape in enumerate(((visual,) if visual is not None else ()) + extra_visuals):
            link.append(_visual_element(name if index == 0 else f"{name}_{index}", *shape))
        if collision is not None:
            shape, attrs, origin = collision
            element = ET.SubElement(link, "collision")
            ET.SubElement(element, "origin", xyz=_vec(*origin), rpy="0 0 0")
            geometry = ET.SubElement(element, "geometry")
            ET.SubElement(geometry, shape, **attrs)
        self.total_mass += mass

    def joint(
        self,
        name: str,
        parent: str,
        child: str,
        origin: tuple[float, float, float],
        axis: tuple[float, float, float] | None = None,
        spec: JointSpec | None = None,
    ) -> None:
        kind = "fixed" if spec is None else "revolute"
        joint = ET.SubElement(self.robot, "joint", name=name, type=kind)
        ET.SubElement(joint, "parent", link=parent)
        ET.SubElement(joint, "child", link=child)
        ET.SubElement(joint, "origin", xyz=_vec(*origin), rpy="0 0 0")
        if spec is not None:
            assert axis is not None
            ET.SubElement(joint, "axis", xyz=_vec(*axis))
            ET.SubElement(
                joint,
                "limit",
                lower=_fmt(spec.lower),
                upper=_fmt(spec.upper),
                effort=_fmt(spec.effort),
                velocity=_fmt(spec.velocity),
            )

    def chain(
        self,
        prefix: str,
        parent: str,
        child: str,
        origin: tuple[float, float, float],
        axes: list[tuple[str, tuple[float, float, float], JointSpec]],
    ) -> None:
        """A multi-DOF joint as 1-DOF joints through massless, zero-length fictitious links."""
        previous = parent
        for index, (suffix, axis, spec) in enumerate(axes):
            last = index == len(axes) - 1
            link_name = child if last else f"{prefix}_{suffix}_link"
            if not last:
                self.link(link_name)  # fictitious link: zero length, mass and inertia
            self.joint(f"{prefix}_{suffix}", previous, link_name, origin if index == 0 else (0, 0, 0), axis, spec)
            previous = link_name

    def xml(self) -> str:
        ET.indent(self.robot, space="  ")
        body = ET.tostring(self.robot, encoding="unicode")
        return '<?xml version="1.0"?>\n' + body + "\n"


def _rod_inertia(mass: float, length: float, gyration_fraction: float, radius: float) -> tuple[float, float, float]:
    """Inertia of a limb segment along z: transverse from Winter's radius of gyration,
    longitudinal from a solid cylinder of the given radius (kg·m²)."""
    transverse = mass * (gyration_fraction * length) ** 2
    return (transverse, transverse, 0.5 * mass * radius**2)


def _box_inertia(mass: float, sx: float, sy: float, sz: float) -> tuple[float, float, float]:
    """Inertia of a uniform box of size sx × sy × sz (m) about its centre (kg·m²)."""
    return (
        mass * (sy**2 + sz**2) / 12.0,
        mass * (sx**2 + sz**2) / 12.0,
        mass * (sx**2 + sy**2) / 12.0,
    )


SKIN = "0.93 0.76 0.62 1"
SHIRT = "0.25 0.42 0.70 1"
TROUSERS = "0.25 0.25 0.30 1"
SHOE = "0.15 0.15 0.15 1"
CONTACT = "0.90 0.20 0.20 1"


def build_humanoid_urdf(height: float = BODY_HEIGHT_M, mass: float = BODY_MASS_KG) -> str:
    """Return the URDF text of the humanoid for a body ``height`` (m) and ``mass`` (kg)."""
    h = height
    w = _UrdfWriter("humanoid")
    w.comment(
        f"Generated by humanoid_primitives.core.anthropometry (hp urdf); do not edit by hand. "
        f"Body height {_fmt(h)} m, mass {_fmt(mass)} kg. Segment masses, lengths, centres of mass "
        f"and radii of gyration: D. A. Winter, Biomechanics and Motor Control of Human Movement, "
        f"4th ed., 2009, Table 4.1 and Fig. 4.1."
    )
    w.comment(
        "Frames: x forward, y left, z up. Zero joint angles = upright stance. Multi-DOF joints are "
        "chains of 1-DOF joints through fictitious links of zero length, mass and inertia."
    )

    hip_height = HEIGHT_FRACTION["hip"] * h
    knee_height = HEIGHT_FRACTION["knee"] * h
    ankle_height = HEIGHT_FRACTION["ankle"] * h
    lumbar_height = LUMBAR_HEIGHT_FRACTION * h
    thoracolumbar_height = THORACOLUMBAR_HEIGHT_FRACTION * h
    midthoracic_height = MIDTHORACIC_HEIGHT_FRACTION * h
    neck_height = NECK_HEIGHT_FRACTION * h
    shoulder_height = HEIGHT_FRACTION["shoulder"] * h
    elbow_height = HEIGHT_FRACTION["elbow"] * h
    wrist_height = HEIGHT_FRACTION["wrist"] * h
    trunk_width = HIP_WIDTH_FRACTION * h

    # --- pelvis (floating base); frame on the line through both hip joint centres. Its centre
    # of mass is put on that line too (Winter: 0.105 of the pelvis length above the greater
    # trochanter), so pybullet's base position (the base's inertial frame) is the pelvis frame.
    pelvis_mass = MASS_FRACTION["pelvis"] * mass
    pelvis_len = lumbar_height - hip_height
    w.comment(
        f"pelvis: floating base, {_fmt(MASS_FRACTION['pelvis'])} M; box {_fmt(TRUNK_DEPTH)} x "
        f"{_fmt(trunk_width)} x {_fmt(pelvis_len + 0.05)} m (uniform-box inertia)"
    )
    pelvis_size = (TRUNK_DEPTH, trunk_width, pelvis_len + 0.05)
    pelvis_centre = (0.0, 0.0, (pelvis_len - 0.05) / 2)
    w.link(
        "pelvis",
        pelvis_mass,
        (0.0, 0.0, 0.0),
        _box_inertia(pelvis_mass, *pelvis_size),
        visual=("box", {"size": _vec(*pelvis_size)}, pelvis_centre, TROUSERS),
        collision=("box", {"size": _vec(*pelvis_size)}, pelvis_centre),
    )

    # --- legs
    for side, sign in (("left", 1.0), ("right", -1.0)):
        _add_leg(w, side, sign, mass, hip_height, knee_height, ankle_height)

    # --- trunk: abdomen, lower thorax, upper thorax joined by 2-DOF (roll, pitch) joints.
    thorax_mass = MASS_FRACTION["thorax"] * mass
    segments = [
        ("abdomen", "lumbar", "pelvis", lumbar_height, thoracolumbar_height, MASS_FRACTION["abdomen"] * mass),
        ("lower_thorax", "thoracolumbar", "abdomen", thoracolumbar_height, midthoracic_height, thorax_mass / 2),
        ("upper_thorax", "midthoracic", "lower_thorax", midthoracic_height, neck_height, thorax_mass / 2),
    ]
    parent_height = hip_height
    for link_name, joint_name, parent, bottom_height, top_height, seg_mass in segments:
        length = top_height - bottom_height
        size = (TRUNK_DEPTH, trunk_width, length)
        w.comment(
            f"{link_name}: {_fmt(seg_mass / mass)} M (Winter {'abdomen' if link_name == 'abdomen' else 'thorax / 2'}),"
            f" uniform box {_fmt(size[0])} x {_fmt(size[1])} x {_fmt(size[2])} m; joint {joint_name} (roll, pitch)"
        )
        w.link(
            link_name,
            seg_mass,
            (0, 0, length / 2),
            _box_inertia(seg_mass, *size),
            visual=("box", {"size": _vec(*size)}, (0, 0, length / 2), SHIRT),
            collision=("box", {"size": _vec(*size)}, (0, 0, length / 2)),
        )
        w.chain(
            joint_name,
            parent,
            link_name,
            (0, 0, bottom_height - parent_height),
            [("x", (1, 0, 0), TRUNK_X), ("y", (0, 1, 0), TRUNK_Y)],
        )
        parent_height = bottom_height

    # --- head and neck on a 2-DOF neck joint at C7/T1.
    head_mass = MASS_FRACTION["head_neck"] * mass
    head_len = h - neck_height
    head_k = GYRATION_FRACTION["head_neck"] * head_len
    head_radius = HEAD_RADIUS
    w.comment(
        f"head_neck: {_fmt(MASS_FRACTION['head_neck'])} M, C7/T1 to vertex {_fmt(head_len)} m; "
        f"radius of gyration {_fmt(GYRATION_FRACTION['head_neck'])} x length (Winter)"
    )
    head_centre = (0.0, 0.0, head_len - head_radius)
    neck_len = head_len - 2 * head_radius + 0.02
    w.link(
        "head",
        head_mass,
        (0, 0, head_len * 0.6),
        (head_mass * head_k**2, head_mass * head_k**2, 0.4 * head_mass * head_radius**2),
        visual=("sphere", {"radius": _fmt(head_radius)}, head_centre, SKIN),
        extra_visuals=(("cylinder", {"radius": "0.05", "length": _fmt(neck_len)}, (0, 0, neck_len / 2), SKIN),),
        collision=("sphere", {"radius": _fmt(head_radius)}, head_centre),
    )
    w.chain(
        "neck",
        "upper_thorax",
        "head",
        (0, 0, neck_height - midthoracic_height),
        [("x", (1, 0, 0), NECK_X), ("y", (0, 1, 0), NECK_Y)],
    )

    # --- arms on a 3-DOF shoulder, 1-DOF elbow and 1-DOF wrist.
    for side, sign in (("left", 1.0), ("right", -1.0)):
        _add_arm(
            w, side, sign, mass, h, shoulder_height - midthoracic_height, shoulder_height, elbow_height, wrist_height
        )

    w.comment(f"total mass {_fmt(w.total_mass)} kg")
    return w.xml()


def _mirror_roll(spec: JointSpec, sign: float) -> JointSpec:
    """Roll and yaw limits are written for the left side; the right side mirrors them."""
    if sign > 0:
        return spec
    return JointSpec(-spec.upper, -spec.lower, spec.effort, spec.velocity)


def _add_leg(
    w: _UrdfWriter, side: str, sign: float, mass: float, hip_height: float, knee_height: float, ankle_height: float
) -> None:
    thigh_len = hip_height - knee_height
    shank_len = knee_height - ankle_height
    foot_len = FOOT_LENGTH_FRACTION * (hip_height / HEIGHT_FRACTION["hip"])
    foot_width = FOOT_WIDTH_FRACTION * (hip_height / HEIGHT_FRACTION["hip"])

    thigh_mass = MASS_FRACTION["thigh"] * mass
    shank_mass = MASS_FRACTION["shank"] * mass
    foot_mass = MASS_FRACTION["foot"] * mass
    w.comment(
        f"{side} leg: thigh {_fmt(MASS_FRACTION['thigh'])} M, length {_fmt(thigh_len)} m; shank "
        f"{_fmt(MASS_FRACTION['shank'])} M, length {_fmt(shank_len)} m; foot {_fmt(MASS_FRACTION['foot'])} M "
        f"split {_fmt(1 - TOE_MASS_FRACTION_OF_FOOT)} body / {_fmt(TOE_MASS_FRACTION_OF_FOOT)} toes"
    )
    r = LIMB_RADIUS["thigh"]
    w.link(
        f"{side}_thigh",
        thigh_mass,
        (0, 0, -COM_FRACTION_PROXIMAL["thigh"] * thigh_len),
        _rod_inertia(thigh_mass, thigh_len, GYRATION_FRACTION["thigh"], r),
        visual=("cylinder", {"radius": _fmt(r), "length": _fmt(thigh_len)}, (0, 0, -thigh_len / 2), TROUSERS),
        collision=("cylinder", {"radius": _fmt(r * 0.8), "length": _fmt(thigh_len * 0.8)}, (0, 0, -thigh_len / 2)),
    )
    w.chain(
        f"{side}_hip",
        "pelvis",
        f"{side}_thigh",
        (0, sign * HIP_JOINT_HALF_SPACING, 0),
        [("z", (0, 0, 1), HIP_Z), ("x", (1, 0, 0), _mirror_roll(HIP_ROLL_OUT, sign)), ("y", (0, 1, 0), HIP_Y)],
    )

    r = LIMB_RADIUS["shank"]
    w.link(
        f"{side}_shank",
        shank_mass,
        (0, 0, -COM_FRACTION_PROXIMAL["shank"] * shank_len),
        _rod_inertia(shank_mass, shank_len, GYRATION_FRACTION["shank"], r),
        visual=("cylinder", {"radius": _fmt(r), "length": _fmt(shank_len)}, (0, 0, -shank_len / 2), TROUSERS),
        collision=("cylinder", {"radius": _fmt(r * 0.8), "length": _fmt(shank_len * 0.7)}, (0, 0, -shank_len * 0.45)),
    )
    w.joint(f"{side}_knee", f"{side}_thigh", f"{side}_shank", (0, 0, -thigh_len), (0, 1, 0), KNEE)

    # Two-link foot: foot body from the heel to the metatarsal heads, toes beyond.
    toe_len = TOE_LENGTH_FRACTION_OF_FOOT * foot_len
    body_len = foot_len - toe_len
    heel_x = -HEEL_BEHIND_ANKLE
    ball_x = heel_x + body_len
    body_mass = foot_mass * (1 - TOE_MASS_FRACTION_OF_FOOT)
    toe_mass = foot_mass * TOE_MASS_FRACTION_OF_FOOT
    sole_z = -ankle_height  # sole plane in the foot frame (foot frame on the ankle axis)
    body_size = (body_len, foot_width, ankle_height)
    body_centre = (heel_x + body_len / 2, 0, sole_z + ankle_height / 2)
    w.link(
        f"{side}_foot",
        body_mass,
        body_centre,
        _box_inertia(body_mass, *body_size),
        visual=("box", {"size": _vec(*body_size)}, body_centre, SHOE),
    )
    w.chain(
        f"{side}_ankle",
        f"{side}_shank",
        f"{side}_foot",
        (0, 0, -shank_len),
        [("y", (0, 1, 0), ANKLE_Y), ("x", (1, 0, 0), ANKLE_X)],
    )
    toe_height = 0.4 * ankle_height
    toe_size = (toe_len, foot_width, toe_height)
    toe_centre = (toe_len / 2, 0, toe_height / 2)
    w.link(
        f"{side}_toes",
        toe_mass,
        toe_centre,
        _box_inertia(toe_mass, *toe_size),
        visual=("box", {"size": _vec(*toe_size)}, toe_centre, SHOE),
    )
    w.joint(f"{side}_toe", f"{side}_foot", f"{side}_toes", (ball_x, 0, sole_z), (0, 1, 0), TOE)

    # The paper's six contact points: 1-4 foot-body corners, 5-6 toe tips (Fig. 2).
    rc = CONTACT_SPHERE_RADIUS
    half_width = foot_width / 2 - rc
    corners = [
        (f"{side}_contact_heel_inner", f"{side}_foot", (heel_x + rc, -sign * half_width, sole_z + rc)),
        (f"{side}_contact_heel_outer", f"{side}_foot", (heel_x + rc, sign * half_width, sole_z + rc)),
        (f"{side}_contact_ball_inner", f"{side}_foot", (ball_x - rc, -sign * half_width, sole_z + rc)),
        (f"{side}_contact_ball_outer", f"{side}_foot", (ball_x - rc, sign * half_width, sole_z + rc)),
        (f"{side}_contact_toe_inner", f"{side}_toes", (toe_len - rc, -sign * half_width, rc)),
        (f"{side}_contact_toe_outer", f"{side}_toes", (toe_len - rc, sign * half_width, rc)),
    ]
    w.comment(f"{side} foot contact points (sphere radius {_fmt(rc)} m, visco-elastic: see config/simulator.yaml)")
    for name, parent, position in corners:
        w.link(
            name,
            visual=("sphere", {"radius": _fmt(rc)}, (0, 0, 0), CONTACT),
            collision=("sphere", {"radius": _fmt(rc)}, (0, 0, 0)),
        )
        w.joint(f"{name}_joint", parent, name, position)


def _add_arm(
    w: _UrdfWriter,
    side: str,
    sign: float,
    mass: float,
    h: float,
    shoulder_above_midthoracic: float,
    shoulder_height: float,
    elbow_height: float,
    wrist_height: float,
) -> None:
    upper_len = shoulder_height - elbow_height
    fore_len = elbow_height - wrist_height
    hand_len = HAND_LENGTH_FRACTION * h
    w.comment(
        f"{side} arm: upper arm {_fmt(MASS_FRACTION['upper_arm'])} M, length {_fmt(upper_len)} m; forearm "
        f"{_fmt(MASS_FRACTION['forearm'])} M, length {_fmt(fore_len)} m; hand {_fmt(MASS_FRACTION['hand'])} M, "
        f"length {_fmt(hand_len)} m"
    )
    for segment, parent, length, joint_origin in (
        ("upper_arm", "upper_thorax", upper_len, None),
        ("forearm", f"{side}_upper_arm", fore_len, upper_len),
        ("hand", f"{side}_forearm", hand_len, fore_len),
    ):
        seg_mass = MASS_FRACTION[segment] * mass
        r = LIMB_RADIUS[segment]
        colour = SKIN if segment == "hand" else SHIRT
        w.link(
            f"{side}_{segment}",
            seg_mass,
            (0, 0, -COM_FRACTION_PROXIMAL[segment] * length),
            _rod_inertia(seg_mass, length, GYRATION_FRACTION[segment], r),
            visual=("cylinder", {"radius": _fmt(r), "length": _fmt(length)}, (0, 0, -length / 2), colour),
            collision=("cylinder", {"radius": _fmt(r * 0.8), "length": _fmt(length * 0.8)}, (0, 0, -length / 2)),
        )
        if joint_origin is None:
            w.chain(
                f"{side}_shoulder",
                parent,
                f"{side}_upper_arm",
                (0, sign * SHOULDER_JOINT_HALF_SPACING, shoulder_above_midthoracic),
                [
                    ("y", (0, 1, 0), SHOULDER_Y),
                    ("x", (1, 0, 0), _mirror_roll(SHOULDER_ROLL_OUT, sign)),
                    ("z", (0, 0, 1), _mirror_roll(SHOULDER_Z, sign)),
                ],
            )
        elif segment == "forearm":
            w.joint(f"{side}_elbow", parent, f"{side}_forearm", (0, 0, -joint_origin), (0, 1, 0), ELBOW)
        else:
            w.joint(f"{side}_wrist", parent, f"{side}_hand", (0, 0, -joint_origin), (0, 1, 0), WRIST)
