"""The walk on flat ground through the launched graph (three processes, lockstep clock):
N half-steps with a change of the step parameters half-way, then the figures beside the
paper's (two half-steps in 2.3 s, Fig. 8). Prints figures; exits 1 if the walk did not
finish without a fall.

Usage: python benchmarks/walk.py [--gait dynamic] [--steps 20] [--intensity I] [--duration D]
       [--new-intensity I2] [--new-duration D2] [--output walk_benchmark]

Defaults by gait: I and D the protocol's defaults (dynamic I 1.0, D 1.0 s; static I 1.0,
D 2.5 s), then I 0.8 and D 1.2 s (dynamic) or 3.0 s (static).

A "step" here is a half-step of the paper: one swing of one leg, ended by its touchdown.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from humanoid_primitives.core import protocol

DEFAULTS = {  # I, D, then I, D
    gait: (protocol.DEFAULT_STEP_INTENSITY, protocol.DEFAULT_HALF_STEP_DURATION_S[gait], 0.8, then_s)
    for gait, then_s in (("dynamic", 1.2), ("static", 3.0))
}
PAPER_HALF_STEPS, PAPER_DURATION_S = 2, 2.3  # the paper's walk (section IV.C, Fig. 8)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--gait", choices=protocol.GAITS, default=protocol.DEFAULT_GAIT)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--intensity", type=float)
    parser.add_argument("--duration", type=float)
    parser.add_argument("--new-intensity", type=float)
    parser.add_argument("--new-duration", type=float)
    parser.add_argument("--output", default="walk_benchmark")
    args = parser.parse_args()
    for name, default in zip(("intensity", "duration", "new_intensity", "new_duration"), DEFAULTS[args.gait]):
        if getattr(args, name) is None:
            setattr(args, name, default)
    output = Path(args.output)
    report = output / "report.json"
    change_after = args.steps // 2
    command = [
        sys.executable, "-m", "humanoid_primitives.launch", "--walk", str(args.steps), "--gait", args.gait,
        "--intensity", str(args.intensity), "--duration", str(args.duration),
        "--change-after", str(change_after), "--new-intensity", str(args.new_intensity),
        "--new-duration", str(args.new_duration), "--report", str(report), "--output", str(output),
    ]  # fmt: skip
    finished = subprocess.run(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if not report.exists():
        print(finished.stdout[-3000:])
        print("no report: the launcher failed")
        return 1
    summary = json.loads(report.read_text())
    shares = summary.get("torque_shares") or {}
    paper_speed = None  # the paper gives the time, not the distance, of its two half-steps
    rows = [
        ("half-steps planned", summary["steps_planned"], PAPER_HALF_STEPS),
        ("half-steps completed before any fall", summary["steps_completed"], PAPER_HALF_STEPS),
        ("fell", summary["fell"], False),
        ("duration, s", summary["duration_s"], PAPER_DURATION_S),
        ("s per half-step", round(summary["duration_s"] / max(summary["steps_completed"], 1), 2),
         round(PAPER_DURATION_S / PAPER_HALF_STEPS, 2)),
        ("distance (pelvis), m", summary["distance_m"], None),
        ("speed, m/s", summary["speed_mps"], paper_speed),
        ("step length (between landings), m", summary["step_length_m"], None),
        ("lateral drift, m", summary["lateral_drift_m"], None),
        ("torque share learned", shares.get("learned"), None),
        ("torque share learned-model fallback", shares.get("fallback"), None),
        ("torque share balance reflex (legs)", shares.get("reflex"), None),
        ("torque share posture hold (trunk, arms)", shares.get("hold"), None),
        ("learned fallbacks (primitives)", summary["learned_fallbacks"], None),
    ]  # fmt: skip
    changes = len(summary["parameter_changes"])
    print(
        f"{args.gait} walk of {args.steps} half-steps, I={args.intensity} D={args.duration} s; after {change_after}: "
        f"I={args.new_intensity} D={args.new_duration} s (changes accepted: {changes})"
    )
    print(f"{'':42} {'ours':>10} {'paper':>10}")
    for name, ours, paper in rows:
        print(f"{name:42} {json.dumps(ours):>10} {'' if paper is None else json.dumps(paper):>10}")
    loop = summary.get("executor_loop") or {}
    print(f"executor loop: {json.dumps(loop)}")
    print(f"recording: {summary['recording']}; figures in {output}/")
    return 0 if summary["outcome"] == "finished" and not summary["fell"] else 1


if __name__ == "__main__":
    sys.exit(main())
