"""Effort command validation and the command watchdog (core, no rclpy)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from humanoid_primitives.core.commands import CommandError, CommandWatchdog, EffortCommandParser, damping_torques

NAMES = ("a", "b", "c")
LIMITS = np.array([10.0, 20.0, 5.0])


@pytest.fixture
def parser() -> EffortCommandParser:
    return EffortCommandParser(NAMES, LIMITS)


def test_matched_by_name_in_any_order_and_unnamed_joints_get_zero(parser):
    command = parser.parse(["c", "a"], [1.0, -2.0])
    np.testing.assert_array_equal(command.tau, [-2.0, 0.0, 1.0])
    assert command.clamped == ()


def test_beyond_limit_is_clamped_and_reported(parser):
    command = parser.parse(["a", "b", "c"], [100.0, -25.0, 4.0])
    np.testing.assert_array_equal(command.tau, [10.0, -20.0, 4.0])
    assert command.clamped == ("a", "b")


@pytest.mark.parametrize(
    "names, efforts, reason",
    [
        ([], [], "names no joints"),
        (["a", "b"], [1.0], "name has 2 entries but effort has 1"),
        (["a"], [1.0, 2.0], "name has 1 entries but effort has 2"),
        (["a", "knee"], [1.0, 2.0], "unknown joint name.*'knee'"),
        (["a", "a"], [1.0, 2.0], "repeated: a"),
        (["a", "b"], [math.nan, 1.0], "non-finite effort for a"),
        (["b"], [math.inf], "non-finite effort for b"),
        (["c"], [-math.inf], "non-finite effort for c"),
    ],
)
def test_bad_commands_are_rejected_whole(parser, names, efforts, reason):
    with pytest.raises(CommandError, match=reason):
        parser.parse(names, efforts)


def test_watchdog_expires_after_timeout_and_resumes():
    watchdog = CommandWatchdog(0.02)
    assert watchdog.check(0.0), "no command yet: safe state"
    watchdog.feed(0.100)
    assert watchdog.take_transition() == "resumed"
    assert not watchdog.check(0.120)
    assert watchdog.check(0.121)
    assert watchdog.take_transition() == "expired"
    assert watchdog.take_transition() is None
    assert watchdog.check(0.2)
    watchdog.feed(0.2)
    assert not watchdog.check(0.201)
    assert watchdog.take_transition() == "resumed"


def test_watchdog_zero_timeout_disables_it():
    watchdog = CommandWatchdog(0.0)
    assert not watchdog.check(100.0)
    with pytest.raises(ValueError):
        CommandWatchdog(-1.0)
    with pytest.raises(ValueError):
        CommandWatchdog(math.nan)


def test_damping_opposes_motion():
    np.testing.assert_array_equal(damping_torques(np.array([1.0, -2.0]), np.array([3.0, 3.0])), [-3.0, 6.0])
