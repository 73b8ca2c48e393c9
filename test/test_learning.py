"""The learned primitives on quick datasets: the leg model, the dataset and its sidecar,
training, model files, and the fast evaluator against scikit-learn (leg bending; leg
stretching and the trunk's inclination go through the same pipeline from their own
recipes)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from sklearn.svm import SVR

from humanoid_primitives import paths
from humanoid_primitives.core.chains import (
    RATE_FILTER_GAP_S,
    RateFilter,
    SupportLeg,
    SwingLeg,
    TrunkLean,
    chain_class,
    pelvis_pitch,
    primitive_target,
)
from humanoid_primitives.core.primitives import PrimitiveLibrary
from humanoid_primitives.core.simulator import GRAVITY_MPS2, HumanoidSim, SimConfig
from humanoid_primitives.core.svr_model import (
    LEARNED_PRIMITIVES,
    TRAINED_PRIMITIVES,
    ModelFileError,
    SvrModel,
    load_learned,
)
from humanoid_primitives.learning import dataset, train


@pytest.fixture(scope="module")
def quick():
    recipe = dataset.Recipe.load("quick")
    return recipe, dataset.generate(recipe, workers=2)


@pytest.fixture(scope="module")
def leg(robot_model):
    swing = SwingLeg(robot_model, "left")
    yield swing
    swing.close()


@pytest.fixture(scope="module")
def support(robot_model):
    chain = SupportLeg(robot_model, "left")
    yield chain
    chain.close()


@pytest.mark.parametrize(("chain", "q"), [("leg", [0.05, -0.3, 0.6]), ("support", [-0.3, 0.6, -0.2])])
def test_leg_jacobian_matches_finite_differences(request, chain, q):
    chain, q = request.getfixturevalue(chain), np.array(q)
    jacobian = chain.jacobian(q)
    eps = 1e-3
    numeric = np.column_stack(
        [(chain.task_position(q + eps * e) - chain.task_position(q - eps * e)) / (2 * eps) for e in np.eye(3)]
    )
    np.testing.assert_allclose(jacobian, numeric, atol=2e-4)


def test_the_support_leg_carries_the_whole_body_on_its_foot(support, robot_model):
    """Rooted at the foot: at rest the ankle's torque is the body's weight moment about the
    ankle (m g times the centre of mass's lead), the hip centre is straight above the
    ankle when the pelvis is upright over it, and the pitch is about the leg's joint
    angles' sum turned round; a lean beyond the sole is not feasible, nor is a torque beyond an
    effort limit."""
    zeros = np.zeros(3)
    for q in ([-0.35, 0.7, -0.35], [-0.2, 0.6, -0.3], [-0.4, 0.5, -0.2]):
        q = np.array(q)
        tau = support.torques(q, zeros, zeros)
        com = support.dynamics.center_of_mass(support.full(q), (0, 0, 0), (0, 0, 0, 1))
        # (the toes' weight, carried by the foot itself, and the ankle axis's roll with the
        # body rolled over the foot aside: 1.5 %)
        assert tau[0] == pytest.approx(robot_model.total_mass * GRAVITY_MPS2 * com[0], rel=0.02)
        assert support.task_position(q)[2] == pytest.approx(-q.sum(), abs=2e-3)  # (exact without the roll)
    hip = support.task_position(np.array([-0.35, 0.7, -0.35]))
    assert abs(hip[0]) < 2e-3 and 0.7 < hip[1] < 0.85 and abs(hip[2]) < 1e-6
    assert support.sole_x == pytest.approx((-0.05, 0.1295))
    weight = robot_model.total_mass * GRAVITY_MPS2
    assert support.feasible(np.array([0.05 * weight, -70.0, 20.0]))
    assert not support.feasible(np.array([0.125 * weight, -70.0, 20.0])), "the pressure 5 mm from the ball"
    assert not support.feasible(np.array([-0.045 * weight, -70.0, 20.0])), "the pressure 5 mm from the heel"
    assert not support.feasible(np.array([0.05 * weight, -201.0, 20.0])), "beyond the knee's 200 N·m"
    ball = 0.1295 * weight
    np.testing.assert_allclose(support.carried(np.array([0.2 * weight, -250.0, 20.0])), [ball, -200.0, 20.0])
    np.testing.assert_allclose(support.carried(np.array([-0.1 * weight, 50.0, -20.0])), [-0.05 * weight, 50.0, -20.0])
    assert support.can_start(np.array([-0.35, 0.7, -0.35]))
    assert not support.can_start(np.array([-0.35, 0.7, -0.15])), "the pelvis 0.2 rad from level"
    assert not support.can_start(np.array([-0.1, 0.7, -0.6])), "the pressure behind the heel"
    with pytest.raises(ValueError, match="needs the robot rooted at right_foot"):
        SupportLeg(robot_model, "right", dynamics=support.dynamics)


def test_the_support_leg_stands_over_its_foot_and_feeds_back_the_upper_bodys_pitch(support, robot_model):
    """Its posture rolls the body over the foot (the centre of mass above the ankle
    sideways, the pelvis level), and the joint vectors it is fed count the spine's pitch
    bend against the hip, so that the pitch it sees is the upper body's (as in the data,
    where the spine is held straight)."""
    from types import SimpleNamespace

    crouch = np.array([-0.35, 0.7, -0.35])
    assert abs(support.dynamics.center_of_mass(support.full(crouch), (0, 0, 0), (0, 0, 0, 1))[1]) < 0.01
    assert abs(support.task_position(crouch)[2]) < 1e-6, "the pelvis level"
    q_full, dq_full = support.posture.copy(), np.zeros(robot_model.n_joints)
    q_full[support.indices], dq_full[support.indices] = crouch, [0.1, -0.2, 0.3]
    q_full[robot_model.joint_index["lumbar_y"]] += 0.04
    dq_full[robot_model.joint_index["thoracolumbar_y"]] = 0.5
    state = SimpleNamespace(q=q_full, dq=dq_full)
    q, dq = support.training_frame(crouch, dq_full[support.indices], state)
    np.testing.assert_allclose(q, crouch - [0.0, 0.0, 0.04])
    np.testing.assert_allclose(dq, [0.1, -0.2, 0.3 - 0.5])
    upper_body = support.dynamics.link_pose("upper_thorax", q_full)[1]
    assert support.task_position(q)[2] == pytest.approx(pelvis_pitch(upper_body), abs=1e-3)  # (rolled: not exact)


def test_the_support_leg_recipe_runs_through_the_same_pipeline(support, robot_model):
    """Movements from nearly at rest end settled at the hip target of the intensity, with
    the foot's pressure inside the sole at every sample."""
    recipe = dataclasses.replace(dataset.Recipe.load("quick", "support_stretching"), movements=3)
    data = dataset.generate(recipe, workers=1)
    assert data.meta["inputs"] == list(SupportLeg.INPUT_NAMES) and data.Y.shape[1] == 3
    assert data.meta["counts"]["rejected_movements"] > 0, "some random starts cannot stand on the foot"
    pressure = data.Y[:, 0] / (robot_model.total_mass * GRAVITY_MPS2)
    assert np.all(pressure >= -0.04) and np.all(pressure <= 0.1195)
    library = PrimitiveLibrary.load(model=robot_model)
    for movement in range(3):
        rows = data.X[data.movement == movement]
        target = primitive_target(support, library, rows[0, 0], np.array(recipe.target_reference),
                                  "support_stretching")  # fmt: skip
        assert np.linalg.norm(support.task_position(rows[-1, 5:8]) - target) < 2e-3


def test_primitive_target_rises_with_intensity(robot_model, leg):
    library = PrimitiveLibrary.load(model=robot_model)
    reference = np.array([0.0, -0.25, 0.5])
    heights = [primitive_target(leg, library, i, reference, "leg_bending")[2] for i in (0.0, 0.5, 1.0)]
    assert heights[0] < heights[1] < heights[2]


def test_stretching_target_goes_forward_and_down_with_intensity(robot_model, leg):
    library = PrimitiveLibrary.load(model=robot_model)
    bent = np.array(dataset.Recipe.load("default", "leg_stretching").target_reference)
    targets = np.array([primitive_target(leg, library, i, bent, "leg_stretching") for i in (0.0, 0.5, 1.0)])
    assert np.all(np.diff(targets[:, 0]) > 0) and np.all(np.diff(targets[:, 2]) < 0)


def test_the_stretching_recipe_runs_through_the_same_pipeline(leg, robot_model):
    recipe = dataclasses.replace(dataset.Recipe.load("quick", "leg_stretching"), movements=3, start_speed_spread=0.0)
    data = dataset.generate(recipe, workers=1)
    assert data.meta["primitive"] == data.meta["recipe"]["primitive"] == "leg_stretching"
    library = PrimitiveLibrary.load(model=robot_model)
    for movement in range(3):
        rows = data.X[data.movement == movement]
        target = primitive_target(leg, library, rows[0, 0], np.array(recipe.target_reference), "leg_stretching")
        assert np.linalg.norm(leg.ankle_position(rows[-1, 5:8]) - target) < 2e-3


def test_the_trunk_recipe_runs_through_the_same_pipeline(robot_model):
    """The inclination's trunk lean: movements from rest end settled at the intensity's
    lean, the inputs are [I, S, q, dq] of the lumbar joint, and the torques are the
    inverse dynamics of the upper body with the pelvis held (upright and still: its
    weight's moment alone)."""
    recipe = dataclasses.replace(dataset.Recipe.load("quick", "inclination"), movements=3, start_speed_spread=0.0)
    data = dataset.generate(recipe, workers=1)
    assert data.meta["inputs"] == list(TrunkLean.INPUT_NAMES) and data.X.shape[1] == 4 and data.Y.shape[1] == 1
    library = PrimitiveLibrary.load(model=robot_model)
    trunk = TrunkLean(robot_model)
    try:
        for movement in range(3):
            rows = data.X[data.movement == movement]
            target = primitive_target(trunk, library, rows[0, 0], recipe.target_reference, "inclination")
            assert 0.0 < target[0] <= 0.06 + 1e-12, "a forward lean, at most the library's 0.06 rad"
            assert abs(rows[-1, 2] - target[0]) < 2e-3 and abs(rows[-1, 3]) < dataset.SETTLED_SPEED
        still = trunk.torques(np.zeros(1), np.zeros(1), np.zeros(1))
        leaning = trunk.torques(np.array([0.2]), np.zeros(1), np.zeros(1))
        assert leaning[0] < still[0] < 0.0, "leaning forward, the upper body's weight pulls further forward"
    finally:
        trunk.close()
    with pytest.raises(ValueError, match="recipe quick: side must be null or left out"):
        dataclasses.replace(recipe, side="left")
    with pytest.raises(ValueError, match="target_reference must be 1 finite angles"):
        dataclasses.replace(recipe, target_reference=[0.0, 0.0, 0.0])


@pytest.mark.parametrize(
    ("field", "value"),
    [("side", "middle"), ("movements", 0), ("sample_period", 0.0), ("start_ranges", {"knee": [0.1, 0.8]}),
     ("intensity_range", [0.8, 0.2]), ("intensity_range", [0.0, 1.0]), ("speed_range", [0.2, 1.5]),
     ("target_reference", [0.0, float("nan"), 0.5]), ("hold", -1.0), ("ankle_motion", "teleport"),
     ("ik_gain", 0.0), ("min_knee", -0.1), ("sample_period", "1e-3"), ("hold", None), ("target_reference", 0.5)],
)  # fmt: skip
def test_a_recipe_that_cannot_make_a_dataset_is_refused_naming_the_field(field, value):
    with pytest.raises(ValueError, match=f"recipe quick: {field} must be"):
        dataclasses.replace(dataset.Recipe.load("quick"), **{field: value})


def test_dataset_schema_and_sidecar(quick, tmp_path, robot_model):
    recipe, data = quick
    assert data.X.shape[1] == 11 and data.Y.shape[1] == 3 and len(data.X) == len(data.Y) == len(data.movement)
    assert set(np.unique(data.movement)) == set(range(recipe.movements))
    assert np.all(np.isfinite(data.X)) and np.all(np.isfinite(data.Y))
    path = dataset.save(data, tmp_path / "ds")
    sidecar = json.loads(path.with_suffix(".json").read_text())
    assert sidecar["recipe"]["seed"] == recipe.seed and sidecar["robot_model_sha256"] == robot_model.sha256
    assert sidecar["counts"]["samples"] == len(data.X) and sidecar["inputs"][0] == "intensity"
    again = dataset.load(path)
    np.testing.assert_array_equal(again.X, data.X)


def test_dataset_does_not_depend_on_the_number_of_workers(quick):
    recipe, data = quick
    np.testing.assert_array_equal(dataset.generate(recipe, workers=1).X, data.X)


def test_a_movement_from_rest_follows_a_straight_ankle_line_to_its_target(quick, leg, robot_model):
    recipe = dataclasses.replace(quick[0], start_speed_spread=0.0, movements=3)
    data = dataset.generate(recipe, workers=1)
    library = PrimitiveLibrary.load(model=robot_model)
    for movement in range(3):
        rows = data.X[data.movement == movement]
        positions = np.array([leg.ankle_position(q) for q in rows[:, 5:8]])
        target = primitive_target(leg, library, rows[0, 0], np.array(recipe.target_reference), "leg_bending")
        assert np.linalg.norm(positions[-1] - target) < 2e-3
        direction = (target - positions[0]) / np.linalg.norm(target - positions[0])
        offsets = positions - positions[0]
        off_line = offsets - np.outer(offsets @ direction, direction)
        assert np.abs(off_line).max() < 2e-3, "the ankle stays on its straight line"
        assert np.linalg.norm(rows[-1, 2:5]) < dataset.SETTLED_SPEED, "settled at the end"


def test_inverse_dynamics_torques_reproduce_the_motion_in_the_simulator(quick, leg, robot_model):
    """The dataset's torques (with the inverse-dynamics torques that keep every other joint
    still), applied open loop in the simulator with the pelvis held, move the leg as
    planned."""
    recipe = dataclasses.replace(quick[0], start_speed_spread=0.0, movements=2)  # starts at rest, as reset does
    data = dataset.generate(recipe, workers=1)
    rows = data.X[data.movement == 0]
    dt = recipe.sample_period
    planned_q, planned_dq = rows[:, 5:8], rows[:, 8:11]
    planned_ddq = np.diff(planned_dq, axis=0) / dt  # the generator's own integration step
    n = robot_model.n_joints
    with HumanoidSim(dataclasses.replace(SimConfig.from_yaml(), fixed_base=True, base_lift=0.15), robot_model) as sim:
        state = sim.reset(leg.full(planned_q[0]))
        worst = 0.0
        for k in range(len(planned_ddq)):
            dq, ddq = np.zeros(n), np.zeros(n)
            dq[leg.indices], ddq[leg.indices] = state.dq[leg.indices], planned_ddq[k]
            tau = leg.dynamics.inverse_dynamics(state.q, dq, ddq)[6:]
            np.testing.assert_allclose(
                tau[leg.indices], data.Y[data.movement == 0][k], atol=0.5 + 0.05 * np.abs(tau[leg.indices]).max()
            )
            sim.step(tau)
            state = sim.read_state()
            worst = max(worst, float(np.abs(state.q[leg.indices] - planned_q[k + 1]).max()))
    assert worst < np.radians(1.0), f"largest tracking error {np.degrees(worst):.2f} deg"


def test_forward_dynamics_inverts_the_inverse_dynamics(leg):
    q, dq, tau = np.array([0.1, -0.4, 0.7]), np.array([0.5, -1.0, 2.0]), np.array([20.0, -35.0, 12.0])
    np.testing.assert_allclose(leg.torques(q, dq, leg.accelerations(q, dq, tau)), tau, atol=1e-6)


def test_a_torque_beyond_its_effort_limit_is_saturated_and_the_motion_follows_from_it(quick, leg):
    """Fast movements from fast starts ask for more than the motors have in their first
    instants: the samples keep the saturated torques, and the next sample's speeds are
    what those torques give."""
    recipe = dataclasses.replace(quick[0], speed_range=[1.0, 1.0], start_speed_spread=2.0, movements=4)
    data = dataset.generate(recipe, workers=1)
    assert np.all(np.abs(data.Y) <= leg.effort_limits)
    saturated = np.flatnonzero(np.isclose(np.abs(data.Y), leg.effort_limits).any(axis=1)[:-1])
    saturated = saturated[data.movement[saturated] == data.movement[saturated + 1]]
    assert len(saturated) > 0, "these movements hit a limit"
    for k in saturated[:20]:
        q, dq, next_dq = data.X[k, 5:8], data.X[k, 8:11], data.X[k + 1, 8:11]
        np.testing.assert_allclose(leg.accelerations(q, dq, data.Y[k]), (next_dq - dq) / recipe.sample_period,
                                   rtol=1e-6, atol=1e-6)  # fmt: skip


def test_training_model_files_and_evaluator(quick, tmp_path):
    recipe, data = quick
    model, report = train.train(data, recipe.training, seed=1)
    assert set(report["held_out_nmse"]) == {"tau_hip_x", "tau_hip_y", "tau_knee"}
    path = model.save(tmp_path / "m")
    loaded = SvrModel.load(path)
    x = data.X[data.movement == 0][50]
    np.testing.assert_array_equal(loaded.predict(x), model.predict(x))
    meta = json.loads(path.with_suffix(".json").read_text())
    assert meta["versions"]["scikit-learn"] and meta["dataset_sha256"]["X"] and meta["scores"]
    with pytest.raises(ValueError, match="non-finite input: q_knee"):
        loaded.predict(np.where(np.arange(11) == 7, np.nan, x))
    with pytest.raises(ValueError, match="non-finite input: speed"):
        loaded.predict(np.where(np.arange(11) == 1, np.inf, x))
    with pytest.raises(ValueError, match="expected 11 inputs"):
        loaded.predict(x[:5])
    assert loaded.evaluate(x).in_domain
    far = x.copy()
    far[7] = 5.0
    verdict = loaded.evaluate(far)
    assert not verdict.in_domain and "q_knee" in verdict.reason


def test_tampered_or_corrupted_model_is_refused(quick, tmp_path):
    recipe, data = quick
    model, _ = train.train(data, recipe.training, seed=1)
    path = model.save(tmp_path / "m")
    meta = json.loads(path.with_suffix(".json").read_text())
    meta["sha256"]["coefficients"] = "0" * 64
    path.with_suffix(".json").write_text(json.dumps(meta))
    with pytest.raises(ModelFileError, match="coefficients does not match its sha256"):
        SvrModel.load(path)
    path.write_bytes(b"not a zip file")
    with pytest.raises(ModelFileError, match="cannot read the arrays"):
        SvrModel.load(path)


def test_the_shipped_models_load_by_primitive_and_a_swapped_file_is_refused(tmp_path):
    models = load_learned()
    assert [m.meta["primitive"] for m in models] == list(LEARNED_PRIMITIVES)
    shipped = paths.share_dir() / "models"
    for suffix in (".npz", ".json"):  # the bending's files where the stretching's should be
        (tmp_path / f"stretching{suffix}").write_bytes((shipped / f"leg_bending{suffix}").read_bytes())
    with pytest.raises(ModelFileError, match="a model of 'leg_bending', expected leg_stretching"):
        load_learned({"leg_stretching": tmp_path / "stretching"})
    with pytest.raises(ValueError, match="no learned primitive leg_strech"):
        load_learned({"leg_strech": tmp_path / "stretching"})


def test_fast_evaluator_equals_sklearn(quick):
    recipe, data = quick
    rng = np.random.default_rng(0)
    rows = rng.choice(len(data.X), 400, replace=False)
    X, Y = data.X[rows], data.Y[rows]
    mean, scale = X.mean(0), X.std(0)
    Z = (X - mean) / scale
    # Duplicate samples give identical support vectors: their coefficients must accumulate.
    Z = np.vstack([Z, Z[:20]])
    Y = np.vstack([Y, Y[:20]])
    svrs = [SVR(kernel="rbf", C=100.0, epsilon=0.1, gamma=0.07).fit(Z, Y[:, j]) for j in range(3)]
    model = SvrModel.from_svrs(
        svrs,
        mean,
        scale,
        X.min(0),
        X.max(0),
        {"gamma": 0.07, "inputs": SwingLeg.INPUT_NAMES, "outputs": SwingLeg.OUTPUT_NAMES},
    )
    tests = data.X[rng.choice(len(data.X), 200, replace=False)]
    expected = np.column_stack([svr.predict((tests - mean) / scale) for svr in svrs])
    fast = np.array([model.predict(x) for x in tests])
    np.testing.assert_allclose(fast, expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(model.predict_many(tests), expected, rtol=0, atol=1e-9)


@pytest.mark.parametrize("primitive", TRAINED_PRIMITIVES)
def test_shipped_model_loads_and_belongs_to_this_robot(robot_model, primitive):
    model = SvrModel.load(paths.share_dir() / "models" / primitive)
    assert model.meta["robot_model_sha256"] == robot_model.sha256, "URDF changed: run `make models`"
    chain = chain_class(primitive)
    assert model.input_names == chain.INPUT_NAMES and model.output_names == chain.OUTPUT_NAMES
    assert model.meta["C"] == 100.0 and model.meta["epsilon"] == 0.1
    expected = dataset.Recipe.load("default", primitive).as_dict()
    assert model.meta["recipe"] == expected, "recipe changed: run `make models`"


def test_hp_train_quick_writes_a_model(tmp_path):
    import subprocess
    import sys

    result = subprocess.run(
        [sys.executable, "-m", "humanoid_primitives", "train", "leg_bending", "--recipe", "quick",
         "--output", str(tmp_path / "m"), "--workers", "1"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "held-out nMSE" in result.stdout and "samples/s" in result.stdout
    assert SvrModel.load(tmp_path / "m").meta["recipe"]["name"] == "quick"


def hp_evaluate(tmp_path, primitive: str, trials: int, seed: int):
    """``hp evaluate`` of a shipped model in its own process: (the finished process, its
    JSON report, the path of its PNG)."""
    import subprocess
    import sys

    report_path, png = tmp_path / "report.json", tmp_path / f"{primitive}.png"
    result = subprocess.run(
        [sys.executable, "-m", "humanoid_primitives", "evaluate", primitive, "--trials", str(trials), "--seed",
         str(seed), "--json", str(report_path), "--png", str(png)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    return result, json.loads(report_path.read_text()), png


def test_closed_loop_evaluation_of_the_shipped_model(tmp_path):
    """The paper's Fig. 7 test on the shipped model: SVR torques alone drive the leg."""
    _, report, png = hp_evaluate(tmp_path, "leg_bending", trials=2, seed=3)
    assert [c["intensity"] for c in report["paper_cases"]] == [0.41, 0.92]
    assert report["random"]["n"] == 2 and report["random"]["seed"] == 3
    for case in report["paper_cases"]:
        assert case["error_m"] < 0.02, f"paper case I={case['intensity']}: {case['error_m']:.3f} m"
        assert 0.0 < case["t_prim_s"] < 3.0
    assert {"median_error_m", "p90_error_m", "max_error_m"} <= set(report["random"])
    assert png.stat().st_size > 10_000


def test_closed_loop_evaluation_of_the_shipped_inclination(tmp_path):
    """The same test for the trunk: the learned torque alone leans the upper body to the
    intensity's lean, errors reported in rad."""
    result, report, png = hp_evaluate(tmp_path, "inclination", trials=3, seed=5)
    assert report["unit"] == "rad" and report["paper_cases"] == [] and report["random"]["n"] == 3
    assert report["random"]["max_error_rad"] < np.radians(0.5), report["random"]
    assert "deg" in result.stdout and png.stat().st_size > 10_000


def test_closed_loop_evaluation_of_the_shipped_support_leg(tmp_path):
    """The same test for the support leg, its foot welded flat to the ground: the learned
    torques alone take the whole body's hip to the intensity's target."""
    result, report, png = hp_evaluate(tmp_path, "support_stretching", trials=3, seed=5)
    assert report["unit"] == "m" and report["paper_cases"] == [] and report["random"]["n"] == 3
    assert report["random"]["max_error_m"] < 0.01, report["random"]
    for trial in report["random"]["trials"]:
        assert abs(trial["residual"][2]) < np.radians(2.0), "the pelvis's pitch reached too"
    assert png.stat().st_size > 10_000


def test_the_rate_filter_is_a_first_order_low_pass_that_restarts_after_a_pause():
    """Fed a step, it follows as a first-order lag of its time constant; it starts again
    from the raw rates when time goes back (a reset) or after a pause; with a time constant
    of 0 (every chain but the trunk) the rates pass unchanged."""
    low_pass = RateFilter(0.005)
    assert low_pass(0.0, np.zeros(1)) == pytest.approx([0.0])
    for k in range(1, 6):
        filtered = low_pass(k * 0.001, np.ones(1))
    assert filtered[0] == pytest.approx(1.0 - (0.005 / 0.006) ** 5), "five 1 ms samples of a unit step"
    assert low_pass(0.005, np.full(1, 9.0)) == pytest.approx(filtered), "asked again at the same time: the same"
    assert low_pass(0.0, np.full(1, 3.0)) == pytest.approx([3.0]), "time went back: the raw rate"
    assert low_pass(RATE_FILTER_GAP_S + 0.01, np.full(1, -2.0)) == pytest.approx([-2.0]), "after a pause: the raw rate"
    rates = np.array([1.0, -2.0, 3.0])
    assert RateFilter(0.0)(0.0, rates) is rates
    assert TrunkLean.RATE_FILTER_S == 0.005 and SwingLeg.RATE_FILTER_S == 0.0 and SupportLeg.RATE_FILTER_S == 0.0
    with pytest.raises(ValueError, match="time constant must be >= 0 s"):
        RateFilter(-0.001)
