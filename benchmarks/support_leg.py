"""Why support-leg stretching is not learned by the paper's pipeline, what data with the
foot held instead would say, and where the walk's torque goes (prints figures).

The learned primitives' data come from inverse dynamics of the robot with the pelvis held
and the foot in the air (the paper's eq. 3, no contact: ``learning/dataset.py``). A
support leg carries the body instead. This walks each gait in lockstep in one process
(``--steps`` half-steps, default parameters but the learned support leg off: the reflex's
support leg is what it measures) and, every 20 ms of single support, compares
the torques applied to the support leg's learned joints (hip roll, hip pitch, knee) with
the held-pelvis inverse dynamics of the same leg state (the torques the pipeline would
have recorded for it; no acceleration term, which is small in stance), and with the
inverse dynamics of the whole robot rooted at the support foot, held in place
(``RobotModel.rooted_at``: every joint's angle and speed, accelerations from the speeds
of the tick before) — what a support-leg primitive learned from foot-held data would be
trained on; its median difference from the applied torques says how far the walk's foot
is from held, and so does the support foot's linear acceleration (every tick of single
support; a held foot has none). It also splits
the Σ|τ| applied over the whole walk (every tick from the walk command on) by the role of
the joints: the joints the learned primitives drive (a swing leg's hip roll, hip pitch and
knee; the lumbar pitch), the support legs', and the rest — the ceiling on the share of
torque that learned swing and trunk primitives can give.

Usage: python benchmarks/support_leg.py [--steps 8] [--gaits dynamic static]
"""

from __future__ import annotations

import argparse

import numpy as np

from humanoid_primitives.core.chains import LEG_JOINTS, SwingLeg
from humanoid_primitives.core.dynamics import RigidBodyDynamics
from humanoid_primitives.core.robot_model import SIDES
from humanoid_primitives.core.simulator import HumanoidSim, SimConfig
from humanoid_primitives.lockstep import walk_in_process

SINGLE_SUPPORT_LOAD_N = 300.0  # this foot carries at least this, the other nothing
SAMPLE_PERIOD_MS = 20
SETTLED_S = 3.0  # samples from this sim time on (after the stand and the first step's start)


ROLES = (
    "swing leg: hip roll, hip pitch, knee",
    "swing leg: hip yaw, ankle, toe",
    "single support leg: hip roll, hip pitch, knee",
    "single support leg: hip yaw, ankle, toe",
    "legs in double support",
    "lumbar pitch",
    "the rest of the trunk, neck, arms",
)


def joint_roles(model, loads: np.ndarray) -> np.ndarray:
    """(n_joints,) index into :data:`ROLES` of each joint with the feet carrying ``loads``
    (2,) N (left, right): a foot without load swings, the other one supports."""
    swinging = [side for k, side in enumerate(SIDES) if loads[k] <= 0.0 and loads[1 - k] > 0.0]
    roles = np.full(model.n_joints, ROLES.index("the rest of the trunk, neck, arms"))
    for name, index in model.joint_index.items():
        side, _, joint = name.partition("_")
        if name == "lumbar_y":
            roles[index] = ROLES.index("lumbar pitch")
        elif side in SIDES and joint in LEG_JOINTS + ("hip_z", "ankle_y", "ankle_x", "toe"):
            if not swinging:
                roles[index] = ROLES.index("legs in double support")
            else:
                role = "swing leg" if side == swinging[0] else "single support leg"
                part = "hip roll, hip pitch, knee" if joint in LEG_JOINTS else "hip yaw, ankle, toe"
                roles[index] = ROLES.index(f"{role}: {part}")
    return roles


def support_torques(gait: str, steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
    """(applied (k, 3), held-pelvis inverse dynamics (k, 3), foot-held inverse dynamics less
    applied (k, 3)) N·m at the support leg's learned joints, the support foot's linear
    acceleration m/s² at every tick of single support, Σ|τ| (len(ROLES),) N·m·ticks applied
    by role over the walk, and the walk's summary."""
    applied, held, foot_held, foot_acceleration = [], [], [], []
    by_role = np.zeros(len(ROLES))
    with HumanoidSim(SimConfig.from_yaml()) as sim:
        model = sim.model
        legs = {side: SwingLeg(model, side, posture=model.standing_posture()) for side in SIDES}
        feet = {side: RigidBodyDynamics(model.rooted_at(f"{side}_foot"), fixed_base=True) for side in SIDES}
        roles_by_loads = {}  # (left loaded, right loaded) -> joint_roles of such loads, computed once
        floating = RigidBodyDynamics(model)
        before = {}  # the tick before: time s, joint speeds (n_joints,) rad/s, support foot and its velocity (3,) m/s

        def on_tick(state, record):
            if record.walk_statuses:  # from the walk command on
                loaded = tuple(bool(load > 0.0) for load in state.foot_loads)
                if loaded not in roles_by_loads:
                    roles_by_loads[loaded] = joint_roles(model, state.foot_loads)
                np.add.at(by_role, roles_by_loads[loaded], np.abs(state.tau))
            last_t, last_dq, last_foot = before.get("t", -1.0), before.get("dq"), before.get("foot")
            single = [side for k, side in enumerate(SIDES)
                      if state.foot_loads[k] > SINGLE_SUPPORT_LOAD_N and state.foot_loads[1 - k] <= 0.0]  # fmt: skip
            foot = None
            if single and state.time_s >= SETTLED_S:
                jacobian = floating.point_jacobian(f"{single[0]}_foot", state.q, (0.0, 0.0, 0.0), state.base_position,
                                                   state.base_orientation)[:3]  # fmt: skip
                foot = (single[0], jacobian @ np.r_[state.base_linear_velocity, state.base_angular_velocity, state.dq])
                if last_foot is not None and last_foot[0] == single[0]:
                    foot_acceleration.append(np.linalg.norm(foot[1] - last_foot[1]) / (state.time_s - last_t))
            before.update(t=state.time_s, dq=state.dq.copy(), foot=foot)
            if round(state.time_s * 1000) % SAMPLE_PERIOD_MS or state.time_s < SETTLED_S or last_dq is None:
                return []
            for k, side in enumerate(SIDES):
                if state.foot_loads[k] > SINGLE_SUPPORT_LOAD_N and state.foot_loads[1 - k] <= 0.0:
                    leg = legs[side]
                    q_leg, dq_leg = state.q[leg.indices], state.dq[leg.indices]
                    applied.append(np.abs(state.tau[leg.indices]))
                    held.append(np.abs(leg.torques(q_leg, dq_leg, np.zeros(3))))
                    ddq = (state.dq - last_dq) / (state.time_s - last_t)
                    foot_held.append(feet[side].inverse_dynamics(state.q, state.dq, ddq)[6 + leg.indices]
                                     - state.tau[leg.indices])  # fmt: skip
            return []

        try:
            run = walk_in_process(
                sim, {"v": 1, "op": "walk", "steps": steps, "gait": gait}, on_tick=on_tick, learned_support=False
            )  # the reflex's support leg, as the figures are of it
        finally:
            for dynamics in (*legs.values(), *feet.values(), floating):
                dynamics.close()
    return np.array(applied), np.array(held), np.array(foot_held), np.array(foot_acceleration), by_role, run.summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=8)
    parser.add_argument("--gaits", nargs="+", default=["dynamic", "static"], choices=["dynamic", "static"])
    args = parser.parse_args()
    print(f"support leg in single support, median |torque| N·m ({', '.join(LEG_JOINTS)}); last column: median "
          "|foot-held inverse dynamics - applied|")  # fmt: skip
    print(f"{'gait':8} {'half-steps':>10} {'samples':>8}   {'applied (the walk)':>22}   {'held pelvis, foot free':>22}"
          f"   {'foot held: difference':>22}")  # fmt: skip
    shares, shaking = {}, {}
    for gait in args.gaits:
        applied, held, foot_held, shaking[gait], by_role, summary = support_torques(gait, args.steps)
        shares[gait] = (by_role / by_role.sum(), summary)
        if not len(applied):
            print(f"{gait:8} {summary['steps_completed']:>10} {0:>8}   (no single support sampled)")
            continue
        columns = [" ".join(f"{v:6.1f}" for v in np.median(values, axis=0)) for values in (applied, held)]
        columns.append(" ".join(f"{v:6.1f}" for v in np.median(np.abs(foot_held), axis=0)))
        row = "   ".join(f"{column:>22}" for column in columns)
        print(f"{gait:8} {summary['steps_completed']:>10} {len(applied):>8}   {row}")
    print()
    print("support foot's linear acceleration in single support, every tick, m/s² (a held foot: 0)")
    for gait, accelerations in shaking.items():
        if len(accelerations):
            p50, p90, top = np.percentile(accelerations, [50, 90, 100])
            print(f"{gait:8} {len(accelerations):>8} ticks   p50 {p50:5.2f}   p90 {p90:5.2f}   max {top:6.1f}")
    print()
    print("share of the walk's Σ|τ| by the joints' role (the same walks)")
    print(f"{'':46}" + "".join(f"{gait:>10}" for gait in shares))
    for k, role in enumerate(ROLES):
        print(f"{role:46}" + "".join(f"{share[k]:10.1%}" for share, _ in shares.values()))
    learned = "".join(f"{summary['learned_torque_share']:10.1%}" for _, summary in shares.values())
    print(f"{'learned (the walk summary)':46}" + learned)


if __name__ == "__main__":
    main()
