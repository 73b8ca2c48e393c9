"""Closed-loop evaluation of a learned primitive (the paper's Fig. 7 test).

In the simulator, held as in the data generation (the pelvis; for a support leg its foot,
welded flat to the ground: :meth:`HumanoidSim.hold_foot_flat`), the learned joints (three
of a leg, the trunk's one) get only the SVR torques, computed every millisecond from the
current state; all other joints hold the chain's posture (PD within the explicit-stability
bound plus gravity, both of the held model). Measured: the distance between the
intensity's target of the task point (the ankle, the hip centre, or for the trunk its
joint angles: :mod:`humanoid_primitives.core.chains`) and where it ends up, in the task
point's unit (m or rad), every component's residual, and the movement time t_prim (until
its speed stays below 2 cm/s, or 0.02 rad/s; for a support leg's hip the norm of its x,
z and pitch rates together, m/s and rad/s).

The paper gives its starting angles as hip about x, hip about y and knee: 0°, 40°, 10° and
0°, 30°, 15°. It does not give its sign convention; here they are read as hip flexion (the
thigh forward, our hip_y negative) and knee flexion.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import asdict, dataclass

import numpy as np

from humanoid_primitives import paths
from humanoid_primitives.core.chains import RateFilter, chain_class, primitive_target
from humanoid_primitives.core.control import bounded_gains, gains_by_pattern
from humanoid_primitives.core.primitives import PrimitiveLibrary, duration_from_speed
from humanoid_primitives.core.robot_model import RobotModel
from humanoid_primitives.core.simulator import HumanoidSim, SimConfig
from humanoid_primitives.core.svr_model import SvrModel
from humanoid_primitives.learning.dataset import Recipe, sample_start

SETTLED_SPEED = 0.02  # m/s, rad/s
PELVIS_LIFT_M = 0.15  # the held pelvis is raised so that the swing foot never touches the ground
PAPER_CASES = (
    # intensity, speed S, start (hip x, hip y, knee) in rad, the paper's error (m) and t_prim (s)
    {"intensity": 0.41, "speed": 0.45, "start": (0.0, -np.radians(40), np.radians(10)), "paper_error_m": 0.063,
     "paper_t_prim_s": 0.69},
    {"intensity": 0.92, "speed": 0.70, "start": (0.0, -np.radians(30), np.radians(15)), "paper_error_m": 0.027,
     "paper_t_prim_s": 0.46},
)  # fmt: skip


@dataclass
class Trial:
    intensity: float
    speed: float
    start: list[float]
    error: float  # in the task point's unit (m, rad)
    residual: list[float]  # target - reached, per task component (m or rad; a support leg's hip: m, m, rad)
    t_prim_s: float
    outside_domain_share: float
    path: np.ndarray  # (k, 3 or 1): the task point (the ankle in the pelvis frame, m; the trunk's lean, rad;
    # a support leg's hip: x, z m and pitch rad in the foot frame)
    target: np.ndarray  # (3,) or (1,)


class PrimitiveEvaluation:
    """Runs closed-loop trials of a learned primitive's model (leg bending, leg stretching,
    inclination, support stretching)."""

    def __init__(self, model: SvrModel, recipe: Recipe) -> None:
        self.model = model
        self.recipe = recipe
        robot = RobotModel.load()
        self.chain = chain_class(recipe.primitive)(robot, recipe.side)
        self.foot_held = self.chain.held_link != robot.base_link
        config = SimConfig.from_yaml()
        if not self.foot_held:
            config = dataclasses.replace(config, fixed_base=True, base_lift=PELVIS_LIFT_M)
        try:
            self.sim = HumanoidSim(config, model=robot)
        except BaseException:
            self.chain.close()  # no physics server left behind by a failed start
            raise
        self.library = PrimitiveLibrary.load(model=robot)
        self.unit = self.chain.TASK_UNIT
        self.time_step = self.sim.time_step  # s between the samples of a trial's path
        self.held = self.chain.dynamics  # the held model: the pelvis's, or the foot's
        self.posture = self.chain.posture
        kp, kd = gains_by_pattern(robot)
        inertia = self.held.effective_joint_inertia(self.posture)
        self.kp, self.kd = bounded_gains(kp, kd, inertia, self.sim.time_step)

    def trial(self, start, intensity: float, speed: float) -> Trial:
        start = np.asarray(start, dtype=float)
        q = self.posture.copy()
        q[self.chain.indices] = start
        state = self.sim.reset(q)
        if self.foot_held:
            state = self.sim.hold_foot_flat(self.chain.held_link)
        target = primitive_target(
            self.chain, self.library, intensity, np.array(self.recipe.target_reference), self.recipe.primitive
        )
        duration = duration_from_speed(speed)
        steps = int(max(3.0 * duration, 1.5) / self.sim.time_step)
        path, speeds, outside = np.empty((steps, len(start))), np.empty(steps), 0
        rate_filter = RateFilter(self.chain.RATE_FILTER_S)  # as the executor feeds the model
        for k in range(steps):
            joints = self.chain.indices
            x, _ = self.chain.model_input(intensity, speed, state.q[joints], state.dq[joints], state, rate_filter)
            prediction = self.model.evaluate(x)
            outside += not prediction.in_domain
            tau = self.held.generalized_gravity(state.q)[6:] + self.kp * (self.posture - state.q) - self.kd * state.dq
            tau[self.chain.indices] = prediction.outputs
            self.sim.step(tau)
            state = self.sim.read_state()
            path[k] = self.chain.task_position(state.q[self.chain.indices])
            speeds[k] = np.linalg.norm(self.chain.jacobian(state.q[self.chain.indices]) @ state.dq[self.chain.indices])
        moving = np.flatnonzero(speeds >= SETTLED_SPEED)
        t_prim = (moving[-1] + 1) * self.sim.time_step if len(moving) else 0.0
        return Trial(
            intensity, speed, start.tolist(), self.chain.task_error(path[-1], target), (target - path[-1]).tolist(),
            float(t_prim), outside / steps, path, target,
        )  # fmt: skip

    def random_trials(self, n: int, seed: int) -> list[Trial]:
        rng = np.random.default_rng(seed)
        trials = []
        for _ in range(n):
            start = sample_start(self.chain, self.recipe, rng)
            trials.append(
                self.trial(start, rng.uniform(*self.recipe.intensity_range), rng.uniform(*self.recipe.speed_range))
            )
        return trials

    def close(self) -> None:
        self.sim.close()
        self.chain.close()


def report(paper_trials: list[Trial], random_trials: list[Trial], seed: int, unit: str = "m") -> dict:
    """The evaluation as JSON: errors named ``error_m`` (the ankle, a support leg's hip
    centre) or ``error_rad`` (the trunk)."""
    errors = np.array([t.error for t in random_trials])
    return {
        "unit": unit,
        "paper_cases": [
            {"intensity": t.intensity, "speed": t.speed, "start_rad": t.start, f"error_{unit}": t.error,
             "t_prim_s": t.t_prim_s, "paper_error_m": case["paper_error_m"], "paper_t_prim_s": case["paper_t_prim_s"],
             "outside_domain_share": t.outside_domain_share}
            for t, case in zip(paper_trials, PAPER_CASES)
        ],
        "random": {
            "n": len(random_trials), "seed": seed,
            f"median_error_{unit}": float(np.median(errors)) if len(errors) else None,
            f"p90_error_{unit}": float(np.percentile(errors, 90)) if len(errors) else None,
            f"max_error_{unit}": float(errors.max()) if len(errors) else None,
            "median_t_prim_s": float(np.median([t.t_prim_s for t in random_trials])) if len(errors) else None,
            "trials": [{(f"error_{unit}" if k == "error" else k): v for k, v in asdict(t).items()
                        if k not in ("path", "target")} for t in random_trials],
        },
    }  # fmt: skip


def write_json(path, document: dict) -> None:
    paths.write_atomically(path, (json.dumps(document, indent=2) + "\n").encode())


def format_error(value: float, unit: str, millimetres: bool = False) -> str:
    """A task-point error for people: the ankle's in cm (``millimetres``: in mm, for
    errors below 1 mm), the trunk's in degrees."""
    if unit != "m":
        return f"{np.degrees(value):.2f} deg"
    return f"{1000 * value:.3f} mm" if millimetres else f"{100 * value:.2f} cm"
