"""The executor core on the ground, without ROS: the balance reflex keeps the robot on one
foot while the learned leg bending lifts the other (without it the robot falls), and the
planner's walk runs through it half-step by half-step; and, with the pelvis held, two
learned primitives of one leg in turn."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from humanoid_primitives.core import protocol
from humanoid_primitives.core.executor import ExecutorCore
from humanoid_primitives.core.learned import ModelBlend
from humanoid_primitives.core.planner import WalkPlanner
from humanoid_primitives.core.primitives import PrimitiveLibrary
from humanoid_primitives.core.robot_model import other_side
from humanoid_primitives.core.simulator import HumanoidSim, SimConfig
from humanoid_primitives.core.svr_model import load_learned

WALK_OPS = ("walk", "set", "stop", "stand")  # these go to the planner; the others to the executor core


def run(
    commands: dict[int, dict],
    seconds: float,
    balance: bool = True,
    planner: WalkPlanner | None = None,
    sim_class: type[HumanoidSim] = HumanoidSim,
):
    """Step the simulator with the executor's torques; ``commands`` by step index (walk
    commands go to ``planner``, whose primitive commands go to the core).
    Returns (fell, final state, statuses, core)."""
    sim = sim_class(SimConfig.from_yaml())
    model = sim.model
    core = ExecutorCore(model, PrimitiveLibrary.load(model=model), load_learned(), sim.time_step, feedback_delay=0.008)
    if not balance:
        core.walk = None  # the held-pelvis law: gravity and PD only
    state = sim.reset(model.standing_posture())
    statuses, fell = [], False

    def route(messages):
        for kind, text in messages:
            if kind == "primitive":
                core.submit(protocol.parse_primitive_command(text))
            else:
                statuses.append(json.loads(text))

    try:
        for k in range(int(seconds / sim.time_step)):
            if k in commands and commands[k].get("op") in WALK_OPS:
                route(planner.command(json.dumps({"v": 1, **commands[k]}), state.time_s))
            elif k in commands:
                try:
                    core.submit(protocol.parse_primitive_command(json.dumps({"v": 1, **commands[k]})))
                except protocol.ProtocolError as error:  # as the node answers it
                    statuses.append(json.loads(protocol.rejection(error, state.time_s)))
            tau = core.step(state)
            for text in core.take_statuses():
                status = json.loads(text)
                statuses.append(status)
                if planner is not None:
                    route(planner.on_status(status, state.time_s))
            sim.step(tau)
            state = sim.read_state()
            if sim.has_fallen(state):
                fell = True
                break
        return fell, state, statuses, core
    finally:
        core.close()
        sim.close()


def one_leg(stance: str) -> dict[int, dict]:
    return {
        300: {"id": "w", "primitive": "weight_transfer", "side": stance, "intensity": 0.5, "duration": 2.0},
        2600: {"id": "b", "primitive": "leg_bending", "side": other_side(stance), "intensity": 0.6, "duration": 0.6},
    }


@pytest.mark.parametrize("stance", ["right", "left"])
def test_learned_leg_bending_on_one_foot_with_the_balance_reflex(stance):
    fell, state, statuses, core = run(one_leg(stance), 5.0)
    assert not fell
    bending = next(s for s in statuses if s["id"] == "b" and s["status"] == "finished")
    assert bending["result"]["ankle_target_error_m"] < 0.02
    loads = dict(zip(("left", "right"), state.foot_loads))
    assert loads[other_side(stance)] == 0.0, "the bent leg's foot is in the air"
    stance_foot = core.walk.balance.sole_centre(stance)[:2]
    assert np.linalg.norm(core.walk.com_path[3] - stance_foot) < 0.02, "the transfer aims at the stance foot"
    # the servo leaves about 2 cm of offset towards the lifted leg in single support
    assert np.linalg.norm(core.walk.balance.com[:2] - core.walk.com_path[3]) < 0.03, "and the centre of mass is there"
    assert core.learned_torque_share > 0


def test_a_support_model_of_another_primitive_is_refused(robot_model):
    from humanoid_primitives.core.svr_model import load_model

    library = PrimitiveLibrary.load(model=robot_model)
    with pytest.raises(ValueError, match="the support model is one of 'leg_bending'"):
        ExecutorCore(robot_model, library, [], 0.001, support_model=load_model("leg_bending"))


def test_a_stretching_foot_that_never_lands_is_aborted_not_finished(monkeypatch):
    """A swing that finds no ground (here: no load ever counts as a landing) must not pass
    for a finished step: the planner would go on and shift the weight onto a foot in the air."""
    from humanoid_primitives.core import balance

    monkeypatch.setattr(balance, "SUPPORT_LOAD_N", 1e9)
    commands = one_leg("right")
    commands[3300] = {"id": "s", "primitive": "leg_stretching", "side": "left", "intensity": 0.6, "duration": 0.5}
    _, _, statuses, core = run(commands, 5.2)
    ends = [s for s in statuses if s["id"] == "s" and s["status"] in ("finished", "aborted")]
    assert [s["status"] for s in ends] == ["aborted"] and "no touchdown" in ends[0]["reason"]
    assert 4.75 <= ends[0]["t"] < 4.9, "after three times its duration (from 3.3 s)"
    assert not core.runs


def test_a_bending_of_a_foot_that_carries_half_the_weight_is_aborted_not_started():
    """Standing on both feet, a leg bending would lift a foot that carries half the robot
    (an outside user's first command dropped the robot this way): it is aborted when due,
    naming the load and the transfer to send first, and the robot stands on."""
    bending = {"id": "b", "primitive": "leg_bending", "side": "left", "intensity": 0.6, "duration": 0.5}
    fell, state, statuses, _ = run({300: bending}, 1.5)
    assert not fell
    ours = [s for s in statuses if s["id"] == "b"]
    assert [s["status"] for s in ours] == ["accepted", "aborted"], ours
    assert "the left foot carries 5" in ours[1]["reason"] and "(weight_transfer, side right)" in ours[1]["reason"]
    assert min(state.foot_loads) > 100.0, "both feet still carry the robot"


def test_a_bending_before_any_foot_contact_is_known_is_aborted(robot_model):
    """No load on either foot (no /foot_contacts yet): the lift's load is unknown, so the
    bending does not start."""
    with HumanoidSim(SimConfig.from_yaml(), robot_model) as sim:
        core = ExecutorCore(robot_model, PrimitiveLibrary.load(model=robot_model), [], sim.time_step)
        try:
            state = sim.reset(robot_model.standing_posture())
            unknown = dataclasses.replace(state, contact_forces=np.zeros_like(state.contact_forces))
            bending = {"v": 1, "id": "b", "primitive": "leg_bending", "side": "left", "intensity": 0.5}
            core.submit(protocol.parse_primitive_command(json.dumps(bending)))
            core.step(unknown)
            ended = [json.loads(text) for text in core.take_statuses() if '"aborted"' in text]
            assert len(ended) == 1 and ended[0]["reason"].startswith("no foot carries load"), ended
        finally:
            core.close()


def test_a_fall_is_reported_and_aborts_every_primitive(robot_model):
    with HumanoidSim(SimConfig.from_yaml(), robot_model) as sim:
        core = ExecutorCore(robot_model, PrimitiveLibrary.load(model=robot_model), [], sim.time_step)
        try:
            state = sim.reset(robot_model.standing_posture())
            later = {"v": 1, "id": "t", "primitive": "weight_transfer", "side": "right", "intensity": 0.5,
                     "duration": 2.0, "start": 5.0}  # fmt: skip
            core.submit(protocol.parse_primitive_command(json.dumps(later)))
            core.step(state)
            down = dataclasses.replace(state, base_position=state.base_position * [1.0, 1.0, 0.3])
            core.step(down)
            core.step(down)
            statuses = [json.loads(text) for text in core.take_statuses()]
            fallen = [s for s in statuses if s["status"] == "fallen"]
            assert len(fallen) == 1 and fallen[0]["id"] is None and fallen[0]["pelvis_height_m"] < 0.3, statuses
            assert {"id": "t", "status": "aborted", "reason": "the robot fell"}.items() <= statuses[-1].items()
            assert not core.runs
            again = {"v": 1, "id": "t2", "primitive": "weight_transfer", "side": "right", "intensity": 0.5}
            with pytest.raises(protocol.ProtocolError, match="the robot has fallen") as refused:
                core.submit(protocol.parse_primitive_command(json.dumps(again)))
            assert refused.value.field == "primitive" and refused.value.id == "t2"
            schedule = {"v": 1, "op": "schedule", "commands": [{k: v for k, v in again.items() if k != "v"}]}
            with pytest.raises(protocol.ProtocolError, match="/simulator/reset") as refused:
                core.submit(protocol.parse_primitive_command(json.dumps(schedule)))
            assert refused.value.field == "commands" and not core.runs
            up = dataclasses.replace(state, time_s=state.time_s + 0.002)
            core.step(up)  # the pelvis up again, but no reset: still refused (as the planner refuses walks)
            with pytest.raises(protocol.ProtocolError, match="the robot has fallen"):
                core.submit(protocol.parse_primitive_command(json.dumps(again)))
            core.step(state)  # the clock back: a reset, after which commands are taken and a fall is reported again
            core.submit(protocol.parse_primitive_command(json.dumps(again)))
            assert "t2" in core.runs
            core.take_statuses()
            core.step(dataclasses.replace(down, time_s=state.time_s + 0.001))
            assert [json.loads(text)["status"] for text in core.take_statuses()] == ["fallen", "aborted"]
        finally:
            core.close()


def test_a_cancel_is_answered_too(robot_model):
    """A cancel gets its ``accepted`` (``op`` cancel), then the primitive its ``aborted``; a
    cancel of all with nothing running is answered all the same."""
    core = ExecutorCore(robot_model, PrimitiveLibrary.load(model=robot_model), [], 0.001)
    try:
        later = {"v": 1, "id": "t", "primitive": "weight_transfer", "side": "right", "intensity": 0.5, "start": 5.0}
        core.submit(protocol.parse_primitive_command(json.dumps(later)), 0.0)
        core.take_statuses()
        core.submit(protocol.parse_primitive_command('{"v": 1, "op": "cancel", "id": "t"}'), 0.1)
        answered = [json.loads(text) for text in core.take_statuses()]
        assert [(s["id"], s["status"], s.get("op")) for s in answered] == [("t", "accepted", "cancel"),
                                                                          ("t", "aborted", None)]  # fmt: skip
        core.submit(protocol.parse_primitive_command('{"v": 1, "op": "cancel", "all": true}'), 0.2)
        (answer,) = map(json.loads, core.take_statuses())
        assert answer["status"] == "accepted" and answer["id"] is None and answer["op"] == "cancel" and answer["all"]
    finally:
        core.close()


def test_without_the_reflex_the_robot_falls_from_one_foot():
    fell, _, _, _ = run(one_leg("right"), 5.0, balance=False)
    assert fell


def test_a_weight_transfer_from_the_very_first_tick_moves_the_centre_of_mass():
    transfer = {"id": "w", "primitive": "weight_transfer", "side": "right", "intensity": 0.5, "duration": 1.0}
    fell, _, statuses, core = run({0: transfer}, 1.5)
    assert not fell
    finished = next(s for s in statuses if s["id"] == "w" and s["status"] == "finished")
    assert finished["result"]["com_error_m"] < 0.02
    assert core.walk.balance.com[1] < -0.06, "over the right foot"


def test_a_weight_transfer_too_fast_for_the_feet_is_slowed_down():
    """At 0.5 s (intensity 0.5, from standing) the centre of mass would need its centre of
    pressure beyond the outer foot's edge (the robot tipped over sideways): the transfer is
    stretched to the shortest duration that keeps it inside, says so when it starts, and
    ends on that time with the body over the foot."""
    from humanoid_primitives.core.executor import CAPTURE_POINT_ARRIVAL_M

    transfer = {"id": "w", "primitive": "weight_transfer", "side": "left", "intensity": 0.5, "duration": 0.5}
    fell, _, statuses, _ = run({300: transfer}, 1.8)
    assert not fell
    started = next(s for s in statuses if s["id"] == "w" and s["status"] == "started")
    assert 0.75 < started["duration"] < 1.0 and "centre of pressure" in started["stretched"], started
    finished = next(s for s in statuses if s["id"] == "w" and s["status"] == "finished")
    assert finished["t"] == pytest.approx(0.3 + started["duration"], abs=2e-3)
    assert finished["result"]["overrun_s"] < 0.01
    assert finished["result"]["capture_point_error_m"] <= CAPTURE_POINT_ARRIVAL_M
    ordinary = {**transfer, "duration": 1.0}  # slow enough: not stretched
    _, _, statuses, _ = run({300: ordinary}, 0.35)
    started = next(s for s in statuses if s["id"] == "w" and s["status"] == "started")
    assert "stretched" not in started and "duration" not in started


def test_an_update_that_hurries_a_transfer_is_slowed_down_too():
    """Cut short mid-way to 0.6 s (0.3 s left, from standing), the transfer's new path is
    stretched again, and the update's acceptance says so."""
    transfer = {"id": "w", "primitive": "weight_transfer", "side": "left", "intensity": 0.5, "duration": 1.0}
    update = {"op": "update", "id": "w", "duration": 0.6}
    fell, _, statuses, _ = run({300: transfer, 600: update}, 2.0)
    assert not fell
    accepted = next(s for s in statuses if s["status"] == "accepted" and s.get("op") == "update")
    assert "centre of pressure" in accepted["stretched"] and accepted["duration"] > 0.6, accepted
    finished = next(s for s in statuses if s["id"] == "w" and s["status"] == "finished")
    assert finished["t"] == pytest.approx(0.3 + accepted["duration"], abs=2e-3)


def test_the_slowed_down_transfer_keeps_the_pendulum_pressure_on_the_edge_of_the_feet():
    """At the shortest duration the linear inverted pendulum's centre of pressure along the
    path just touches the hull of the soles; 5 % faster it leaves it."""
    from scipy.spatial import Delaunay

    from humanoid_primitives.core.dynamics import GRAVITY_MPS2
    from humanoid_primitives.core.primitives import s_profile
    from humanoid_primitives.core.robot_model import SIDES

    _, _, _, core = run({}, 0.05)
    walk, balance = core.walk, core.walk.balance
    soles = Delaunay(np.vstack([balance.anchors[side][:2] + balance.corners[side][:, :2] for side in SIDES]))
    height = balance.com[2] - balance.sole_centre("left")[2]
    start, end = balance.com[:2].copy(), balance.sole_centre("left")[:2] - [0.0, 0.015]
    shortest = walk.shortest_transfer_s(start, end)
    tau = np.linspace(0.0, 1.0, 2001)
    s, _, dds = s_profile(tau)

    def pressure(duration):
        return start + s[:, None] * (end - start) - (dds[:, None] * (end - start)) / duration**2 * height / GRAVITY_MPS2

    assert np.all(soles.find_simplex(pressure(shortest * 1.001)) >= 0)
    assert np.any(soles.find_simplex(pressure(shortest * 0.95)) < 0)
    assert walk.shortest_transfer_s(start, start + [0.0, 0.01]) < 0.3 < shortest, "a small shift is fast"


@pytest.fixture
def unslowed_transfers(monkeypatch):
    """Weight transfers run on their own duration, however fast (not slowed down to what
    the feet carry), so that the capture point's wait and abort get something to guard."""
    from humanoid_primitives.core.balance import WalkReflex

    monkeypatch.setattr(WalkReflex, "shortest_transfer_s", lambda self, start, end: 0.0)


def test_a_weight_transfer_too_fast_to_follow_waits_for_the_capture_point(unslowed_transfers):
    """Lifting a foot while the body still moves sideways tips the robot over: a transfer
    ends only once the capture point has arrived, later than planned if need be (here its
    path is not slowed down to what the feet can follow)."""
    from humanoid_primitives.core.executor import CAPTURE_POINT_ARRIVAL_M

    transfer = {"id": "w", "primitive": "weight_transfer", "side": "left", "intensity": 0.5, "duration": 0.65}
    fell, _, statuses, _ = run({300: transfer}, 2.2)
    assert not fell
    finished = next(s for s in statuses if s["id"] == "w" and s["status"] == "finished")
    assert finished["result"]["overrun_s"] > 0.1, "the body lagged its path: the transfer ran over"
    assert finished["t"] == pytest.approx(0.3 + 0.65 + finished["result"]["overrun_s"], abs=2e-3)
    assert finished["result"]["capture_point_error_m"] <= CAPTURE_POINT_ARRIVAL_M


def test_a_weight_transfer_waiting_for_its_capture_point_cannot_be_updated(unslowed_transfers):
    transfer = {"id": "w", "primitive": "weight_transfer", "side": "left", "intensity": 0.5, "duration": 0.65}
    update = {"op": "update", "id": "w", "intensity": 0.25}
    _, _, statuses, _ = run({300: transfer, 1100: update}, 1.3)
    rejected = [s for s in statuses if s["status"] == "rejected"]
    assert len(rejected) == 1 and rejected[0]["field"] == "id" and "duration" in rejected[0]["reason"]


def test_a_weight_transfer_whose_capture_point_never_arrives_is_aborted(monkeypatch, unslowed_transfers):
    from humanoid_primitives.core import executor

    monkeypatch.setattr(executor, "CAPTURE_POINT_ARRIVAL_M", 0.0)
    transfer = {"id": "w", "primitive": "weight_transfer", "side": "left", "intensity": 0.5, "duration": 0.5}
    fell, _, statuses, core = run({0: transfer}, 1.7)
    ends = [s for s in statuses if s["id"] == "w" and s["status"] in ("finished", "aborted")]
    assert [s["status"] for s in ends] == ["aborted"] and "capture point" in ends[0]["reason"]
    assert ends[0]["t"] == pytest.approx(1.5, abs=2e-3), "after three times its duration"
    assert not fell and not core.runs


def test_an_update_retargets_a_running_weight_transfer():
    transfer = {"id": "w", "primitive": "weight_transfer", "side": "right", "intensity": 0.5, "duration": 1.0}
    update = {"op": "update", "id": "w", "intensity": 0.25}
    fell, _, statuses, core = run({0: transfer, 400: update}, 1.8)
    assert not fell
    width = core.walk.step_width_m
    assert core.walk.com_path[3][1] == pytest.approx(-0.25 * width, abs=0.01), "a quarter of the way across"
    assert abs(core.walk.balance.com[1] - core.walk.com_path[3][1]) < 0.01


def test_standing_still_is_not_disturbed():
    fell, state, _, core = run({}, 2.0)
    assert not fell
    assert np.linalg.norm(core.walk.balance.com[:2] - core.walk.com_path[3]) < 0.005, "the centre of mass stays"
    assert np.linalg.norm(state.base_position[:2]) < 0.02, "the pelvis only moves back as the knees bend"


def test_the_contact_forces_are_refreshed_after_the_torques_and_apply_from_the_next_tick(robot_model):
    """command() leaves the refresh to refresh() (the node calls it once the torques are
    out), except on a walk's first tick, which has no contact forces yet: every 10th tick,
    and on the tick the contacts change (here the first after the reset, both feet down)."""
    with HumanoidSim(SimConfig.from_yaml()) as sim:
        core = ExecutorCore(robot_model, PrimitiveLibrary.load(model=robot_model), [], sim.time_step)
        try:
            balance = core.walk.balance
            state = sim.reset(robot_model.standing_posture())
            refreshed_on = []
            for tick in range(2 * core.hold_refresh_ticks + 1):
                before = balance.wrench_torque.copy()
                tau = core.command(state)
                if tick == 0:
                    assert np.abs(balance.wrench_torque).max() > 1.0, "the first tick has its contact forces"
                else:
                    np.testing.assert_array_equal(balance.wrench_torque, before)
                before = balance.wrench_torque.copy()
                core.refresh()
                if not np.array_equal(balance.wrench_torque, before):
                    refreshed_on.append(tick)
                sim.step(tau)
                state = sim.read_state()
            assert refreshed_on == [1, 10, 20]
        finally:
            core.close()


def test_two_half_steps_of_the_planner_walk_on_the_ground():
    """The paper's walk (two half-steps) through planner and executor, no ROS: no fall, the
    feet land where they were sent, one after the other, and the pelvis moves forward."""
    walk = {"op": "walk", "steps": 2, "gait": "static"}  # the default step: intensity 1, 2.5 s per half-step
    fell, state, statuses, core = run({1000: walk}, 12.0, planner=WalkPlanner("left"))
    assert not fell
    assert any(s.get("status") == "finished" and s.get("id") == "walk1" for s in statuses)
    landings = [s for s in statuses if s.get("status") == "finished" and s["id"].endswith("stretching")]
    assert [s["result"]["touched_down"] for s in landings] == [True, True]
    assert all(s["result"]["landing_error_m"] < 0.05 for s in landings)
    assert all(s["t"] - 0.002 < s["result"]["touchdown_s"] <= s["t"] for s in landings), "it ends at touchdown"
    swings = [s["side"] for s in statuses if s.get("status") == "started" and s["id"].endswith("bending")]
    assert swings == ["left", "right"], "the feet alternate"
    assert state.base_position[0] > 0.1, "the pelvis moved forward"
    acceptance = next(s for s in statuses if s.get("status") == "finished" and s["id"].endswith("acceptance"))
    assert acceptance["result"] == {"subsumed_by_reflex": True}, "its joints are all leg joints"
    assert core.torque_shares["learned"] > 0


@pytest.mark.parametrize("tick, swinging", [(3400, "bending"), (4300, "stretching")])
def test_stand_in_the_middle_of_a_swing_puts_the_foot_down_and_keeps_the_robot_up(tick, swinging):
    """``stand`` cancels everything at once, here in single support: the swing foot goes
    down where it is and the robot stands on both feet."""
    commands = {
        1000: {"op": "walk", "duration": 3.4, "gait": "static"},
        tick: {"op": "stand"},
    }  # the ticks fit 3.4 s half-steps
    fell, state, statuses, core = run(commands, tick / 1000 + 4.0, planner=WalkPlanner("left"))
    aborted = [s["id"] for s in statuses if s.get("status") == "aborted"]
    assert any(a.endswith(swinging) for a in aborted), f"the stand came during {swinging}: {aborted}"
    assert not fell
    assert any(s.get("id") == "walk1" and s.get("status") == "stopped" for s in statuses)
    assert not core.runs and core.walk.swing is None, "the foot came down"
    assert min(state.foot_loads) > 30.0, "on both feet"


def test_a_simulator_reset_aborts_the_running_primitives():
    import dataclasses

    sim = HumanoidSim(SimConfig.from_yaml())
    core = ExecutorCore(sim.model, PrimitiveLibrary.load(model=sim.model), None, sim.time_step)
    try:
        state = sim.reset(sim.model.standing_posture())
        core.step(dataclasses.replace(state, time_s=1.0))
        core.submit(protocol.parse_primitive_command('{"v": 1, "id": "a", "primitive": "arm_swing", "side": "left", '
                                                     '"intensity": 0.5, "duration": 2.0}'))  # fmt: skip
        core.step(dataclasses.replace(state, time_s=1.001))
        core.take_statuses()
        core.step(dataclasses.replace(state, time_s=0.001))  # the simulation restarted at t = 0
        after = [json.loads(s) for s in core.take_statuses()]
        aborted = [s for s in after if s["status"] == "aborted"]
        assert aborted and aborted[0]["id"] == "a" and "reset" in aborted[0]["reason"]
        assert after[-1] == {"v": 1, "id": None, "status": "reset", "t": 0.001}, "then the reset itself"
        assert not core.runs
        # the walk reflex starts again too: no touchdown of the old timeline counts as recent
        core.walk.balance.touchdown_time["left"] = 4.0
        core.step(dataclasses.replace(state, time_s=0.0))
        core.step(dataclasses.replace(state, time_s=0.001))
        assert not core.walk.balance.touchdown_time
    finally:
        core.close()
        sim.close()


def dynamic_steps(*entries: tuple[str, str, float], duration: float = 1.0) -> dict:
    """A schedule of dynamic steps (id, side, start s)."""
    commands = [{"id": identifier, "primitive": "dynamic_step", "side": side, "intensity": 1.0, "duration": duration,
                 "start": start} for identifier, side, start in entries]  # fmt: skip
    return {"op": "schedule", "commands": commands}


def test_dynamic_steps_walk_on_the_pendulum_reference():
    schedule = dynamic_steps(("s1", "left", 1.5), ("s2", "right", 2.5), ("s3", "left", 3.5))
    fell, state, statuses, core = run({300: schedule}, 5.8)
    assert not fell
    ends = {s["id"]: s for s in statuses if s["status"] in ("finished", "aborted")}
    assert [ends[k]["status"] for k in ("s1", "s2", "s3")] == ["finished"] * 3, ends
    for k in ("s1", "s2", "s3"):
        result = ends[k]["result"]
        assert result["touched_down"] and result["landing_error_m"] < 0.1, result  # (short, at 1.0 s)
    started = {s["id"]: s for s in statuses if s["status"] == "started"}
    assert started["s2"]["foothold_m"][0] > started["s1"]["foothold_m"][0] + 0.3, "each 0.35 m ahead of the other foot"
    assert state.base_position[0] > 0.7, "three steps, the first one's half"
    assert core.walk.pattern is not None and not core.runs


def test_dynamic_steps_are_checked_against_the_schedule():
    with HumanoidSim(SimConfig.from_yaml()) as sim:
        model = sim.model
        core = ExecutorCore(model, PrimitiveLibrary.load(model=model), None, sim.time_step)
        try:
            core.step(sim.reset(model.standing_posture()))
            core.submit(protocol.parse_primitive_command(json.dumps({"v": 1, **dynamic_steps(("s1", "left", 1.0))})))
            rejections = {
                "start": dynamic_steps(("s2", "right", 1.5)),  # overlaps s1 (1.0 to 2.0 s)
                "duration": dynamic_steps(("s3", "right", 2.0), duration=3.0),
            }
            for field, command in rejections.items():
                with pytest.raises(protocol.ProtocolError) as caught:
                    core.submit(protocol.parse_primitive_command(json.dumps({"v": 1, **command})))
                assert caught.value.field == f"commands[0].{field}", caught.value
            transfer = {"v": 1, "id": "w", "primitive": "weight_transfer", "side": "left", "intensity": 0.5}
            with pytest.raises(protocol.ProtocolError, match="dynamic step s1") as caught:
                core.submit(protocol.parse_primitive_command(json.dumps(transfer)))
            assert caught.value.field == "primitive"
            update = {"v": 1, "op": "update", "id": "s1", "duration": 1.2}
            core.submit(protocol.parse_primitive_command(json.dumps(update)))
            assert core.walk.footsteps["s1"].end == pytest.approx(2.2), "a pending step changes, and is re-planned"
            while sim.read_state().time_s < 1.1:  # past its start
                sim.step(core.step(sim.read_state()))
            assert core.runs["s1"].started
            with pytest.raises(protocol.ProtocolError, match="cannot change"):
                core.submit(protocol.parse_primitive_command(json.dumps(update)))
        finally:
            core.close()


def test_a_dynamic_step_whose_foot_has_not_landed_by_its_end_stops_the_walk(monkeypatch):
    """No load ever counts as a landing: the first step is aborted at its end, before the
    second could lift the only foot on the ground, and with it the walk."""
    from humanoid_primitives.core import balance

    monkeypatch.setattr(balance, "SUPPORT_LOAD_N", 1e9)
    _, _, statuses, core = run({300: dynamic_steps(("s1", "left", 1.5), ("s2", "right", 2.5))}, 2.7)
    ends = {s["id"]: s for s in statuses if s["status"] in ("finished", "aborted")}
    assert ends["s1"]["status"] == "aborted" and "had not landed" in ends["s1"]["reason"], "the failing step says why"
    assert ends["s2"]["status"] == "aborted" and ends["s1"]["t"] == pytest.approx(2.5, abs=0.002)
    assert core.walk.pattern.footsteps == () and not core.runs, "the reference comes to rest where the feet are"


def test_the_learned_bending_rides_on_a_dynamic_step_and_hands_the_foot_over():
    schedule = dynamic_steps(("s1", "left", 1.5), ("s2", "right", 2.5))
    schedule["commands"].insert(1, {"id": "b1", "primitive": "leg_bending", "side": "left", "intensity": 0.8,
                                    "duration": 0.35, "start": 1.5})  # half of the 0.7 s single support  # fmt: skip
    schedule["commands"].append({"id": "b9", "primitive": "leg_bending", "side": "right", "intensity": 0.8,
                                 "duration": 0.4, "start": 2.0})  # no right dynamic step lifts then  # fmt: skip
    fell, _, statuses, core = run({300: schedule}, 4.0)
    assert not fell
    by_id = {(s["id"], s["status"]): s for s in statuses}
    assert by_id[("b1", "started")]["rides_on"] == "s1"
    handed = by_id[("b1", "finished")]
    assert handed["result"]["handed_over"] and handed["t"] == pytest.approx(1.85, abs=0.002), "at the set-down"
    assert handed["result"]["ankle_target_error_m"] < 0.03
    assert by_id[("s1", "finished")]["result"]["landing_error_m"] < 0.12
    assert "no dynamic step lifts" in by_id[("b9", "aborted")]["reason"]
    assert core.learned_torque_share > 0


def test_a_simulator_reset_mid_dynamic_walk_aborts_every_step():
    with HumanoidSim(SimConfig.from_yaml()) as sim:
        model = sim.model
        core = ExecutorCore(model, PrimitiveLibrary.load(model=model), None, sim.time_step)
        try:
            state = sim.reset(model.standing_posture())
            text = json.dumps({"v": 1, **dynamic_steps(("s1", "left", 1.0), ("s2", "right", 2.0))})
            core.submit(protocol.parse_primitive_command(text), 0.0)
            while state.time_s < 1.3:  # s1 in the air, s2 pending
                sim.step(core.step(state))
                state = sim.read_state()
            core.step(sim.reset(model.standing_posture()))
            ended = [json.loads(s) for s in core.take_statuses()]
            aborted = {s["id"] for s in ended if s["status"] == "aborted"}
            assert aborted == {"s1", "s2"} and not core.runs
        finally:
            core.close()


def test_cancelling_the_dynamic_walk_before_its_first_step_keeps_the_body_between_the_feet():
    commands = {300: dynamic_steps(("s1", "left", 1.5), ("s2", "right", 2.5)), 800: {"op": "cancel", "all": True}}
    fell, state, _, core = run(commands, 3.5)
    assert not fell and not core.runs
    soles = [core.walk.balance.sole_centre(side)[:2] for side in ("left", "right")]
    target = core.walk.com_target(state.time_s)[0]
    assert np.linalg.norm(target - np.mean(soles, axis=0)) < 0.03, "no stale step pulls the reference away"


@pytest.mark.parametrize("tick", [2800, 3300])  # the swing foot rising, then coming down
def test_stand_in_the_middle_of_a_dynamic_step_lands_the_foot_and_brings_the_body_to_rest(tick):
    """The foot in the air lands at its foothold, the step issued after it becomes the
    closing step: the robot stops within that half-step, its feet side by side."""
    commands = {1500: {"op": "walk", "gait": "dynamic", "duration": 1.0}, tick: {"op": "stand"}}
    fell, state, statuses, core = run(commands, 6.0, planner=WalkPlanner())
    assert not fell
    stopped = next(s for s in statuses if s["status"] == "stopped")
    assert stopped["t"] == pytest.approx(4.5, abs=0.05), "at the end of the step after the stand"
    assert state.foot_loads.min() > 100, "both feet carry the robot"
    assert np.linalg.norm(state.base_linear_velocity[:2]) < 0.15, "no longer walking (0.3 m/s and more)"
    soles = [core.walk.balance.sole_centre(side) for side in ("left", "right")]
    assert abs(soles[0][0] - soles[1][0]) < 0.1, "the feet side by side"


def learned_command(identifier: str, primitive: str, start: float, side: str = "left"):
    document = {"v": 1, "id": identifier, "primitive": primitive, "side": side, "intensity": 0.6, "duration": 0.5,
                "start": start}  # fmt: skip
    return protocol.parse_primitive_command(json.dumps(document))


@pytest.fixture
def held_pelvis_core(robot_model):
    core = ExecutorCore(robot_model, PrimitiveLibrary.load(model=robot_model), load_learned(), 0.001, fixed_base=True)
    yield core
    core.close()


def test_learned_primitives_of_one_leg_may_follow_but_not_overlap(held_pelvis_core):
    core = held_pelvis_core
    core.submit(learned_command("b1", "leg_bending", 1.0), 0.0)
    core.submit(learned_command("s1", "leg_stretching", 1.5), 0.0)  # where the bending's time ends
    assert all(run.learned for run in core.runs.values())
    with pytest.raises(protocol.ProtocolError, match="drives these joints from 1.500 to 2.000 s") as caught:
        core.submit(learned_command("b2", "leg_bending", 1.8), 0.0)
    assert caught.value.field == "primitive"
    with pytest.raises(protocol.ProtocolError, match="drives these joints from 1.500") as caught:
        core.submit(protocol.parse_primitive_command('{"v": 1, "op": "update", "id": "b1", "duration": 0.8}'), 0.0)
    assert caught.value.field == "duration" and core.runs["b1"].duration == 0.5, "the update changed nothing"
    core.submit(learned_command("r1", "leg_bending", 1.8, side="right"), 0.0)
    assert core.runs["r1"].learned, "the other leg is free"


def test_a_learned_stretching_takes_the_leg_from_a_bending_still_settling(held_pelvis_core):
    """The paper's swing with the pelvis held: the stretching, listed first, starts where the
    bending's time ends and supersedes it (without that the bending, later in the
    schedule, would keep driving the leg)."""
    core = held_pelvis_core
    config = dataclasses.replace(SimConfig.from_yaml(), fixed_base=True, base_lift=0.15)
    with HumanoidSim(config, core.model) as sim:
        state = sim.reset(core.model.standing_posture())
        entries = [{"id": "s1", "primitive": "leg_stretching", "side": "left", "intensity": 0.6, "duration": 0.6,
                    "start": 0.7},
                   {"id": "b1", "primitive": "leg_bending", "side": "left", "intensity": 0.9, "duration": 0.6,
                    "start": 0.1}]  # fmt: skip
        core.submit(protocol.parse_primitive_command(json.dumps({"v": 1, "op": "schedule", "commands": entries})), 0.0)
        ended = {}
        while len(ended) < 2 and state.time_s < 3.0:
            sim.step(core.step(state))
            state = sim.read_state()
            for status in map(json.loads, core.take_statuses()):
                if status["status"] in ("finished", "aborted"):
                    ended[status["id"]] = status
    assert ended["b1"]["status"] == "finished" and ended["b1"]["result"]["superseded_by"] == "s1"
    assert ended["b1"]["result"]["ankle_target_error_m"] < 0.01, "the bending had (nearly) arrived"
    assert ended["s1"]["status"] == "finished" and ended["s1"]["result"]["ankle_target_error_m"] < 0.01
    assert ended["s1"]["result"]["fallback_share"] == 0.0


def test_learned_inclination_leans_the_trunk_on_the_ground_without_chatter():
    """The trunk's learned inclination standing on both feet: the lumbar torque comes from
    its model (no fallback), the upper body ends at the intensity's lean, and its input is
    the lean in the world (lumbar plus pelvis pitch): fed the lumbar angle relative to the
    free pelvis, the learned damping made the joint chatter at about 110 Hz."""
    lumbar_speeds = []

    class Recording(HumanoidSim):
        def read_state(self):
            state = super().read_state()
            lumbar_speeds.append(state.dq[self.model.joint_index["lumbar_y"]])
            return state

    commands = {1500: {"id": "i", "primitive": "inclination", "intensity": 0.8, "duration": 0.8}}
    fell, state, statuses, core = run(commands, 3.5, sim_class=Recording)
    assert not fell
    started = next(s for s in statuses if s["id"] == "i" and s["status"] == "started")
    finished = next(s for s in statuses if s["id"] == "i" and s["status"] == "finished")
    assert started["learned"] and started["trunk_target_rad"] == [pytest.approx(0.8 * 0.06, abs=1e-4)]
    assert finished["result"]["fallback_share"] == 0.0
    assert finished["result"]["trunk_target_error_rad"] < 0.01
    assert not any(s["status"] == "fallback" for s in statuses if s["id"] == "i")
    during = np.array(lumbar_speeds[1500:2700])
    sign_changes_per_s = np.count_nonzero(np.diff(np.sign(during)) != 0) / 1.2
    assert sign_changes_per_s < 40, f"the lumbar chatters: {sign_changes_per_s:.0f} sign changes of its speed per s"
    assert core.torque_shares["learned"] > 0
    # After it finished its model holds the lean (a second later it is still there) ...
    assert finished["result"]["held_by_model"] and finished["t"] < 3.0
    lumbar = core.learned["inclination"].chains[None]
    lean, _ = lumbar.training_frame(state.q[lumbar.indices], state.dq[lumbar.indices], state)
    assert abs(lean[0] - 0.8 * 0.06) < 0.01, f"the lean a second after: {lean[0]:.3f} rad"
    # ... until a stale state hands the trunk to the posture hold, where it is.
    assert core.lean_held_by_model
    core.abort_learned("joint state stale")
    assert not core.lean_held_by_model
    assert core.hold_posture[lumbar.indices] == pytest.approx(state.q[lumbar.indices], abs=1e-3)


def test_a_dynamic_step_hands_a_held_lean_to_the_posture_hold():
    """Held in the world through the pendulum walk, the learned lean fed the pelvis's pitch
    back onto it (walks fell): a dynamic step's start ends the hold."""
    commands = {
        500: {"id": "i", "primitive": "inclination", "intensity": 0.5, "duration": 0.6},
        2000: {"id": "d", "primitive": "dynamic_step", "side": "left", "intensity": 0.5, "duration": 1.0,
               "start": 2.6},
    }  # fmt: skip
    fell, _, statuses, core = run(commands, 2.5)
    assert not fell and core.lean_held_by_model, "before the step the model holds the lean"
    fell, state, statuses, core = run(commands, 2.7)
    assert any(s["id"] == "d" and s["status"] == "started" for s in statuses)
    assert not fell and not core.lean_held_by_model


def test_a_learned_models_share_moves_by_a_twentieth_a_tick_not_at_once():
    """From the fallback (0) the model takes 20 ticks to drive its joints alone; outside its
    domain it gives them back by the same steps; a chain no model drove on the tick before
    starts again from ``fresh``; run twice on a tick (a stretching superseding a bending)
    the second goes on from where the first began."""
    blend = ModelBlend(0.001)
    shares = [blend.advance("left", tick, inside, fresh=0.0)
              for tick, inside in enumerate([True] * 25 + [False] * 5 + [True] * 2)]  # fmt: skip
    np.testing.assert_allclose(shares[:3], [0.05, 0.10, 0.15])
    assert shares[18] < 1.0 and shares[19:25] == [1.0] * 6
    np.testing.assert_allclose(shares[25:], [0.95, 0.90, 0.85, 0.80, 0.75, 0.80, 0.85])
    assert blend.last("left", 32) == pytest.approx(0.85) and blend.last("left", 33) == 0.0
    assert blend.advance("left", 33, True, fresh=0.0) == pytest.approx(0.05), "after a gap: from the fallback"
    assert blend.advance("left", 33, True, fresh=0.0) == pytest.approx(0.05), "the same tick again: not 0.10"
    assert blend.advance(None, 33, False, fresh=1.0) == pytest.approx(0.95), "each chain its own (held pelvis: 1)"


def test_on_the_ground_a_models_torques_are_mixed_with_the_reflexs_by_its_share(robot_model, monkeypatch):
    core = ExecutorCore(robot_model, PrimitiveLibrary.load(model=robot_model), load_learned(), 0.001)
    try:
        with HumanoidSim(SimConfig.from_yaml(), robot_model) as sim:
            state = sim.reset(robot_model.standing_posture())
        model_torques, reflex = np.array([10.0, 20.0, 30.0]), np.array([-10.0, 0.0, 10.0])
        monkeypatch.setattr(core.learned["leg_bending"], "evaluate", lambda *_: (model_torques, True, "", np.zeros(3)))
        for tick in range(3):
            core.ticks = tick
            torques, share, *_ = core._model_torques("leg_bending", "left", 0.5, 0.5, state, reflex)
            assert share == pytest.approx(0.05 * (tick + 1)), "on the ground it starts from the reflex"
            np.testing.assert_allclose(torques, share * model_torques + (1 - share) * reflex)
    finally:
        core.close()
