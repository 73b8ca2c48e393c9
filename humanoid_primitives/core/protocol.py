"""The JSON protocol between a walk planner (or a user's script) and the primitive executor.

One module owns the schema, its validation and the error messages. Every message is a JSON
object with ``"v": 1`` on a ``std_msgs/String`` topic. JSON is untrusted input: a message
over :data:`MAX_MESSAGE_BYTES`, invalid JSON, NaN or Infinity, nesting deeper than
:data:`MAX_DEPTH`, numbers beyond :data:`MAX_ABS_NUMBER`, duplicate keys, unknown fields or
out-of-range values raise :class:`ProtocolError`, whose ``field`` names the offending field
(``""`` for the message as a whole); the nodes answer with a ``rejected`` status and change
nothing.

``/primitive_commands`` (to the executor), ``op`` defaults to ``"start"``::

    {"v": 1, "id": "c1", "primitive": "leg_bending", "side": "left",
     "intensity": 0.6, "duration": 0.5, "start": 12.35}
    {"v": 1, "op": "schedule", "commands": [{"id": "c2", "primitive": ...}, ...]}
    {"v": 1, "op": "update", "id": "c1", "intensity": 0.8, "duration": 0.6}
    {"v": 1, "op": "cancel", "id": "c1"}          (or "all": true)

``start`` is sim time (s; omitted: now; more than :data:`PAST_TOLERANCE_S` in the past is
rejected, and so is one further ahead than the executor schedules: 600 s, a dynamic step
10 s); ``duration`` s (omitted: the library's default); ``side`` for sided primitives.

``/primitive_status`` (from the executor), one message per event::

    {"v": 1, "id": "c1", "status": "accepted", "t": 12.30}
    {"v": 1, "id": "c1", "status": "rejected", "field": "intensity", "reason": "..."}
    {"v": 1, "id": "c1", "status": "started", "t": 12.35, "primitive": "leg_bending", ...}
    {"v": 1, "id": "c1", "status": "finished", "t": 13.01, "result": {"ankle_target_error_m": ...}}
    {"v": 1, "id": "c1", "status": "aborted", "t": 12.70, "reason": "cancelled"}

Executor events that belong to no command have ``"id": null`` (``stale_state``,
``state_resumed``, ``reset``: the simulation went back in time, every primitive was
aborted and the executor holds the new posture; ``fallen``, with ``pelvis_height_m``: the
pelvis came down below the executor's ``fall_pelvis_height`` (the simulator's fall
height), and every primitive was aborted,
"the robot fell"; until the simulation is reset a new primitive, schedule or walk is
rejected with :data:`FALLEN_REASON`); ``contact`` (with ``feet``, the feet now
carrying load) whenever that set changes; ``fallback`` reports a learned primitive whose
input left its training domain (the executor then blends those joints' torques over 20 ms
into its documented fallback: with the pelvis held the hold law towards the intensity's
target posture, on the ground the balance reflex's torques).

``/walk_commands`` (to the planner)::

    {"v": 1, "op": "walk", "id": "w1", "steps": 4, "intensity": 0.8, "duration": 1.2}
    {"v": 1, "op": "walk", "id": "w2", "steps": 4, "gait": "static", "duration": 3.4}
    {"v": 1, "op": "set", "intensity": 0.6}       (applies from the next step issued on)
    {"v": 1, "op": "stop"}                        (finish the step(s) issued, come to rest)
    {"v": 1, "op": "stand"}                       (stop as soon as it can: the static gait
                                                   cancels everything now; the dynamic one
                                                   within the half-step to come)

``steps`` is the number of half-steps (omitted or null: until stopped); ``gait`` one of
:data:`GAITS` (default :data:`DEFAULT_GAIT`); ``intensity`` the step intensity (0, 1];
``duration`` s per half-step (double support plus swing), within the gait's
:data:`HALF_STEP_DURATION_RANGE_S`. The
planner answers on ``/walk_status`` with the same statuses as the executor plus ``step``
(a half-step completed) and ``stopped``. A walk's own statuses carry its id; the
``accepted`` of a set, stop or stand carries that command's id (the walk's when it has
none) and ``walk``, the id of the walk it acts on.

``/push`` (to the simulator: a disturbance, for trying the walk's push recovery)::

    {"v": 1, "force": [0.0, 100.0, 0.0], "duration": 0.1}

``force`` N in the world frame on the pelvis (each component within :data:`MAX_PUSH_N`),
``duration`` s within (0, :data:`MAX_PUSH_S`], on the steps that start within it from the
next one on (a push shorter than a step acts for one step). A bad push is counted
(``rejected_pushes`` in ``/simulator_diagnostics``), logged (at most one warning a
second) and changes nothing.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass

PROTOCOL_VERSION = 1
MAX_MESSAGE_BYTES = 16_384
MAX_DEPTH = 4  # a schedule is {"commands": [{...}]}: depth 3
MAX_ABS_NUMBER = 1e6
MAX_INTEGER_DIGITS = 15
MAX_SCHEDULE_LENGTH = 64
MIN_DURATION_S = 0.01
MAX_DURATION_S = 60.0
PAST_TOLERANCE_S = 0.01
ID_PATTERN = re.compile(r"[A-Za-z0-9_.:\-]{1,64}")

STATUSES = (
    "accepted", "rejected", "started", "finished", "aborted", "fallback", "contact", "stale_state", "state_resumed",
    "reset", "fallen",
)  # fmt: skip
WALK_STATUSES = ("accepted", "rejected", "started", "step", "finished", "stopped", "aborted")
# The rejection of a new primitive or walk after the executor's ``fallen`` (until the simulation is reset)
FALLEN_REASON = "the robot has fallen: stand it up first (the simulator's /simulator/reset service)"
FELL = "the robot fell"  # why a fall aborted every primitive (and the walk)


class ProtocolError(ValueError):
    """A message that is rejected as a whole. ``field`` names the offending field ("" for
    the message itself); ``id`` is the message's command id when it could be read."""

    def __init__(self, field: str, reason: str, id: str | None = None) -> None:
        super().__init__(f"{field}: {reason}" if field else reason)
        self.field = field
        self.reason = reason
        self.id = id


# ------------------------------------------------------------------- decoding
def _reject_constant(name: str):
    raise ProtocolError("", f"{name} is not allowed")


def _object_without_duplicates(pairs):
    document = {}
    for key, value in pairs:
        if key in document:
            raise ProtocolError(key, "duplicate key")
        document[key] = value
    return document


def _integer_too_long(digits: str) -> bool:
    """An integer's digits (sign stripped) beyond what the decoder takes."""
    return len(digits) > MAX_INTEGER_DIGITS


def _float_out_of_range(value: float) -> bool:
    return not math.isfinite(value) or abs(value) > MAX_ABS_NUMBER


def _parse_int(text: str) -> int:
    if _integer_too_long(text.lstrip("-")):
        raise ProtocolError("", f"number too large: {text[:20]}...")
    return int(text)


def _parse_float(text: str) -> float:
    value = float(text)
    if _float_out_of_range(value):
        raise ProtocolError("", f"number out of range: {text[:20]}")
    return value


def _nesting_depth(text: str) -> int:
    """Bracket depth outside strings, counted before parsing (deep nesting would otherwise
    cost a RecursionError deep in the parser)."""
    depth = deepest = 0
    in_string = escaped = False
    for char in text:
        if in_string:
            if escaped:
                escaped = False
            elif char == "\\":
                escaped = True
            elif char == '"':
                in_string = False
        elif char == '"':
            in_string = True
        elif char in "[{":
            depth += 1
            deepest = max(deepest, depth)
            if deepest > MAX_DEPTH:
                return deepest
        elif char in "]}":
            depth -= 1
    return deepest


def readable_id(document: dict) -> str | None:
    """The document's ``id`` when it is a valid one (to name in a rejection), else None."""
    identifier = document.get("id")
    return identifier if isinstance(identifier, str) and ID_PATTERN.fullmatch(identifier) else None


def decode(text: str | bytes) -> dict:
    """The JSON object of one message, checked for size, depth, number range, duplicate
    keys and version; ProtocolError otherwise."""
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError:
            raise ProtocolError("", "message is not UTF-8") from None
    if len(text.encode("utf-8", errors="replace")) > MAX_MESSAGE_BYTES:
        raise ProtocolError("", f"message longer than {MAX_MESSAGE_BYTES} bytes")
    if _nesting_depth(text) > MAX_DEPTH:
        raise ProtocolError("", f"nesting deeper than {MAX_DEPTH}")
    try:
        document = json.loads(
            text,
            object_pairs_hook=_object_without_duplicates,
            parse_constant=_reject_constant,
            parse_int=_parse_int,
            parse_float=_parse_float,
        )
    except ProtocolError as error:
        # Refused by a check of the decoder: name the command and the field from a lenient
        # parse of the same text (JSON otherwise, so that a client can match the rejection).
        try:
            lenient = json.loads(text)
        except (ValueError, RecursionError):
            lenient = None
        identifier = readable_id(lenient) if isinstance(lenient, dict) else None
        field = error.field or (_refused_number_path(lenient) if lenient is not None else None) or ""
        raise ProtocolError(field, error.reason, identifier) from None
    except (ValueError, RecursionError) as error:
        raise ProtocolError("", f"invalid JSON: {str(error)[:80]}") from None
    if not isinstance(document, dict):
        raise ProtocolError("", f"expected a JSON object, got {type(document).__name__}")
    identifier = readable_id(document)
    if "v" not in document:
        raise ProtocolError("v", f"missing (this is protocol version {PROTOCOL_VERSION})", identifier)
    if type(document["v"]) is not int or document["v"] != PROTOCOL_VERSION:
        raise ProtocolError("v", f"unsupported version {document['v']!r}, expected {PROTOCOL_VERSION}", identifier)
    return document


def _refused_number_path(value, path: str = "") -> str | None:
    """The path (``intensity``, ``commands[0].start``) of the first number in a leniently
    parsed document that :func:`decode` refuses (NaN, Infinity, beyond
    :data:`MAX_ABS_NUMBER`, an integer of more than :data:`MAX_INTEGER_DIGITS` digits), else None."""
    if isinstance(value, float) and _float_out_of_range(value):
        return path
    if isinstance(value, int) and not isinstance(value, bool) and _integer_too_long(str(abs(value))):
        return path
    children = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    for key, child in children:
        found = _refused_number_path(child, f"{path}[{key}]" if isinstance(key, int) else f"{path}.{key}".lstrip("."))
        if found is not None:
            return found
    return None


# -------------------------------------------------------------------- fields
class _Fields:
    """Typed reads from one object, each error naming the field (with ``prefix``)."""

    def __init__(self, document: dict, allowed: set[str], prefix: str = "", id: str | None = None) -> None:
        self.document = document
        self.prefix = prefix
        self.id = id
        unknown = sorted(set(document) - allowed)
        if unknown:
            raise ProtocolError(prefix + unknown[0], "unknown field", id)

    def error(self, name: str, reason: str) -> ProtocolError:
        return ProtocolError(self.prefix + name, reason, self.id)

    def identifier(self, name: str = "id") -> str:
        if name not in self.document:
            raise self.error(name, "missing")
        value = self.document[name]
        if not isinstance(value, str) or not ID_PATTERN.fullmatch(value):
            got = json.dumps(value)[:40]
            raise self.error(name, f"must be 1-64 characters of letters, digits and _ . : -, got {got}")
        return value

    def number(self, name: str, low: float, high: float, default=None, low_open: bool = False) -> float | None:
        if name not in self.document:
            return default
        value = self.document[name]
        if not isinstance(value, int | float) or isinstance(value, bool):
            raise self.error(name, f"must be a number, got {json.dumps(value)[:40]}")
        below = value <= low if low_open else value < low
        if below or value > high:
            bracket = "(" if low_open else "["
            raise self.error(name, f"must be in {bracket}{low:g}, {high:g}], got {value:g}")
        return float(value)

    def choice(self, name: str, choices: tuple, default=None):
        value = self.document.get(name, default)
        if value not in choices:
            raise self.error(name, f"must be one of {', '.join(map(str, choices))}, got {json.dumps(value)[:40]}")
        return value

    def flag(self, name: str) -> bool:
        value = self.document.get(name, False)
        if not isinstance(value, bool):
            raise self.error(name, "must be true or false")
        return value


# ------------------------------------------------------ primitive commands
@dataclass(frozen=True)
class StartCommand:
    """Start primitive ``primitive`` on ``side`` (None for unsided ones) at sim time
    ``start`` (s; None = now), reaching ``intensity`` ∈ [0, 1] in ``duration`` s (None =
    the library's default)."""

    id: str
    primitive: str
    side: str | None
    intensity: float
    duration: float | None
    start: float | None


@dataclass(frozen=True)
class ScheduleCommand:
    commands: tuple[StartCommand, ...]


@dataclass(frozen=True)
class UpdateCommand:
    """New ``intensity`` and/or ``duration`` (s, counted from the primitive's start) for a
    running or pending primitive."""

    id: str
    intensity: float | None
    duration: float | None


@dataclass(frozen=True)
class CancelCommand:
    """Cancel one primitive (``id``) or, with ``id`` None, all of them."""

    id: str | None


PrimitiveCommand = StartCommand | ScheduleCommand | UpdateCommand | CancelCommand
_START_FIELDS = {"id", "primitive", "side", "intensity", "duration", "start"}


def _start_command(document: dict, prefix: str = "", allowed_extra: frozenset = frozenset()) -> StartCommand:
    identifier = readable_id(document)
    fields = _Fields(document, _START_FIELDS | allowed_extra, prefix, identifier)
    identifier = fields.identifier()
    primitive = document.get("primitive")
    if not isinstance(primitive, str) or not primitive:
        raise fields.error("primitive", "missing or not a name")
    side = document.get("side")
    if "side" in document and side not in ("left", "right"):
        raise fields.error("side", f"must be left or right, got {json.dumps(side)[:40]}")
    intensity = fields.number("intensity", 0.0, 1.0)
    if intensity is None:
        raise fields.error("intensity", "missing")
    return StartCommand(
        id=identifier,
        primitive=primitive,
        side=side,
        intensity=intensity,
        duration=fields.number("duration", MIN_DURATION_S, MAX_DURATION_S),
        start=fields.number("start", 0.0, MAX_ABS_NUMBER),
    )


def parse_primitive_command(text: str | bytes) -> PrimitiveCommand:
    """A /primitive_commands message (see the module text); ProtocolError naming the field."""
    document = decode(text)
    op = document.get("op", "start")
    identifier = readable_id(document)
    if op == "start":
        return _start_command(document, allowed_extra=frozenset({"v", "op"}))
    if op == "schedule":
        fields = _Fields(document, {"v", "op", "commands"})
        commands = document.get("commands")
        if not isinstance(commands, list) or not commands:
            raise fields.error("commands", "must be a non-empty list of start commands")
        if len(commands) > MAX_SCHEDULE_LENGTH:
            raise fields.error("commands", f"more than {MAX_SCHEDULE_LENGTH} entries")
        parsed = []
        for k, entry in enumerate(commands):
            if not isinstance(entry, dict):
                raise fields.error(f"commands[{k}]", "must be an object")
            parsed.append(_start_command(entry, prefix=f"commands[{k}]."))
        ids = [c.id for c in parsed]
        repeated = sorted({i for i in ids if ids.count(i) > 1})
        if repeated:
            raise fields.error("commands", f"id {repeated[0]} used twice")
        return ScheduleCommand(tuple(parsed))
    if op == "update":
        fields = _Fields(document, {"v", "op", "id", "intensity", "duration"}, id=identifier)
        update = UpdateCommand(
            fields.identifier(),
            fields.number("intensity", 0.0, 1.0),
            fields.number("duration", MIN_DURATION_S, MAX_DURATION_S),
        )
        if update.intensity is None and update.duration is None:
            raise fields.error("intensity", "an update needs intensity or duration")
        return update
    if op == "cancel":
        fields = _Fields(document, {"v", "op", "id", "all"}, id=identifier)
        if fields.flag("all"):
            if "id" in document:
                raise fields.error("all", "give id or all, not both")
            return CancelCommand(None)
        return CancelCommand(fields.identifier())
    raise ProtocolError("op", f"must be start, schedule, update or cancel, got {json.dumps(op)[:40]}", identifier)


# ------------------------------------------------------------ walk commands
DEFAULT_STEP_INTENSITY = 1.0
GAITS = ("static", "dynamic")  # the quasi-static walk of the paper, the pendulum walk of dynamic steps
DEFAULT_GAIT = "dynamic"
DEFAULT_HALF_STEP_DURATION_S = {"static": 2.5, "dynamic": 1.0}
# The dynamic gait's half-steps: 0.85 s fell (0.65 s of single support), and so did 1.55-1.95 s
# at step intensities of 0.6 and more (the lateral sway grew over the long double supports
# until the robot fell sideways; benchmarks/dynamic_walk.py); 0.9-1.5 s walked 20 of 20 at
# every intensity tried. The static gait's: 2.0 s fell at I = 0.8 (after 8 of 20 half-steps),
# 1.5 s at I = 0.8-1.0 and 1.75 s at I = 1.0; from 2.5 s on every walk tried made 20 of 20 (I 0.3-1.0).
# Long ones: two half-steps of 6, 10 and 15 s walked at I = 0.15, 0.6 and 1.0 (and 10 s at 0.05), but 20 s
# fell at I = 0.15 and 60 s at 0.15 and 0.6 (the body drifted sideways over the long single support).
HALF_STEP_DURATION_RANGE_S = {"static": (2.5, 15.0), "dynamic": (0.9, 1.5)}
MAX_WALK_STEPS = 10_000


def gait_ranges(template: str, skip: str | None = None) -> str:
    """Each gait's half-step duration range but ``skip``'s, worded by ``template`` (with
    ``{gait}``, ``{low}`` and ``{high}`` in s), joined by commas (for error messages)."""
    return ", ".join(template.format(gait=g, low=low, high=high)
                     for g, (low, high) in HALF_STEP_DURATION_RANGE_S.items() if g != skip)  # fmt: skip


def check_half_step_duration(gait: str, duration: float, identifier: str | None = None) -> None:
    """ProtocolError (field ``duration``) for a half-step ``duration`` (s) out of ``gait``'s
    :data:`HALF_STEP_DURATION_RANGE_S`."""
    low, high = HALF_STEP_DURATION_RANGE_S[gait]
    if not low <= duration <= high:
        raise ProtocolError("duration", f"the {gait} gait takes [{low:g}, {high:g}] s per half-step, got {duration:g}",
                            identifier)  # fmt: skip


@dataclass(frozen=True)
class WalkCommand:
    """``op`` walk, set, stop or stand. For walk: ``steps`` half-steps (None: until
    stopped) and the ``gait`` (None: :data:`DEFAULT_GAIT`); for walk and set: step
    ``intensity`` (0, 1] and ``duration`` s per half-step (None: unchanged or the gait's
    default; a set's duration is checked against the walking gait's range by the planner)."""

    op: str
    id: str | None = None
    steps: int | None = None
    intensity: float | None = None
    duration: float | None = None
    gait: str | None = None


def parse_walk_command(text: str | bytes) -> WalkCommand:
    """A /walk_commands message (see the module text); ProtocolError naming the field."""
    document = decode(text)
    identifier = readable_id(document)
    op = document.get("op")
    if op not in ("walk", "set", "stop", "stand"):
        raise ProtocolError("op", f"must be walk, set, stop or stand, got {json.dumps(op)[:40]}", identifier)
    allowed = {"v", "op", "id"} | ({"steps", "intensity", "duration", "gait"} if op == "walk" else set())
    allowed |= {"intensity", "duration"} if op == "set" else set()
    fields = _Fields(document, allowed, id=identifier)
    if "id" in document:
        identifier = fields.identifier()
    steps = document.get("steps")
    integer = isinstance(steps, int) and not isinstance(steps, bool)
    if steps is not None and not (integer and 1 <= steps <= MAX_WALK_STEPS):
        raise fields.error(
            "steps", f"must be an integer in [1, {MAX_WALK_STEPS}] or null, got {json.dumps(steps)[:40]}"
        )
    gait = fields.choice("gait", GAITS) if "gait" in document else None
    intensity = fields.number("intensity", 0.0, 1.0, low_open=True)
    low, high = HALF_STEP_DURATION_RANGE_S[gait or DEFAULT_GAIT] if op == "walk" else (
        min(r[0] for r in HALF_STEP_DURATION_RANGE_S.values()), MAX_DURATION_S)  # fmt: skip
    try:
        duration = fields.number("duration", low, high)
    except ProtocolError as error:
        if op == "set":  # (the planner checks it against the walking gait's range)
            gaits = gait_ranges("the {gait} gait takes [{low:g}, {high:g}]")
            raise ProtocolError("duration", f"{error.reason} ({gaits})", identifier) from None
        if gait is not None:
            raise
        others = gait_ranges('"gait": "{gait}" takes [{low:g}, {high:g}]', skip=DEFAULT_GAIT)
        raise ProtocolError(
            "duration", f"{error.reason} for the default {DEFAULT_GAIT} gait ({others})", identifier
        ) from None
    if op == "set" and intensity is None and duration is None:
        raise fields.error("intensity", "a set needs intensity or duration")
    return WalkCommand(op, identifier, steps, intensity, duration, gait)


# ------------------------------------------------------------------- pushes
MAX_PUSH_N = 1000.0
MAX_PUSH_S = 5.0


@dataclass(frozen=True)
class PushCommand:
    """A disturbance: ``force`` (3,) N on the pelvis, world frame, for ``duration`` s."""

    force: tuple[float, float, float]
    duration: float


def parse_push_command(text: str | bytes) -> PushCommand:
    """A /push message (see the module text); ProtocolError naming the field."""
    document = decode(text)
    fields = _Fields(document, {"v", "force", "duration"})
    force = document.get("force")
    numbers = isinstance(force, list) and all(isinstance(f, int | float) and not isinstance(f, bool) for f in force)
    if not (numbers and len(force) == 3 and all(abs(f) <= MAX_PUSH_N for f in force)):
        raise fields.error("force", f"must be 3 numbers (N) within ±{MAX_PUSH_N:g}, got {json.dumps(force)[:40]}")
    if "duration" not in document:
        raise fields.error("duration", "missing")
    duration = fields.number("duration", 0.0, MAX_PUSH_S, low_open=True)
    return PushCommand(tuple(float(f) for f in force), duration)


# ------------------------------------------------------------------ statuses
def status_message(status: str, id: str | None, t: float | None = None, **fields) -> str:
    """The JSON text of one status (``status`` from :data:`STATUSES` or
    :data:`WALK_STATUSES`); extra ``fields`` must be JSON-serializable and finite."""
    document = {"v": PROTOCOL_VERSION, "id": id, "status": status}
    if t is not None:
        document["t"] = round(float(t), 6)
    document.update(fields)
    return json.dumps(document, allow_nan=False)


def rejection(error: ProtocolError, t: float | None = None) -> str:
    return status_message("rejected", error.id, t, field=error.field, reason=error.reason)
