"""A learned primitive at run time: its SVR model bound to the chain it drives, and the
blend between a model's torques and its fallback's.

:class:`LearnedPrimitive` turns a chain's state on the ground or with the pelvis held into
the model's input (the chain's training frame, the trained side's signs for the mirrored
leg, the chain's rate filter) and its outputs back into the chain's torques;
:class:`ModelBlend` moves each chain's share between its model and its fallback (the
executor's, :mod:`humanoid_primitives.core.executor`).
"""

from __future__ import annotations

import numpy as np

from humanoid_primitives.core.chains import RateFilter, chain_class
from humanoid_primitives.core.dynamics import RigidBodyDynamics
from humanoid_primitives.core.primitives import PrimitiveLibrary, duration_from_speed
from humanoid_primitives.core.robot_model import SIDES, RobotModel
from humanoid_primitives.core.svr_model import SvrModel

# A learned primitive's model takes its joints over from the fallback (and gives them back) gradually, its share of
# their torques moving by at most one time step's worth of this per tick: towards 1 while its input is in its training
# domain, towards 0 outside (a per-tick switch between model and fallback torques chattered, 100-160 N·m a tick)
MODEL_BLEND_S = 0.02


class LearnedPrimitive:
    """A learned primitive's model (``meta['primitive']``) with the chain it drives
    (:func:`~humanoid_primitives.core.chains.chain_class`): a leg primitive for both legs
    (trained on ``meta['recipe']['side']``, mirrored for the other), the trunk's
    inclination for its one chain (side None). ``task``, ``unit``: the name and unit of the
    task point (ankle, m; trunk, rad)."""

    def __init__(self, model: SvrModel, robot: RobotModel, library: PrimitiveLibrary, fixed: RigidBodyDynamics):
        self.model = model
        self.primitive = model.meta["primitive"]
        recipe = model.meta["recipe"]
        chain = chain_class(self.primitive)
        self.task, self.unit = chain.TASK, chain.TASK_UNIT
        self.trained_side = recipe["side"]
        self.intensity_range = tuple(recipe["intensity_range"])
        self.speed_range = tuple(recipe["speed_range"])
        self.chains = {side: chain(robot, side, dynamics=fixed) for side in (SIDES if chain.SIDED else (None,))}
        self._rate_filters = {side: RateFilter(chain.RATE_FILTER_S) for side in self.chains}
        indices = self.chains[self.trained_side].indices
        amplitudes = library[self.primitive].amplitudes(robot, self.trained_side)[indices]
        reference = np.asarray(recipe["target_reference"], float)
        self._signs = {}  # per side: the signs of (joint vectors, task vectors) from the trained side
        self.target_posture = {}  # per side: (n,) rad at intensity 0 and the change per unit intensity
        for side in self.chains:
            same = side == self.trained_side
            signs = (np.ones(len(indices)), np.ones(len(indices))) if same else (chain.MIRROR_Q, chain.MIRROR_TASK)
            self._signs[side] = signs
            self.target_posture[side] = (signs[0] * reference, signs[0] * amplitudes)
        self._input = np.empty(len(model.input_names))  # the model's input, written in place every tick

    @property
    def duration_range(self) -> tuple[float, float]:
        return duration_from_speed(self.speed_range[1]), duration_from_speed(self.speed_range[0])

    def target_joint_posture(self, side: str | None, intensity: float) -> np.ndarray:
        """(n,) rad: the chain's posture whose task point is the target of ``intensity``."""
        base, change = self.target_posture[side]
        return base + intensity * change

    def target(self, side: str | None, intensity: float) -> np.ndarray:
        """The task-point target: the ankle in the pelvis frame (3,) m, the trunk's lean (1,) rad."""
        return self.chains[side].task_position(self.target_joint_posture(side, intensity))

    def target_error(self, side: str | None, intensity: float, q: np.ndarray, state) -> float:
        """The task point of the chain's joints ``q`` in ``state`` from the target of
        ``intensity`` (m, rad)."""
        chain = self.chains[side]
        q, _ = chain.training_frame(q, np.zeros_like(q), state)
        return float(np.linalg.norm(chain.task_position(q) - self.target(side, intensity)))

    def evaluate(self, side: str | None, intensity: float, speed: float, q: np.ndarray, dq: np.ndarray, state):
        """(torques (n,) N·m, in_domain, reason, task-point velocity (m/s in the pelvis
        frame, rad/s)) for the chain's joints ``q``, ``dq`` in ``state`` (its pelvis and
        time). The rates are the chain's rate filter's (``RATE_FILTER_S``), in the model's
        input and in the velocity returned alike."""
        signs = self._signs[side]
        x, velocity = self.chains[side].model_input(intensity, speed, q, dq, state, self._rate_filters[side], signs,
                                                    out=self._input)  # fmt: skip
        prediction = self.model.evaluate(x)
        return signs[0] * prediction.outputs, prediction.in_domain, prediction.reason, velocity


class ModelBlend:
    """The share (0 to 1) each chain's learned model has of its joints' torques, the rest
    being its fallback's, keyed by chain (a side; None: the trunk). Each tick a model runs
    its share moves by ``time_step /`` :data:`MODEL_BLEND_S` (20 ms from one end to the
    other), up while its input is in its training domain, down outside; a chain no model
    drove on the tick before starts again from ``fresh``."""

    def __init__(self, time_step: float) -> None:
        self.change = time_step / MODEL_BLEND_S
        self._shares: dict[str | None, tuple[int, float, float]] = {}  # chain -> (tick, share before, after)

    def advance(self, chain: str | None, tick: int, in_domain: bool, fresh: float) -> float:
        """The share of a model running on ``tick``. Run twice on one tick (a stretching
        that supersedes a bending), the second goes on from the share before the first."""
        last_tick, before, after = self._shares.get(chain, (-2, 0.0, 0.0))
        start = {tick: before, tick - 1: after}.get(last_tick, fresh)
        share = min(start + self.change, 1.0) if in_domain else max(start - self.change, 0.0)
        self._shares[chain] = (tick, start, share)
        return share

    def last(self, chain: str | None, tick: int) -> float:
        """The share the chain's model had on the tick before ``tick`` (0 if none ran then)."""
        last_tick, _, share = self._shares.get(chain, (-2, 0.0, 0.0))
        return share if last_tick == tick - 1 else 0.0
