"""Why support-leg stretching is not learned by the paper's pipeline (prints figures).

The learned primitives' data come from inverse dynamics of the robot with the pelvis held
and the foot in the air (the paper's eq. 3, no contact: ``learning/dataset.py``). A
support leg carries the body instead. This walks each gait in lockstep in one process
(``--steps`` half-steps, default parameters) and, every 20 ms of single support, compares
the torques applied to the support leg's learned joints (hip roll, hip pitch, knee) with
the held-pelvis inverse dynamics of the same leg state (the torques the pipeline would
have recorded for it; no acceleration term, which is small in stance).

Usage: python benchmarks/support_leg.py [--steps 8] [--gaits dynamic static]
"""

from __future__ import annotations

import argparse

import numpy as np

from humanoid_primitives.core.chains import LEG_JOINTS, SwingLeg
from humanoid_primitives.core.robot_model import SIDES
from humanoid_primitives.core.simulator import HumanoidSim, SimConfig
from humanoid_primitives.lockstep import walk_in_process

SINGLE_SUPPORT_LOAD_N = 300.0  # this foot carries at least this, the other nothing
SAMPLE_PERIOD_MS = 20
SETTLED_S = 3.0  # samples from this sim time on (after the stand and the first step's start)


def support_torques(gait: str, steps: int) -> tuple[np.ndarray, np.ndarray, dict]:
    """(applied (k, 3), held-pelvis inverse dynamics (k, 3)) N·m at the support leg's
    learned joints, and the walk's summary."""
    applied, held = [], []
    with HumanoidSim(SimConfig.from_yaml()) as sim:
        model = sim.model
        legs = {side: SwingLeg(model, side, posture=model.standing_posture()) for side in SIDES}

        def on_tick(state, record):
            if round(state.time_s * 1000) % SAMPLE_PERIOD_MS or state.time_s < SETTLED_S:
                return []
            for k, side in enumerate(SIDES):
                if state.foot_loads[k] > SINGLE_SUPPORT_LOAD_N and state.foot_loads[1 - k] <= 0.0:
                    leg = legs[side]
                    q_leg, dq_leg = state.q[leg.indices], state.dq[leg.indices]
                    applied.append(np.abs(state.tau[leg.indices]))
                    held.append(np.abs(leg.torques(q_leg, dq_leg, np.zeros(3))))
            return []

        try:
            run = walk_in_process(sim, {"v": 1, "op": "walk", "steps": steps, "gait": gait}, on_tick=on_tick)
        finally:
            for leg in legs.values():
                leg.close()
    return np.array(applied), np.array(held), run.summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=8)
    parser.add_argument("--gaits", nargs="+", default=["dynamic", "static"], choices=["dynamic", "static"])
    args = parser.parse_args()
    print(f"support leg in single support, median |torque| N·m ({', '.join(LEG_JOINTS)})")
    print(f"{'gait':8} {'half-steps':>10} {'samples':>8}   {'applied (the walk)':>22}   {'held pelvis, foot free':>22}")
    for gait in args.gaits:
        applied, held, summary = support_torques(gait, args.steps)
        if not len(applied):
            print(f"{gait:8} {summary['steps_completed']:>10} {0:>8}   (no single support sampled)")
            continue
        ours = " ".join(f"{v:6.1f}" for v in np.median(applied, axis=0))
        theirs = " ".join(f"{v:6.1f}" for v in np.median(held, axis=0))
        print(f"{gait:8} {summary['steps_completed']:>10} {len(applied):>8}   {ours:>22}   {theirs:>22}")


if __name__ == "__main__":
    main()
