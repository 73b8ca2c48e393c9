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


def test_compute_ends_at_the_output_and_work_at_the_end_of_the_tick():
    timer = LoopTimer(0.001)
    for _ in range(3):
        timer.tick_started()
        timer.output_sent()
        time.sleep(0.003)  # work after the output (the executor's deferred refresh)
        timer.tick_done()
    for _ in range(3):
        timer.tick_started()
        timer.tick_done()  # no output (no new state): work only
    summary = timer.summary()
    assert len(timer.compute_s) == 3 and len(timer.work_s) == 6
    assert summary["compute_max_us"] < 1000
    assert summary["work_max_us"] >= 3000


def test_a_loop_that_marks_no_output_computes_the_whole_tick():
    timer = LoopTimer(0.001)
    timer.tick_started()
    time.sleep(0.003)
    timer.tick_done()
    assert timer.summary()["compute_max_us"] >= 3000


def test_a_pause_starts_a_fresh_deadline_and_is_not_counted():
    timer = LoopTimer(0.001)
    timer.tick_started()
    timer.tick_done()
    timer.pause()
    time.sleep(0.02)
    timer.tick_started()
    assert timer.periods == 0 and timer.late_periods == 0
    assert timer.next_deadline() > time.perf_counter() - 1e-4, "no backlog after a pause"


def test_a_late_loop_still_takes_its_input_every_tick(ros_context):
    """Every tick over its period (always behind its deadlines): each one must still run a
    ready callback, or a catching-up simulator never hears a command."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from std_msgs.msg import String

    from humanoid_primitives.nodes.common import FixedRateLoop

    node = Node("late_loop", context=ros_context)
    received: list[str] = []
    node.create_subscription(String, "/late_loop", lambda msg: received.append(msg.data), 10)
    publisher = node.create_publisher(String, "/late_loop", 10)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    ticks = 0

    def tick() -> bool:
        nonlocal ticks
        ticks += 1
        publisher.publish(String(data=str(ticks)))
        time.sleep(0.003)  # three periods
        if ticks == 40:
            loop.running = False
        return True

    loop = FixedRateLoop(node, LoopTimer(0.001), tick, "late loop")
    try:
        loop.run(executor)
    finally:
        executor.shutdown()
        node.destroy_node()
    assert ticks == 40 and loop.error is None
    assert len(received) >= 38, f"{len(received)} of 40 messages taken by a loop always late"
