"""The walk planner: walk commands -> primitive commands, on-line (no rclpy here).

Two gaits (``gait`` of the walk command, :data:`protocol.GAITS`).

**static** — the quasi-static walk of the paper: the kinematic walk of
:mod:`humanoid_primitives.core.gait` issued phase by phase instead of as one schedule,
each phase started by an event of the previous one:

1. **double support** — ``weight_transfer`` onto the coming support leg (from the middle
   at the first half-step), and after a touchdown ``weight_acceptance`` of the front leg
   and ``support_stretching`` of the rear one; ``inclination`` in the second half-step.
   Ends when ``weight_transfer`` is ``finished``.
2. **swing** — ``leg_bending`` of the swing leg (the learned primitive) with ``arm_swing``;
   when leg bending is ``finished``, ``leg_stretching``. The half-step ends at
   **touchdown** (a ``contact`` status of the executor naming the swing foot once
   stretching runs) or when stretching is ``finished``, whichever comes first.
3. After the last half-step (or ``stop``) a closing double support centres the pelvis
   between the feet; when all its primitives are ``finished`` the walk is ``finished`` (or
   ``stopped``).

**dynamic** — the pendulum walk: each half-step is one ``dynamic_step`` of the swing leg
with an ``arm_swing`` (with ``learned_swing`` also the learned ``leg_bending`` over the
first half of its single support, at :data:`DYNAMIC_BENDING_INTENSITY`), timed: the first
starts :data:`DYNAMIC_FIRST_TRANSFER_S` after the walk command (the pressure moves onto
the first support foot meanwhile), each next one where the one before ends, and each is
issued when the one before has ``started``, so that the executor always plans its centre
of mass over the next foothold too. A half-step is completed when its step is
``finished``; a ``stop`` ends the walk after the step already issued. After the last a
**closing step** (a ``dynamic_step`` of intensity 0, :data:`CLOSING_ROLE`, not counted in
``steps_completed``) brings the rear foot beside the front one, and the executor brings the
centre of mass to rest between the feet: the robot stands as it stood before the walk, so
that the next walk starts as the first did. (A next walk from the staggered feet and the
posture of a half-step fell in 11 of 30 trials, in 0 of 25 after a closing step.) The walk
ends when the closing step is ``finished``. A ``stand`` stops at once: the step already
issued and not yet started becomes the closing step (an ``update`` to intensity 0, its arm
swing replaced by one back to standing), so the robot stops within that half-step with its
feet side by side and the walk ends ``stopped`` when it has finished (a body at 0.3 m/s
cannot stop dead: with everything cancelled and the feet staggered, 4 of 8 stands just
after a touchdown fell 3-4 s later). A step due within :data:`STAND_UPDATE_MARGIN_S` is
left to run (through the graph the update could come after its foot lifted) and the
closing step follows it, as after a ``stop``; so does the closing step already on its way.
Before the first step is due, or if the executor refuses the update, a ``stand`` cancels
everything and the executor holds the posture it is in. (The update, the cancel of that
step's arm swing and the arm swing back are three messages: should the step start between
them, through a loaded graph, its arm swing would be cut short, or the swing back be
refused as in the past and the walk aborted; the margin makes that unlikely.)

Each half-step's ``arm_swing`` swings the arm on the swing leg's other side forward by the
step intensity (and the other arm back) from where the arms are: the arms go between the
standing posture and one side's extreme (a swing about the standing posture, tried, made
the 0.9 s dynamic walk fall after 10 half-steps). The closing phase of both gaits brings
them back to the standing posture. A walk that ends by cancelling everything (aborted, or
a ``stand`` that cancels) leaves an arm swing where its minimum-jerk path was: the planner
counts the part done by then, and the next walk's first swing goes to its extreme from
there. (After ``set``s of the intensity the closing swing, at most 1, may leave them short
of standing, as before.)

Parameters are read when a primitive is issued, so a ``set`` applies from the next
primitive on without stopping (dynamic: from the next step issued, the one after the
step that follows the current one). A static half-step of ``duration`` D spends
:data:`DOUBLE_SUPPORT_SHARE` of D in double support and the rest in the swing (half
bending, half stretching). Leg bending is learned on a range of intensities and durations;
its intensity is the step intensity raised to at least :data:`MIN_BENDING_INTENSITY` and
its duration kept within :data:`BENDING_DURATION_RANGE_S`.

:meth:`WalkPlanner.command` and :meth:`on_status` return the
messages to send: ``("primitive", json)`` for ``/primitive_commands`` and ``("walk",
json)`` for ``/walk_status``.
"""

from __future__ import annotations

import json

from humanoid_primitives.core import protocol
from humanoid_primitives.core.primitives import Activation, dynamic_single_support_s
from humanoid_primitives.core.robot_model import SIDES, other_side

DOUBLE_SUPPORT_SHARE = 0.6
INCLINATION_INTENSITY = 0.35
MIN_BENDING_INTENSITY = 0.3  # the foot's lift; at 0.2 and below, a static step's foot, barely lifted, touched down
# at once where the bending had taken it with the pelvis (7 cm inside its target)
CANCEL_ALL = json.dumps({"v": protocol.PROTOCOL_VERSION, "op": "cancel", "all": True})
BENDING_DURATION_RANGE_S = (0.4, 0.9)
INCLINATION_DURATION_RANGE_S = (0.6, 0.9)  # within the learned inclination's (0.55-1.10 s); a kinematic one too
STAND_UPDATE_MARGIN_S = 0.1  # s: a stand leaves a dynamic step due sooner than this to run, and closes after it
ANSWER_TIMEOUT_S = 1.0  # s (sim time): a primitive command with no status by then was lost
ANSWER_CHECK_PERIOD_S = 0.25
NOT_READY_REASON = (
    "the planner is not ready (no primitive executor listens on /primitive_commands yet, or no sim "
    "time yet): send again later"
)
DYNAMIC_FIRST_TRANSFER_S = 1.0  # s from the walk command to the first dynamic step
DYNAMIC_BENDING_INTENSITY = 0.8  # learned_swing: the bending's ankle target is then 11 cm up, 5 cm ahead of the hip
WALK_ID_CHARS = 32  # a primitive command id begins with at most this much of its walk's id
CLOSING_ROLE = "closing"  # the dynamic walk's closing step (see is_closing_step)


def is_closing_step(identifier: object) -> bool:
    """Whether a primitive command id is a dynamic walk's closing step (the planner names
    its commands ``<walk id, at most WALK_ID_CHARS of it>.<walk number>-<half-steps completed>-<role>``)."""
    return isinstance(identifier, str) and identifier.endswith(f"-{CLOSING_ROLE}")


def issued_for_walk(identifier: object, walk_id: str) -> bool:
    """Whether a primitive command id is one the planner issued for the walk ``walk_id``
    (the format of :func:`is_closing_step`)."""
    return isinstance(identifier, str) and identifier.startswith(f"{walk_id[:WALK_ID_CHARS]}.")


class WalkPlanner:
    """One walk at a time (see the module text)."""

    def __init__(self, first_swing: str = "left", learned_swing: bool = False) -> None:
        if first_swing not in SIDES:
            raise ValueError(f"first_swing must be one of {SIDES}, got {first_swing!r}")
        if not isinstance(learned_swing, bool):
            raise ValueError(f"learned_swing must be true or false, got {learned_swing!r}")
        self.first_swing = first_swing
        self.learned_swing = learned_swing
        self.walk_id: str | None = None
        self.phase = "idle"  # idle, double_support, swing, closing (static); stepping (dynamic)
        self.gait = protocol.DEFAULT_GAIT
        self.steps_planned: int | None = None
        self.steps_completed = 0
        self.intensity = protocol.DEFAULT_STEP_INTENSITY
        self.duration = protocol.DEFAULT_HALF_STEP_DURATION_S[protocol.DEFAULT_GAIT]
        self.swing_side = first_swing
        self.stop_requested = False
        self.fallen = False  # the executor said ``fallen``, and no ``reset`` since: a walk is refused
        self._walks = 0
        self._pending: dict[str, str] = {}  # primitive command id -> its role, until it ends
        self._unanswered: dict[str, float | None] = {}  # id -> when first checked, until the executor answers
        self._phase_ids: set[str] = set()  # the ids issued in the current phase, until they finish
        self._stretching = False
        self._steps_issued = 0  # dynamic: steps issued in this walk
        self._arm_offset = 0.0  # where the arm swings have taken the arms (+: the left one forward), in intensity
        self._arm_swings: dict[str, list] = {}  # id -> [start s (None until accepted), duration s, signed intensity]
        self._arms_cut_short = False  # a cancel cut an arm swing short: the next walk's first goes to its extreme
        self._next_start = 0.0  # dynamic: s, where the next step starts
        self._last_step: dict | None = None  # dynamic: the step issued last (id, number, start, duration, arms)
        self._stand_update: str | None = None  # dynamic: the step a stand made the closing one, until answered

    @property
    def walking(self) -> bool:
        return self.phase != "idle"

    # ---------------------------------------------------------------- commands
    def command(self, text: str, now: float, ready: bool = True) -> list[tuple[str, str]]:
        """Handle one /walk_commands message (JSON text). A walk is refused (with
        :data:`NOT_READY_REASON`) while the node is not ``ready``: no executor listens for
        its primitives yet (its first command would be lost and the walk would never
        start), or its clock has no sim time yet (the walk would be timed from 0); and with
        :data:`~protocol.FALLEN_REASON` after the executor's ``fallen``, until its ``reset``."""
        try:
            command = protocol.parse_walk_command(text)
            if command.op == "walk" and not ready and not self.walking:
                raise protocol.ProtocolError("op", NOT_READY_REASON, command.id)
            if command.op == "walk" and self.fallen and not self.walking:
                raise protocol.ProtocolError("op", protocol.FALLEN_REASON, command.id)
            return self._command(command, now)
        except protocol.ProtocolError as error:
            return [("walk", protocol.rejection(error, now))]

    def _command(self, command: protocol.WalkCommand, now: float) -> list[tuple[str, str]]:
        if command.op == "walk":
            if self.walking:  # (the same id again: this command is refused, not the walk of that id)
                again = " (this command, sent again with its id, is refused; the walk goes on)"
                raise protocol.ProtocolError(
                    "op", f"walk {self.walk_id} is in progress{again if command.id == self.walk_id else ''}: "
                    "set, stop or stand", command.id,
                )  # fmt: skip
            self._walks += 1
            self.walk_id = command.id or f"walk{self._walks}"
            self.steps_planned = command.steps
            self.steps_completed = 0
            self.gait = command.gait or protocol.DEFAULT_GAIT
            self.intensity = command.intensity or protocol.DEFAULT_STEP_INTENSITY
            self.duration = command.duration or protocol.DEFAULT_HALF_STEP_DURATION_S[self.gait]
            self.swing_side = self.first_swing
            self.stop_requested = False
            self._arm_swings = {key: swing for key, swing in self._arm_swings.items()  # (a former walk's, still going)
                                if swing[0] is not None and swing[0] + swing[1] > now}  # fmt: skip
            out = [("walk", self._status("accepted", now, steps=self.steps_planned, gait=self.gait))]
            out += [("walk", self._status("started", now, intensity=self.intensity, duration=self.duration))]
            if self.gait == "dynamic":
                self._enter("stepping")
                self._steps_issued = 0
                self._last_step, self._stand_update = None, None
                self._next_start = round(now + DYNAMIC_FIRST_TRANSFER_S, 6)
                return out + self._dynamic_step()
            return out + self._double_support(now)
        if not self.walking:
            raise protocol.ProtocolError("op", f"no walk in progress to {command.op}", command.id)
        if command.op == "set":
            if command.duration is not None:
                protocol.check_half_step_duration(self.gait, command.duration, command.id)
            self.intensity = command.intensity if command.intensity is not None else self.intensity
            self.duration = command.duration if command.duration is not None else self.duration
            return [("walk", self._answer(command, now, intensity=self.intensity, duration=self.duration))]
        if command.op == "stop":
            self.stop_requested = True
            return [("walk", self._answer(command, now))]
        out = [("walk", self._answer(command, now))]
        if self.gait == "dynamic":
            closing = self._stand_dynamic(now)
            if closing is not None:  # the walk ends when that step has finished
                return out + closing
        # stand: everything ends now; the executor holds the posture it is in
        return out + self._cancel_all(now) + self._end("stopped", now)

    def _stand_dynamic(self, now: float) -> list[tuple[str, str]] | None:
        """A ``stand`` in the dynamic walk: the step issued last and not yet started becomes
        the closing step (see the module text); one due within :data:`STAND_UPDATE_MARGIN_S`
        goes on as after a ``stop``, the closing step after it; None when the stand must
        cancel everything (the first step not due yet: nothing moves)."""
        last = self._last_step
        if last is None:
            return None
        due = last["start"] < now + STAND_UPDATE_MARGIN_S  # (so is one that has started)
        if self.steps_completed == 0 and last["number"] == 1 and not due:
            return None
        self.stop_requested = True
        if self._pending.get(last["id"]) == CLOSING_ROLE:
            return []  # the closing step is on its way already
        if due:  # the update could come after its foot has lifted: it goes on, the closing step after it
            return []
        self._pending[last["id"]] = CLOSING_ROLE
        self._stand_update = last["id"]
        self._unanswered[last["id"]] = None
        update = {"v": protocol.PROTOCOL_VERSION, "op": "update", "id": last["id"], "intensity": 0.0}
        out = [("primitive", json.dumps(update))]
        if last["arms"] is not None:  # that step's arm swing never starts: the arms are where the one before left them
            arms_id, swung = last["arms"]
            self._pending.pop(arms_id, None)
            self._unanswered.pop(arms_id, None)
            self._arm_swings.pop(arms_id, None)
            self._arm_offset -= swung
            out.append(("primitive", json.dumps({"v": protocol.PROTOCOL_VERSION, "op": "cancel", "id": arms_id})))
        return out + self._arm_swing(f"arms{last['number']}-stand", None, last["duration"], last["start"])

    def _status(self, status: str, now: float, identifier: str | None = None, **fields) -> str:
        """A /walk_status text under ``identifier`` (default: the walk's id)."""
        return protocol.status_message(status, identifier or self.walk_id, now, steps_completed=self.steps_completed,
                                       **fields)  # fmt: skip

    def _answer(self, command: protocol.WalkCommand, now: float, **fields) -> str:
        """The ``accepted`` status of a set, stop or stand: under the command's own id (as
        its rejection would be), the walk's when it has none, with the walk it acts on."""
        return self._status("accepted", now, command.id, op=command.op, walk=self.walk_id, **fields)

    def _end(self, status: str, now: float, **fields) -> list[tuple[str, str]]:
        out = [("walk", self._status(status, now, steps_planned=self.steps_planned, **fields))]
        self.phase = "idle"
        self._pending.clear()
        self._unanswered.clear()
        self._stand_update = None
        return out

    def _cancel_all(self, now: float) -> list[tuple[str, str]]:
        """Cancel everything the executor runs. An arm swing cut short leaves the arms where
        its minimum-jerk path was at ``now`` (one not started: where they were), so the
        arm offset takes only the part of each swing done by then."""
        for start, duration, amount in self._arm_swings.values():
            done = 0.0 if start is None else float(Activation(start, duration, 1.0).evaluate(now)[0])
            self._arm_offset -= amount * (1.0 - done)
            self._arms_cut_short |= done < 1.0
        self._arm_swings.clear()
        return [("primitive", CANCEL_ALL)]

    def _abort(self, now: float, reason: str) -> list[tuple[str, str]]:
        """Everything the executor runs is cancelled and the walk ends ``aborted``."""
        return [*self._cancel_all(now), *self._end("aborted", now, reason=reason)]

    # ------------------------------------------------------------------ phases
    def _issue(self, role: str, primitive: str, side: str | None, intensity: float, duration: float,
               start: float | None = None):  # fmt: skip
        identifier = self._identifier(role)
        self._pending[identifier] = role
        self._unanswered[identifier] = None
        self._phase_ids.add(identifier)
        document = {"v": protocol.PROTOCOL_VERSION, "id": identifier, "primitive": primitive, "intensity": intensity,
                    "duration": round(duration, 4)}  # fmt: skip
        if side is not None:
            document["side"] = side
        if start is not None:
            document["start"] = round(start, 6)
        return ("primitive", json.dumps(document))

    def _identifier(self, role: str) -> str:
        """The id of the primitive command of ``role`` issued now: the walk's number keeps
        the ids of a walk apart from a former one of the same name (is_closing_step and
        issued_for_walk read this format)."""
        return f"{self.walk_id[:WALK_ID_CHARS]}.{self._walks}-{self.steps_completed}-{role}"

    def _enter(self, phase: str) -> None:
        self.phase = phase
        self._phase_ids = set()

    def _double_support(self, now: float) -> list[tuple[str, str]]:
        self._enter("double_support")
        swing, support = self.swing_side, other_side(self.swing_side)
        first = self.steps_completed == 0
        span = DOUBLE_SUPPORT_SHARE * self.duration
        out = [self._issue("transfer", "weight_transfer", support, 0.5 if first else 1.0, span)]
        if not first:
            out.append(self._issue("acceptance", "weight_acceptance", support, self.intensity, span))
            out.append(self._issue("support", "support_stretching", swing, self.intensity, span))
        if self.steps_completed == 1:
            out.append(self._inclination(span))
        return out

    def _inclination(self, span: float) -> tuple[str, str]:
        """The walk's trunk lean, over ``span`` s kept within :data:`INCLINATION_DURATION_RANGE_S`
        (the learned inclination's durations)."""
        low, high = INCLINATION_DURATION_RANGE_S
        return self._issue("inclination", "inclination", None, INCLINATION_INTENSITY, min(max(span, low), high))

    @property
    def _half_swing(self) -> float:
        """s: half of the single support (bending, then stretching)."""
        return (1.0 - DOUBLE_SUPPORT_SHARE) * self.duration / 2

    def _swing(self) -> list[tuple[str, str]]:
        self._enter("swing")
        self._stretching = False
        half = self._half_swing
        low, high = BENDING_DURATION_RANGE_S
        bending = min(max(half, low), high)
        intensity = max(self.intensity, MIN_BENDING_INTENSITY)
        out = [self._issue("bending", "leg_bending", self.swing_side, round(intensity, 4), bending)]
        return out + self._arm_swing("arms", other_side(self.swing_side), 2 * half)

    def _arm_swing(self, role: str, forward: str | None, duration: float, start: float | None = None):
        """The ``arm_swing`` (a list of at most one command) that swings the ``forward``
        side's arm forward by the step intensity and the other arm back, from where the
        arms are (after a cancel cut a swing short: to that extreme, from where it left
        them); ``forward`` None: back to the standing posture (nothing when they are
        there)."""
        forward_sign = 0.0 if forward is None else (1.0 if forward == "left" else -1.0)
        target = forward_sign * self.intensity + (0.0 if forward is None or self._arms_cut_short else self._arm_offset)
        self._arms_cut_short = self._arms_cut_short and forward is None
        change = min(max(target - self._arm_offset, -1.0), 1.0)
        side, intensity = ("left" if change > 0 else "right"), round(abs(change), 4)
        if intensity == 0.0:
            return []
        amount = intensity if side == "left" else -intensity
        self._arm_offset += amount
        command = self._issue(role, "arm_swing", side, intensity, duration, start)
        self._arm_swings[self._identifier(role)] = [start, duration, amount]
        return [command]

    def _closing(self) -> list[tuple[str, str]]:
        self._enter("closing")
        front, rear = other_side(self.swing_side), self.swing_side
        span = DOUBLE_SUPPORT_SHARE * self.duration
        return [
            self._issue("transfer", "weight_transfer", front, 0.5, span),
            self._issue("acceptance", "weight_acceptance", front, 0.5 * self.intensity, span),
            self._issue("support", "support_stretching", rear, 0.5 * self.intensity, span),
            *self._arm_swing("arms", None, span),
        ]

    def _dynamic_step(self, closing: bool = False) -> list[tuple[str, str]]:
        """The next dynamic step (and arm swing), timed where the one before ends;
        ``closing``: the walk's closing step (see the module text)."""
        start, side = self._next_start, self._dynamic_side(self._steps_issued)
        self._steps_issued += 1
        self._next_start = round(start + round(self.duration, 4), 6)  # from the start and duration as sent
        number = self._steps_issued
        role, intensity = (CLOSING_ROLE, 0.0) if closing else (f"step{number}", self.intensity)
        out = [self._issue(role, "dynamic_step", side, intensity, self.duration, start)]
        if self.learned_swing:
            lift_s = dynamic_single_support_s(self.duration) / 2
            out.append(self._issue(f"bending{number}", "leg_bending", side, DYNAMIC_BENDING_INTENSITY, lift_s, start))
        offset = self._arm_offset
        arms = self._arm_swing(f"arms{number}", None if closing else other_side(side), self.duration, start)
        swing = (self._identifier(f"arms{number}"), self._arm_offset - offset) if arms else None
        self._last_step = {"id": self._identifier(role), "number": number, "start": start,
                           "duration": round(self.duration, 4), "arms": swing}  # fmt: skip
        return out + arms

    def _dynamic_side(self, step: int) -> str:
        """The swing side of the dynamic walk's step number ``step`` (from 0)."""
        return self.first_swing if step % 2 == 0 else other_side(self.first_swing)

    def _more_steps_wanted(self) -> bool:
        return not self.stop_requested and (self.steps_planned is None or self._steps_issued < self.steps_planned)

    def _on_dynamic_status(self, role: str, kind: str, now: float) -> list[tuple[str, str]]:
        if role == CLOSING_ROLE:
            return self._end("stopped" if self.stop_requested else "finished", now) if kind == "finished" else []
        if not role.startswith("step"):
            return []
        if kind == "started":
            if self._more_steps_wanted():
                return self._dynamic_step()
            if CLOSING_ROLE not in self._pending.values():
                return self._dynamic_step(closing=True)
            return []
        if kind != "finished":
            return []
        side = self._dynamic_side(self.steps_completed)
        self.steps_completed += 1
        return [("walk", self._status("step", now, side=side))]

    def _half_step_done(self, now: float) -> list[tuple[str, str]]:
        self.steps_completed += 1
        out = [("walk", self._status("step", now, side=self.swing_side))]
        self.swing_side = other_side(self.swing_side)
        done = self.steps_planned is not None and self.steps_completed >= self.steps_planned
        return out + (self._closing() if done or self.stop_requested else self._double_support(now))

    # ------------------------------------------------------------------ events
    def on_status(self, status: dict, now: float) -> list[tuple[str, str]]:
        """Handle one /primitive_status document (already decoded; anyone may publish there,
        so documents of the wrong shape are ignored)."""
        identifier = status.get("id")
        if identifier is None and status.get("status") == "contact":
            feet = status.get("feet")
            return self._on_contact(feet, now) if isinstance(feet, list) else []
        if identifier is None and status.get("status") == "fallen":  # no new walk until the reset
            self.fallen = True
            return []
        if identifier is None and status.get("status") == "reset":  # the robot stands anew, arms down
            self.fallen = False
            self._arm_offset, self._arms_cut_short = 0.0, False
            self._arm_swings.clear()
            return []
        if not self.walking or not isinstance(identifier, str) or identifier not in self._pending:
            return []
        if status.get("op") == "cancel":  # the answer to a cancel: its aborted follows
            return []
        self._unanswered.pop(identifier, None)  # any status of a command answers it
        kind = status.get("status")
        swing = self._arm_swings.get(identifier)
        start = status.get("start")
        if swing is not None and kind == "accepted" and swing[0] is None and type(start) in (int, float):
            swing[0] = float(start)  # (the quasi-static walk's arm swings start when the executor takes them)
        if swing is not None and kind == "finished":
            del self._arm_swings[identifier]
        if kind == "rejected" and identifier == self._stand_update:  # too late to make it the closing step
            self._stand_update = None
            return [*self._cancel_all(now), *self._end("stopped", now)]
        if kind in ("rejected", "aborted"):
            detail = " ".join(str(part) for part in (status.get("field"), status.get("reason")) if part)
            reason = f"{identifier} {kind}: {detail}" if detail else f"{identifier} {kind}"
            if status.get("reason") in (protocol.FELL, protocol.FALLEN_REASON):  # (not one primitive's doing)
                reason, self.fallen = protocol.FELL, True  # (no new walk until the reset, as after ``fallen``)
            return self._abort(now, reason)
        if identifier == self._stand_update and kind == "accepted" and status.get("op") == "update":
            self._stand_update = None  # it is the closing step now
        if self.gait == "dynamic":
            role = self._pending[identifier] if kind != "finished" else self._pending.pop(identifier)
            return self._on_dynamic_status(role, kind, now)
        if kind != "finished":
            return []
        role = self._pending.pop(identifier)
        self._phase_ids.discard(identifier)
        if self.phase == "double_support" and role == "transfer":
            return self._swing()
        if self.phase == "swing" and role == "bending":
            self._stretching = True
            return [self._issue("stretching", "leg_stretching", self.swing_side, self.intensity, self._half_swing)]
        if self.phase == "swing" and role == "stretching":
            return self._half_step_done(now)
        if self.phase == "closing" and not self._phase_ids:
            return self._end("stopped" if self.stop_requested else "finished", now)
        return []

    def check_answers(self, now: float) -> list[tuple[str, str]]:
        """Call now and then (the node: every :data:`ANSWER_CHECK_PERIOD_S`): a primitive
        command that the executor has not answered :data:`ANSWER_TIMEOUT_S` after it was
        first checked was lost; the walk is aborted rather than left waiting for ever."""
        for identifier, since in list(self._unanswered.items()):
            if since is None:
                self._unanswered[identifier] = now
            elif now - since > ANSWER_TIMEOUT_S:
                reason = f"the executor did not answer {identifier} within {ANSWER_TIMEOUT_S:g} s"
                return self._abort(now, reason)
        return []

    def _on_contact(self, feet: list[str], now: float) -> list[tuple[str, str]]:
        """Touchdown of the swing foot while it stretches ends the swing."""
        if self.phase == "swing" and self._stretching and self.swing_side in feet:
            self._stretching = False
            return self._half_step_done(now)
        return []
