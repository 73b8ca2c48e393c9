"""LoopTimer: deadlines, late periods, pauses and dropped backlog (no ROS)."""

from __future__ import annotations

import time

from humanoid_primitives.core.loop import LoopTimer


def test_counts_late_periods_and_drops_a_long_backlog():
    timer = LoopTimer(0.001, max_backlog_s=0.003)
    for k in range(6):
        timer.tick_started()
        if k == 2:
            time.sleep(0.01)  # a stall: one late period, and a backlog of about 9 ms to drop
        timer.tick_done()
        timer.sleep()
    summary = timer.summary()
    assert summary["ticks"] == 6 and summary["periods"] == 5
    assert summary["late_periods"] >= 1 and summary["period_max_ms"] >= 10.0
    assert 0.005 <= timer.dropped_s <= 0.02, timer.dropped_s
    assert summary["compute_max_us"] >= 10_000


def test_a_pause_starts_a_fresh_deadline_and_is_not_counted():
    timer = LoopTimer(0.001)
    timer.tick_started()
    timer.tick_done()
    timer.pause()
    time.sleep(0.02)
    timer.tick_started()
    assert timer.periods == 0 and timer.late_periods == 0
    assert timer.next_deadline() > time.perf_counter() - 1e-4, "no backlog after a pause"
