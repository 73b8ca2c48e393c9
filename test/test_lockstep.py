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
