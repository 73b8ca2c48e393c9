"""Dataset generation rate and training wall time of the default leg-bending recipe
(prints figures). The model is written to a temporary folder, not over the shipped one.

Usage: python benchmarks/train.py [--recipe default] [--workers 2]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

from humanoid_primitives.learning import dataset, train


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--recipe", default="default")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    recipe = dataset.Recipe.load(args.recipe)
    started = time.perf_counter()
    data = dataset.generate(recipe, workers=args.workers)
    generation = time.perf_counter() - started
    started = time.perf_counter()
    model, report = train.train(data, recipe.training, seed=recipe.seed)
    training = time.perf_counter() - started
    with tempfile.TemporaryDirectory() as folder:
        model.save(os.path.join(folder, "leg_bending"))
    counts = data.meta["counts"]
    print(f"recipe {recipe.name}: {counts['movements']} movements, {counts['samples']} samples, "
          f"{counts['seconds_of_motion']:.1f} s of motion")  # fmt: skip
    print(
        f"  dataset generation   {generation:7.1f} s with {args.workers} workers = "
        f"{counts['samples'] / generation:8.0f} samples/s"
    )
    print(f"  training             {training:7.1f} s ({report['training_samples']} samples, gamma {report['gamma']:g}, "
          f"{report['merged_support_vectors']} merged support vectors)")  # fmt: skip
    print("  held-out nMSE        " + ", ".join(f"{k} {v:.4f}" for k, v in report["held_out_nmse"].items()))


if __name__ == "__main__":
    main()
