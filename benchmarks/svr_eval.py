"""Per-call latency of the leg-bending model: the fast evaluator against scikit-learn's
``[m.predict(x[None]) for m in models]``, side by side (prints figures).

Models are shipped as arrays, not pickles, so the scikit-learn models are trained here from
the same dataset and recipe as the shipped model (about a minute); the fast evaluator built
from them is checked equal to them, then both are timed on the same inputs.

Usage: python benchmarks/svr_eval.py [--calls 3000] [--dataset data/leg_bending]
(the dataset comes from `hp train leg_bending --dataset data/leg_bending`).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from humanoid_primitives.learning import dataset as datasets
from humanoid_primitives.learning import train


def latencies(function, inputs) -> np.ndarray:
    times = np.empty(len(inputs))
    for i, x in enumerate(inputs):
        started = time.perf_counter()
        function(x)
        times[i] = time.perf_counter() - started
    return times * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--calls", type=int, default=3000)
    parser.add_argument("--dataset", default="data/leg_bending")
    args = parser.parse_args()
    data = datasets.load(args.dataset)
    recipe = datasets.Recipe(**data.meta["recipe"])
    svrs: list = []
    model, _ = train.train(data, recipe.training, seed=recipe.seed, keep_svrs=svrs)
    inputs = data.X[np.random.default_rng(0).choice(len(data.X), args.calls, replace=False)]

    def sklearn_call(x):
        z = ((x - model.mean) / model.scale)[None]
        return [svr.predict(z) for svr in svrs]

    expected = np.array([np.concatenate(sklearn_call(x)) for x in inputs])
    fast = np.array([model.predict(x) for x in inputs])
    print(
        f"fast evaluator vs scikit-learn, max |difference| over {args.calls} inputs: "
        f"{np.abs(fast - expected).max():.2e} N·m"
    )
    fast_us = latencies(model.predict, inputs)
    sklearn_us = latencies(sklearn_call, inputs)
    print(
        f"model: {len(model.support_vectors)} merged support vectors "
        f"({', '.join(str(len(s.support_vectors_)) for s in svrs)} per output), {len(model.input_names)} inputs"
    )
    print(f"{'':26} {'p50 us':>10} {'p99 us':>10}")
    for name, values in (("fast evaluator", fast_us), ("scikit-learn, 3 x predict", sklearn_us)):
        print(f"{name:26} {np.percentile(values, 50):10.1f} {np.percentile(values, 99):10.1f}")
    print(
        f"{'speed-up':26} {np.percentile(sklearn_us, 50) / np.percentile(fast_us, 50):9.1f}x "
        f"{np.percentile(sklearn_us, 99) / np.percentile(fast_us, 99):9.1f}x   (goal >= 40x at p50, >= 10x at p99)"
    )


if __name__ == "__main__":
    main()
