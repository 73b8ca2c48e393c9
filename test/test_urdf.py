"""The humanoid model: structure of the paper's section II, human proportions, and that the
committed URDF is exactly what the anthropometric builder produces."""

from __future__ import annotations

import numpy as np
import pybullet
import pytest

from humanoid_primitives import paths
from humanoid_primitives.core import anthropometry
from humanoid_primitives.core.robot_model import SIDES, RobotModel
from humanoid_primitives.core.simulator import HumanoidSim


def test_committed_urdf_is_generated_from_the_table():
    committed = paths.urdf_path().read_text()
    assert committed == anthropometry.build_humanoid_urdf(), "run `hp urdf` to regenerate urdf/humanoid.urdf"


def test_urdf_names_its_anthropometric_source():
    assert "Winter" in paths.urdf_path().read_text()


def test_at_least_30_actuated_joints_and_a_floating_pelvis(robot_model: RobotModel):
    assert robot_model.n_joints >= 30
    assert robot_model.base_link == "pelvis"  # the floating base: six unactuated DOF


def _axis(model: RobotModel, name: str) -> np.ndarray:
    return np.array(next(j.axis for j in model.joints if j.name == name))


@pytest.mark.parametrize("side", SIDES)
def test_leg_structure(robot_model: RobotModel, side: str):
    model = robot_model
    hip = [f"{side}_hip_z", f"{side}_hip_x", f"{side}_hip_y"]
    axes = np.array([_axis(model, n) for n in hip])
    assert np.allclose(axes @ axes.T, np.eye(3)), "hip axes are mutually orthogonal"
    joints = {j.name: j for j in model.joints}
    # The three hip joints are joined by massless, inertia-free fictitious links.
    for name in hip[:2]:
        link = model.links[joints[name].child]
        assert link.mass == 0.0
    assert joints[f"{side}_hip_y"].child == f"{side}_thigh"
    assert joints[f"{side}_knee"].child == f"{side}_shank"
    ankle_axes = np.array([_axis(model, f"{side}_ankle_y"), _axis(model, f"{side}_ankle_x")])
    assert np.allclose(ankle_axes @ ankle_axes.T, np.eye(2)), "2-DOF ankle"
    assert model.links[joints[f"{side}_ankle_y"].child].mass == 0.0
    # Two-link foot: foot body and toes joined by one DOF.
    assert joints[f"{side}_ankle_x"].child == f"{side}_foot"
    assert joints[f"{side}_toe"].parent == f"{side}_foot" and joints[f"{side}_toe"].child == f"{side}_toes"
    # Six contact points: four corners of the foot body, two at the toe tips.
    on_body = [n for n in model.contact_point_names if n.startswith(side) and model.parent_of[n] == f"{side}_foot"]
    on_toes = [n for n in model.contact_point_names if n.startswith(side) and model.parent_of[n] == f"{side}_toes"]
    assert len(on_body) == 4 and len(on_toes) == 2


def test_trunk_arms_and_head(robot_model: RobotModel):
    joints = {j.name: j for j in robot_model.joints}
    trunk_links = ["abdomen", "lower_thorax", "upper_thorax"]
    for prefix, link in zip(("lumbar", "thoracolumbar", "midthoracic"), trunk_links):
        assert f"{prefix}_x" in joints and f"{prefix}_y" in joints, "2-DOF trunk joint"
        assert joints[f"{prefix}_y"].child == link
    assert joints["neck_y"].child == "head"
    for side in SIDES:
        assert {f"{side}_shoulder_{a}" for a in "xyz"} <= set(joints), "3-DOF shoulder"
        assert joints[f"{side}_elbow"].child == f"{side}_forearm"


def test_limits_are_realistic(robot_model: RobotModel):
    assert np.all(robot_model.lower_limits < robot_model.upper_limits)
    assert np.all(robot_model.effort_limits > 0) and np.all(robot_model.effort_limits <= 300)
    knee = robot_model.joint_index["left_knee"]
    assert robot_model.lower_limits[knee] == 0.0 and np.degrees(robot_model.upper_limits[knee]) == pytest.approx(140)


def test_mass_and_height_as_loaded_by_pybullet(robot_model: RobotModel):
    with HumanoidSim(model=robot_model) as sim:
        sim.reset()
        client = sim.client_id
        n_links = pybullet.getNumJoints(sim.robot_id, physicsClientId=client)
        mass = sum(pybullet.getDynamicsInfo(sim.robot_id, i, physicsClientId=client)[0] for i in range(-1, n_links))
        head_top = pybullet.getAABB(sim.robot_id, sim._link_index["head"], physicsClientId=client)[1][2]
        margin = 0.001  # pybullet pads bounding boxes by the collision margin
        height = head_top - margin
    assert mass == pytest.approx(anthropometry.BODY_MASS_KG, rel=0.03)
    assert height == pytest.approx(anthropometry.BODY_HEIGHT_M, rel=0.03)


def test_bad_urdf_is_refused_with_a_message():
    with pytest.raises(ValueError, match="contact point links missing"):
        RobotModel('<robot name="x"><link name="pelvis"/></robot>')
