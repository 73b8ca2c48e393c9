"""The node graph's three parts in one process, in lockstep, without ROS transport.

:func:`walk_in_process` steps the simulator core, the executor core and the planner
together: every tick the executor's torques for the newest state are applied at once,
and the planner and the executor exchange the same JSON texts the nodes send over
/primitive_commands, /primitive_status and /walk_status. The figures come from the same
:func:`humanoid_primitives.scenario.summarize` as ``hp launch --walk``'s. Tests and
benchmarks use it to walk quickly and reproducibly (no scheduling noise); ``hp launch``
runs the real graph of three processes.
"""

from __future__ import annotations

import json
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from humanoid_primitives.core import protocol
from humanoid_primitives.core.executor import ExecutorCore
from humanoid_primitives.core.planner import WalkPlanner
from humanoid_primitives.core.primitives import PrimitiveLibrary
from humanoid_primitives.core.simulator import HumanoidSim, SimState
from humanoid_primitives.core.svr_model import load_learned, load_model
from humanoid_primitives.scenario import WalkRecord, summarize

FEEDBACK_DELAY_S = 0.008  # the executor node's default (config/primitive_executor.yaml)
PELVIS_PERIOD_S = 1.0  # like the simulator node's diagnostics


@dataclass
class LockstepRun:
    """A walk in-process: ``summary`` as :func:`~humanoid_primitives.scenario.summarize`
    gives it, ``record`` the statuses behind it; with ``sample_every`` ticks, ``samples``
    holds t (k,) s, q (k, n_joints) rad, base_position (k, 3) m, base_orientation (k, 4)
    xyzw from the reset on. ``torque_steps_nm`` (ticks - 1,) N·m: every tick, the largest
    change of any joint's commanded torque from the tick before (chatter shows here)."""

    summary: dict
    record: WalkRecord
    samples: dict[str, np.ndarray] = field(default_factory=dict)
    torque_steps_nm: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def torque_step_p99_nm(self) -> float:
        """N·m: the 99th percentile of :attr:`torque_steps_nm` (0 for no ticks)."""
        return float(np.percentile(self.torque_steps_nm, 99)) if len(self.torque_steps_nm) else 0.0

    def torque_step_max_nm(self) -> float:
        """N·m: the largest of :attr:`torque_steps_nm`, a one-tick jump the p99 does not see
        (0 for no ticks)."""
        return float(np.max(self.torque_steps_nm)) if len(self.torque_steps_nm) else 0.0


def walk_in_process(
    sim: HumanoidSim,
    walk: dict,
    stand_s: float = 1.5,
    timeout_s: float = 120.0,
    after_s: float = 1.0,
    use_learned: bool = True,
    learned_swing: bool = False,
    step_adjustment: bool = True,
    learned_set_down: bool = False,
    learned_support: bool = False,
    sample_every: int = 0,
    on_tick: Callable[[SimState, WalkRecord], list[dict]] | None = None,
    command_delay_steps: int = 0,
) -> LockstepRun:
    """Reset ``sim`` to the standing posture, stand ``stand_s`` (s), send the walk
    command ``walk`` (a /walk_commands document) and run until the walk ends (then
    ``after_s`` more), the robot falls, or ``timeout_s`` of sim time. ``on_tick`` may
    return more /walk_commands documents to send (e.g. a ``set`` after some steps).
    ``use_learned``, ``step_adjustment``, ``learned_set_down``, ``learned_support``,
    ``learned_swing``: as the executor's and the planner's parameters.
    ``command_delay_steps``: each tick's torques act that many steps later than computed (a
    constant state-to-torque delay, as the graph's realtime clock has one to two; the first
    torques act until then)."""
    if not (
        isinstance(command_delay_steps, int | np.integer)
        and not isinstance(command_delay_steps, bool)
        and command_delay_steps >= 0
    ):
        raise ValueError(f"command_delay_steps must be a non-negative integer, got {command_delay_steps!r}")
    model = sim.model
    learned = load_learned() if use_learned else []
    support = load_model("support_stretching") if use_learned and learned_support else None
    core = ExecutorCore(model, PrimitiveLibrary.load(model=model), learned, sim.time_step,
                        feedback_delay=FEEDBACK_DELAY_S, step_adjustment=step_adjustment,
                        learned_set_down=learned_set_down, support_model=support,
                        fall_pelvis_height_m=sim.config.fall_pelvis_height)  # fmt: skip
    try:
        return _run(
            sim,
            core,
            WalkPlanner(learned_swing=learned_swing),
            walk,
            stand_s,
            timeout_s,
            after_s,
            sample_every,
            on_tick,
            int(command_delay_steps),
        )
    finally:
        core.close()


def _run(sim, core, planner, walk, stand_s, timeout_s, after_s, sample_every, on_tick, delay_steps) -> LockstepRun:
    record = WalkRecord()
    samples: list[tuple] = []
    torque_steps: list[float] = []
    previous_torques = None
    computed: deque[np.ndarray] = deque()  # the torques of the last ticks, the oldest acting now

    def route(messages: list[tuple[str, str]], t: float) -> None:
        for kind, text in messages:
            if kind == "walk":
                record.walk_statuses.append(json.loads(text))
                continue
            try:
                core.submit(protocol.parse_primitive_command(text), t)
            except protocol.ProtocolError as error:
                core.outbox.append(protocol.rejection(error, t))

    def send(document: dict, t: float) -> None:
        route(planner.command(json.dumps(document), t), t)

    state = sim.reset(sim.model.standing_posture())
    ended_at, fell_at, ticks, next_pelvis = None, None, 0, 0.0
    while state.time_s < timeout_s:
        t = state.time_s
        if ticks == int(round(stand_s / sim.time_step)):
            send(walk, t)
        torques = core.step(state)
        for text in core.take_statuses():
            status = json.loads(text)
            record.primitive_statuses.append(status)
            route(planner.on_status(status, t), t)
        if on_tick is not None:
            for document in on_tick(state, record):
                send(document, t)
        if sample_every and ticks % sample_every == 0:
            samples.append((t, state.q, state.base_position, state.base_orientation))
        if t >= next_pelvis:
            record.pelvis.append((t, *(float(v) for v in state.base_position)))
            next_pelvis += PELVIS_PERIOD_S
        if previous_torques is not None:
            torque_steps.append(float(np.max(np.abs(torques - previous_torques))))
        previous_torques = np.array(torques)  # (a copy: the executor may reuse its array)
        computed.append(previous_torques)
        sim.step(computed.popleft() if len(computed) > delay_steps else computed[0])
        state = sim.read_state()
        ticks += 1
        if fell_at is None and sim.has_fallen(state):
            fell_at = state.time_s
            record.fallen = True
            break
        if ended_at is None and record.walk_end() is not None:
            ended_at = state.time_s
        if ended_at is not None and state.time_s >= ended_at + after_s:
            break
    record.pelvis.append((state.time_s, *(float(v) for v in state.base_position)))
    record.diagnostics = {
        "/simulator_diagnostics": {"fallen_at_s": fell_at},
        "/executor_diagnostics": {
            "learned_torque_share": round(core.learned_torque_share, 4),
            "torque_shares": {name: round(share, 4) for name, share in core.torque_shares.items()},
            "support_ticks": dict(core.support_ticks),  # the learned support leg's (learned_support)
        },
    }
    recorded = {}
    if samples:
        names = ("t", "q", "base_position", "base_orientation")
        recorded = {name: np.array(column) for name, column in zip(names, zip(*samples))}
    steps = walk.get("steps")
    summary = summarize(record, steps if isinstance(steps, int) else 0)
    return LockstepRun(summary, record, recorded, np.array(torque_steps))
