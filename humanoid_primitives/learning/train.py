"""Training of a learned primitive (leg bending, leg stretching, inclination): scikit-learn SVR
with an RBF kernel, one model per torque, the paper's C = 100 and ε = 0.1, on a random
10 % of the samples (paper section IV.B), inputs standardized, γ picked from a small grid
on validation movements.
Scores are normalized mean squared errors (MSE / variance) per torque on held-out movements
the models never saw."""

from __future__ import annotations

import platform
import sys
import time

import numpy as np
import sklearn
from sklearn.svm import SVR

from humanoid_primitives.core.svr_model import SvrModel
from humanoid_primitives.learning.dataset import Dataset
from humanoid_primitives.paths import array_sha256

GAMMA_SEARCH_SAMPLES = 3000  # per candidate γ: fit on this many samples (fast), score on validation movements
KERNEL_THRESHOLD_QUANTILE = 0.005  # of held-out samples' largest kernel value: below it an input is "far"


def progress(message: str) -> None:
    print(f"[train] {message}", file=sys.stderr, flush=True)


def nmse(truth: np.ndarray, prediction: np.ndarray) -> np.ndarray:
    """Per column: mean squared error / variance of the truth."""
    return ((truth - prediction) ** 2).mean(axis=0) / truth.var(axis=0)


def _split_movements(dataset: Dataset, share: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    movements = np.unique(dataset.movement)
    held = rng.choice(movements, size=max(1, int(round(share * len(movements)))), replace=False)
    return np.setdiff1d(movements, held), held


def _fit(Z: np.ndarray, Y: np.ndarray, gamma: float, C: float, epsilon: float) -> list[SVR]:
    return [SVR(kernel="rbf", C=C, epsilon=epsilon, gamma=gamma).fit(Z, Y[:, j]) for j in range(Y.shape[1])]


def train(dataset: Dataset, settings: dict, seed: int = 0, keep_svrs: list | None = None) -> tuple[SvrModel, dict]:
    """Fit the model; returns it and a report of the scores and choices. The fitted
    scikit-learn models are appended to ``keep_svrs`` when given (for comparisons)."""
    rng = np.random.default_rng(seed)
    C, epsilon = float(settings["C"]), float(settings["epsilon"])
    train_movements, held_out = _split_movements(dataset, float(settings["held_out_movements"]), rng)
    in_train = np.isin(dataset.movement, train_movements)
    train_index = np.flatnonzero(in_train)
    chosen = rng.choice(
        train_index, size=max(10, int(round(float(settings["subsample"]) * len(train_index)))), replace=False
    )
    X, Y = dataset.X[chosen], dataset.Y[chosen]
    mean, scale = X.mean(axis=0), X.std(axis=0)
    scale[scale < 1e-12] = 1.0  # a constant feature (never in practice) keeps its value
    Z = (X - mean) / scale

    # γ: fit on part of the training movements, score on the others.
    fit_movements, validation_movements = _split_movements(
        Dataset(dataset.X[chosen], Y, dataset.movement[chosen], {}), 0.2, rng
    )
    fit_rows = np.flatnonzero(np.isin(dataset.movement[chosen], fit_movements))
    fit_rows = rng.choice(fit_rows, size=min(GAMMA_SEARCH_SAMPLES, len(fit_rows)), replace=False)
    validation = np.isin(dataset.movement, validation_movements)
    Z_validation = (dataset.X[validation] - mean) / scale
    search = {}
    for gamma in settings["gamma_grid"]:
        started = time.perf_counter()
        svrs = _fit(Z[fit_rows], Y[fit_rows], gamma, C, epsilon)
        prediction = np.column_stack([svr.predict(Z_validation) for svr in svrs])
        search[float(gamma)] = float(nmse(dataset.Y[validation], prediction).mean())
        progress(f"gamma {gamma:g}: validation nMSE {search[float(gamma)]:.4f} ({time.perf_counter() - started:.1f} s)")
    gamma = min(search, key=search.get)

    timings = {}
    svrs = []
    for j, name in enumerate(dataset.meta["outputs"]):
        started = time.perf_counter()
        progress(f"fitting {name} ({j + 1}/{Y.shape[1]}) on {len(Z)} samples, gamma {gamma:g} ...")
        svrs.append(SVR(kernel="rbf", C=C, epsilon=epsilon, gamma=gamma).fit(Z, Y[:, j]))
        timings[name] = time.perf_counter() - started
        progress(f"  {svrs[-1].support_vectors_.shape[0]} support vectors, {timings[name]:.1f} s")

    if keep_svrs is not None:
        keep_svrs.extend(svrs)
    meta = {
        "primitive": dataset.meta["primitive"],
        "inputs": dataset.meta["inputs"],
        "outputs": dataset.meta["outputs"],
        "gamma": gamma,
        "C": C,
        "epsilon": epsilon,
    }
    low, high = dataset.X[in_train].min(axis=0), dataset.X[in_train].max(axis=0)
    recipe = dataset.meta["recipe"]
    for name in ("intensity", "speed"):  # drawn uniformly from the recipe's range: all of it is trained on
        k = dataset.meta["inputs"].index(name)
        low[k], high[k] = min(low[k], recipe[f"{name}_range"][0]), max(high[k], recipe[f"{name}_range"][1])
    model = SvrModel.from_svrs(svrs, mean, scale, low, high, meta)

    held = np.isin(dataset.movement, held_out)
    prediction = np.vstack(
        [model.predict_many(chunk) for chunk in np.array_split(dataset.X[held], 1 + held.sum() // 2000)]
    )
    scores = nmse(dataset.Y[held], prediction)
    largest_kernel = np.array([model.kernel_row(x).max() for x in dataset.X[held]])
    model.kernel_threshold = float(np.quantile(largest_kernel, KERNEL_THRESHOLD_QUANTILE))
    report = {
        "gamma_search_validation_nmse": search,
        "gamma": gamma,
        "held_out_movements": int(len(held_out)),
        "held_out_samples": int(held.sum()),
        "training_samples": int(len(Z)),
        "support_vectors": {name: int(s.support_vectors_.shape[0]) for name, s in zip(dataset.meta["outputs"], svrs)},
        "merged_support_vectors": int(len(model.support_vectors)),
        "held_out_nmse": {name: float(v) for name, v in zip(dataset.meta["outputs"], scores)},
        "fit_seconds": timings,
    }
    model.meta.update(
        kernel_threshold=model.kernel_threshold,
        scores=report,
        recipe=dataset.meta["recipe"],
        dataset_sha256={name: array_sha256(getattr(dataset, name)) for name in ("X", "Y", "movement")},
        robot_model_sha256=dataset.meta["robot_model_sha256"],
        versions={
            "scikit-learn": sklearn.__version__,
            "numpy": np.__version__,
            "python": platform.python_version(),
        },
    )
    return model, report
