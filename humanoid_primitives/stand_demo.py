"""``hp stand``: the robot standing in the simulator, headless, with a summary and a picture.

The torques come from :class:`PostureController` (PD about the standing posture plus the
static-equilibrium torques); nothing else holds the robot up.
"""

from __future__ import annotations

import contextlib
import io
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from humanoid_primitives import paths
from humanoid_primitives.core.control import PostureController
from humanoid_primitives.core.dynamics import RigidBodyDynamics
from humanoid_primitives.core.simulator import GRAVITY_MPS2, HumanoidSim, SimConfig


@dataclass
class StandSummary:
    sim_duration_s: float
    wall_duration_s: float
    pelvis_height_start_m: float
    pelvis_height_min_m: float
    pelvis_height_max_m: float
    mean_contact_force_last_s_n: float
    weight_n: float
    max_joint_error_rad: float
    fell: bool
    cop_m: np.ndarray

    def lines(self) -> list[str]:
        cop = ", ".join(f"{side} ({x:+.3f}, {y:+.3f})" for side, (x, y) in zip(("left", "right"), self.cop_m[:, :2]))
        return [
            f"simulated        {self.sim_duration_s:.2f} s in {self.wall_duration_s:.2f} s wall "
            f"(real-time factor {self.sim_duration_s / self.wall_duration_s:.2f})",
            f"pelvis height    start {self.pelvis_height_start_m:.4f} m, range "
            f"[{self.pelvis_height_min_m:.4f}, {self.pelvis_height_max_m:.4f}] m",
            f"contact forces   {self.mean_contact_force_last_s_n:.1f} N over the 12 points "
            f"(mean of the last second) vs weight {self.weight_n:.1f} N "
            f"({100 * (self.mean_contact_force_last_s_n / self.weight_n - 1):+.2f} %)",
            f"centre of press. {cop} m",
            f"posture error    max {np.degrees(self.max_joint_error_rad):.2f} deg",
            f"fell             {'yes' if self.fell else 'no'}",
        ]


def stand(duration_s: float = 5.0, picture: Path | None = None, config: SimConfig | None = None) -> StandSummary:
    """Hold the robot standing for ``duration_s`` of sim time; optionally write a PNG."""
    config = config or SimConfig.from_yaml()
    if not np.isfinite(duration_s) or duration_s < config.time_step:
        raise ValueError(f"duration must be a positive number of seconds (at least one step), got {duration_s}")
    with HumanoidSim(config) as sim, contextlib.closing(RigidBodyDynamics(sim.model)) as dynamics:
        q_ref = sim.model.standing_posture()
        state = sim.reset(q_ref)
        controller = PostureController(dynamics, q_ref, sim.time_step)
        steps = int(round(duration_s / sim.time_step))
        heights = np.empty(steps)
        forces = np.empty(steps)
        fell = False
        start_height = state.base_position[2]
        wall_start = time.perf_counter()
        for k in range(steps):
            sim.step(controller.torques(state.q, state.dq, state.base_position, state.base_orientation))
            state = sim.read_state()
            heights[k] = state.base_position[2]
            forces[k] = state.contact_forces.sum()
            fell = fell or sim.has_fallen(state)
        wall = time.perf_counter() - wall_start
        last_second = forces[-min(steps, int(round(1.0 / sim.time_step))) :]
        summary = StandSummary(
            sim_duration_s=steps * sim.time_step,
            wall_duration_s=wall,
            pelvis_height_start_m=start_height,
            pelvis_height_min_m=float(heights.min()),
            pelvis_height_max_m=float(heights.max()),
            mean_contact_force_last_s_n=float(last_second.mean()),
            weight_n=sim.model.total_mass * GRAVITY_MPS2,
            max_joint_error_rad=float(np.abs(state.q - q_ref).max()),
            fell=fell,
            cop_m=state.cop,
        )
        if picture is not None:
            write_png(Path(picture), sim.render(800, 600))
    return summary


def write_png(path: Path, rgb: np.ndarray) -> None:
    """Write an (h, w, 3) uint8 image as PNG, atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    plt.imsave(buffer, rgb, format="png")
    paths.write_atomically(path, buffer.getvalue())
