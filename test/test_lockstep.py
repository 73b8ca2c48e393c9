"""The planner and the executor walk the dynamic gait in one process, in lockstep (the
graph's parts and messages without ROS transport)."""

from __future__ import annotations

import numpy as np
import pytest

from humanoid_primitives import lockstep
from humanoid_primitives.core.simulator import HumanoidSim, SimConfig
from humanoid_primitives.lockstep import walk_in_process
from humanoid_primitives.scenario import touchdowns


def test_four_dynamic_half_steps_walk_at_the_pace_of_the_goal():
    with HumanoidSim(SimConfig.from_yaml()) as sim:
        run = walk_in_process(sim, {"v": 1, "op": "walk", "steps": 4, "gait": "dynamic"}, timeout_s=20.0)
    summary = run.summary
    assert summary["outcome"] == "finished" and not summary["fell"], summary
    assert summary["steps_completed"] == 4
    assert summary["touchdowns"] == ["left", "right", "left", "right", "left"], "four steps and the closing one"
    assert summary["distance_m"] > 1.0, "four steps 0.35 m ahead of the other foot, the first one's half"
    assert summary["duration_s"] == 6.0, "the first step 1 s after the command, then one a second, and the closing"
    assert summary["step_length_m"] > 0.3, "of the four steps (the closing one is half of one)"
    assert abs(summary["lateral_drift_m"]) < 0.06
    assert summary["learned_torque_share"] == 0.0, "by default the dynamic gait's legs are the reflex's"
    statuses = run.record.primitive_statuses
    assert all("learned_set_down" not in s.get("result", {}) for s in statuses), "no step swung by the model"
    *_, (_, front_x, _), (side, closing_x, closing) = touchdowns(statuses)
    assert closing and side == "left" and abs(closing_x - front_x) < 0.1, "the feet side by side again (not 0.35 m)"


@pytest.mark.xfail(
    strict=True,
    reason="a known regression: since the balance fixes of 2026-12-17 (the weight for a tilted pelvis, the "
    "vertical damping) the learned stretching's inputs leave its training domain for whole set-downs "
    "(fallback share 1.0 in some, 0.13 % of the torque learned); docs/walk.md",
)
def test_the_learned_stretching_swings_the_dynamic_steps_forward():
    """With ``learned_set_down`` the reflex lifts each 0.35 m step's foot, the learned leg
    stretching swings the leg forward from mid-swing (hip pitch and knee; the reflex's hip
    roll places the foot sideways), and once the model's foot is past its closest approach
    to the foothold or down near the ground early the reflex sets it down on its foothold;
    the closing step (feet side by side) is the reflex's."""
    walk = {"v": 1, "op": "walk", "steps": 4, "gait": "dynamic"}
    with HumanoidSim(SimConfig.from_yaml()) as sim:
        run = walk_in_process(sim, walk, timeout_s=20.0, learned_set_down=True)
    summary = run.summary
    assert summary["outcome"] == "finished" and not summary["fell"], summary
    assert summary["steps_completed"] == 4
    assert summary["step_length_m"] > 0.34, "left to the model (its target 16.5 cm ahead of the hip) 0.31 m"
    assert summary["learned_torque_share"] > 0.005, summary["torque_shares"]
    statuses = run.record.primitive_statuses
    landed = [s for s in statuses if "touchdown_s" in s.get("result", {})]
    set_downs = [s["result"].get("learned_set_down") for s in landed]
    assert len(set_downs) == 5, "four steps and the closing one"
    assert all(d is not None and d["ticks"] > 150 and d["fallback_share"] < 0.5 for d in set_downs[:4]), set_downs
    handed_back = [d.get("handed_back", "the foot landed") for d in set_downs[:4]]
    assert all(reason.startswith("the foot ") for reason in handed_back), "turned back or down early, no push"
    assert set_downs[4] is None, "the closing step is set down by the reflex"
    footholds = {s["id"]: s["foothold_m"] for s in statuses if s["status"] == "started" and "foothold_m" in s}
    for step in landed[:4]:
        sideways_m = step["result"]["landed_at_m"][1] - footholds[step["id"]][1]
        assert abs(sideways_m) < 0.015, f"{step['id']}: {sideways_m:.3f} m beside its foothold (the model's: 2-5 cm)"
        assert step["result"]["landing_error_m"] < 0.05, step


@pytest.mark.slow
def test_a_second_walk_starts_as_the_first_did():
    """Five dynamic half-steps, then, 1.3 s after that walk has finished, four more: both
    finish. Each ends with the feet side by side and the arms in the standing posture
    (before the closing step a next walk started from staggered feet and a half-swung arm
    posture and fell in 11 of 30 trials)."""
    second = {"v": 1, "op": "walk", "id": "second", "steps": 4}
    ends: dict[str, float] = {}

    def then_walk_again(state, record):
        for status in record.walk_statuses:
            if status["status"] in ("finished", "aborted") and status["id"] not in ends:
                ends[status["id"]] = state.time_s
        if "first" in ends and second["id"] not in {s["id"] for s in record.walk_statuses}:
            return [second] if state.time_s >= ends["first"] + 1.3 else []
        return []

    with HumanoidSim(SimConfig.from_yaml()) as sim:
        standing = sim.model.standing_posture()
        arms = [i for i, name in enumerate(sim.model.joint_names) if "shoulder" in name or "elbow" in name]
        run = walk_in_process(sim, {"v": 1, "op": "walk", "id": "first", "steps": 5}, timeout_s=30.0, after_s=8.0,
                              sample_every=10, on_tick=then_walk_again)  # fmt: skip
    walks = {s["id"]: s for s in run.record.walk_statuses if s["status"] in ("finished", "aborted")}
    assert [walks[w]["status"] for w in ("first", "second")] == ["finished", "finished"], walks
    assert not run.record.fallen
    landed = touchdowns(run.record.primitive_statuses)
    assert [closing for *_, closing in landed] == [False] * 5 + [True] + [False] * 4 + [True]
    for k in (5, 10):  # each walk's closing step lands beside the foot before it
        assert landed[k][0] != landed[k - 1][0] and abs(landed[k][1] - landed[k - 1][1]) < 0.1, landed
    t, q = run.samples["t"], run.samples["q"]
    for name, end in ends.items():
        settled = q[np.searchsorted(t, end + 0.5), arms]
        assert np.abs(settled - standing[arms]).max() < 0.05, f"{name}: the arms back in the standing posture"


def test_a_change_of_step_mid_walk_is_followed():
    def change(state, record):
        if record.steps_completed() == 2 and not any(s.get("op") == "set" for s in record.walk_statuses):
            return [{"v": 1, "op": "set", "intensity": 0.6, "duration": 1.2}]
        return []

    with HumanoidSim(SimConfig.from_yaml()) as sim:
        run = walk_in_process(sim, {"v": 1, "op": "walk", "steps": 6, "gait": "dynamic"}, timeout_s=25.0,
                              on_tick=change)  # fmt: skip
    summary = run.summary
    assert summary["outcome"] == "finished" and not summary["fell"], summary
    assert summary["parameter_changes"][0]["intensity"] == 0.6
    steps = [s for s in run.record.primitive_statuses if s["status"] == "accepted" and "step" in s["id"]]
    assert summary["duration_s"] > 6.6, "later steps take 1.2 s"
    landings = [s["result"]["landed_at_m"][0] for s in run.record.primitive_statuses
                if s["status"] == "finished" and "step" in s["id"]]  # fmt: skip
    lengths = [b - a for a, b in zip(landings, landings[1:])]
    assert lengths[-1] < 0.8 * lengths[1], f"shorter steps after the change: {lengths}"
    assert len(steps) == 6


def test_short_static_steps_lift_the_foot_and_land_it_where_it_was_sent():
    """A static half-step of a small intensity (I = 0.1: 1.5 cm ahead) still lifts the foot
    clear of the ground (the bending's intensity is at least MIN_BENDING_INTENSITY), so it
    lands near its target, not where the bending left it beside the other foot; and the
    swing's computed torque takes it there within 1 cm (PD alone: 1.5-2.7 cm beyond)."""
    with HumanoidSim(SimConfig.from_yaml()) as sim:
        walk = {"v": 1, "op": "walk", "steps": 2, "gait": "static", "intensity": 0.1}
        run = walk_in_process(sim, walk, timeout_s=20.0)
    assert run.summary["outcome"] == "finished" and not run.summary["fell"], run.summary
    landings = [s["result"] for s in run.record.primitive_statuses
                if s["status"] == "finished" and s["id"].endswith("stretching")]  # fmt: skip
    assert len(landings) == 2 and all(r["landing_error_m"] < 0.01 for r in landings), landings
    assert abs(run.summary["lateral_drift_m"]) < 0.03, run.summary


def test_static_half_steps_carry_a_tick_of_delay_without_the_learned_lean_chattering():
    """The paper's two static half-steps with every torque applied a step late still walk,
    and the learned models' torques stay smooth: with the trunk's lean rate unfiltered
    (TrunkLean.RATE_FILTER_S = 0) the held lean chattered by up to 120-130 N·m a tick in the second
    half-step's single support and the learned share of the torque rose from 4 % to 12 %."""
    with HumanoidSim(SimConfig.from_yaml()) as sim:
        walk = {"v": 1, "op": "walk", "steps": 2, "gait": "static"}
        run = walk_in_process(sim, walk, timeout_s=20.0, command_delay_steps=1)
    summary = run.summary
    assert summary["outcome"] == "finished" and not summary["fell"] and summary["steps_completed"] == 2, summary
    assert 0.0 < summary["torque_shares"]["learned"] < 0.08, summary["torque_shares"]
    assert run.torque_step_p99_nm() < 10.0, f"torque steps p99 {run.torque_step_p99_nm():.1f} N·m"


@pytest.fixture(scope="module")
def static_walks() -> dict[bool, lockstep.LockstepRun]:
    """The paper's two static half-steps without the learned support leg and with it."""
    runs = {}
    for learned_support in (False, True):
        with HumanoidSim(SimConfig.from_yaml()) as sim:
            walk = {"v": 1, "op": "walk", "steps": 2, "gait": "static"}
            runs[learned_support] = walk_in_process(sim, walk, timeout_s=20.0, learned_support=learned_support)
    return runs


def test_the_learned_support_leg_carries_the_static_gaits_single_support(static_walks):
    """With ``learned_support`` the learned support-leg stretching drives the single
    support leg's ankle pitch, knee and hip pitch in the static gait (limited to what the
    foot carries; its fallback on ticks outside its domain: the reflex's): two half-steps
    as in the paper still walk, a larger share of the torque is learned than without it,
    and every single-support tick is counted. Without it (the default) no joint's torque
    jumps by more than a few N·m from one tick to the next."""
    for learned_support, run in static_walks.items():
        ticks = run.record.diagnostics["/executor_diagnostics"]["support_ticks"]
        assert (sum(ticks.values()) > 1000) is learned_support, ticks  # two single supports of about 1 s
        summary = run.summary
        assert summary["outcome"] == "finished" and not summary["fell"] and summary["steps_completed"] == 2, summary
    without, with_support = (static_walks[k].summary["torque_shares"] for k in (False, True))
    assert with_support["learned"] > without["learned"], (without, with_support)
    assert with_support["fallback"] > without["fallback"], "some single-support ticks outside its domain"
    assert static_walks[False].torque_step_p99_nm() < 10.0, "the reflex's and the swing models' torques are smooth"


@pytest.mark.xfail(
    strict=True,
    reason="known, the reason learned_support is off by default: in the walk the learned support leg's torques "
    "chatter at 500 Hz (the model's own outputs swing by 100-250 N·m from tick to tick, and its ticks alternate "
    "with the reflex's fallback); low-passed, the robot fell in its first half-step; docs/primitives.md",
)
def test_the_learned_support_legs_torques_are_smooth(static_walks):
    assert static_walks[True].torque_step_p99_nm() < 10.0


def _pushed_walk(force_n, at_s: float, step_adjustment: bool, learned_set_down: bool):
    """Seven dynamic half-steps of 1.0 s, the pelvis pushed for 0.1 s at ``at_s``."""
    with HumanoidSim(SimConfig.from_yaml()) as sim:

        def push(state, record):
            if abs(state.time_s - at_s) < 0.5 * sim.time_step:
                sim.push(force_n, 0.1)
            return []

        walk = {"v": 1, "op": "walk", "steps": 7, "duration": 1.0}
        return walk_in_process(sim, walk, timeout_s=25.0, step_adjustment=step_adjustment, on_tick=push,
                               learned_set_down=learned_set_down)  # fmt: skip


def test_a_push_is_caught_by_moving_the_flying_foot():
    """To the left, 100 N for 0.1 s 0.1 s into the fifth half-step's single support (the
    left foot's), the reflex setting the feet down: the walk without step adjustment does not
    finish (benchmarks/push_recovery.py);
    with it the left foot lands further out, the next steps go on from there, and the walk
    finishes."""
    force, at_s = (0.0, 100.0, 0.0), 6.6
    caught = _pushed_walk(force, at_s, step_adjustment=True, learned_set_down=False)
    summary = caught.summary
    assert summary["outcome"] == "finished" and not summary["fell"], summary
    fifth = next(s for s in caught.record.primitive_statuses if s["status"] == "finished" and s["id"].endswith("step5"))
    assert fifth["result"]["step_adjustment_m"][1] > 0.05, fifth
    assert fifth["result"]["landing_error_m"] < 0.05, "it lands where the adjustment sent it"
    assert _pushed_walk(force, at_s, step_adjustment=False, learned_set_down=False).summary["steps_completed"] != 7


def test_a_push_hands_the_learned_set_down_back_to_the_reflex():
    """The learned stretching ignores the foothold: once a push is detected the reflex sets
    the foot down where the step adjustment sends it (without the hand-back this push
    ended the walk), and the steps before and after are the model's again."""
    caught = _pushed_walk((0.0, 100.0, 0.0), 6.6, step_adjustment=True, learned_set_down=True)
    summary = caught.summary
    assert summary["outcome"] == "finished" and not summary["fell"], summary
    results = {s["id"].rsplit("-", 1)[-1]: s["result"] for s in caught.record.primitive_statuses
               if s["status"] == "finished" and "touchdown_s" in s.get("result", {})}  # fmt: skip
    assert "push" in results["step5"]["learned_set_down"]["handed_back"], results["step5"]
    assert results["step5"]["step_adjustment_m"][1] > 0.02  # 3.3 cm (over 5 cm before the balance fixes)
    others = [results[f"step{k}"]["learned_set_down"].get("handed_back", "") for k in (1, 2, 3, 4, 7)]
    assert not any("push" in reason for reason in others), others


def test_a_stale_state_hands_the_learned_set_down_back_to_the_reflex(monkeypatch):
    """The executor node aborts its learned primitives when the state goes stale; a learned
    set-down under way goes back to the reflex the same way (here 0.15 s into the third
    step's set-down), and the walk goes on."""
    cores = []

    class Recorded(lockstep.ExecutorCore):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            cores.append(self)

    monkeypatch.setattr(lockstep, "ExecutorCore", Recorded)

    def stale_once(state, record):
        if abs(state.time_s - 5.0) < 0.5e-3:  # the third step: lift 4.5-4.85 s, set-down 4.85-5.2 s
            cores[0].abort_learned("joint state stale")
        return []

    walk = {"v": 1, "op": "walk", "steps": 4, "gait": "dynamic", "duration": 1.0}
    with HumanoidSim(SimConfig.from_yaml()) as sim:
        run = walk_in_process(sim, walk, timeout_s=20.0, learned_set_down=True, on_tick=stale_once)
    assert run.summary["outcome"] == "finished" and not run.summary["fell"], run.summary
    results = {s["id"].rsplit("-", 1)[-1]: s["result"] for s in run.record.primitive_statuses
               if s["status"] == "finished" and "touchdown_s" in s.get("result", {})}  # fmt: skip
    assert results["step3"]["learned_set_down"]["handed_back"] == "joint state stale", results["step3"]
    assert results["step4"]["learned_set_down"]["ticks"] > 100, "the next step's is the model's again"
    assert results["step4"]["learned_set_down"].get("handed_back") != "joint state stale"


@pytest.mark.parametrize("delay", [-1, 1.5, True])
def test_a_delay_that_is_not_a_whole_number_of_steps_is_refused(delay):
    with pytest.raises(ValueError, match="command_delay_steps must be a non-negative integer"):
        walk_in_process(None, {}, command_delay_steps=delay)


def test_a_command_delay_applies_each_ticks_torques_that_many_steps_later(monkeypatch):
    """The executor's torques numbered by their tick: with a delay of N steps the simulator
    is given, at tick k, the torques of tick k - N (the first ones until then)."""
    from humanoid_primitives.core.executor import ExecutorCore

    def numbered(self, state):
        self.ticks = getattr(self, "ticks", 0) + 1
        return np.full(self.model.n_joints, float(self.ticks))

    monkeypatch.setattr(ExecutorCore, "step", numbered)
    applied = []

    class Recording(HumanoidSim):
        def step(self, tau):
            applied.append(float(tau[0]))
            return super().step(np.zeros_like(tau))

    with Recording(SimConfig.from_yaml()) as sim:
        walk_in_process(sim, {}, stand_s=10.0, timeout_s=0.0095, command_delay_steps=np.int64(3))
    assert applied == [1.0, 1.0, 1.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0], applied
