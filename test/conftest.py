"""Test isolation: localhost-only discovery and a ROS domain of this run's own, set before
any rclpy context is created, so that parallel runs on one machine never cross-talk."""

from __future__ import annotations

import os
import random

import pytest

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
if "HP_TEST_DOMAIN_ID" in os.environ:
    os.environ["ROS_DOMAIN_ID"] = os.environ["HP_TEST_DOMAIN_ID"]
else:
    # Domains 1-101 are valid for every DDS port mapping; pick one per run.
    os.environ["ROS_DOMAIN_ID"] = str(random.Random(os.getpid()).randint(1, 101))


@pytest.fixture
def ros_context():
    """An rclpy Context of the test's own, shut down afterwards."""
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        context.try_shutdown()


@pytest.fixture(scope="session")
def robot_model():
    from humanoid_primitives.core.robot_model import RobotModel

    return RobotModel.load()
