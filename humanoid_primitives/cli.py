"""``hp``: the package's command line (one command, several subcommands)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from humanoid_primitives.core.svr_model import TRAINED_PRIMITIVES


def positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text}")
    return value


def _count(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be 0 or more, got {text}")
    return value


def _seconds(text: str) -> float:
    value = float(text)
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds, got {text}")
    return value


def _intensity(text: str) -> float:
    value = float(text)
    if not 0 < value <= 1:
        raise argparse.ArgumentTypeError(f"must be in (0, 1], got {text}")
    return value


def _generated_file(output, relative: str) -> Path:
    """Where a generator writes by default: the checkout, never an installed share folder."""
    from humanoid_primitives import paths

    if output:
        return Path(output)
    source = paths.source_dir()
    if source is None:
        raise SystemExit(f"hp: not running from a checkout; pass --output (the default is <checkout>/{relative})")
    return source / relative


def _stand(args: argparse.Namespace) -> int:
    from humanoid_primitives.stand_demo import stand

    summary = stand(args.duration, args.picture)
    print("humanoid_primitives: standing in the simulator (headless)")
    for line in summary.lines():
        print("  " + line)
    if args.picture is not None:
        print(f"  picture          {args.picture}")
    return 1 if summary.fell else 0


def _urdf(args: argparse.Namespace) -> int:
    from humanoid_primitives import paths
    from humanoid_primitives.core.anthropometry import build_humanoid_urdf

    target = _generated_file(args.output, "urdf/humanoid.urdf")
    paths.write_atomically(target, build_humanoid_urdf().encode())
    print(f"wrote {target}")
    return 0


def _plot(args: argparse.Namespace) -> int:
    from humanoid_primitives import plots

    if args.figure == "composition":
        print(f"wrote {plots.plot_composition(args.output or Path('composition.png'))}")
        return 0
    if args.figure == "run":
        try:
            written = plots.figures_from_recording(
                args.recording, args.output or args.recording.parent, animate=not args.no_animation
            )
        except (OSError, ValueError) as error:
            print(f"hp plot run: {error}", file=sys.stderr)
            return 1
        for path in written:
            print(f"wrote {path}")
        return 0
    from humanoid_primitives.core.gait import kinematic_walk, replay_with_servo
    from humanoid_primitives.core.primitives import PrimitiveLibrary
    from humanoid_primitives.core.simulator import HumanoidSim, SimConfig

    with HumanoidSim(SimConfig.from_yaml()) as sim:
        library = PrimitiveLibrary.load(model=sim.model)
        plan = kinematic_walk(sim.model, library, n_steps=args.steps, step_intensity=args.step_intensity)
        replay = replay_with_servo(plan, sim)
    title = (
        f"kinematic walk, {args.steps} half-steps at step intensity {args.step_intensity:g}, replayed with a joint "
        f"position servo: pelvis {replay.base_position[0, 0]:+.2f} -> {replay.base_position[-1, 0]:+.2f} m"
        + (f", FELL at {replay.fell_at:.2f} s" if replay.fell else "")
    )
    output = args.output or Path("stick.png")
    plots.plot_stick(output, replay.t, replay.q, replay.base_position, replay.base_orientation, args.spacing, title)
    print(f"wrote {output} ({title})")
    return 1 if replay.fell else 0


def _train(args: argparse.Namespace) -> int:
    import time

    from humanoid_primitives.learning import dataset, train

    recipe = dataset.Recipe.load(args.recipe, args.primitive)
    started = time.perf_counter()
    data = dataset.generate(recipe, workers=args.workers, progress=True)
    generation_s = time.perf_counter() - started
    counts = data.meta["counts"]
    print(
        f"dataset: {counts['movements']} movements, {counts['samples']} samples "
        f"({counts['seconds_of_motion']:.1f} s of motion, {counts['rejected_movements']} movements rejected) "
        f"in {generation_s:.1f} s ({counts['samples'] / generation_s:.0f} samples/s)"
    )
    if args.dataset:
        print(f"wrote {dataset.save(data, args.dataset)}")
    started = time.perf_counter()
    model, report = train.train(data, recipe.training, seed=recipe.seed)
    training_s = time.perf_counter() - started
    output = _generated_file(args.output, f"models/{args.primitive}")
    model.meta["timings_s"] = {"dataset_generation": generation_s, "training": training_s}
    print(f"wrote {model.save(output)} (training {training_s:.1f} s)")
    print("held-out nMSE: " + ", ".join(f"{k} {v:.4f}" for k, v in report["held_out_nmse"].items()))
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from humanoid_primitives import paths, plots
    from humanoid_primitives.core.robot_model import RobotModel
    from humanoid_primitives.core.svr_model import ModelFileError, SvrModel
    from humanoid_primitives.learning import evaluate
    from humanoid_primitives.learning.dataset import Recipe

    try:
        model = SvrModel.load(args.model or paths.share_dir() / "models" / args.primitive)
    except ModelFileError as error:
        print(f"hp evaluate: {error}", file=sys.stderr)
        return 2
    if model.meta.get("robot_model_sha256") != RobotModel.load().sha256:
        print(
            "hp: the model was trained on another version of the robot's URDF; retrain it (make models)",
            file=sys.stderr,
        )
        return 2
    recipe = Recipe(**model.meta["recipe"])
    if recipe.primitive != args.primitive:
        print(f"hp: that model is of {recipe.primitive}, not {args.primitive}", file=sys.stderr)
        return 2
    evaluation = evaluate.PrimitiveEvaluation(model, recipe)
    unit = evaluation.unit
    try:
        cases = evaluate.PAPER_CASES if recipe.primitive == "leg_bending" else ()  # the paper's are bendings
        paper = [evaluation.trial(c["start"], c["intensity"], c["speed"]) for c in cases]
        random = evaluation.random_trials(args.trials, args.seed)
    finally:
        evaluation.close()
    document = evaluate.report(paper, random, args.seed, unit)
    if document["paper_cases"]:
        print(f"{'case':28} {'error':>9} {'paper':>9} {'t_prim':>8} {'paper':>8}")
    for case in document["paper_cases"]:
        print(
            f"I={case['intensity']:.2f} S={case['speed']:.2f}{'':14} {100 * case[f'error_{unit}']:7.3f}cm "
            f"{100 * case['paper_error_m']:7.1f}cm {case['t_prim_s']:7.2f}s {case['paper_t_prim_s']:7.2f}s"
        )
    stats = document["random"]
    if stats["n"]:
        small = stats[f"max_error_{unit}"] < 0.001  # (all below 1 mm: in mm, not as 0.01 cm)

        def error(name: str) -> str:
            return evaluate.format_error(stats[f"{name}_error_{unit}"], unit, millimetres=small)

        print(
            f"{stats['n']} random trials (seed {args.seed}): median {error('median')}, p90 {error('p90')}, "
            f"max {error('max')}, median t_prim {stats['median_t_prim_s']:.2f} s"
        )
    if args.json:
        evaluate.write_json(args.json, document)
        print(f"wrote {args.json}")
    png = args.png or Path(f"{args.primitive}.png")
    figure = plots.plot_learned_primitive(png, paper, random, recipe.primitive, evaluation.chain, evaluation.time_step)
    print(f"wrote {figure}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hp", description="humanoid_primitives: walking from learned motion primitives"
    )
    sub = parser.add_subparsers(dest="command", required=True)

    stand = sub.add_parser("stand", help="stand in the simulator (headless), print a summary, write a picture")
    stand.add_argument("--duration", type=_seconds, default=5.0, help="seconds of sim time (default 5)")
    stand.add_argument("--picture", type=Path, default=Path("stand.png"), help="PNG to write (default stand.png)")
    stand.set_defaults(run=_stand)

    urdf = sub.add_parser("urdf", help="regenerate urdf/humanoid.urdf from the anthropometric table")
    urdf.add_argument("--output", help="write here instead of the package's urdf/humanoid.urdf")
    urdf.set_defaults(run=_urdf)

    train = sub.add_parser("train", help="generate the dataset of a learned primitive and train its SVR model")
    train.add_argument("primitive", choices=TRAINED_PRIMITIVES)
    train.add_argument("--recipe", default="default", help="recipe in config/learning.yaml (default: default)")
    train.add_argument(
        "--output", type=Path, help="model path without suffix (default: the package's models/<primitive>)"
    )
    train.add_argument("--dataset", type=Path, help="also write the dataset here (.npz + .json)")
    train.add_argument("--workers", type=positive_int, help="processes for the dataset (default: all cores)")
    train.set_defaults(run=_train)

    evaluation = sub.add_parser("evaluate", help="closed-loop evaluation of a learned primitive (paper Fig. 7)")
    evaluation.add_argument("primitive", choices=TRAINED_PRIMITIVES)
    evaluation.add_argument(
        "--trials", type=_count, default=20, help="random trials besides the paper's cases (default 20; 0: none)"
    )
    evaluation.add_argument("--seed", type=int, default=0, help="seed of the random trials (default 0)")
    evaluation.add_argument("--model", type=Path, help="model path without suffix (default: the shipped one)")
    evaluation.add_argument("--json", type=Path, help="write the report as JSON here")
    evaluation.add_argument("--png", type=Path, help="figure (default <primitive>.png)")
    evaluation.set_defaults(run=_evaluate)

    plot = sub.add_parser("plot", help="write a figure as PNG")
    plot_sub = plot.add_subparsers(dest="figure", required=True)
    composition = plot_sub.add_parser("composition", help="the paper's Fig. 4: primitives superposed at the left hip")
    composition.add_argument("--output", type=Path, help="PNG to write (default composition.png)")
    stick = plot_sub.add_parser("stick", help="stick diagrams of the kinematic walk replayed in the simulator (Fig. 3)")
    stick.add_argument("--steps", type=positive_int, default=4, help="half-steps (default 4)")
    stick.add_argument("--step-intensity", type=_intensity, default=1.0, help="step intensity in (0, 1] (default 1)")
    stick.add_argument("--spacing", type=_seconds, default=1.0, help="seconds between drawn frames (default 1)")
    stick.add_argument("--output", type=Path, help="PNG to write (default stick.png)")
    recorded = plot_sub.add_parser(
        "run", help="stick diagram, joint trajectories and GIF of a recorded run (an MCAP file from hp launch --walk)"
    )
    recorded.add_argument("recording", type=Path, help="the run's .mcap file")
    recorded.add_argument("--output", type=Path, help="directory for the figures (default: the recording's)")
    recorded.add_argument("--no-animation", action="store_true", help="skip the GIF")
    plot.set_defaults(run=_plot)

    from humanoid_primitives import introspection, launch

    launcher = sub.add_parser(
        "launch",
        help="start the simulator, executor and planner nodes (a --walk scenario)",
        description=launch.__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    launch.add_arguments(launcher)
    launcher.set_defaults(run=launch.run)

    introspection.add_arguments(sub)
    for name in ("topic", "node"):
        sub.choices[name].set_defaults(run=introspection.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
