"""The walk summary of ``hp launch --walk`` from what the scenario observed (no ROS)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from humanoid_primitives.scenario import WalkObserver, summarize


class Observed(SimpleNamespace):
    walk_end = WalkObserver.walk_end
    steps_completed = WalkObserver.steps_completed


def observed(pelvis, simulator=None, walk_statuses=None) -> Observed:
    return Observed(
        walk_statuses=walk_statuses or [{"status": "started", "t": 0.0}],
        primitive_statuses=[],
        pelvis=pelvis,
        diagnostics={"/simulator_diagnostics": simulator or {}},
        fallen=bool(simulator and simulator.get("fallen")),
    )


def test_a_finished_walk_counts_the_pelvis_from_start_to_end():
    pelvis = [(t, 0.05 * t, 0.0, 0.9) for t in range(7)]
    ends = [{"status": "started", "t": 0.0}, {"status": "finished", "t": 5.5}]
    summary = summarize(observed(pelvis, walk_statuses=ends), steps_planned=2)
    assert not summary["fell"] and summary["outcome"] == "finished"
    assert summary["distance_m"] == pytest.approx(0.30), "to the first sample at or after the end"
    assert summary["duration_s"] == pytest.approx(5.5)


def test_the_walk_is_measured_from_the_pelvis_before_its_start():
    """The walk command comes between two 1 Hz samples: the robot stood still at the one
    before (at the one after, the first weight transfer is on its way sideways)."""
    pelvis = [(0.0, 0.0, 0.0, 0.9), (1.0, 0.0, 0.0, 0.9), (2.0, 0.0, -0.04, 0.9), (3.0, 0.3, 0.01, 0.9)]
    ends = [{"status": "started", "t": 1.5}, {"status": "finished", "t": 2.5}]
    summary = summarize(observed(pelvis, walk_statuses=ends), steps_planned=1)
    assert summary["lateral_drift_m"] == pytest.approx(0.01) and summary["distance_m"] == pytest.approx(0.3)


def test_a_fall_is_no_distance_walked():
    """The pelvis flies forward as the robot falls: distance and speed stop at the last
    sample before the fall."""
    pelvis = [(t, 0.05 * t, 0.0, 0.9) for t in range(6)] + [(6.0, 0.9, 0.1, 0.2)]
    summary = summarize(observed(pelvis, {"fallen": True, "fallen_at_s": 5.5}), steps_planned=4)
    assert summary["fell"] and summary["outcome"] == "fell"
    assert summary["distance_m"] == pytest.approx(0.25)
    assert summary["duration_s"] == pytest.approx(5.0), "to the same sample"
    assert summary["speed_mps"] == pytest.approx(0.05)


def test_a_fall_after_the_walk_leaves_the_walk_as_it_was():
    pelvis = [(t, 0.05 * min(t, 5), 0.0, 0.9) for t in range(7)] + [(7.0, 0.9, 0.1, 0.2)]
    ends = [{"status": "started", "t": 0.0}, {"status": "finished", "t": 5.5}]
    summary = summarize(observed(pelvis, {"fallen": True, "fallen_at_s": 6.5}, ends), steps_planned=2)
    assert summary["fell"], "a fall is a fall"
    assert summary["distance_m"] == pytest.approx(0.25) and summary["duration_s"] == pytest.approx(5.5)


def test_a_step_made_the_closing_one_by_a_stand_is_no_step_length():
    """A ``stand`` turns the next step into the closing one by an update to intensity 0:
    its short landing counts as a closing touchdown, not in the step length."""
    from humanoid_primitives.scenario import touchdowns

    def step(identifier, side, x):
        landing = {"touched_down": True, "landed_at_m": [x, 0, 0]}
        return [{"id": identifier, "status": "started", "side": side},
                {"id": identifier, "status": "finished", "result": landing}]  # fmt: skip

    statuses = [*step("w.1-0-step1", "left", 0.35), *step("w.1-1-step2", "right", 0.70),
                {"id": "w.1-1-step3", "status": "accepted", "op": "update", "intensity": 0.0},
                *step("w.1-1-step3", "left", 0.75)]  # fmt: skip
    assert touchdowns(statuses) == [("left", 0.35, False), ("right", 0.70, False), ("left", 0.75, True)]
