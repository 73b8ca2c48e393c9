"""The walk's envelope: 20 half-steps (of the dynamic gait unless ``--gait static``) for
each of a few step intensities and durations, through the planner and the executor in lockstep in one process
(:func:`humanoid_primitives.lockstep.walk_in_process`: the graph's parts and messages,
without ROS transport; ``benchmarks/walk.py`` walks through the launched graph). Prints
one row per walk beside the issue's goal (0.3 m/s) and the paper's pace (two half-steps
in 2.3 s).

Usage: python benchmarks/dynamic_walk.py [--steps 20] [--walks 1.0:0.9 0.8:1.2 ...] [--gait static]
       [--no-step-adjustment] [--learned-swing] [--learned-set-down] [--learned-support]
       [--no-learned] [--delay-steps N] [--figures DIR [--figure-steps 8]]
(each walk as step intensity : half-step duration s; a dynamic step of intensity I lands
I × 0.35 m ahead of the other foot, a static one I × 0.15 m; ``--figures`` also walks the first one
``--figure-steps`` half-steps and draws DIR/dynamic_walk_stick.png and
DIR/dynamic_walk.gif from it). ``--delay-steps N``: every torque acts N simulator steps
(ms) after the state it was computed from, a constant delay (the graph's realtime clock has
one to two); ``--no-learned``: no learned model (the reflex's and kinematic laws instead).
"""

from __future__ import annotations

import argparse
import time
from multiprocessing import Pool
from pathlib import Path

from humanoid_primitives import plots
from humanoid_primitives.core.balance import DYNAMIC_STEP_LENGTH_PER_INTENSITY_M, STEP_LENGTH_PER_INTENSITY_M
from humanoid_primitives.core.simulator import HumanoidSim, SimConfig
from humanoid_primitives.lockstep import LockstepRun, walk_in_process
from humanoid_primitives.recording import RecordedRun

DEFAULT_WALKS = ("1.0:1.0", "0.3:1.0", "0.5:1.0", "0.7:1.0", "1.0:0.9", "1.0:1.05", "1.0:1.1", "1.0:1.2",
                 "1.0:1.3", "1.0:1.4", "1.0:1.5", "0.5:1.5")  # fmt: skip
DEFAULT_STATIC_WALKS = ("1.0:2.5", "0.3:2.5", "0.6:2.5", "0.8:2.5", "0.8:3.0", "1.0:4.0")  # the static gait's
GOAL_MPS = 0.3
STEP_M_PER_INTENSITY = {"dynamic": DYNAMIC_STEP_LENGTH_PER_INTENSITY_M, "static": STEP_LENGTH_PER_INTENSITY_M}


def command(steps: int, spec: str, gait: str = "dynamic") -> dict:
    intensity, duration = (float(v) for v in spec.split(":"))
    return {"v": 1, "op": "walk", "steps": steps, "gait": gait, "intensity": intensity, "duration": duration}


def walk_timeout_s(steps: int, spec: str) -> float:
    """s of simulated time a walk of ``steps`` half-steps of ``spec`` gets (a static swing
    can end later than planned)."""
    return 10.0 + 3.0 * steps * max(float(spec.split(":")[1]), 1.0)


def walk(job: tuple[int, str, str, dict]) -> tuple[str, LockstepRun, float]:
    """One walk: (half-steps, spec, gait, options of :func:`walk_in_process`)."""
    steps, spec, gait, options = job
    started = time.perf_counter()
    with HumanoidSim(SimConfig.from_yaml()) as sim:
        run = walk_in_process(sim, command(steps, spec, gait), timeout_s=walk_timeout_s(steps, spec), **options)
    return spec, run, time.perf_counter() - started


def draw(directory: Path, steps: int, spec: str, gait: str, **options) -> None:
    """Stick diagram and animation of one walk (sampled every 10 ms); ``options`` as for
    :func:`walk_in_process` (the flags of this run)."""
    with HumanoidSim(SimConfig.from_yaml()) as sim:
        run = walk_in_process(sim, command(steps, spec, gait), timeout_s=walk_timeout_s(steps, spec), sample_every=10,
                              **options)  # fmt: skip
        names = sim.model.joint_names
    t, q, position, orientation = (run.samples[k] for k in ("t", "q", "base_position", "base_orientation"))
    directory.mkdir(parents=True, exist_ok=True)
    s = run.summary
    title = (f"{gait} walk (planner + executor in-process): {s['steps_completed']} half-steps, I:D {spec}, "
             f"{'fell' if s['fell'] else s['outcome']}, {s['distance_m']:.2f} m")  # fmt: skip
    print(plots.plot_stick(directory / "dynamic_walk_stick.png", t, q, position, orientation, 0.5, title))
    recorded = RecordedRun(tuple(names), t, q, t, position, orientation)
    print(plots.write_animation(directory / "dynamic_walk.gif", recorded, fps=10.0, width=400, height=300))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--gait", choices=("dynamic", "static"), default="dynamic")
    parser.add_argument("--walks", nargs="+", help="default: a dozen dynamic walks, or six static ones")
    parser.add_argument("--figures", type=Path, help="directory for a stick diagram and a GIF of the first walk")
    parser.add_argument("--figure-steps", type=int, default=8)
    parser.add_argument(
        "--no-step-adjustment", dest="step_adjustment", action="store_false", help="the executor's step_adjustment off"
    )
    parser.add_argument(
        "--learned-swing", action="store_true", help="the planner's learned_swing on (the learned bending rides)"
    )
    parser.add_argument(
        "--learned-set-down",
        action="store_true",
        help="the executor's learned_set_down on (the learned stretching swings the legs forward)",
    )
    parser.add_argument(
        "--learned-support",
        action="store_true",
        help="the executor's learned_support on (the learned support-leg stretching drives the static gait's single "
        "support leg)",
    )
    parser.add_argument("--no-learned", dest="use_learned", action="store_false", help="no learned model at all")
    parser.add_argument("--delay-steps", type=int, default=0, metavar="N",
                        help="every torque acts N steps (ms) after its state (default 0: the next step)")  # fmt: skip
    args = parser.parse_args()
    if args.delay_steps < 0:
        parser.error(f"--delay-steps must be >= 0, got {args.delay_steps}")
    args.walks = args.walks or list(DEFAULT_STATIC_WALKS if args.gait == "static" else DEFAULT_WALKS)
    options = {"step_adjustment": args.step_adjustment, "learned_swing": args.learned_swing,
               "learned_set_down": args.learned_set_down, "learned_support": args.learned_support,
               "use_learned": args.use_learned, "command_delay_steps": args.delay_steps}  # fmt: skip
    with Pool(2) as pool:
        results = pool.map(walk, [(args.steps, spec, args.gait, options) for spec in args.walks])
    adjustment = "on" if args.step_adjustment else "off"
    swing = (", learned swing" if args.learned_swing else "") + (", learned set-down" if args.learned_set_down else "")
    swing += ", learned support leg" if args.learned_support else ""
    swing += ", no learned model" if not args.use_learned else ""
    swing += f", torques {args.delay_steps} ms late" if args.delay_steps else ""
    print(f"{args.gait} walk in-process (lockstep), {args.steps} half-steps each, step adjustment {adjustment}{swing} "
          f"(goal {GOAL_MPS} m/s; the paper: 2 half-steps in 2.3 s)")  # fmt: skip
    print(f"{'I':>5} {'D s':>5} {'step m':>7} {'half-steps':>11} {'outcome':>9} {'distance m':>11} {'drift m':>8} "
          f"{'speed m/s':>10} {'learned':>8} {'landed m':>9} {'jump Nm':>8} {'max Nm':>7} "
          f"{'wall s':>7}  reason")  # fmt: skip
    for spec, run, wall in results:
        intensity, duration = spec.split(":")
        s = run.summary
        outcome = "fell" if s["fell"] else s["outcome"]
        done = f"{s['steps_completed']} of {s['steps_planned']}"
        landed = f"{s['step_length_m']:.3f}" if s["step_length_m"] is not None else "-"
        length = float(intensity) * STEP_M_PER_INTENSITY[args.gait]
        print(f"{intensity:>5} {duration:>5} {length:7.3f} {done:>11} {outcome:>9} {s['distance_m']:11.3f} "
              f"{s['lateral_drift_m']:8.3f} {s['speed_mps']:10.3f} {s['learned_torque_share']:8.3f} {landed:>9} "
              f"{run.torque_step_p99_nm():8.1f} {run.torque_step_max_nm():7.1f} {wall:7.1f}  "
              f"{(s['reason'] or '')[:70]}")  # fmt: skip
    if args.learned_support and args.gait == "static":
        for spec, run, _ in results:
            ticks = run.record.diagnostics["/executor_diagnostics"]["support_ticks"]
            total = max(sum(ticks.values()), 1)
            print(f"{spec}: the learned support leg's single-support ticks: "
                  + ", ".join(f"{name} {count} ({count / total:.0%})" for name, count in ticks.items()))  # fmt: skip
    print("step m: asked, ahead of the other foot; landed m: mean between landings; speed: pelvis distance over "
          "the time from the walk command to the walk's end (the first step starts 1 s after the command), or to "
          "the last 1 Hz sample before a fall; jump Nm: the 99th percentile over ticks of the largest change of a "
          "joint's torque from the tick before; max Nm: the largest of those")  # fmt: skip
    if args.figures is not None:
        draw(args.figures, args.figure_steps, args.walks[0], args.gait, **options)


if __name__ == "__main__":
    main()
