"""Learned primitive models at run time: loading from data (no pickles) and a fast
evaluator for the 1 kHz loop.

A model holds one RBF support vector regression per output, trained on the same
standardized inputs: ``f_j(x) = Σ_i w_ij · exp(−γ‖z − c_i‖²) + b_j`` with
``z = (x − mean) / scale``. The support vectors of all outputs are merged into one set, so
one kernel row ``exp(−γ(‖z‖² + ‖c‖² − 2 z·c))`` serves every output (repeated support
vectors accumulate their coefficients). The evaluator equals scikit-learn's
``SVR.predict`` to 1e-9 (tested) and refuses non-finite inputs.

It also says when an input lies outside the training domain: outside the per-feature range
seen in training, or farther from every support vector than held-out training samples ever
are (the largest kernel value of the row below a threshold calibrated at training time).

Files: ``<name>.npz`` (arrays, loaded with ``allow_pickle=False``) and ``<name>.json``
(names, versions, recipe, dataset hash, scores, and the sha256 of every array, checked on
loading so that a corrupted or edited file is refused).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from humanoid_primitives import paths

MODEL_FORMAT = 1
LEARNED_PRIMITIVES = ("leg_bending", "leg_stretching", "inclination")  # those the executor runs; recipes in
# config/learning.yaml; the joints each drives: core.chains
# Every primitive with a recipe and a shipped model: support_stretching is trained and evaluated
# with its foot held, and run by the executor only as its support_model (learned_support: the
# static gait's single support leg), not as a command.
TRAINED_PRIMITIVES = (*LEARNED_PRIMITIVES, "support_stretching")
ARRAYS = ("mean", "scale", "support_vectors", "support_sq_norms", "coefficients", "intercepts", "x_min", "x_max")


class ModelFileError(ValueError):
    """A model file that cannot be trusted or read; the message says which and why."""


@dataclass(frozen=True)
class Prediction:
    """outputs: (n_outputs,); in_domain: False when the input is outside the training
    domain, with ``reason`` naming the feature or the distance test."""

    outputs: np.ndarray
    in_domain: bool
    reason: str = ""


class SvrModel:
    """The merged RBF-SVR of one primitive (see the module text)."""

    def __init__(self, arrays: dict[str, np.ndarray], meta: dict) -> None:
        self.meta = meta
        self.gamma = float(meta["gamma"])
        self.kernel_threshold = float(meta.get("kernel_threshold", 0.0))
        self.input_names = tuple(meta["inputs"])
        self.output_names = tuple(meta["outputs"])
        self.mean = arrays["mean"]
        self.scale = arrays["scale"]
        self.support_vectors = arrays["support_vectors"]
        self.support_sq_norms = arrays["support_sq_norms"]
        self.coefficients = arrays["coefficients"]
        self.intercepts = arrays["intercepts"]
        self.x_min = arrays["x_min"]
        self.x_max = arrays["x_max"]
        n_inputs, n_outputs = len(self.input_names), len(self.output_names)
        shapes_ok = (
            self.mean.shape == self.scale.shape == self.x_min.shape == self.x_max.shape == (n_inputs,)
            and self.support_vectors.ndim == 2
            and self.support_vectors.shape[1] == n_inputs
            and self.support_sq_norms.shape == (len(self.support_vectors),)
            and self.coefficients.shape == (len(self.support_vectors), n_outputs)
            and self.intercepts.shape == (n_outputs,)
        )
        if not shapes_ok:
            raise ModelFileError("model arrays have inconsistent shapes")
        self._inverse_scale = 1.0 / self.scale
        # Evaluation in one pass over the support vectors, standardization folded in:
        # exp(-γ‖z - c_i‖²) = exp(-γ‖z‖²) · exp([x, 1]·B_i) with B_i = [2γ c_i / scale, a_i]
        # and a_i = -γ‖c_i‖² - (2γ c_i / scale)·mean; B is stored (n_inputs + 1, n_sv) so that
        # the product streams through memory.
        linear = (2.0 * self.gamma * self.support_vectors * self._inverse_scale).T
        offset = -self.gamma * self.support_sq_norms - self.mean @ linear
        self._B = np.ascontiguousarray(np.vstack([linear, offset]))
        self._x1 = np.ones(len(self.mean) + 1)  # scratch: [x, 1]
        self._g = self.gamma * self._inverse_scale**2
        self._two_mu_g = 2.0 * self.mean * self._g
        self._mu_mu_g = float(self.mean @ (self.mean * self._g))
        self._weights_t = np.ascontiguousarray(self.coefficients.T)
        self._row = np.empty(len(self.support_vectors))  # scratch: the evaluator is not re-entrant

    @classmethod
    def from_svrs(cls, svrs, mean, scale, x_min, x_max, meta: dict) -> SvrModel:
        """Merge fitted ``sklearn.svm.SVR`` models (one per output, same γ, trained on the
        standardized inputs) into one model."""
        vectors: dict[bytes, int] = {}
        rows: list[np.ndarray] = []
        entries: list[tuple[int, int, float]] = []
        for output, svr in enumerate(svrs):
            for vector, coefficient in zip(svr.support_vectors_, svr.dual_coef_[0]):
                key = vector.tobytes()
                if key not in vectors:
                    vectors[key] = len(rows)
                    rows.append(vector)
                entries.append((vectors[key], output, float(coefficient)))
        support = np.array(rows, dtype=float)
        coefficients = np.zeros((len(support), len(svrs)))
        for row, output, coefficient in entries:  # accumulate: identical vectors do occur
            coefficients[row, output] += coefficient
        arrays = {
            "mean": np.asarray(mean, float),
            "scale": np.asarray(scale, float),
            "support_vectors": support,
            "support_sq_norms": np.einsum("ij,ij->i", support, support),
            "coefficients": coefficients,
            "intercepts": np.array([float(svr.intercept_[0]) for svr in svrs]),
            "x_min": np.asarray(x_min, float),
            "x_max": np.asarray(x_max, float),
        }
        return cls(arrays, meta)

    # ------------------------------------------------------------- evaluation
    def kernel_row(self, x: np.ndarray) -> np.ndarray:
        """(n_sv,) the kernel values exp(−γ‖z − c_i‖²) of one raw input (a fresh array)."""
        scale = self._unnormalized_row(np.asarray(x, dtype=float))
        return scale * self._row

    def _unnormalized_row(self, x: np.ndarray) -> float:
        """Fill the scratch row with exp([x, 1]·B); return the factor exp(−γ‖z‖²)."""
        # γ‖z‖² = x·(x∘g) − 2 x·(μ∘g) + μ·(μ∘g) with g = γ / scale²: two short dot products.
        exponent = float(x @ (x * self._g)) - float(x @ self._two_mu_g) + self._mu_mu_g
        if not exponent <= 600.0:  # so far out (or not finite) that exp could overflow: the direct form
            self._checked(x)
            z = (x - self.mean) * self._inverse_scale
            distance = exponent / self.gamma + self.support_sq_norms - 2.0 * (self.support_vectors @ z)
            np.exp(-self.gamma * np.maximum(distance, 0.0), out=self._row)
            return 1.0
        self._x1[:-1] = x
        np.dot(self._x1, self._B, out=self._row)
        np.exp(self._row, out=self._row)
        return math.exp(-exponent)

    def _checked(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.shape != self.mean.shape:
            raise ValueError(f"expected {len(self.mean)} inputs, got shape {x.shape}")
        if not np.all(np.isfinite(x)):
            bad = [self.input_names[i] for i in np.flatnonzero(~np.isfinite(x))]
            raise ValueError(f"non-finite input: {', '.join(bad)}")
        return x

    def predict(self, x: np.ndarray) -> np.ndarray:
        """(n_outputs,) for one input (n_inputs,); ValueError for a wrong shape or a
        non-finite value."""
        if type(x) is not np.ndarray or x.dtype != np.float64:
            x = np.asarray(x, dtype=float)
        if x.shape != self.mean.shape:
            raise ValueError(f"expected {len(self.mean)} inputs, got shape {x.shape}")
        factor = self._unnormalized_row(x)
        outputs = self._weights_t @ self._row
        outputs *= factor
        outputs += self.intercepts
        if not math.isfinite(float(outputs.sum())):  # a non-finite input shows here; name it
            self._checked(x)
        return outputs

    def evaluate(self, x: np.ndarray) -> Prediction:
        """Outputs and the training-domain verdict for one input, from one kernel pass."""
        x = self._checked(x)
        scale = self._unnormalized_row(x)
        outputs = scale * (self._weights_t @ self._row) + self.intercepts
        outside = np.flatnonzero((x < self.x_min) | (x > self.x_max))
        if len(outside):
            return Prediction(outputs, False, f"{self.input_names[outside[0]]} outside its training range")
        if scale * self._row.max() < self.kernel_threshold:
            return Prediction(outputs, False, "far from every training sample")
        return Prediction(outputs, True)

    def predict_many(self, X: np.ndarray) -> np.ndarray:
        """(m, n_outputs) for inputs (m, n_inputs), vectorized (for evaluation and tests)."""
        Z = (np.asarray(X, float) - self.mean) * self._inverse_scale
        distance = np.einsum("ij,ij->i", Z, Z)[:, None] + self.support_sq_norms[None] - 2.0 * Z @ self.support_vectors.T
        return np.exp(-self.gamma * np.maximum(distance, 0.0)) @ self.coefficients + self.intercepts

    # ------------------------------------------------------------------ files
    def arrays(self) -> dict[str, np.ndarray]:
        return {name: getattr(self, name) for name in ARRAYS}

    def save(self, path: str | Path) -> Path:
        return paths.write_arrays(path, self.arrays(), dict(self.meta, format=MODEL_FORMAT))

    @classmethod
    def load(cls, path: str | Path) -> SvrModel:
        try:
            arrays, meta = paths.read_arrays(path, ARRAYS)
        except ValueError as error:
            raise ModelFileError(str(error)) from None
        if meta.get("format") != MODEL_FORMAT:
            raise ModelFileError(f"{path}: model format {meta.get('format')!r}, expected {MODEL_FORMAT}")
        return cls(arrays, meta)


def load_learned(paths_by_primitive: dict[str, str | Path] | None = None) -> list[SvrModel]:
    """The learned primitives' models: each of :data:`LEARNED_PRIMITIVES` from its path in
    ``paths_by_primitive`` (missing or empty: the package's ``models/<primitive>``). A file
    that holds another primitive's model is refused."""
    unknown = set(paths_by_primitive or {}) - set(LEARNED_PRIMITIVES)
    if unknown:
        raise ValueError(f"no learned primitive {', '.join(sorted(unknown))}; learned: {', '.join(LEARNED_PRIMITIVES)}")
    return [load_model(primitive, (paths_by_primitive or {}).get(primitive)) for primitive in LEARNED_PRIMITIVES]


def load_model(primitive: str, path: str | Path | None = None) -> SvrModel:
    """The model of ``primitive`` (one of :data:`TRAINED_PRIMITIVES`) from ``path`` (None or
    empty: the package's ``models/<primitive>``); a file that holds another primitive's
    model is refused."""
    path = path or paths.share_dir() / "models" / primitive
    model = SvrModel.load(path)
    if model.meta.get("primitive") != primitive:
        raise ModelFileError(f"{path}: a model of {model.meta.get('primitive')!r}, expected {primitive}")
    return model
