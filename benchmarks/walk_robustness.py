"""How often the dynamic walk falls when it starts from other states than the one the
envelope (``benchmarks/dynamic_walk.py``) always starts from, in-process (lockstep).

* **Start times**: one walk of ``--steps`` half-steps for each standing time in
  ``--stands`` (s from the reset to the walk command) and each half-step duration in
  ``--durations``: the simulation is deterministic, so a different start time is a
  different (slightly perturbed) starting state.
* **Second walks**: ``--first`` half-steps, then, ``wait`` s after that walk has ended,
  ``--second`` more, for each wait in ``--waits``: the second walk starts from the stance
  and posture the first one left.
* **Stands**: a walk of ``--steps`` half-steps (the default duration) stopped by ``stand`` at each time in
  ``--stand-times`` (s after the walk command; every phase of the half-steps), then, 1 s
  after it has stopped, ``--second`` more half-steps from where it stood.

Usage: python benchmarks/walk_robustness.py [--steps 20] [--durations 1.0 1.3]
       [--stands 1.0 1.25 ...] [--first 6] [--second 6] [--waits 1.0 1.25 ...]
       [--stand-times 1.5 1.75 ...] [--learned-set-down]
"""

from __future__ import annotations

import argparse
from multiprocessing import Pool

from humanoid_primitives.core import protocol
from humanoid_primitives.core.simulator import HumanoidSim, SimConfig
from humanoid_primitives.lockstep import walk_in_process

DEFAULT_DURATION_S = protocol.DEFAULT_HALF_STEP_DURATION_S["dynamic"]
DEFAULT_STANDS = (1.0, 1.1, 1.25, 1.35, 1.5, 1.6, 1.75, 1.85, 2.0, 2.1, 2.25, 2.4, 2.5, 2.6, 2.75, 2.9, 3.0, 3.25,
                  3.5, 4.0)  # fmt: skip
DEFAULT_WAITS = (1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8, 1.9, 2.0, 2.1, 2.2, 2.3, 2.4, 2.5, 2.6, 2.7, 2.8, 2.9,
                 3.0, 3.25, 3.5, 4.0, 5.0)  # fmt: skip
DEFAULT_STAND_TIMES = tuple(1.5 + 0.25 * k for k in range(21))  # s after the walk command: 1.5-6.5
WALK_COMMAND_S = 1.5  # s after the reset (walk_in_process's default standing time)


def walk_from(job: tuple[float, float, int, bool]) -> tuple[float, float, int, bool]:
    """One walk of ``steps`` half-steps of ``duration`` s sent ``stand`` s after the reset:
    (stand, duration, half-steps completed, fell)."""
    stand, duration, steps, set_down = job
    with HumanoidSim(SimConfig.from_yaml()) as sim:
        run = walk_in_process(sim, {"v": 1, "op": "walk", "steps": steps, "duration": duration}, stand_s=stand,
                              timeout_s=stand + 10.0 + 2.0 * steps * duration, after_s=2.0,
                              learned_set_down=set_down)  # fmt: skip
    return stand, duration, run.summary["steps_completed"], run.record.fallen


def walk_twice(job: tuple[float, int, int, bool]) -> tuple[float, str, bool]:
    """``first`` half-steps, then ``second`` more ``wait`` s after the first walk ended:
    (wait, how the second walk ended, fell)."""
    wait, first, second, set_down = job
    ended: dict[str, float] = {}

    def then_again(state, record):
        for status in record.walk_statuses:
            if status["status"] in ("finished", "stopped", "aborted") and status["id"] not in ended:
                ended[status["id"]] = state.time_s
        sent = any(s["id"] == "second" for s in record.walk_statuses)
        if "first" in ended and not sent and state.time_s >= ended["first"] + wait:
            return [{"v": 1, "op": "walk", "id": "second", "steps": second}]
        return []

    with HumanoidSim(SimConfig.from_yaml()) as sim:
        after_s = wait + 2.0 * second + 5.0  # the run goes on this long after the first walk's end
        run = walk_in_process(sim, {"v": 1, "op": "walk", "id": "first", "steps": first}, on_tick=then_again,
                              timeout_s=10.0 + 2.5 * (first + second) + wait, after_s=after_s,
                              learned_set_down=set_down)  # fmt: skip
    end = next((s["status"] for s in run.record.walk_statuses if s["id"] == "second"
                and s["status"] in ("finished", "stopped", "aborted")), "not ended")  # fmt: skip
    return wait, end, run.record.fallen


def walk_and_stand(job: tuple[float, int, int, bool]) -> tuple[float, bool, str, str]:
    """A walk of ``steps`` half-steps, ``stand`` at ``at`` s after the walk command, then
    ``second`` more 1 s after it stopped: (at, fell, how the first ended, how the second did)."""
    at, steps, second, set_down = job
    ended: dict[str, float] = {}
    stand_sent = []

    def stand_then_again(state, record):
        for status in record.walk_statuses:
            if status["status"] in ("finished", "stopped", "aborted") and status["id"] not in ended:
                ended[status["id"]] = state.time_s
        sent = {s["id"] for s in record.walk_statuses}
        if state.time_s >= WALK_COMMAND_S + at and not stand_sent and "first" not in ended:
            stand_sent.append(state.time_s)
            return [{"v": 1, "op": "stand"}]
        if "first" in ended and "second" not in sent and state.time_s >= ended["first"] + 1.0:
            return [{"v": 1, "op": "walk", "id": "second", "steps": second}]
        return []

    with HumanoidSim(SimConfig.from_yaml()) as sim:
        run = walk_in_process(sim, {"v": 1, "op": "walk", "id": "first", "steps": steps}, on_tick=stand_then_again,
                              stand_s=WALK_COMMAND_S, timeout_s=WALK_COMMAND_S + at + 2.0 * second + 12.0,
                              after_s=2.0 * second + 8.0, learned_set_down=set_down)  # fmt: skip

    def end(identifier: str) -> str:
        statuses = run.record.walk_statuses
        return next((s["status"] for s in statuses if s["id"] == identifier
                     and s["status"] in ("finished", "stopped", "aborted")), "not ended")  # fmt: skip

    return at, run.record.fallen, end("first"), end("second")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--durations", type=float, nargs="+", default=[DEFAULT_DURATION_S, 1.3], help="s per half-step")
    parser.add_argument("--stands", type=float, nargs="+", default=list(DEFAULT_STANDS), help="s before the walk")
    parser.add_argument("--first", type=int, default=6)
    parser.add_argument("--second", type=int, default=6)
    parser.add_argument("--waits", type=float, nargs="+", default=list(DEFAULT_WAITS), help="s between the walks")
    parser.add_argument("--stand-times", type=float, nargs="+", default=list(DEFAULT_STAND_TIMES),
                        help="s after the walk command")  # fmt: skip
    parser.add_argument("--learned-set-down", action="store_true", help="the executor's learned_set_down on")
    args = parser.parse_args()
    set_down = args.learned_set_down
    with Pool(2) as pool:
        starts = pool.map(walk_from, [(s, d, args.steps, set_down) for d in args.durations for s in args.stands])
        seconds = pool.map(walk_twice, [(w, args.first, args.second, set_down) for w in args.waits])
        stands = pool.map(walk_and_stand, [(t, args.steps, args.second, set_down) for t in args.stand_times])
    learned = ", learned set-down" if set_down else ""
    print(f"dynamic walk (I = 1.0{learned}) in-process: {args.steps} half-steps from {len(args.stands)} start times")
    print("  D s   fell   of   fell at (start s: half-steps completed)")
    for duration in args.durations:
        runs = [r for r in starts if r[1] == duration]
        falls = [f"{stand:g}: {completed}" for stand, _, completed, fell in runs if fell]
        print(f"{duration:5.2f} {len(falls):6d} {len(runs):4d}   {', '.join(falls) or '-'}")
    falls = [w for w, _, fell in seconds if fell]
    print(f"second walk of {args.second} half-steps after a first of {args.first}, {len(args.waits)} waits "
          f"({min(args.waits):g}-{max(args.waits):g} s): fell {len(falls)} of {len(seconds)}"
          + (f" (after waits {', '.join(f'{w:g}' for w in falls)} s)" if falls else ""))  # fmt: skip
    unfinished = [f"{w:g} s: {end}" for w, end, fell in seconds if end != "finished" and not fell]
    if unfinished:
        print(f"second walks that did not finish without a fall: {', '.join(unfinished)}")
    falls = [f"{at:g}" for at, fell, _, _ in stands if fell]
    low, high = min(args.stand_times), max(args.stand_times)
    print(f"stand in a walk of {args.steps}, {len(stands)} times ({low:g}-{high:g} s after the walk command), "
          f"then {args.second} half-steps: fell {len(falls)} of {len(stands)}"
          + (f" (stands at {', '.join(falls)} s)" if falls else ""))  # fmt: skip
    odd = [f"{at:g} s: {first}, then {second}" for at, fell, first, second in stands
           if not fell and (first != "stopped" or second != "finished")]  # fmt: skip
    if odd:
        print(f"stands not stopped, or not followed by a finished walk: {', '.join(odd)}")


if __name__ == "__main__":
    main()
