"""The planner and the executor walk the dynamic gait in one process, in lockstep (the
graph's parts and messages without ROS transport)."""

from __future__ import annotations

from humanoid_primitives.core.simulator import HumanoidSim, SimConfig
from humanoid_primitives.lockstep import walk_in_process


def test_four_dynamic_half_steps_walk_at_the_pace_of_the_goal():
    with HumanoidSim(SimConfig.from_yaml()) as sim:
        run = walk_in_process(sim, {"v": 1, "op": "walk", "steps": 4, "gait": "dynamic"}, timeout_s=20.0)
    summary = run.summary
    assert summary["outcome"] == "finished" and not summary["fell"], summary
    assert summary["steps_completed"] == 4 and summary["touchdowns"] == ["left", "right", "left", "right"]
    assert summary["distance_m"] > 1.0, "four steps 0.35 m ahead of the other foot, the first one's half"
    assert summary["duration_s"] == 5.0, "the first step 1 s after the command, then one a second"
    assert abs(summary["lateral_drift_m"]) < 0.06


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


def _pushed_walk(force_n, at_s: float, step_adjustment: bool):
    """Seven dynamic half-steps, the pelvis pushed for 0.1 s at ``at_s``."""
    with HumanoidSim(SimConfig.from_yaml()) as sim:

        def push(state, record):
            if abs(state.time_s - at_s) < 0.5 * sim.time_step:
                sim.push(force_n, 0.1)
            return []

        walk = {"v": 1, "op": "walk", "steps": 7}
        return walk_in_process(sim, walk, timeout_s=25.0, step_adjustment=step_adjustment, on_tick=push)


def test_a_push_is_caught_by_moving_the_flying_foot():
    """To the left, 100 N for 0.1 s 0.1 s into the fifth half-step's single support (the
    left foot's): the walk without step adjustment does not finish (benchmarks/push_recovery.py);
    with it the left foot lands further out, the next steps go on from there, and the walk
    finishes."""
    force, at_s = (0.0, 100.0, 0.0), 6.6
    caught = _pushed_walk(force, at_s, step_adjustment=True)
    summary = caught.summary
    assert summary["outcome"] == "finished" and not summary["fell"], summary
    fifth = next(s for s in caught.record.primitive_statuses if s["status"] == "finished" and s["id"].endswith("step5"))
    assert fifth["result"]["step_adjustment_m"][1] > 0.05, fifth
    assert fifth["result"]["landing_error_m"] < 0.05, "it lands where the adjustment sent it"
    assert _pushed_walk(force, at_s, step_adjustment=False).summary["steps_completed"] != 7
