"""The training set of a learned primitive (leg bending; leg stretching and the trunk's
inclination from their own recipes), generated as in the paper's section IV (steps 1–6).

Each primitive drives a chain of joints with a task point
(:mod:`humanoid_primitives.core.chains`): the swing leg's hip x, hip y and knee with the
ankle, or the spine's lumbar pitch joint with its angle. Below, "ankle" stands for the
task point. For each movement: a random starting posture of the chain's joints
(step 1; optionally with random joint speeds, so that the learned law sees states off the
nominal paths), a random intensity I and speed S (step 2), and the ankle's desired motion
toward the intensity's target (step 3), one of:

* ``min_jerk`` (the paper's): along the straight line from the start to the target with a
  minimum-jerk velocity profile over the duration of S, tracked with a stiff PD pull that
  removes integration drift;
* ``attractor``: a critically damped second-order attractor ``a = ω²(p_target − p) − 2ω·v``
  with ω = 5.83 / duration(S): from rest it too moves the ankle along the straight line
  with a smooth velocity profile and arrives within 2 % after the duration, and since it is
  one law for every state, the torque it needs is a function of the state alone (the
  paper's "vector field" of ref. [7]).

At every 1 ms sample (step 4) the joint accelerations follow from the 3×3 Jacobian,
q̈ = J⁻¹(a − J̇q̇), the driving torques from inverse dynamics of the robot with the pelvis
held (eq. 3; the foot is in the air) or, for a support leg, with its foot held (the robot
rooted there), and the state is integrated. A movement ends after a
short hold once settled at the target (step 5); then the next (step 6). A torque beyond
its joint's effort limit (the first instants of a fast movement from a perturbed start)
is saturated at the limit, and the sample's accelerations are then those the saturated
torques give (forward dynamics), as on the robot: every sample is a state, a torque the
motors can apply and its motion. Movements that leave the joint range, come near the
straight-knee singularity, do not settle or need torques the chain cannot carry (a
support leg: a centre of pressure outside its sole) are rejected and counted.

Each sample's inputs are the chain's (a leg: ``[I, S, v_ankle (3), q_L (3), q̇_L (3)]``,
dimension 11; the trunk: ``[I, S, q, q̇]``, dimension 4) and its outputs the torques at its
joints (a leg: 3, the trunk: 1).
"""

from __future__ import annotations

import os
import platform
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from humanoid_primitives import paths
from humanoid_primitives.core.chains import chain_class, primitive_target
from humanoid_primitives.core.primitives import PrimitiveLibrary, duration_from_speed, s_profile
from humanoid_primitives.core.robot_model import SIDES, RobotModel

DATASET_FORMAT = 1
ATTRACTOR_SETTLING = 5.83  # ω·duration: a critically damped approach is within 2 % after the duration
MAX_DURATION_FACTOR = 4.0  # a movement that has not settled after 4 durations is rejected
SETTLED_DISTANCE = 0.002  # m for the ankle, rad for the trunk
SETTLED_SPEED = 0.01  # m/s, rad/s
ANKLE_MOTIONS = ("attractor", "min_jerk")
MAX_ATTEMPTS = 100  # rejected movements in a row before a recipe is declared unusable


@dataclass
class Recipe:
    """A training recipe from ``config/learning.yaml`` (see the comments there). ``side``
    is None for a chain without sides (the trunk), which may leave it out; ``min_knee`` is
    a leg's (the trunk's recipe leaves it out)."""

    name: str
    side: str | None
    movements: int
    seed: int
    sample_period: float
    start_ranges: dict[str, list[float]]
    intensity_range: list[float]
    speed_range: list[float]
    target_reference: list[float]
    hold: float
    start_speed_spread: float
    ankle_motion: str
    ik_gain: float
    min_knee: float | None = None
    training: dict = field(default_factory=dict)
    primitive: str = "leg_bending"  # the section of config/learning.yaml the recipe is in

    def __post_init__(self) -> None:
        """Refuse a recipe that cannot make a dataset, naming the field."""

        def check(ok: bool, name: str, wanted: str) -> None:
            if not ok:
                raise ValueError(f"recipe {self.name}: {name} must be {wanted}, got {getattr(self, name)!r}")

        def is_number(value) -> bool:
            return isinstance(value, int | float) and not isinstance(value, bool) and np.isfinite(value)

        def is_range(value, low=-np.inf, high=np.inf) -> bool:
            return (
                isinstance(value, list | tuple)
                and len(value) == 2
                and all(is_number(v) for v in value)
                and low <= value[0] <= value[1] <= high
            )

        try:
            chain = chain_class(self.primitive)
        except KeyError as error:
            raise ValueError(f"recipe {self.name}: {error.args[0]}") from None
        numbers = ["sample_period", "hold", "start_speed_spread", "ik_gain"] + (["min_knee"] if chain.SIDED else [])
        for name in numbers:
            check(is_number(getattr(self, name)), name, "a finite number")
        if chain.SIDED:
            check(self.side in SIDES, "side", f"one of {SIDES}")
            check(self.min_knee >= 0, "min_knee", ">= 0 rad")
        else:
            check(self.side is None, "side", f"null or left out ({self.primitive} has no side)")
            check(self.min_knee is None, "min_knee", f"left out ({self.primitive} has no knee)")
        check(isinstance(self.movements, int) and self.movements >= 1, "movements", "a whole number >= 1")
        check(self.sample_period > 0, "sample_period", "> 0 s")
        check(
            isinstance(self.start_ranges, dict)
            and set(self.start_ranges) == set(chain.JOINTS)
            and all(is_range(r) for r in self.start_ranges.values()),
            "start_ranges",
            f"[low, high] rad for each of {chain.JOINTS}",
        )
        check(is_range(self.intensity_range, 0.0, 1.0) and self.intensity_range[0] > 0, "intensity_range", "in (0, 1]")
        check(is_range(self.speed_range, 0.0, 1.0), "speed_range", "[low, high] in [0, 1]")
        reference = self.target_reference
        joints = len(chain.JOINTS)
        check(isinstance(reference, list | tuple) and len(reference) == joints and all(map(is_number, reference)),
              "target_reference", f"{joints} finite angles (rad)")  # fmt: skip
        check(self.hold >= 0, "hold", ">= 0 s")
        check(self.start_speed_spread >= 0, "start_speed_spread", ">= 0 rad/s")
        check(self.ankle_motion in ANKLE_MOTIONS, "ankle_motion", f"one of {ANKLE_MOTIONS}")
        check(self.ik_gain > 0, "ik_gain", "> 0 1/s")

    @classmethod
    def load(cls, recipe: str = "default", primitive: str = "leg_bending", path: str | Path | None = None) -> Recipe:
        path = Path(path) if path is not None else paths.config_path("learning.yaml")
        recipes = (yaml.safe_load(Path(path).read_text()) or {}).get(primitive)
        if not recipes or recipe not in recipes:
            raise KeyError(f"{path}: no recipe {recipe!r} for {primitive!r}; known: {sorted(recipes or {})}")
        body = dict(recipes[recipe])
        if "inherit" in body:
            base = dict(recipes[body.pop("inherit")])
            base.update(body)
            body = base
        fields_ = {f for f in cls.__dataclass_fields__ if f not in ("name", "primitive")}  # those two: not in the file
        unknown = set(body) - fields_
        if not chain_class(primitive).SIDED:
            body.setdefault("side", None)
            body.setdefault("min_knee", None)
        missing = fields_ - set(body) - {"training"}
        if unknown or missing:
            raise ValueError(f"{path}: recipe {recipe}: unknown {sorted(unknown)}, missing {sorted(missing)}")
        return cls(name=recipe, primitive=primitive, **body)

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass
class Dataset:
    """X: (N, n_inputs) inputs, Y: (N, n_outputs) N·m outputs, movement: (N,) movement index of each sample."""

    X: np.ndarray
    Y: np.ndarray
    movement: np.ndarray
    meta: dict


def sample_start(chain, recipe: Recipe, rng: np.random.Generator) -> np.ndarray:
    """(n,) rad: a random starting posture of ``chain``'s joints within the recipe's
    ranges, drawn again until a movement may start there
    (:meth:`~humanoid_primitives.core.chains.HeldChain.can_start`: for a support leg its
    pressure inside its sole and the pelvis near level; for every chain its torques at rest
    within the effort limits)."""
    for _ in range(MAX_ATTEMPTS):
        q = np.array([rng.uniform(*recipe.start_ranges[joint]) for joint in chain.JOINTS])
        if chain.can_start(q):
            return q
    raise ValueError(
        f"recipe {recipe.name}: {MAX_ATTEMPTS} starting postures in a row cannot start a movement; check its ranges"
    )


def _movement(chain, library: PrimitiveLibrary, recipe: Recipe, rng: np.random.Generator):
    """One movement's samples (inputs, outputs) of ``chain``, or None when it is
    rejected."""
    q = sample_start(chain, recipe, rng)
    dq = rng.normal(0.0, recipe.start_speed_spread, len(q))  # perturbed starts (0: at rest)
    intensity = rng.uniform(*recipe.intensity_range)
    speed = rng.uniform(*recipe.speed_range)
    duration = duration_from_speed(speed)
    target = primitive_target(chain, library, intensity, np.array(recipe.target_reference), recipe.primitive)
    start = chain.task_position(q)
    if np.linalg.norm(target - start) < 0.01:
        return None
    if recipe.ankle_motion == "min_jerk":
        desired = _min_jerk_line(start, target, duration, recipe.ik_gain)
    else:  # attractor (the recipe checked it is one of the two)
        desired = _attractor(target, ATTRACTOR_SETTLING / duration)
    dt = recipe.sample_period
    rows, taus = [], []
    settled_for = 0.0
    for k in range(int(MAX_DURATION_FACTOR * duration / dt)):
        if not chain.valid(q, recipe.min_knee):
            return None
        jacobian = chain.jacobian(q)
        position, velocity = chain.task_position(q), jacobian @ dq
        acceleration = desired(k * dt, position, velocity)
        h = 1e-5
        drift = (chain.jacobian(q + h * dq) @ dq - velocity) / h  # J̇ q̇
        ddq = np.linalg.solve(jacobian, acceleration - drift)
        tau = chain.torques(q, dq, ddq)
        limited = chain.limited(tau)
        if np.any(limited != tau):  # the motors saturate: the motion is what their torques make of it
            tau, ddq = limited, chain.accelerations(q, dq, limited)
        if not chain.feasible(tau):
            return None
        rows.append(chain.inputs(intensity, speed, q, dq, velocity))
        taus.append(tau)
        if np.linalg.norm(target - position) < SETTLED_DISTANCE and np.linalg.norm(velocity) < SETTLED_SPEED:
            settled_for += dt
            if settled_for >= recipe.hold:
                break
        else:
            settled_for = 0.0  # the hold counts time spent settled without a break
        dq = dq + ddq * dt
        q = q + dq * dt
    else:
        return None
    return np.array(rows), np.array(taus)


def _min_jerk_line(start: np.ndarray, target: np.ndarray, duration: float, gain: float):
    """The paper's reference: along the straight line with a minimum-jerk profile over the
    duration, plus a stiff PD pull (``gain`` 1/s, critically damped) onto the reference
    that removes integration drift and brings perturbed starts onto the line."""

    def acceleration(t: float, position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        s, ds, dds = s_profile(min(t / duration, 1.0))
        moving = t < duration
        p_ref = start + (target - start) * s
        v_ref = (target - start) * ds / duration if moving else np.zeros_like(start)
        a_ref = (target - start) * dds / duration**2 if moving else np.zeros_like(start)
        return a_ref + gain**2 * (p_ref - position) + 2.0 * gain * (v_ref - velocity)

    return acceleration


def _attractor(target: np.ndarray, omega: float):
    """A critically damped second-order attractor to the target: from rest it moves the
    ankle along the straight line with a smooth velocity profile, arriving within 2 % after
    the duration, and from any state it converges: one torque law for every state."""

    def acceleration(t: float, position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        return omega**2 * (target - position) - 2.0 * omega * velocity

    return acceleration


def _generate_chunk(args) -> tuple[list, int]:
    recipe_dict, seeds = args
    recipe = Recipe(**recipe_dict)
    model = RobotModel.load()
    library = PrimitiveLibrary.load(model=model)
    chain = chain_class(recipe.primitive)(model, recipe.side)
    results, rejected = [], 0
    try:
        for seed in seeds:
            rng = np.random.default_rng(seed)
            for _ in range(MAX_ATTEMPTS):
                movement = _movement(chain, library, recipe, rng)
                if movement is not None:
                    results.append(movement)
                    break
                rejected += 1
            else:
                raise ValueError(
                    f"recipe {recipe.name}: {MAX_ATTEMPTS} movements in a row were rejected; check its ranges"
                )
    finally:
        chain.close()
    return results, rejected


def generate(recipe: Recipe, workers: int | None = None, progress: bool = False) -> Dataset:
    """Generate the dataset of ``recipe``, spread over ``workers`` processes (default: the
    machine's cores). The result depends only on the recipe, not on the number of workers."""
    workers = workers or min(os.cpu_count() or 1, recipe.movements)
    seeds = [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(recipe.seed).spawn(recipe.movements)]
    block = max(1, recipe.movements // 20)
    blocks = [seeds[i : i + block] for i in range(0, len(seeds), block)]
    payload = {k: v for k, v in recipe.as_dict().items() if k != "name"} | {"name": recipe.name}
    results: list = [None] * len(blocks)
    done = 0
    if workers == 1:
        for index, seeds_of_block in enumerate(blocks):
            results[index] = _generate_chunk((payload, seeds_of_block))
    else:
        with ProcessPoolExecutor(workers) as pool:
            futures = {pool.submit(_generate_chunk, (payload, b)): i for i, b in enumerate(blocks)}
            for future in as_completed(futures):
                results[futures[future]] = future.result()
                done += len(blocks[futures[future]])
                if progress:
                    print(f"[dataset] {done}/{recipe.movements} movements", file=sys.stderr, flush=True)
    movements = [movement for chunk, _ in results for movement in chunk]
    X = np.vstack([m[0] for m in movements])
    Y = np.vstack([m[1] for m in movements])
    index = np.concatenate([np.full(len(m[0]), i) for i, m in enumerate(movements)])
    model = RobotModel.load()
    meta = {
        "format": DATASET_FORMAT,
        "primitive": recipe.primitive,
        "recipe": recipe.as_dict(),
        "robot_model_sha256": model.sha256,
        "inputs": list(chain_class(recipe.primitive).INPUT_NAMES),
        "outputs": list(chain_class(recipe.primitive).OUTPUT_NAMES),
        "counts": {
            "movements": recipe.movements,
            "samples": int(len(X)),
            "rejected_movements": int(sum(rejected for _, rejected in results)),
            "seconds_of_motion": float(len(X) * recipe.sample_period),
        },
        "versions": {"numpy": np.__version__, "python": platform.python_version()},
    }
    return Dataset(X, Y, index, meta)


def save(dataset: Dataset, path: str | Path) -> Path:
    """Write ``<path>.npz`` and the JSON sidecar ``<path>.json`` atomically."""
    return paths.write_arrays(path, {"X": dataset.X, "Y": dataset.Y, "movement": dataset.movement}, dataset.meta)


def load(path: str | Path) -> Dataset:
    """Read a dataset written by :func:`save`, checking the arrays against the sidecar."""
    arrays, meta = paths.read_arrays(path, ("X", "Y", "movement"))
    return Dataset(arrays["X"], arrays["Y"], arrays["movement"], meta)
