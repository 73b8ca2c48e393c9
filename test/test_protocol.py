"""The JSON protocol and the walk planner, without ROS: every rejection names its field,
valid documents parse to what they say, and the planner issues the walk's phases in order."""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from humanoid_primitives.core import protocol
from humanoid_primitives.core.planner import CANCEL_ALL, WalkPlanner


def test_a_start_command_parses_with_defaults():
    command = protocol.parse_primitive_command('{"v": 1, "id": "c1", "primitive": "arm_swing", "intensity": 0.5}')
    assert command == protocol.StartCommand("c1", "arm_swing", None, 0.5, None, None)


def test_schedule_update_and_cancel_parse():
    schedule = protocol.parse_primitive_command(json.dumps({"v": 1, "op": "schedule", "commands": [
        {"id": "a", "primitive": "leg_bending", "side": "left", "intensity": 0.5, "start": 1.0},
        {"id": "b", "primitive": "inclination", "intensity": 0.3, "duration": 0.8}]}))  # fmt: skip
    assert [c.id for c in schedule.commands] == ["a", "b"]
    assert schedule.commands[0].start == 1.0
    update = protocol.parse_primitive_command('{"v": 1, "op": "update", "id": "a", "duration": 0.7}')
    assert update == protocol.UpdateCommand("a", None, 0.7)
    assert protocol.parse_primitive_command('{"v": 1, "op": "cancel", "all": true}') == protocol.CancelCommand(None)


@pytest.mark.parametrize(
    "text, field",
    [
        ('{"v": 1, "op": "schedule", "commands": [{"id": "a", "primitive": "x", "intensity": 2}]}',
         "commands[0].intensity"),
        ('{"v": 1, "op": "schedule", "commands": [{"id": "a", "primitive": "x", "intensity": 0.1},'
         ' {"id": "a", "primitive": "x", "intensity": 0.1}]}', "commands"),
        ('{"v": 1, "op": "update", "id": "a"}', "intensity"),
        ('{"v": 1, "op": "cancel", "id": "a", "all": true}', "all"),
        ('{"v": 1, "id": "bad id!", "primitive": "x", "intensity": 0.1}', "id"),
        ('{"v": 1, "id": "a", "primitive": "x", "intensity": true}', "intensity"),
        ('{"v": 1, "id": "a", "primitive": "x", "intensity": 0.5, "duration": 0}', "duration"),
        ('{"v": 1, "id": "a", "primitive": "x", "intensity": 0.5, "side": "middle"}', "side"),
        ('{"v": true, "id": "a", "primitive": "x", "intensity": 0.5}', "v"),
        ("[1, 2]", ""),
        ('"text"', ""),
        (b"\xff\xfe", ""),
    ],
)  # fmt: skip
def test_rejections_name_the_field(text, field):
    assert rejected_field(protocol.parse_primitive_command, text) == field


def rejected_field(parse, text) -> str:
    """The field the ProtocolError of ``parse(text)`` names (it must raise one)."""
    with pytest.raises(protocol.ProtocolError) as caught:
        parse(text)
    return caught.value.field


def test_the_rejection_status_carries_the_id_when_it_could_be_read():
    with pytest.raises(protocol.ProtocolError) as caught:
        protocol.parse_primitive_command('{"v": 1, "id": "c7", "primitive": "x", "intensity": 3}')
    status = json.loads(protocol.rejection(caught.value, 1.5))
    assert status == {"v": 1, "id": "c7", "status": "rejected", "t": 1.5, "field": "intensity",
                      "reason": "must be in [0, 1], got 3"}  # fmt: skip


@pytest.mark.parametrize(
    "text, identifier, field",
    [
        ('{"v": 1, "op": "walk", "id": "b15", "steps": 4, "intensity": NaN}', "b15", "intensity"),
        ('{"v": 1, "id": "p10", "primitive": "x", "intensity": 0.5, "start": 1e7}', "p10", "start"),
        ('{"v": 1, "id": "b25", "steps": 4, "steps": 5}', "b25", "steps"),
        ('{"v": 1, "op": "schedule", "commands": [{"id": "a", "start": Infinity}]}', None, "commands[0].start"),
        ('{"v": 1, "id": "b3", "x": 12345678901234567}', "b3", "x"),
        ('{"v": 1.0, "id": "b4", "op": "walk"}', "b4", "v"),
        ('{"v": 1, "id": "b5", "op": ', None, ""),
    ],
)
def test_the_decoders_rejections_name_the_command_and_the_field(text, identifier, field):
    """NaN, numbers out of range and duplicate keys are refused while parsing; the
    rejection still names the command (a client matches it by its id) and the field."""
    with pytest.raises(protocol.ProtocolError) as caught:
        protocol.decode(text)
    assert (caught.value.id, caught.value.field) == (identifier, field)


@pytest.mark.parametrize(
    "text, field",
    [
        ('{"v": 1, "op": "walk", "steps": 0}', "steps"),
        ('{"v": 1, "op": "walk", "steps": 2.5}', "steps"),
        ('{"v": 1, "op": "walk", "intensity": 0}', "intensity"),
        ('{"v": 1, "op": "walk", "duration": 0.2}', "duration"),
        ('{"v": 1, "op": "set"}', "intensity"),
        ('{"v": 1, "op": "stop", "steps": 3}', "steps"),
        ('{"v": 1, "op": "run"}', "op"),
        ('{"v": 1, "op": "walk", "gait": "run"}', "gait"),
        ('{"v": 1, "op": "walk", "gait": "dynamic", "duration": 2.5}', "duration"),
        ('{"v": 1, "op": "walk", "gait": "dynamic", "duration": 1.6}', "duration"),  # fell at 1.55-1.95 s
        ('{"v": 1, "op": "set", "gait": "dynamic"}', "gait"),
    ],
)
def test_walk_command_rejections_name_the_field(text, field):
    assert rejected_field(protocol.parse_walk_command, text) == field


# Generated malformed documents: valid JSON objects with at least one wrong field, and raw text.
# Values no field accepts: negative or huge numbers, non-id text, containers, null, booleans.
_bad_values = st.one_of(
    st.none(), st.booleans(), st.lists(st.integers(), max_size=3), st.dictionaries(st.text(max_size=3), st.none()),
    st.text(max_size=8).filter(lambda s: not protocol.ID_PATTERN.fullmatch(s)),
    st.floats(allow_nan=False, allow_infinity=False).filter(lambda x: x < 0 or x > 1e7),
    st.integers(min_value=-(10**12), max_value=10**12).filter(lambda x: x < 0 or x > 10**7),
)  # fmt: skip
_field_names = st.sampled_from(["intensity", "duration", "start", "id", "primitive", "side", "op", "v", "extra"])


@st.composite
def malformed_primitive_command(draw):
    document = {"v": 1, "id": "f1", "primitive": "arm_swing", "side": "left", "intensity": 0.5}
    name = draw(_field_names)
    value = draw(_bad_values)
    if name == "side" and isinstance(value, str):
        value = value + "\u00e9"  # never a side
    if name == "primitive" and isinstance(value, str):
        value = [value]  # unknown names are the executor's to refuse (it knows the library)
    document[name] = value
    return json.dumps(document)


def raw_text():
    return st.one_of(
        st.text(max_size=200),
        st.binary(max_size=100).map(lambda b: b.decode("latin-1")),
        st.integers(5, 40).map(lambda n: "[" * n + "]" * n),
        st.sampled_from(["NaN", '{"v": 1, "x": -Infinity}', '{"v": 1, "v": 1}', "1" * 50, "{}", "null"]),
    )


MALFORMED_PRIMITIVE = st.one_of(malformed_primitive_command(), raw_text())


@st.composite
def malformed_walk_command(draw):
    document = {"v": 1, "op": "walk", "steps": 2}
    name = draw(st.sampled_from(["steps", "intensity", "duration", "op", "v", "extra"]))
    value = draw(_bad_values)
    document[name] = -1 if name == "steps" and value is None else value  # steps null: walk until stopped
    return json.dumps(document)


MALFORMED_WALK = st.one_of(malformed_walk_command(), raw_text())


@settings(max_examples=500, deadline=None)
@given(MALFORMED_PRIMITIVE)
def test_generated_malformed_primitive_commands_are_rejected(text):
    with pytest.raises(protocol.ProtocolError):
        protocol.parse_primitive_command(text)


@settings(max_examples=300, deadline=None)
@given(MALFORMED_WALK)
def test_generated_malformed_walk_commands_are_rejected(text):
    with pytest.raises(protocol.ProtocolError):
        protocol.parse_walk_command(text)


def statuses(outgoing, topic):
    return [json.loads(text) for kind, text in outgoing if kind == topic]


def finish(planner, outgoing, role, t):
    """Report the primitive of ``role`` among ``outgoing`` finished."""
    identifier = next(c["id"] for c in statuses(outgoing, "primitive") if c["id"].endswith(role))
    return planner.on_status({"id": identifier, "status": "finished"}, t)


def test_the_planner_issues_the_phases_of_a_walk_in_order():
    planner = WalkPlanner("left")
    out = planner.command('{"v": 1, "op": "walk", "gait": "static", "id": "w", "steps": 2, "duration": 2.5}', 0.0)
    assert [s["status"] for s in statuses(out, "walk")] == ["accepted", "started"]
    first = statuses(out, "primitive")
    assert [(c["primitive"], c["side"], c["intensity"]) for c in first] == [("weight_transfer", "right", 0.5)]
    out = finish(planner, out, "transfer", 1.2)
    assert {c["primitive"] for c in statuses(out, "primitive")} == {"leg_bending", "arm_swing"}
    arms = next(c for c in statuses(out, "primitive") if c["primitive"] == "arm_swing")
    assert (arms["side"], arms["intensity"]) == ("right", 1.0), "the right arm forward by the step intensity"
    bending = next(c for c in statuses(out, "primitive") if c["primitive"] == "leg_bending")
    assert bending["side"] == "left" and 0.4 <= bending["duration"] <= 0.9
    out = finish(planner, out, "bending", 1.6)
    assert [c["primitive"] for c in statuses(out, "primitive")] == ["leg_stretching"]
    # touchdown of the swing foot ends the half-step before stretching finishes
    out = planner.on_status({"id": None, "status": "contact", "feet": ["left", "right"]}, 1.9)
    assert [s["status"] for s in statuses(out, "walk")] == ["step"]
    second = {c["primitive"]: c for c in statuses(out, "primitive")}
    assert second["weight_transfer"]["side"] == "left" and second["weight_transfer"]["intensity"] == 1.0
    assert {"weight_acceptance", "support_stretching", "inclination"} <= set(second)
    planner.command('{"v": 1, "op": "set", "intensity": 0.5}', 2.0)
    out = finish(planner, out, "transfer", 3.0)
    arms = next(c for c in statuses(out, "primitive") if c["primitive"] == "arm_swing")
    assert (arms["side"], arms["intensity"]) == ("left", 0.5), "the left arm forward by the new step intensity"
    out = finish(planner, out, "bending", 3.4)
    out = finish(planner, out, "stretching", 3.8)  # no touchdown: stretching's end ends the swing
    assert [s["status"] for s in statuses(out, "walk")] == ["step"]
    closing = statuses(out, "primitive")
    assert {c["primitive"] for c in closing} == {"weight_transfer", "weight_acceptance", "support_stretching",
                                                 "arm_swing"}  # fmt: skip
    arms = next(c for c in closing if c["primitive"] == "arm_swing")
    assert (arms["side"], arms["intensity"]) == ("left", 0.5), "the arms come back to the standing posture"
    assert finish(planner, out, "transfer", 5.0) == [] and finish(planner, out, "acceptance", 5.0) == []
    assert finish(planner, out, "arms", 5.0) == []
    out = planner.on_status({"id": next(c["id"] for c in closing if c["id"].endswith("support")),
                             "status": "finished"}, 5.0)  # fmt: skip
    end = statuses(out, "walk")[-1]
    assert end["status"] == "finished" and end["steps_completed"] == 2 and not planner.walking


def test_the_planner_aborts_on_a_rejected_primitive_and_refuses_a_second_walk():
    planner = WalkPlanner()
    out = planner.command('{"v": 1, "op": "walk", "gait": "static"}', 0.0)
    second = statuses(planner.command('{"v": 1, "op": "walk", "gait": "static"}', 0.1), "walk")
    assert second[0]["status"] == "rejected" and second[0]["field"] == "op"
    assert second[0]["reason"] == "walk walk1 is in progress: set, stop or stand"
    again = statuses(planner.command('{"v": 1, "op": "walk", "id": "walk1"}', 0.1), "walk")[0]
    assert again["id"] == "walk1" and "sent again with its id, is refused; the walk goes on" in again["reason"]
    identifier = statuses(out, "primitive")[0]["id"]
    out = planner.on_status({"id": identifier, "status": "rejected", "field": "x", "reason": "y"}, 0.2)
    assert statuses(out, "walk")[-1]["status"] == "aborted"
    assert statuses(out, "primitive") == [{"v": 1, "op": "cancel", "all": True}]
    assert statuses(planner.command('{"v": 1, "op": "stop"}', 0.3), "walk")[0]["status"] == "rejected"


def test_the_planner_refuses_a_walk_while_no_executor_listens():
    planner = WalkPlanner()
    walk = '{"v": 1, "op": "walk", "gait": "static", "id": "w"}'
    out = planner.command(walk, 0.0, ready=False)
    assert statuses(out, "primitive") == [], "no command goes out to be lost"
    (rejection,) = statuses(out, "walk")
    assert rejection["status"] == "rejected" and rejection["id"] == "w" and rejection["field"] == "op"
    assert "executor" in rejection["reason"] and not planner.walking
    assert statuses(planner.command(walk, 0.5), "walk")[0]["status"] == "accepted"


def test_after_a_fall_the_planner_names_it_and_refuses_a_walk_until_a_reset():
    planner = WalkPlanner()
    walk = '{"v": 1, "op": "walk", "gait": "static", "id": "w"}'
    identifier = statuses(planner.command(walk, 0.0), "primitive")[0]["id"]
    assert planner.on_status({"v": 1, "id": None, "status": "fallen", "pelvis_height_m": 0.4}, 1.0) == []
    out = planner.on_status({"v": 1, "id": identifier, "status": "aborted", "reason": protocol.FELL}, 1.0)
    end = statuses(out, "walk")[-1]
    assert end["status"] == "aborted" and end["reason"] == "the robot fell", end
    (refused,) = statuses(planner.command(walk.replace('"w"', '"w2"'), 2.0), "walk")
    assert refused["status"] == "rejected" and refused["id"] == "w2" and refused["field"] == "op"
    assert refused["reason"] == protocol.FALLEN_REASON and "/simulator/reset" in refused["reason"]
    planner.on_status({"v": 1, "id": None, "status": "reset"}, 0.0)
    out = planner.command(walk.replace('"w"', '"w3"'), 0.5)
    assert statuses(out, "walk")[0]["status"] == "accepted"
    # the executor refuses the walk's first primitive for a fall the planner did not hear of: the same end
    rejection = {"v": 1, "id": statuses(out, "primitive")[0]["id"], "status": "rejected", "field": "primitive",
                 "reason": protocol.FALLEN_REASON}  # fmt: skip
    end = statuses(planner.on_status(rejection, 0.6), "walk")[-1]
    assert end["status"] == "aborted" and end["reason"] == "the robot fell", end
    (refused,) = statuses(planner.command(walk.replace('"w"', '"w4"'), 0.7), "walk")
    assert refused["status"] == "rejected", "remembered: no walk until the reset"


def test_the_planner_aborts_a_walk_whose_command_the_executor_never_answers():
    from humanoid_primitives.core.planner import ANSWER_TIMEOUT_S

    planner = WalkPlanner()
    first = statuses(planner.command('{"v": 1, "op": "walk", "gait": "static", "id": "w"}', 0.0), "primitive")[0]
    assert planner.check_answers(0.1) == []  # first checked now
    planner.on_status({"id": first["id"], "status": "accepted"}, 0.2)
    assert planner.check_answers(0.2 + 2 * ANSWER_TIMEOUT_S) == [], "an answered command is no loss"
    out = finish(planner, [("primitive", json.dumps(first))], "transfer", 3.0)  # the swing's commands
    assert planner.check_answers(3.1) == []
    out = planner.check_answers(3.1 + ANSWER_TIMEOUT_S + 0.01)
    end = statuses(out, "walk")[-1]
    assert end["status"] == "aborted" and "did not answer" in end["reason"] and not planner.walking
    assert statuses(out, "primitive") == [{"v": 1, "op": "cancel", "all": True}]


def test_the_planner_ignores_statuses_of_the_wrong_shape():
    planner = WalkPlanner()
    planner.command('{"v": 1, "op": "walk", "gait": "static", "id": "w"}', 0.0)
    for status in (
        {"id": ["w"], "status": "finished"},
        {"id": {"a": 1}, "status": "aborted"},
        {"id": None, "status": "contact", "feet": 5},
        {"id": None, "status": "contact", "feet": None},
    ):
        assert planner.on_status(status, 0.1) == []
    assert planner.walking


def test_a_new_walk_of_the_same_name_gets_new_primitive_ids():
    planner = WalkPlanner()
    first = statuses(planner.command('{"v": 1, "op": "walk", "gait": "static", "id": "w"}', 0.0), "primitive")
    planner.command('{"v": 1, "op": "stand"}', 0.1)
    second = statuses(planner.command('{"v": 1, "op": "walk", "gait": "static", "id": "w"}', 0.2), "primitive")
    assert {c["id"] for c in first}.isdisjoint({c["id"] for c in second})
    assert planner.on_status({"id": first[0]["id"], "status": "aborted", "reason": "cancelled (all)"}, 0.3) == []
    assert planner.walking


def test_the_planner_issues_a_dynamic_walk_one_timed_step_ahead():
    planner = WalkPlanner("left")
    out = planner.command('{"v": 1, "op": "walk", "id": "w", "steps": 3, "gait": "dynamic", "duration": 1.0}', 10.0)
    assert statuses(out, "walk")[0]["gait"] == "dynamic"
    first = {c["primitive"]: c for c in statuses(out, "primitive")}
    assert set(first) == {"dynamic_step", "arm_swing"}
    step = first["dynamic_step"]
    assert (step["side"], step["start"], step["duration"], step["intensity"]) == ("left", 11.0, 1.0, 1.0)

    def report(command, kind, t):
        return planner.on_status({"id": command["id"], "status": kind}, t)

    def next_step(out):
        return next(c for c in statuses(out, "primitive") if c["primitive"] == "dynamic_step")

    out = report(step, "started", 11.0)
    second = next_step(out)
    assert (second["side"], second["start"]) == ("right", 12.0), "issued when the one before starts"
    planner.command('{"v": 1, "op": "set", "intensity": 0.5, "duration": 1.2}', 11.5)
    out = report(step, "finished", 12.0)
    assert [(s["status"], s["side"], s["steps_completed"]) for s in statuses(out, "walk")] == [("step", "left", 1)]
    third = next_step(report(second, "started", 12.0))
    assert (third["side"], third["start"], third["intensity"], third["duration"]) == ("left", 13.0, 0.5, 1.2)
    closing = {c["primitive"]: c for c in statuses(report(third, "started", 13.0), "primitive")}
    step = closing["dynamic_step"]
    assert (step["side"], step["start"], step["intensity"]) == ("right", 14.2, 0.0), "three steps, then the closing"
    assert step["id"].endswith("closing") and (closing["arm_swing"]["side"], closing["arm_swing"]["intensity"]) == (
        "left", 0.5), "the arms: from the right one half forward back to standing"  # fmt: skip
    report(second, "finished", 13.0)
    out = report(third, "finished", 14.2)
    assert [s["status"] for s in statuses(out, "walk")] == ["step"] and planner.walking
    out = report(step, "finished", 15.4)
    assert [(s["status"], s["steps_completed"]) for s in statuses(out, "walk")] == [("finished", 3)]
    assert not planner.walking


def test_set_stop_and_stand_are_answered_under_their_own_ids():
    """As their rejections are: a client waits for the answer to its own command id."""
    planner = WalkPlanner("left")
    planner.command('{"v": 1, "op": "walk", "id": "w", "gait": "dynamic"}', 0.0)
    for text, identifier in (('{"v": 1, "op": "set", "id": "s2", "intensity": 0.9}', "s2"),
                             ('{"v": 1, "op": "set", "intensity": 0.8}', "w"),
                             ('{"v": 1, "op": "set", "id": "s3", "duration": 0.5}', "s3"),
                             ('{"v": 1, "op": "stop", "id": "halt"}', "halt")):  # fmt: skip
        answer = statuses(planner.command(text, 0.5), "walk")[0]
        assert answer["id"] == identifier
        if answer["status"] == "accepted":
            assert answer["walk"] == "w" and answer["op"] == json.loads(text)["op"]
        else:
            assert answer["field"] == "duration" and "the dynamic gait takes [0.9, 1.5]" in answer["reason"]


def test_a_reset_brings_the_arm_swings_back_to_the_standing_posture():
    """The executor's ``reset`` (the simulation went back in time, the robot stands anew):
    the next walk's first arm swing goes by the step intensity from standing, not from
    where an aborted walk's cancel left the arms."""
    planner = WalkPlanner("left")
    step = statuses(planner.command('{"v": 1, "op": "walk", "id": "w1", "gait": "dynamic"}', 0.0), "primitive")[0]
    planner.on_status({"id": step["id"], "status": "started"}, 1.0)
    planner.on_status({"id": step["id"], "status": "aborted", "reason": "the simulation was reset"}, 1.5)
    assert planner.on_status({"v": 1, "id": None, "status": "reset", "t": 0.0}, 0.0) == []
    first = {
        c["primitive"]: c for c in statuses(planner.command('{"v": 1, "op": "walk", "id": "w2"}', 1.0), "primitive")
    }
    assert (first["arm_swing"]["side"], first["arm_swing"]["intensity"]) == ("right", 1.0)


def test_a_dynamic_walk_stops_after_the_step_already_issued():
    planner = WalkPlanner("left")
    step = statuses(planner.command('{"v": 1, "op": "walk", "gait": "dynamic"}', 0.0), "primitive")[0]
    second = statuses(planner.on_status({"id": step["id"], "status": "started"}, 1.0), "primitive")[0]
    rejected = statuses(planner.command('{"v": 1, "op": "set", "duration": 2.5}', 1.1), "walk")[0]
    assert rejected["status"] == "rejected" and rejected["field"] == "duration", "out of the dynamic gait's range"
    assert statuses(planner.command('{"v": 1, "op": "stop"}', 1.2), "walk")[0]["status"] == "accepted"
    closing = statuses(planner.on_status({"id": second["id"], "status": "started"}, 2.0), "primitive")[0]
    assert closing["id"].endswith("closing") and closing["intensity"] == 0.0
    planner.on_status({"id": step["id"], "status": "finished"}, 2.0)
    planner.on_status({"id": second["id"], "status": "finished"}, 3.0)
    out = planner.on_status({"id": closing["id"], "status": "finished"}, 4.0)
    end = statuses(out, "walk")[-1]
    assert end["status"] == "stopped" and end["steps_completed"] == 2 and not planner.walking


def test_a_dynamic_stand_makes_the_step_already_issued_the_closing_one():
    """A body at 0.3 m/s cannot stop dead: the step issued and not started becomes the
    closing step, its arm swing one back to standing; the walk ends when it has finished."""
    planner = WalkPlanner("left")
    first = statuses(planner.command('{"v": 1, "op": "walk", "gait": "dynamic"}', 0.0), "primitive")
    step = first[0]
    issued = {c["primitive"]: c for c in statuses(planner.on_status({"id": step["id"], "status": "started"}, 1.0),
                                                  "primitive")}  # fmt: skip
    second, arms = issued["dynamic_step"], issued["arm_swing"]
    out = planner.command('{"v": 1, "op": "stand"}', 1.5)
    assert [s["status"] for s in statuses(out, "walk")] == ["accepted"] and planner.walking
    sent = statuses(out, "primitive")
    assert sent[0] == {"v": 1, "op": "update", "id": second["id"], "intensity": 0.0}
    assert sent[1] == {"v": 1, "op": "cancel", "id": arms["id"]}
    back = sent[2]  # the first step's swing left the right arm forward: it comes back over the second step's time
    assert (back["primitive"], back["side"], back["intensity"], back["start"]) == ("arm_swing", "left", 1.0, 2.0)
    assert planner.on_status({"id": second["id"], "status": "accepted", "op": "update"}, 1.5) == []
    assert planner.on_status({"id": arms["id"], "status": "aborted", "reason": "cancelled"}, 1.5) == []
    assert statuses(planner.on_status({"id": second["id"], "status": "started"}, 2.0), "primitive") == []
    planner.on_status({"id": step["id"], "status": "finished"}, 2.0)
    end = statuses(planner.on_status({"id": second["id"], "status": "finished"}, 3.0), "walk")[-1]
    assert end["status"] == "stopped" and end["steps_completed"] == 1 and not planner.walking


def test_a_dynamic_stand_cancels_everything_before_the_first_step_or_when_refused():
    planner = WalkPlanner("left")
    planner.command('{"v": 1, "op": "walk", "gait": "dynamic"}', 0.0)
    out = planner.command('{"v": 1, "op": "stand"}', 0.5)  # the first step has not started: nothing moves yet
    assert ("primitive", CANCEL_ALL) in out and statuses(out, "walk")[-1]["status"] == "stopped"
    step = statuses(planner.command('{"v": 1, "op": "walk", "gait": "dynamic"}', 2.0), "primitive")[0]
    second = statuses(planner.on_status({"id": step["id"], "status": "started"}, 3.0), "primitive")[0]
    assert statuses(planner.command('{"v": 1, "op": "stand"}', 3.5), "primitive")[0]["op"] == "update"
    out = planner.on_status({"id": second["id"], "status": "rejected", "field": "id", "reason": "has lifted"}, 3.5)
    assert ("primitive", CANCEL_ALL) in out, "refused: everything stops as it is"
    assert statuses(out, "walk")[-1]["status"] == "stopped" and not planner.walking


def test_a_dynamic_stand_lets_a_step_due_now_run_and_closes_after_it():
    """Through the graph an update sent as a step starts could come after its foot has
    lifted (and be refused): a step due within the margin goes on, as after a stop."""
    planner = WalkPlanner("left")
    step = statuses(planner.command('{"v": 1, "op": "walk", "gait": "dynamic"}', 0.0), "primitive")[0]
    second = statuses(planner.on_status({"id": step["id"], "status": "started"}, 1.0), "primitive")[0]
    assert second["start"] == 2.0
    out = planner.command('{"v": 1, "op": "stand"}', 1.95)
    assert statuses(out, "primitive") == [] and planner.walking, "nothing changes: the second step is due"
    closing = statuses(planner.on_status({"id": second["id"], "status": "started"}, 2.0), "primitive")[0]
    assert closing["id"].endswith("closing") and closing["intensity"] == 0.0 and closing["start"] == 3.0
    planner.on_status({"id": step["id"], "status": "finished"}, 2.0)
    planner.on_status({"id": second["id"], "status": "finished"}, 3.0)
    end = statuses(planner.on_status({"id": closing["id"], "status": "finished"}, 4.0), "walk")[-1]
    assert end["status"] == "stopped" and end["steps_completed"] == 2


def test_with_learned_swing_each_dynamic_step_comes_with_the_learned_bending():
    planner = WalkPlanner("right", learned_swing=True)
    out = planner.command('{"v": 1, "op": "walk", "gait": "dynamic", "duration": 1.1}', 0.0)
    commands = {c["primitive"]: c for c in statuses(out, "primitive")}
    bending, step = commands["leg_bending"], commands["dynamic_step"]
    assert (bending["side"], bending["start"], bending["duration"]) == ("right", step["start"], 0.4)
    with pytest.raises(ValueError, match="learned_swing"):
        WalkPlanner(learned_swing="yes")


def test_dynamic_steps_follow_each_other_as_sent_whatever_the_rounding():
    planner = WalkPlanner()
    first = statuses(planner.command('{"v": 1, "op": "walk", "gait": "dynamic", "duration": 0.95555}', 0.1234567),
                     "primitive")[0]  # fmt: skip
    second = statuses(planner.on_status({"id": first["id"], "status": "started"}, 1.2), "primitive")[0]
    assert second["start"] == round(first["start"] + first["duration"], 6)


def test_a_walk_too_slow_for_the_default_gait_is_told_which_gait_takes_it():
    with pytest.raises(protocol.ProtocolError) as caught:
        protocol.parse_walk_command('{"v": 1, "op": "walk", "duration": 2.5}')
    assert caught.value.field == "duration" and '"gait": "static" takes [2.5, 15]' in caught.value.reason


def test_a_push_parses():
    push = protocol.parse_push_command('{"v": 1, "force": [0, 100.5, -3], "duration": 0.1}')
    assert push == protocol.PushCommand((0.0, 100.5, -3.0), 0.1)


@pytest.mark.parametrize(
    "text, field",
    [
        ('{"v": 1, "force": [0, 100], "duration": 0.1}', "force"),
        ('{"v": 1, "force": [0, 1e4, 0], "duration": 0.1}', "force"),
        ('{"v": 1, "force": [0, true, 0], "duration": 0.1}', "force"),
        ('{"v": 1, "force": "100", "duration": 0.1}', "force"),
        ('{"v": 1, "force": [0, 100, 0]}', "duration"),
        ('{"v": 1, "force": [0, 100, 0], "duration": 0}', "duration"),
        ('{"v": 1, "force": [0, 100, 0], "duration": 60}', "duration"),
        ('{"v": 1, "force": [0, 100, 0], "duration": 0.1, "at": 3}', "at"),
        ('{"force": [0, 100, 0], "duration": 0.1}', "v"),
    ],
)
def test_push_rejections_name_the_field(text, field):
    assert rejected_field(protocol.parse_push_command, text) == field


@st.composite
def malformed_push(draw):
    document = {"v": 1, "force": [0.0, 100.0, 0.0], "duration": 0.1}
    name = draw(st.sampled_from(["force", "duration", "v", "extra"]))
    value = draw(_bad_values)
    if name == "force" and isinstance(value, list) and len(value) == 3:
        value = [*value, 0]  # three numbers may be a good force
    document[name] = value
    return json.dumps(document)


@settings(max_examples=300, deadline=None)
@given(st.one_of(malformed_push(), raw_text()))
def test_generated_malformed_pushes_are_rejected(text):
    with pytest.raises(protocol.ProtocolError):
        protocol.parse_push_command(text)


def test_an_abort_mid_arm_swing_leaves_the_arms_where_its_path_was():
    """An aborted walk cancels its arm swing mid-way: the executor holds the arms where the
    swing's minimum-jerk path was, so the next walk's closing swing brings them back from
    there (not from where the whole swing would have taken them)."""
    planner = WalkPlanner("left")
    step = statuses(planner.command('{"v": 1, "op": "walk", "id": "w1", "gait": "dynamic"}', 0.0), "primitive")[0]
    arms = next(c for c in statuses(planner.on_status({"id": step["id"], "status": "started"}, 1.0), "primitive")
                if c["primitive"] == "arm_swing")  # fmt: skip
    assert (arms["side"], arms["intensity"], arms["start"], arms["duration"]) == ("left", 1.0, 2.0, 1.0)
    out = planner.on_status({"id": step["id"], "status": "aborted", "reason": "landed off"}, 2.5)
    assert ("primitive", CANCEL_ALL) in out and statuses(out, "walk")[-1]["status"] == "aborted"
    # the first step's swing (the right arm forward, 1.0 to 2.0 s) was done, the second's
    # (back to standing, from 2.0 s) half-way (s(0.5) = 0.5): the right arm half forward
    walk = '{"v": 1, "op": "walk", "id": "w2", "gait": "dynamic", "steps": 1}'
    first = {c["primitive"]: c for c in statuses(planner.command(walk, 10.0), "primitive")}
    assert (first["arm_swing"]["side"], first["arm_swing"]["intensity"]) == ("right", 0.5), (
        "the first step's swing: to the right arm's extreme from half-way"
    )
    started = planner.on_status({"id": first["dynamic_step"]["id"], "status": "started"}, 11.0)
    closing = {c["primitive"]: c for c in statuses(started, "primitive")}
    assert closing["dynamic_step"]["intensity"] == 0.0
    assert (closing["arm_swing"]["side"], closing["arm_swing"]["intensity"]) == ("left", 1.0), "back to standing"


def test_arm_swings_of_walks_never_cancelled_are_as_they_were():
    """Only a cancel that cut a swing short changes the next walk's first arm swing: after
    a walk whose ``set``s left the arms off standing (the closing swing is at most 1) the
    next walk swings by the step intensity from there, as before."""
    planner = WalkPlanner("left")
    out = planner.command('{"v": 1, "op": "walk", "id": "a", "gait": "dynamic", "steps": 3}', 0.0)
    issued = statuses(out, "primitive")
    planner.command('{"v": 1, "op": "set", "intensity": 0.3}', 0.5)
    swings = [c for c in issued if c["primitive"] == "arm_swing"]
    for k, t in enumerate((1.0, 2.0, 3.0)):
        if k == 1:
            planner.command('{"v": 1, "op": "set", "intensity": 1.0}', 1.5)
        step = next(c for c in issued if c["primitive"] == "dynamic_step" and c["start"] == t)
        issued = statuses(planner.on_status({"id": step["id"], "status": "started"}, t), "primitive")
        swings += [c for c in issued if c["primitive"] == "arm_swing"]
        planner.on_status({"id": step["id"], "status": "finished"}, t + 1.0)
    signed = [(1 if c["side"] == "left" else -1) * c["intensity"] for c in swings]
    assert signed == [-1.0, 0.3, -1.0, 1.0], "the closing swing is capped at 1: the arms end 0.7 off standing"
    closing = next(c for c in issued if c["primitive"] == "dynamic_step")
    end = statuses(planner.on_status({"id": closing["id"], "status": "finished"}, 5.0), "walk")[-1]
    assert end["status"] == "finished"
    first = statuses(planner.command('{"v": 1, "op": "walk", "id": "b", "gait": "dynamic"}', 6.0), "primitive")
    arms = next(c for c in first if c["primitive"] == "arm_swing")
    assert (arms["side"], arms["intensity"]) == ("right", 1.0)
