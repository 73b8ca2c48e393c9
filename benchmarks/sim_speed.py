"""How fast the simulator runs (prints figures; quoted in docs/robot_and_simulator.md).

1. Free-running real-time factor of the headless core (DIRECT mode, 1 ms step) while the
   robot stands under the posture controller (the controller's own time is excluded):
   raw ``pybullet.stepSimulation``, ``HumanoidSim.step`` (torque validation, clamping,
   motor command, step), and step plus the full ``read_state`` read-out.
2. The simulator node in ``realtime`` mode, in its own process: achieved /joint_states
   publish rate at a subscriber, sim-time rate, and receive-interval percentiles.

Usage: python benchmarks/sim_speed.py [--seconds 5] [--node-seconds 10]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import numpy as np
import pybullet


def core_speed(sim_seconds: float) -> dict[str, float]:
    from humanoid_primitives.core.control import PostureController
    from humanoid_primitives.core.dynamics import RigidBodyDynamics
    from humanoid_primitives.core.simulator import HumanoidSim, SimConfig

    with HumanoidSim(SimConfig.from_yaml()) as sim:
        dynamics = RigidBodyDynamics(sim.model)
        q_ref = sim.model.standing_posture()
        state = sim.reset(q_ref)
        controller = PostureController(dynamics, q_ref, sim.time_step)
        steps = int(sim_seconds / sim.time_step)
        raw = step_only = full = 0.0
        for _ in range(steps):
            tau = controller.torques(state.q, state.dq, state.base_position, state.base_orientation)
            t0 = time.perf_counter()
            applied = sim.clamp(tau)
            pybullet.setJointMotorControlArray(
                sim.robot_id,
                sim._joint_ids,
                pybullet.TORQUE_CONTROL,
                forces=applied.tolist(),
                physicsClientId=sim.client_id,
            )
            t1 = time.perf_counter()
            pybullet.stepSimulation(physicsClientId=sim.client_id)
            t2 = time.perf_counter()
            sim._steps += 1  # keep the core's clock in step with the manual stepping above
            sim._tau = applied
            state = sim.read_state()
            t3 = time.perf_counter()
            raw += t2 - t1
            step_only += t2 - t0
            full += t3 - t0
        fell = sim.has_fallen(state)
        dynamics.close()
    simulated = steps * 1e-3
    return {
        "steps": steps,
        "rtf_stepSimulation": simulated / raw,
        "rtf_step": simulated / step_only,
        "rtf_step_and_readout": simulated / full,
        "fell": fell,
    }


def node_rate(seconds: float) -> dict[str, float]:
    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from humanoid_primitives.nodes.messages import LATEST_VALUE_QOS
    from humanoid_primitives.nodes.messages import seconds as stamp_seconds

    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("ROS_DOMAIN_ID", str(90 + os.getpid() % 10))
    os.environ.update({k: env[k] for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID")})
    process = subprocess.Popen(
        [sys.executable, "-m", "humanoid_primitives.nodes.simulator_node", "--ros-args", "-p", "clock_mode:=realtime"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    rclpy.init()
    node = Node("sim_speed_benchmark")
    arrivals: list[float] = []
    stamps: list[float] = []

    def on_state(msg: JointState) -> None:
        arrivals.append(time.perf_counter())
        stamps.append(stamp_seconds(msg.header.stamp))

    node.create_subscription(JointState, "/joint_states", on_state, LATEST_VALUE_QOS)
    try:
        deadline = time.monotonic() + 30
        while not arrivals and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        warm_up_end = time.monotonic() + 1.0
        while time.monotonic() < warm_up_end:
            rclpy.spin_once(node, timeout_sec=0.01)
        arrivals.clear()
        stamps.clear()
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.01)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        process.terminate()
        process.wait(timeout=10)
    wall = arrivals[-1] - arrivals[0]
    intervals_ms = np.diff(arrivals) * 1e3
    return {
        "messages": len(arrivals),
        "publish_rate_hz": (len(arrivals) - 1) / wall,
        "sim_time_rate": (stamps[-1] - stamps[0]) / wall,
        "lost_share": 1.0 - (len(stamps) - 1) / max(1, round((stamps[-1] - stamps[0]) / 1e-3)),
        "interval_p50_ms": float(np.percentile(intervals_ms, 50)),
        "interval_p99_ms": float(np.percentile(intervals_ms, 99)),
        "interval_max_ms": float(intervals_ms.max()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=5.0, help="sim seconds for the core measurement")
    parser.add_argument("--node-seconds", type=float, default=10.0, help="wall seconds for the node measurement")
    args = parser.parse_args()
    core = core_speed(args.seconds)
    print(f"core, headless, robot standing, {core['steps']} steps of 1 ms (fell: {core['fell']})")
    print(f"  real-time factor, pybullet.stepSimulation only      {core['rtf_stepSimulation']:6.2f} x")
    print(f"  real-time factor, HumanoidSim.step                  {core['rtf_step']:6.2f} x")
    print(
        f"  real-time factor, step + full state read-out        {core['rtf_step_and_readout']:6.2f} x   (goal >= 3 x)"
    )
    node = node_rate(args.node_seconds)
    print(f"simulator node, realtime mode, {args.node_seconds:g} s, subscriber in another process")
    print(f"  /joint_states publish rate at the subscriber        {node['publish_rate_hz']:8.1f} Hz (goal >= 990 Hz)")
    print(f"  sim time per wall time                              {node['sim_time_rate']:8.4f}")
    print(f"  steps not seen by the subscriber                    {100 * node['lost_share']:8.2f} %")
    print(
        f"  receive interval p50 / p99 / max                    {node['interval_p50_ms']:.3f} / "
        f"{node['interval_p99_ms']:.3f} / {node['interval_max_ms']:.3f} ms"
    )


if __name__ == "__main__":
    main()
