"""Motion primitives (paper section III): parameterized, superposed, changed on-line.

A primitive moves one or more joints together. Kinematically every activated joint ``j``
follows the same scalar *activation* ``u(t)`` scaled by the joint's amplitude at intensity 1:
``Δq_j(t) = A_j · u(t)``. Before ``start`` u = 0; over ``duration`` it rises along the
minimum-jerk "s" curve ``s(τ) = 10τ³ − 15τ⁴ + 6τ⁵`` (zero velocity and acceleration at both
ends) to the ``intensity`` ∈ [0, 1]; afterwards it holds.

A running primitive can be given a new intensity or duration (:meth:`Activation.retarget`):
from the moment of the change the activation follows a quintic that starts with the current
value, velocity and acceleration and ends at the new intensity with zero velocity and
acceleration at the new end time — no jump in position, velocity or acceleration.

Speed: the paper gives a primitive's pace as S ∈ [0, 1] as well as a duration. Its two
leg-bending examples (S = 45 % took 0.69 s, S = 70 % took 0.46 s) fix the linear mapping
``duration = slowest − (slowest − fastest) · S`` with slowest = 1.104 s (S = 0) and
fastest = 0.184 s (S = 1); :func:`duration_from_speed` and :func:`speed_from_duration`.

Superposition (the paper's Fig. 4): the trajectory of every joint is the start posture plus
the sum of the contributions of all primitives on that joint (:class:`Schedule`).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from humanoid_primitives import paths
from humanoid_primitives.core.robot_model import SIDES, RobotModel, other_side

SLOWEST_DURATION_S = 1.104  # S = 0
FASTEST_DURATION_S = 0.184  # S = 1
MIN_RETARGET_TIME_S = 0.05  # a retarget never asks to finish in less than this


# A dynamic step's single support: the half-step less 0.3 s, kept within these (s); its
# double support the rest, at least DYNAMIC_MIN_DOUBLE_SUPPORT_S. Longer single supports
# asked for more horizontal force than the contact forces give (the body ran ahead, the foot
# landed short: 0.8 s at 1.0 s half-steps landed 6 cm shorter than 0.7 s); a fixed 0.7 s fell
# at 1.1 and 2.0 s half-steps, 0.65 s (0.85 s half-steps) fell.
DYNAMIC_SINGLE_SUPPORT_S = (0.7, 0.8)
DYNAMIC_MIN_DOUBLE_SUPPORT_S = 0.2


def dynamic_single_support_s(duration: float) -> float:
    """s: the single support of a dynamic step of ``duration`` s (see
    :data:`DYNAMIC_SINGLE_SUPPORT_S`)."""
    low, high = DYNAMIC_SINGLE_SUPPORT_S
    return min(max(duration - 0.3, low), high, duration - DYNAMIC_MIN_DOUBLE_SUPPORT_S)


def duration_from_speed(speed: float) -> float:
    """Duration (s) of a primitive executed at speed S ∈ [0, 1] (see the module text)."""
    if not (isinstance(speed, int | float) and math.isfinite(speed) and 0.0 <= speed <= 1.0):
        raise ValueError(f"speed must be a number in [0, 1], got {speed!r}")
    return SLOWEST_DURATION_S - (SLOWEST_DURATION_S - FASTEST_DURATION_S) * speed


def speed_from_duration(duration: float) -> float:
    """The speed S of a ``duration`` (s); outside [0, 1] for durations outside the range."""
    return (SLOWEST_DURATION_S - duration) / (SLOWEST_DURATION_S - FASTEST_DURATION_S)


def s_profile(tau: np.ndarray | float) -> tuple[np.ndarray | float, np.ndarray | float, np.ndarray | float]:
    """Minimum-jerk "s" curve on normalized time τ (clipped to [0, 1]): s, ds/dτ, d²s/dτ²;
    Python floats for a float τ (the balance reflex's per-tick case, without numpy),
    numpy values of τ's shape otherwise."""
    if isinstance(tau, float):
        tau = min(max(tau, 0.0), 1.0)
    else:
        tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    s = tau**3 * (10 + tau * (-15 + 6 * tau))
    ds = 30 * tau**2 * (1 - tau) ** 2
    dds = 60 * tau * (1 - tau) * (1 - 2 * tau)
    return s, ds, dds


@dataclass(frozen=True)
class _Quintic:
    """u(t) = Σ c_k (t − t0)^k on [t0, t1]; held at u(t1) afterwards."""

    t0: float
    t1: float
    coefficients: tuple[float, ...]

    @classmethod
    def to_rest(cls, t0: float, u0: float, v0: float, a0: float, t1: float, u1: float) -> _Quintic:
        """From (u0, v0, a0) at t0 to (u1, 0, 0) at t1."""
        T = t1 - t0
        d = u1 - u0 - v0 * T - 0.5 * a0 * T**2
        # Solve for c3, c4, c5 with end velocity and acceleration zero.
        A = np.array([[T**3, T**4, T**5], [3 * T**2, 4 * T**3, 5 * T**4], [6 * T, 12 * T**2, 20 * T**3]])
        b = np.array([d, -v0 - a0 * T, -a0])
        c3, c4, c5 = np.linalg.solve(A, b)
        return cls(t0, t1, (u0, v0, 0.5 * a0, float(c3), float(c4), float(c5)))

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x = np.clip(t, self.t0, self.t1) - self.t0
        c = self.coefficients
        u = c[0] + x * (c[1] + x * (c[2] + x * (c[3] + x * (c[4] + x * c[5]))))
        du = c[1] + x * (2 * c[2] + x * (3 * c[3] + x * (4 * c[4] + x * 5 * c[5])))
        ddu = 2 * c[2] + x * (6 * c[3] + x * (12 * c[4] + x * 20 * c[5]))
        moving = (t >= self.t0) & (t <= self.t1)
        return u, np.where(moving, du, 0.0), np.where(moving, ddu, 0.0)


class Activation:
    """The scalar activation u(t) of one primitive instance (see the module text).

    ``start``, ``duration`` (s) and ``intensity`` are the current parameters; the first
    s-curve keeps the ones the primitive started with, and each retarget adds a quintic
    segment that takes over from its own start time.
    """

    def __init__(self, start: float, duration: float, intensity: float) -> None:
        check_number("start", start, low=0.0)
        check_number("duration", duration, low=1e-3)
        check_number("intensity", intensity, low=0.0, high=1.0)
        self.start = float(start)
        self.duration = float(duration)
        self.intensity = float(intensity)
        self._initial_duration = self.duration
        self._initial_intensity = self.intensity
        self._retargets: list[_Quintic] = []

    @property
    def end(self) -> float:
        """s: when the activation reaches its (latest) target."""
        return self.start + self.duration

    def evaluate(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """u, du/dt (1/s), d²u/dt² (1/s²) at time(s) ``t`` (s)."""
        t = np.asarray(t, dtype=float)
        s, ds, dds = s_profile((t - self.start) / self._initial_duration)
        u = self._initial_intensity * s
        du = self._initial_intensity * ds / self._initial_duration
        ddu = self._initial_intensity * dds / self._initial_duration**2
        for segment in self._retargets:
            seg_u, seg_du, seg_ddu = segment.evaluate(t)
            after = t >= segment.t0
            u, du, ddu = np.where(after, seg_u, u), np.where(after, seg_du, du), np.where(after, seg_ddu, ddu)
        return u, du, ddu

    def retarget(self, now: float, intensity: float | None = None, duration: float | None = None) -> None:
        """Change the target intensity and/or the duration (counted from ``start``) at time
        ``now``: position, velocity and acceleration stay continuous. When the new end
        time is less than ``MIN_RETARGET_TIME_S`` away (or past), the primitive finishes
        ``MIN_RETARGET_TIME_S`` after ``now``. Before ``start`` the parameters are simply
        replaced."""
        check_number("now", now)
        if intensity is not None:
            check_number("intensity", intensity, low=0.0, high=1.0)
        if duration is not None:
            check_number("duration", duration, low=1e-3)
        new_intensity = self.intensity if intensity is None else float(intensity)
        new_duration = self.duration if duration is None else float(duration)
        if now < self.start and not self._retargets:
            self.intensity = self._initial_intensity = new_intensity
            self.duration = self._initial_duration = new_duration
            return
        u, du, ddu = (float(v) for v in self.evaluate(now))
        end = max(self.start + new_duration, now + MIN_RETARGET_TIME_S)
        self._retargets.append(_Quintic.to_rest(now, u, du, ddu, end, new_intensity))
        self.intensity, self.duration = new_intensity, end - self.start


@dataclass(frozen=True)
class JointAmplitude:
    """One joint a primitive activates: ``joint`` is a URDF joint name with ``{side}`` or
    ``{other}`` standing for the primitive's side and the opposite one; ``amplitude`` rad at
    intensity 1, written for a left-side primitive; ``mirror`` the sign the amplitude takes
    for a right-side primitive (default: -1 for roll (x) and yaw (z) joints, +1 for pitch)."""

    joint: str
    amplitude: float
    mirror: float


@dataclass(frozen=True)
class PrimitiveDefinition:
    """A primitive of the library (``config/primitives.yaml``)."""

    name: str
    description: str
    sided: bool
    joints: tuple[JointAmplitude, ...]
    follows: tuple[str, ...] = ()
    default_duration: float = 1.0

    def amplitudes(self, model: RobotModel, side: str | None) -> np.ndarray:
        """(n_joints,) rad: Δq at intensity 1 for the primitive applied on ``side``."""
        if self.sided and side not in SIDES:
            raise ValueError(f"primitive {self.name} needs a side ({' or '.join(SIDES)}), got {side!r}")
        if not self.sided and side is not None:
            raise ValueError(f"primitive {self.name} has no side, got {side!r}")
        vector = np.zeros(model.n_joints)
        for entry in self.joints:
            name = _resolve(entry.joint, side or "left")
            sign = entry.mirror if side == "right" else 1.0
            vector[model.joint_index[name]] += sign * entry.amplitude
        return vector


def _resolve(template: str, side: str) -> str:
    return template.format(side=side, other=other_side(side))


def _default_mirror(joint_template: str) -> float:
    axis = joint_template.rsplit("_", 1)[-1]
    return -1.0 if axis in ("x", "z") else 1.0


class LibraryError(ValueError):
    """A primitive library that cannot be used; the message names the primitive and field."""


class PrimitiveLibrary:
    """The primitives defined in ``config/primitives.yaml``, validated against the robot."""

    def __init__(self, definitions: dict[str, PrimitiveDefinition]) -> None:
        self.definitions = dict(definitions)

    def __getitem__(self, name: str) -> PrimitiveDefinition:
        try:
            return self.definitions[name]
        except KeyError:
            raise KeyError(f"unknown primitive {name!r}; known: {', '.join(sorted(self.definitions))}") from None

    def __contains__(self, name: str) -> bool:
        return name in self.definitions

    @classmethod
    def load(cls, path: str | Path | None = None, model: RobotModel | None = None) -> PrimitiveLibrary:
        path = Path(path) if path is not None else paths.config_path("primitives.yaml")
        return cls.from_document(yaml.safe_load(Path(path).read_text()), model or RobotModel.load(), str(path))

    @classmethod
    def from_document(cls, document, model: RobotModel, source: str = "<document>") -> PrimitiveLibrary:
        if not isinstance(document, dict) or not isinstance(document.get("primitives"), dict):
            raise LibraryError(f"{source}: expected a mapping with a 'primitives' mapping")
        definitions = {}
        for name, body in document["primitives"].items():
            definitions[name] = _parse_definition(str(name), body, model, source)
        for definition in definitions.values():
            for previous in definition.follows:
                if previous not in definitions:
                    raise LibraryError(
                        f"{source}: primitive {definition.name}: field 'follows' names unknown primitive {previous!r}"
                    )
        return cls(definitions)


_FIELDS = {"description", "sided", "joints", "follows", "default_duration"}


def _parse_definition(name: str, body, model: RobotModel, source: str) -> PrimitiveDefinition:
    where = f"{source}: primitive {name}"
    if not isinstance(body, dict):
        raise LibraryError(f"{where}: expected a mapping of fields")
    unknown = set(body) - _FIELDS
    if unknown:
        raise LibraryError(f"{where}: unknown field(s) {', '.join(sorted(unknown))}")
    sided = body.get("sided", True)
    if not isinstance(sided, bool):
        raise LibraryError(f"{where}: field 'sided' must be true or false")
    joints_body = body.get("joints")
    if not isinstance(joints_body, dict) or not joints_body:
        raise LibraryError(f"{where}: field 'joints' must map joint names to amplitudes")
    joints = []
    for template, spec in joints_body.items():
        field_name = f"joints.{template}"
        if isinstance(spec, dict):
            extra = set(spec) - {"amplitude", "mirror"}
            if extra or "amplitude" not in spec:
                raise LibraryError(f"{where}: field '{field_name}' must be a number or {{amplitude, mirror}}")
            amplitude, mirror = spec["amplitude"], spec.get("mirror", _default_mirror(template))
        else:
            amplitude, mirror = spec, _default_mirror(template)
        if not _is_finite_number(amplitude) or abs(amplitude) > math.pi:
            raise LibraryError(
                f"{where}: field '{field_name}' amplitude must be a finite angle in rad, got {amplitude!r}"
            )
        if mirror not in (-1, 1, -1.0, 1.0):
            raise LibraryError(f"{where}: field '{field_name}' mirror must be 1 or -1, got {mirror!r}")
        if ("{side}" in template or "{other}" in template) and not sided:
            raise LibraryError(f"{where}: field '{field_name}' uses a side but the primitive is not sided")
        for side in SIDES:
            try:
                resolved = _resolve(template, side)
            except (KeyError, IndexError, ValueError):
                raise LibraryError(f"{where}: field '{field_name}': use only {{side}} and {{other}}") from None
            if resolved not in model.joint_index:
                raise LibraryError(f"{where}: field '{field_name}' names unknown joint {resolved!r}")
        joints.append(JointAmplitude(template, float(amplitude), float(mirror)))
    follows = body.get("follows", [])
    if not isinstance(follows, list) or not all(isinstance(f, str) for f in follows):
        raise LibraryError(f"{where}: field 'follows' must be a list of primitive names")
    duration = body.get("default_duration", 1.0)
    if not _is_finite_number(duration) or duration <= 0:
        raise LibraryError(f"{where}: field 'default_duration' must be a positive number of seconds")
    description = body.get("description", "")
    if not isinstance(description, str):
        raise LibraryError(f"{where}: field 'description' must be text")
    return PrimitiveDefinition(name, description.strip(), sided, tuple(joints), tuple(follows), float(duration))


def _is_finite_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def check_number(name: str, value, low: float | None = None, high: float | None = None) -> None:
    if not _is_finite_number(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if (low is not None and value < low) or (high is not None and value > high):
        bounds = f"[{low if low is not None else '-inf'}, {high if high is not None else 'inf'}]"
        raise ValueError(f"{name} must be in {bounds}, got {value!r}")


_ids = itertools.count(1)


@dataclass
class PrimitiveInstance:
    """A primitive applied on a side with its parameters (start and duration in s)."""

    definition: PrimitiveDefinition
    side: str | None
    activation: Activation
    amplitudes: np.ndarray
    id: str = field(default_factory=lambda: f"p{next(_ids)}")

    @property
    def label(self) -> str:
        return self.definition.name + (f" ({self.side})" if self.side else "")

    def contribution(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Δq, Δq̇, Δq̈ of this primitive at time(s) ``t``: shape (n_joints,) or (len(t), n_joints)."""
        u, du, ddu = self.activation.evaluate(t)
        return (np.multiply.outer(u, self.amplitudes), np.multiply.outer(du, self.amplitudes),
                np.multiply.outer(ddu, self.amplitudes))  # fmt: skip

    def is_active(self, t: float) -> bool:
        return self.activation.start <= t < self.activation.end


class Schedule:
    """Primitive instances superposed on a start posture ``q0`` ((n_joints,) rad)."""

    def __init__(self, model: RobotModel, library: PrimitiveLibrary, q0: np.ndarray | None = None) -> None:
        self.model = model
        self.library = library
        self.q0 = model.standing_posture() if q0 is None else np.asarray(q0, dtype=float).copy()
        if self.q0.shape != (model.n_joints,):
            raise ValueError(f"start posture must have {model.n_joints} angles")
        self.instances: list[PrimitiveInstance] = []

    def add(
        self,
        name: str,
        side: str | None = None,
        intensity: float = 1.0,
        start: float = 0.0,
        duration: float | None = None,
        speed: float | None = None,
    ) -> PrimitiveInstance:
        """Schedule primitive ``name``; give ``duration`` (s) or ``speed`` (S ∈ [0, 1]) or neither
        (the library's default duration)."""
        definition = self.library[name]
        if duration is not None and speed is not None:
            raise ValueError("give duration or speed, not both")
        if speed is not None:
            duration = duration_from_speed(speed)
        if duration is None:
            duration = definition.default_duration
        instance = PrimitiveInstance(
            definition, side, Activation(start, duration, intensity), definition.amplitudes(self.model, side)
        )
        self.instances.append(instance)
        return instance

    @property
    def end(self) -> float:
        """s: when the last primitive ends."""
        return max((i.activation.end for i in self.instances), default=0.0)

    def evaluate(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q (rad), q̇ (rad/s), q̈ (rad/s²) of every joint at time(s) ``t`` (s)."""
        t = np.asarray(t, dtype=float)
        q = np.broadcast_to(self.q0, t.shape + self.q0.shape).copy()
        dq = np.zeros_like(q)
        ddq = np.zeros_like(q)
        for instance in self.instances:
            dq_i = instance.contribution(t)
            q += dq_i[0]
            dq += dq_i[1]
            ddq += dq_i[2]
        return q, dq, ddq

    def active(self, t: float) -> list[PrimitiveInstance]:
        """The instances moving at time ``t``."""
        return [i for i in self.instances if i.is_active(t)]
