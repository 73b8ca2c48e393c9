"""Timing of the node graph: the three nodes launched as processes (as `hp launch` does),
the robot standing, for each of rclpy's SingleThreadedExecutor and EventsExecutor.

Prints, side by side: the executor loop's achieved rate and share of periods over 2 ms
(counted over the measured span), its per-tick compute p50/p99/max (from the tick's start
to its torques being published, over the ticks that had a new state to compute them for;
last 10 s, from /executor_diagnostics) and the same of every tick's whole work (which also
holds the contact-force refresh every 10th tick, done after the torques are out), the
simulator loop's rate, and the sim -> executor -> sim round trip (from publishing a state
to receiving the command stamped with it; last 10 s), the longest executor period, the
simulator watchdog's expiries (20 ms of sim time without a valid command: safe damping)
and when the robot fell, if it did.

Usage: python benchmarks/loop.py [--seconds 30] [--warmup 5] [--clock-mode realtime]
Goals (issue 5): rate >= 999 Hz, <= 0.1 % of periods over 2 ms, compute p99 <= 200 us.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String

from humanoid_primitives.launch import Launcher, LaunchOptions


class DiagnosticsListener(Node):
    def __init__(self, context) -> None:
        super().__init__("loop_benchmark", context=context)
        self.latest: dict[str, tuple[float, dict]] = {}
        for topic in ("/executor_diagnostics", "/simulator_diagnostics"):
            self.create_subscription(String, topic, self._store(topic), 10)

    def _store(self, topic):
        def store(msg: String) -> None:
            self.latest[topic] = (time.monotonic(), json.loads(msg.data))

        return store


def spin_for(executor, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)


def measure(kind: str, args, domain_id: int) -> dict:
    log = tempfile.NamedTemporaryFile("w", prefix=f"loop_{kind}_", suffix=".log", delete=False)
    options = LaunchOptions(domain_id=domain_id, clock_mode=args.clock_mode, spin_executor=kind)
    launcher = Launcher(options, out=log)
    os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    listener = DiagnosticsListener(context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(listener)
    try:
        launcher.start()
        deadline = time.monotonic() + 90
        while len(listener.latest) < 2 and time.monotonic() < deadline and launcher.dead_node() is None:
            executor.spin_once(timeout_sec=0.1)
        if len(listener.latest) < 2:
            raise RuntimeError(f"the graph did not come up; see {log.name}")
        spin_for(executor, args.warmup)
        wall_a, executor_a = listener.latest["/executor_diagnostics"]
        sim_wall_a, sim_a = listener.latest["/simulator_diagnostics"]
        spin_for(executor, args.seconds)
        wall_b, executor_b = listener.latest["/executor_diagnostics"]
        sim_wall_b, sim_b = listener.latest["/simulator_diagnostics"]
        if launcher.dead_node() is not None:
            raise RuntimeError(f"{launcher.dead_node()} died; see {log.name}")
    finally:
        executor.shutdown()
        listener.destroy_node()
        context.try_shutdown()
        launcher.stop()
        log.close()
    loop_a, loop_b = executor_a["loop"], executor_b["loop"]
    periods = loop_b["periods"] - loop_a["periods"]
    return {
        "executor rate (Hz)": (loop_b["ticks"] - loop_a["ticks"]) / (wall_b - wall_a),
        "periods over 2 ms (%)": 100.0 * (loop_b["late_periods"] - loop_a["late_periods"]) / max(periods, 1),
        "compute p50 (us)": loop_b["compute_p50_us"],
        "compute p99 (us)": loop_b["compute_p99_us"],
        "compute max (us)": loop_b["compute_max_us"],
        "tick work p50 (us)": loop_b["work_p50_us"],
        "tick work p99 (us)": loop_b["work_p99_us"],
        "tick work max (us)": loop_b["work_max_us"],
        "sim steps per s": (sim_b["steps"] - sim_a["steps"]) / (sim_wall_b - sim_wall_a),
        "round trip p50 (ms)": sim_b["round_trip_p50_ms"],
        "round trip p99 (ms)": sim_b["round_trip_p99_ms"],
        "executor period max, whole run (ms)": loop_b["period_max_ms"],
        "sim watchdog expiries": sim_b["watchdog_expiries"] - sim_a["watchdog_expiries"],
        "robot fell at (sim s)": sim_b["fallen_at_s"] if sim_b["fallen"] else "no",
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--warmup", type=float, default=5.0)
    parser.add_argument("--clock-mode", choices=("realtime", "lockstep"), default="realtime")
    parser.add_argument("--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "42")))
    args = parser.parse_args()
    kinds = ("single_threaded", "events")
    results = {kind: measure(kind, args, args.domain_id) for kind in kinds}
    print(f"{args.seconds:g} s standing, simulator clock {args.clock_mode}, 3 node processes on this machine")
    print(f"{'':26}" + "".join(f"{kind:>18}" for kind in kinds))
    for key in results[kinds[0]]:
        cells = []
        for kind in kinds:
            value = results[kind][key]
            cells.append(f"{value:18.3f}" if isinstance(value, float) else f"{value!s:>18}")
        print(f"{key:26}" + "".join(cells))
    print("goals: rate >= 999 Hz, periods over 2 ms <= 0.1 %, compute p99 <= 200 us")


if __name__ == "__main__":
    main()
