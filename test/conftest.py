"""Test isolation: localhost-only discovery and a ROS domain of this run's own, set before
any rclpy context is created, so that parallel runs on one machine never cross-talk."""

from __future__ import annotations

import fcntl
import os
import random
import tempfile

import pytest

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"


def _claim_domain_id() -> int:
    """A ROS domain no other test run on this machine holds: domains 1-101 are valid for
    every DDS port mapping; each run keeps an exclusive lock on the one it takes."""
    start = random.Random(os.getpid()).randint(1, 101)
    for offset in range(101):
        domain = (start + offset - 1) % 101 + 1
        handle = open(os.path.join(tempfile.gettempdir(), f"humanoid_primitives_test_domain_{domain}.lock"), "w")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        _DOMAIN_LOCKS.append(handle)  # held until this process exits
        return domain
    raise RuntimeError("all ROS domains 1-101 are taken by other test runs")


_DOMAIN_LOCKS: list = []
os.environ["ROS_DOMAIN_ID"] = os.environ.get("HP_TEST_DOMAIN_ID") or str(_claim_domain_id())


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
