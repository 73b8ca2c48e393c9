"""Push recovery of the dynamic walk: a push on the pelvis in mid-walk, with the step
adjustment on and off side by side (prints figures).

Each trial walks ``--steps`` half-steps (default gait, in lockstep in one process, as
``benchmarks/dynamic_walk.py``) and pushes the pelvis with a horizontal force for
``--push-s`` s, ``--phase`` s after the fifth half-step has started (its ``started``
status; at the default 1.0 s half-steps single support lasts 0.7 s). A trial counts as
caught when the walk finishes every half-step without a fall.

Usage: python benchmarks/push_recovery.py [--forces 50 100 150 200] [--directions=+x,-x,+y,-y]
       [--phases 0.1 0.3 0.5] [--steps 10] [--push-s 0.1] [--learned-set-down]
(``+y`` pushes to the left: the fifth half-step swings the left foot, so +y pushes
towards the flying foot's side and −y towards the support foot's.)
"""

from __future__ import annotations

import argparse
import itertools
from multiprocessing import Pool

import numpy as np

from humanoid_primitives.core.simulator import HumanoidSim, SimConfig
from humanoid_primitives.lockstep import walk_in_process

PUSHED_STEP = 5
DIRECTIONS = {"+x": (1, 0), "-x": (-1, 0), "+y": (0, 1), "-y": (0, -1)}


def trial(job: tuple) -> tuple:
    force_n, direction, phase_s, adjust, steps, push_s, set_down = job
    force = np.array([*DIRECTIONS[direction], 0.0]) * force_n
    push = {"at_s": None, "read": 0, "steps": 0}  # the push's sim time once its half-step has started
    with HumanoidSim(SimConfig.from_yaml()) as sim:

        def on_tick(state, record):
            for status in record.primitive_statuses[push["read"] :]:
                if status["status"] == "started" and status.get("primitive") == "dynamic_step":
                    push["steps"] += 1
                    if push["steps"] == PUSHED_STEP:
                        push["at_s"] = status["t"] + phase_s
            push["read"] = len(record.primitive_statuses)
            if push["at_s"] is not None and abs(state.time_s - push["at_s"]) < 0.5 * sim.time_step:
                sim.push(force, push_s)
            return []

        walk = {"v": 1, "op": "walk", "steps": steps}
        run = walk_in_process(sim, walk, timeout_s=10.0 + 2.0 * steps, step_adjustment=adjust, on_tick=on_tick,
                              learned_set_down=set_down)  # fmt: skip
    summary = run.summary
    caught = summary["steps_completed"] == steps and not summary["fell"]
    adjustments = [
        np.hypot(*s["result"]["step_adjustment_m"])
        for s in run.record.primitive_statuses
        if s["status"] in ("finished", "aborted") and "step_adjustment_m" in s.get("result", {})
    ]
    return job, caught, summary["steps_completed"], max(adjustments, default=0.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--forces", type=float, nargs="+", default=[50, 100, 150, 200], help="N")
    parser.add_argument("--directions", default=",".join(DIRECTIONS), help="comma-separated: " + " ".join(DIRECTIONS))
    parser.add_argument("--phases", type=float, nargs="+", default=[0.1, 0.3, 0.5], help="s into the half-step")
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--push-s", type=float, default=0.1)
    parser.add_argument("--learned-set-down", action="store_true", help="the executor's learned_set_down on")
    args = parser.parse_args()
    args.directions = args.directions.split(",")  # (one argument: "-x" alone would read as an option)
    unknown = sorted(set(args.directions) - set(DIRECTIONS))
    if unknown:
        parser.error(f"unknown directions {unknown}; choose from {', '.join(DIRECTIONS)}")
    grid = itertools.product(args.directions, args.forces, args.phases, (True, False))
    jobs = [(force, direction, phase, adjust, args.steps, args.push_s, args.learned_set_down)
            for direction, force, phase, adjust in grid]  # fmt: skip
    with Pool(2) as pool:
        results = {job: rest for job, *rest in pool.imap(trial, jobs)}
    learned = " (learned set-down)" if args.learned_set_down else ""
    print(f"push on the pelvis for {args.push_s:g} s in half-step {PUSHED_STEP} of {args.steps}{learned}; "
          f"cell: half-steps completed (* = all, no fall), step adjustment on | off")  # fmt: skip
    header = "".join(f"{f'{phase:g} s':>14}" for phase in args.phases)
    print(f"{'push':>12}{header}")
    caught = {True: 0, False: 0}
    for direction, force in itertools.product(args.directions, args.forces):
        cells = []
        for phase in args.phases:
            cell = []
            for adjust in (True, False):
                ok, completed, _ = results[(force, direction, phase, adjust, args.steps, args.push_s,
                                            args.learned_set_down)]  # fmt: skip
                caught[adjust] += ok
                cell.append(f"{completed}{'*' if ok else ''}")
            cells.append(f"{' | '.join(cell):>14}")
        print(f"{direction} {force:5.0f} N {''.join(cells)}")
    largest = max(rest[2] for job, rest in results.items() if job[3])
    print(f"caught: {caught[True]} of {len(jobs) // 2} with step adjustment, {caught[False]} without; "
          f"largest adjustment {largest:.3f} m")  # fmt: skip


if __name__ == "__main__":
    main()
