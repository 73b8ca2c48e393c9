"""The dynamic (linear-inverted-pendulum) walk in-process, no ROS: 20 half-steps for each
of a few step lengths, single- and double-support times on the balance reflex
(:mod:`humanoid_primitives.core.lipm`). Prints one row per walk, beside the issue's goal
(0.3 m/s) and the paper's pace (two half-steps in 2.3 s). Not yet the node graph: the
planner does not issue this walk (see the README).

Usage: python benchmarks/dynamic_walk.py [--steps 20] [--walks 0.3:0.8:0.2 ...]
       [--figures DIR [--figure-steps 8]]
(each walk as step length m : single support s : double support s; ``--figures`` also
walks the first one ``--figure-steps`` half-steps and draws DIR/dynamic_walk_stick.png and
DIR/dynamic_walk.gif from it).
"""

from __future__ import annotations

import argparse
import time
from multiprocessing import Pool
from pathlib import Path

from humanoid_primitives import plots
from humanoid_primitives.core import lipm
from humanoid_primitives.core.simulator import HumanoidSim, SimConfig
from humanoid_primitives.recording import RecordedRun

DEFAULT_WALKS = ("0.3:0.8:0.2", "0.15:0.8:0.2", "0.2:0.8:0.2", "0.25:0.8:0.2", "0.35:0.8:0.2", "0.4:0.8:0.2",
                 "0.3:0.7:0.2", "0.3:0.9:0.2", "0.3:0.8:0.3", "0.3:0.6:0.2", "0.3:1.0:0.2")  # fmt: skip
GOAL_MPS = 0.3
SHORT_FAILURES = {"fell": "fell", "had not landed": "no touchdown", "from its foothold": "off its foothold"}


def walk(job: tuple[int, str]) -> tuple[str, lipm.WalkRun, float]:
    steps, spec = job
    length, single, double = (float(v) for v in spec.split(":"))
    sim = HumanoidSim(SimConfig.from_yaml())
    started = time.perf_counter()
    try:
        run = lipm.walk_in_simulator(sim, steps, length, single, double)
    finally:
        sim.close()
    return spec, run, time.perf_counter() - started


def draw(directory: Path, steps: int, spec: str) -> None:
    """Stick diagram and animation of one walk (sampled every 10 ms)."""
    length, single, double = (float(v) for v in spec.split(":"))
    with HumanoidSim(SimConfig.from_yaml()) as sim:
        run = lipm.walk_in_simulator(sim, steps, length, single, double, sample_every=10)
        names = sim.model.joint_names
    t, q, position, orientation = (run.samples[k] for k in ("t", "q", "base_position", "base_orientation"))
    directory.mkdir(parents=True, exist_ok=True)
    title = (f"LIPM walk in-process: {len(run.touchdowns)} half-steps of {length} m, {single} + {double} s, "
             f"{run.failure or 'no fall'}, {run.distance_m:.2f} m")  # fmt: skip
    print(plots.plot_stick(directory / "dynamic_walk_stick.png", t, q, position, orientation, 0.5, title))
    recorded = RecordedRun(tuple(names), t, q, t, position, orientation)
    print(plots.write_animation(directory / "dynamic_walk.gif", recorded, fps=10.0, width=400, height=300))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--walks", nargs="+", default=list(DEFAULT_WALKS))
    parser.add_argument("--figures", type=Path, help="directory for a stick diagram and a GIF of the first walk")
    parser.add_argument("--figure-steps", type=int, default=8)
    args = parser.parse_args()
    with Pool(2) as pool:
        results = pool.map(walk, [(args.steps, spec) for spec in args.walks])
    print(f"LIPM walk in-process, {args.steps} half-steps each (goal {GOAL_MPS} m/s; the paper: 2 half-steps in 2.3 s)")
    print(f"{'step m':>7} {'single s':>9} {'double s':>9} {'half-steps':>11} {'failed at s':>22} {'distance m':>11} "
          f"{'drift m':>8} {'speed m/s':>10} {'stride m/s':>11} {'wall s':>7}")  # fmt: skip
    for spec, run, wall in results:
        length, single, double = spec.split(":")
        fell = f"{run.failed_at:.2f} {SHORT_FAILURES[next(k for k in SHORT_FAILURES if k in run.failure)]}" \
            if run.failed else "no"  # fmt: skip
        stride = f"{run.stride_speed_mps:.3f}" if run.stride_speed_mps is not None else "-"
        done = f"{len(run.touchdowns)} of {run.steps_planned}"
        print(f"{length:>7} {single:>9} {double:>9} {done:>11} {fell:>22} {run.distance_m:11.3f} "
              f"{run.lateral_drift_m:8.3f} {run.speed_mps:10.3f} {stride:>11} {wall:7.1f}")  # fmt: skip
    print("half-steps: touchdowns; failed at: sim time (the walk starts at 1.5 s); speed: pelvis distance over "
          "time from the walk's start to its planned end (after a failure: to the last touchdown before it); "
          "stride: between the first and the last touchdown")  # fmt: skip
    if args.figures is not None:
        draw(args.figures, args.figure_steps, args.walks[0])


if __name__ == "__main__":
    main()
