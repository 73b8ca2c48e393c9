"""Sweep of the foot contact's stiffness and damping (prints a table; the choice in
config/simulator.yaml is documented in docs/robot_and_simulator.md from this output).

For each (stiffness, damping): the robot is dropped from 1 cm onto its feet and then held
standing by the posture controller for 2 s. Reported: static sink of the loaded contact
spheres (mm), chatter (standard deviation of the total normal force over the last second,
N, and the largest per-point standard deviation), the peak total force of the landing as
a multiple of body weight, whether the feet left the ground again after landing (bounce),
falls, and the roll stiffness of one foot on its four corner spheres relative to the
toppling stiffness m·g·h of the body standing on it (below 1 the robot cannot stand on one
leg however stiff its ankle: the foot itself rolls over).

Usage: python benchmarks/contact_sweep.py [--seconds 2]
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np
import pybullet

from humanoid_primitives.core.control import PostureController
from humanoid_primitives.core.dynamics import RigidBodyDynamics
from humanoid_primitives.core.simulator import GRAVITY_MPS2, ContactParams, HumanoidSim, SimConfig

STIFFNESS = (3e4, 1e5, 3e5, 1e6)
DAMPING = (3e2, 1e3, 3e3, 1e4)


def trial(stiffness: float, damping: float, seconds: float, dynamics: RigidBodyDynamics) -> dict:
    base = SimConfig.from_yaml()
    config = SimConfig(
        time_step=base.time_step,
        solver_iterations=base.solver_iterations,
        solver_residual_threshold=base.solver_residual_threshold,
        cone_friction=base.cone_friction,
        contact=ContactParams(stiffness=stiffness, damping=damping, lateral_friction=base.contact.lateral_friction),
    )
    with HumanoidSim(config, dynamics.model) as sim:
        q_ref = sim.model.standing_posture()
        state = sim.reset(q_ref)
        position, orientation = state.base_position + [0, 0, 0.01], state.base_orientation
        pybullet.resetBasePositionAndOrientation(
            sim.robot_id, position.tolist(), orientation.tolist(), physicsClientId=sim.client_id
        )
        state = sim.read_state()
        controller = PostureController(dynamics, q_ref, sim.time_step)
        weight = sim.model.total_mass * GRAVITY_MPS2
        totals, per_point = [], []
        landed = bounced = fell = False
        for _ in range(int(seconds / sim.time_step)):
            sim.step(controller.torques(state.q, state.dq, state.base_position, state.base_orientation))
            state = sim.read_state()
            total = state.contact_forces.sum()
            if total > 0.5 * weight:
                landed = True
            elif landed and total == 0.0:
                bounced = True
            totals.append(total)
            per_point.append(state.contact_forces)
            fell = fell or sim.has_fallen(state)
        contacts = pybullet.getContactPoints(bodyA=sim.robot_id, bodyB=sim.ground_id, physicsClientId=sim.client_id)
        sink_mm = -1e3 * np.mean([c[8] for c in contacts if c[9] > 1.0]) if contacts else float("nan")
    last = int(1.0 / config.time_step)
    totals, per_point = np.array(totals), np.array(per_point)
    return {
        "sink_mm": sink_mm,
        "chatter_total_n": float(totals[-last:].std()),
        "chatter_point_n": float(per_point[-last:].std(axis=0).max()),
        "peak_weights": float(totals.max() / weight),
        "bounce": bounced,
        "fell": fell,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=2.0)
    args = parser.parse_args()
    dynamics = RigidBodyDynamics()
    chosen = SimConfig.from_yaml().contact
    header = (
        "stiffness N/m",
        "damping N.s/m",
        "sink mm",
        "chatter N",
        "point N",
        "landing xW",
        "bounce",
        "fell",
        "1-leg roll",
    )
    widths = (13, 13, 8, 10, 8, 10, 6, 5, 10)
    model = dynamics.model
    corners = [offset for _, parent, offset in model.contact_points if parent == "left_foot"]
    half_width = (max(c[1] for c in corners) - min(c[1] for c in corners)) / 2
    toppling = model.total_mass * GRAVITY_MPS2 * 0.92  # N·m/rad, centre of mass about 0.92 m up
    print(" ".join(f"{name:>{width}}" for name, width in zip(header, widths)))
    for stiffness, damping in itertools.product(STIFFNESS, DAMPING):
        r = trial(stiffness, damping, args.seconds, dynamics)
        mark = "  <- config" if (stiffness, damping) == (chosen.stiffness, chosen.damping) else ""
        print(
            f"{stiffness:13.0e} {damping:13.0e} {r['sink_mm']:8.2f} {r['chatter_total_n']:10.2f} "
            f"{r['chatter_point_n']:8.2f} {r['peak_weights']:10.2f} {str(r['bounce']):>6} {str(r['fell']):>5} "
            f"{4 * stiffness * half_width**2 / toppling:10.2f}{mark}"
        )
    dynamics.close()


if __name__ == "__main__":
    main()
