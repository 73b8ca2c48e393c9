"""Effort commands as the simulator receives them: validation, clamping and the watchdog.

No rclpy here: the simulator node converts ``sensor_msgs/JointState`` to plain lists and
hands them to :class:`EffortCommandParser`; :class:`CommandWatchdog` decides when the last
valid command is too old and the joints must fall back to :func:`damping_torques`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


class CommandError(ValueError):
    """A command that is rejected as a whole; the message says why."""


@dataclass(frozen=True)
class EffortCommand:
    """A validated command: ``tau`` (n_joints,) N·m in canonical joint order, already
    clamped; ``clamped`` names the joints whose request exceeded the effort limit."""

    tau: np.ndarray
    clamped: tuple[str, ...]


class EffortCommandParser:
    """Turns (names, efforts) into a full torque vector.

    Joints are matched by name, in any order. Joints the command does not name get zero
    torque. A command is rejected whole (CommandError) when it is empty, when ``names`` and
    ``efforts`` differ in length, when a name is unknown or repeated, or when an effort is not
    finite. Efforts beyond a joint's limit are clamped and reported, not rejected.
    """

    def __init__(self, joint_names: Sequence[str], effort_limits: np.ndarray) -> None:
        self.joint_names = tuple(joint_names)
        self.effort_limits = np.asarray(effort_limits, dtype=float)
        self._index = {name: i for i, name in enumerate(self.joint_names)}
        if len(self._index) != len(self.joint_names) or self.effort_limits.shape != (len(self.joint_names),):
            raise ValueError("joint names must be unique and match the effort limits")

    def parse(self, names: Sequence[str], efforts: Sequence[float]) -> EffortCommand:
        names, efforts = list(names), list(efforts)
        if not names:
            raise CommandError("command names no joints")
        if len(names) != len(efforts):
            raise CommandError(f"name has {len(names)} entries but effort has {len(efforts)}")
        unknown = [n for n in names if n not in self._index]
        if unknown:
            raise CommandError(f"unknown joint name(s): {', '.join(map(repr, unknown[:5]))}")
        if len(set(names)) != len(names):
            repeated = sorted({n for n in names if names.count(n) > 1})
            raise CommandError(f"joint name(s) repeated: {', '.join(repeated)}")
        bad = [n for n, e in zip(names, efforts) if not math.isfinite(e)]
        if bad:
            raise CommandError(f"non-finite effort for {', '.join(bad[:5])}")
        tau = np.zeros(len(self.joint_names))
        tau[[self._index[n] for n in names]] = efforts
        over = np.abs(tau) > self.effort_limits
        clamped = tuple(self.joint_names[i] for i in np.flatnonzero(over))
        return EffortCommand(np.clip(tau, -self.effort_limits, self.effort_limits), clamped)


class CommandWatchdog:
    """Tracks the age of the last valid command in sim time (s).

    ``timeout`` 0 disables it. Before the first command the watchdog is expired (the robot
    starts in the safe state). :meth:`check` returns whether commands are stale and records
    transitions, which :meth:`take_transition` hands out once for logging.
    """

    def __init__(self, timeout: float) -> None:
        if not math.isfinite(timeout) or timeout < 0:
            raise ValueError(f"command_timeout must be a finite number ≥ 0, got {timeout}")
        self.timeout = timeout
        self.last_command_time: float | None = None
        self._expired = timeout > 0
        self._transition: str | None = None

    @property
    def enabled(self) -> bool:
        return self.timeout > 0

    def feed(self, now: float) -> None:
        """A valid command arrived at sim time ``now``."""
        self.last_command_time = now
        if self._expired and self.enabled:
            self._transition = "resumed"
        self._expired = False

    def check(self, now: float) -> bool:
        """True when the joints must be in the safe state at sim time ``now``."""
        if not self.enabled:
            return False
        stale = self.last_command_time is None or now - self.last_command_time > self.timeout + 1e-9
        if stale and not self._expired:
            self._transition = "expired"
        self._expired = stale
        return stale

    def take_transition(self) -> str | None:
        """'expired' or 'resumed' once after each change, else None."""
        transition, self._transition = self._transition, None
        return transition


def damping_torques(dq: np.ndarray, damping_gains: np.ndarray) -> np.ndarray:
    """The safe state: viscous damping ``-D · q̇`` (N·m) for joint speeds ``dq`` (rad/s)."""
    return -np.asarray(damping_gains) * np.asarray(dq)
