"""Figures: the composition of a joint trajectory from primitives (the paper's Fig. 4) and
stick diagrams of a motion (Fig. 3). ``hp plot composition`` and ``hp plot stick``."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from humanoid_primitives import paths  # noqa: E402
from humanoid_primitives.core import anthropometry  # noqa: E402
from humanoid_primitives.core.dynamics import RigidBodyDynamics, rotation_matrix  # noqa: E402
from humanoid_primitives.core.primitives import PrimitiveLibrary, Schedule  # noqa: E402
from humanoid_primitives.core.robot_model import SIDES, RobotModel  # noqa: E402

# The paper's Fig. 4 (left hip, about the axis orthogonal to walking): primitive, side,
# intensity, start (s), duration (s); the 0.5 s hold after swing stretching and 4 s in all.
FIG4_SEQUENCE = (
    ("leg_bending", "left", 0.6, 0.0, 0.9),
    ("leg_stretching", "left", 0.15, 0.9, 0.6),
    ("support_stretching", "left", 1.0, 2.0, 1.2),
    ("inclination", None, 0.35, 3.2, 0.8),
)
FIG4_JOINT = "left_hip_y"


def save_figure(figure, path: Path, dpi: int = 110) -> None:
    """Write a matplotlib figure as PNG, atomically."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(figure)
    paths.write_atomically(Path(path), buffer.getvalue())


def composition_schedule(model: RobotModel, library: PrimitiveLibrary) -> Schedule:
    schedule = Schedule(model, library)
    for name, side, intensity, start, duration in FIG4_SEQUENCE:
        schedule.add(name, side, intensity, start, duration)
    return schedule


def plot_composition(path: Path, model: RobotModel | None = None, library: PrimitiveLibrary | None = None) -> Path:
    """The paper's Fig. 4: each primitive's contribution to the left hip pitch and their sum."""
    model = model or RobotModel.load()
    library = library or PrimitiveLibrary.load(model=model)
    schedule = composition_schedule(model, library)
    joint = model.joint_index[FIG4_JOINT]
    t = np.linspace(0.0, 4.0, 801)
    q, _, _ = schedule.evaluate(t)
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, height_ratios=(1, 1.4))
    for instance in schedule.instances:
        contribution = np.degrees(instance.contribution(t)[0][:, joint])
        top.plot(t, contribution, label=f"{instance.definition.name}, intensity {instance.activation.intensity:g}")
        top.axvspan(instance.activation.start, instance.activation.end, alpha=0.06, color="grey")
    top.set_ylabel("contribution (deg)")
    top.set_title("Primitives superposed at the left hip (pitch, the axis orthogonal to walking)")
    top.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    top.grid(alpha=0.3)
    bottom.plot(t, np.degrees(q[:, joint]), color="black", linewidth=2, label="sum + start posture")
    bottom.axhline(np.degrees(schedule.q0[joint]), color="grey", linestyle=":", label="start posture")
    bottom.axvspan(1.5, 2.0, alpha=0.12, color="tab:green", label="0.5 s hold")
    bottom.set_xlabel("time (s)")
    bottom.set_ylabel("left hip pitch (deg, + = extension)")
    bottom.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    bottom.grid(alpha=0.3)
    save_figure(figure, path)
    return Path(path)


# Stick figure: chains of link frames drawn as lines (plus the top of the head).
HEAD_TOP = "head_top"


def _stick_chains(model: RobotModel) -> list[tuple[str, list[str]]]:
    chains = [("trunk", ["pelvis", "abdomen", "lower_thorax", "upper_thorax", "head", HEAD_TOP])]
    for side in SIDES:
        chains.append(
            (
                f"{side} leg",
                [
                    "pelvis",
                    f"{side}_thigh",
                    f"{side}_shank",
                    f"{side}_foot",
                    f"{side}_toes",
                    f"{side}_contact_toe_outer",
                ],
            )
        )
        chains.append((f"{side} heel", [f"{side}_foot", f"{side}_contact_heel_outer"]))
        chains.append((f"{side} arm", ["upper_thorax", f"{side}_upper_arm", f"{side}_forearm", f"{side}_hand"]))
    return chains


def _head_length(model: RobotModel) -> float:
    """m from the neck joint to the top of the head, from the table the URDF is built from."""
    return anthropometry.BODY_HEIGHT_M * (1.0 - anthropometry.NECK_HEIGHT_FRACTION)


def stick_points(dynamics: RigidBodyDynamics, q: np.ndarray, base_position, base_orientation) -> dict[str, np.ndarray]:
    """World positions (3,) m of the stick figure's points for one configuration."""
    model = dynamics.model
    points = {}
    for _, chain in _stick_chains(model):
        for name in chain:
            if name in points:
                continue
            if name in model.fixed_offset or name == HEAD_TOP:  # points fixed on a link
                parent, offset = (
                    ("head", np.array([0.0, 0.0, _head_length(model)]))
                    if name == HEAD_TOP
                    else (model.parent_of[name], model.fixed_offset[name])
                )
                position, orientation = dynamics.link_pose(parent, q, base_position, base_orientation)
                rotation = rotation_matrix(orientation)
                points[name] = position + rotation @ offset
            else:
                points[name] = dynamics.link_pose(name, q, base_position, base_orientation)[0]
    return points


def plot_stick(
    path: Path,
    t: np.ndarray,
    q: np.ndarray,
    base_position: np.ndarray,
    base_orientation: np.ndarray,
    frame_spacing: float = 0.5,
    title: str = "",
    dynamics: RigidBodyDynamics | None = None,
) -> Path:
    """Side view and perspective view of the motion, one stick figure every
    ``frame_spacing`` s (the paper's Fig. 3). Arrays as in :class:`gait.Replay`."""
    if not np.isfinite(frame_spacing) or frame_spacing <= 0:
        raise ValueError(f"frame spacing must be a positive number of seconds, got {frame_spacing}")
    own = dynamics is None
    dynamics = dynamics or RigidBodyDynamics()
    chains = _stick_chains(dynamics.model)
    picks = np.unique([int(np.argmin(np.abs(t - s))) for s in np.arange(t[0], t[-1] + 1e-9, frame_spacing)])
    figure = plt.figure(figsize=(12, 5.5))
    side = figure.add_subplot(1, 2, 1)
    perspective = figure.add_subplot(1, 2, 2, projection="3d")
    colours = plt.cm.viridis(np.linspace(0.0, 1.0, len(picks)))
    for colour, index in zip(colours, picks):
        points = stick_points(dynamics, q[index], base_position[index], base_orientation[index])
        for label, chain in chains:
            xyz = np.array([points[name] for name in chain])
            width = 1.6 if label.startswith("left") or label == "trunk" else 1.0
            side.plot(xyz[:, 0], xyz[:, 2], color=colour, linewidth=width)
            perspective.plot(xyz[:, 0], xyz[:, 1], xyz[:, 2], color=colour, linewidth=width)
    side.set_aspect("equal")
    side.set_xlabel("x, walking direction (m)")
    side.set_ylabel("z, height (m)")
    side.set_title("side view (left limbs drawn thicker)")
    side.grid(alpha=0.3)
    perspective.set_xlabel("x (m)")
    perspective.set_ylabel("y (m)")
    perspective.set_zlabel("z (m)")
    perspective.set_title("perspective view")
    x_low, x_high = base_position[:, 0].min() - 0.4, base_position[:, 0].max() + 0.5
    perspective.set_xlim(x_low, x_high)
    perspective.set_ylim(-0.5, 0.5)
    perspective.set_zlim(0.0, 1.8)
    perspective.set_box_aspect((x_high - x_low, 1.0, 1.8))
    perspective.view_init(elev=15, azim=-55)
    mappable = plt.cm.ScalarMappable(cmap="viridis", norm=plt.Normalize(t[picks[0]], t[picks[-1]]))
    figure.colorbar(mappable, ax=[side, perspective], shrink=0.7, label="time (s)")
    if title:
        figure.suptitle(title)
    save_figure(figure, path)
    if own:
        dynamics.close()
    return Path(path)


def plot_learned_primitive(
    path: Path, paper_trials: list, random_trials: list, primitive: str, chain, time_step: float
) -> Path:
    """Paths of a learned primitive's task point in closed loop (like the paper's Figs. 5
    and 7): for a leg the ankle (a support leg: the hip) in the sagittal plane
    (``chain.PLANE``), for the trunk its lean against time (samples ``time_step`` s apart);
    start (circle), intensity target (cross), where it ended (dot); the paper's cases (leg
    bending only) on the left."""
    from humanoid_primitives.learning.evaluate import format_error

    unit = chain.TASK_UNIT
    if chain.PLANE is not None:
        components = [index for index, _ in chain.PLANE]
        labels = tuple(label for _, label in chain.PLANE)
    else:
        labels = ("time (s)", f"{chain.JOINTS[0]}, the trunk's lean (rad)")

    def planar(points: np.ndarray) -> np.ndarray:
        """(k, 2) plotted coordinates of task-point samples (k, 3) or (k, 1)."""
        if chain.PLANE is not None:
            return points[:, components]
        return np.column_stack([np.arange(len(points)) * time_step, points[:, 0]])

    panels = [(paper_trials, "the paper's two cases")] if paper_trials else []
    panels.append((random_trials, "random trials"))
    figure, axes = plt.subplots(1, len(panels), figsize=(6 * len(panels), 4.6), squeeze=False)
    for axis, (trials, title) in zip(axes[0], panels):
        for trial in trials:
            points = planar(trial.path)
            if chain.PLANE is not None:
                target = planar(trial.target[None])[0]
            else:  # a lean: at the end of its time axis
                target = np.array([points[-1, 0], trial.target[0]])
            line = axis.plot(points[:, 0], points[:, 1], linewidth=1.0, alpha=0.8)[0]
            colour = line.get_color()
            axis.plot(*points[0], "o", color=colour, markersize=5, fillstyle="none")
            axis.plot(*target, "x", color=colour, markersize=7)
            axis.plot(*points[-1], ".", color=colour, markersize=8)
            if trials is paper_trials:
                label = f"I={trial.intensity:.2f}, S={trial.speed:.2f}: "
                label += f"{format_error(trial.error, unit)}, {trial.t_prim_s:.2f} s"
                axis.annotate(label, target, textcoords="offset points", xytext=(6, 6), fontsize=8, color=colour)
        errors = np.array([t.error for t in trials])
        if len(errors):
            title += f": median {format_error(np.median(errors), unit)}, max {format_error(errors.max(), unit)}"
            title += f" (n={len(errors)})"
        axis.set_title(title, fontsize=10)
        axis.set_xlabel(labels[0])
        if chain.PLANE is not None:
            axis.set_aspect("equal", adjustable="datalim")
        axis.grid(alpha=0.3)
    axes[0, 0].set_ylabel(labels[1])
    name = primitive.replace("_", " ")
    figure.suptitle(f"Learned {name} in closed loop: o start, x target of the intensity, . reached")
    save_figure(figure, path)
    return Path(path)


# ------------------------------------------------------------------ recorded runs
RECORDED_JOINTS = ("hip_y", "knee", "ankle_y", "hip_x")
LEGEND_COLUMNS = 4


def _primitive_intervals(statuses: list[dict]) -> list[tuple[str, float, float]]:
    """(label, start, end) in s of every primitive that started, from its statuses."""
    started: dict[str, tuple[str, float]] = {}
    intervals = []
    for status in statuses:
        identifier, t = status.get("id"), status.get("t")
        if not isinstance(identifier, str) or not isinstance(t, int | float):
            continue
        if status.get("status") == "started":
            label = f"{status.get('primitive', '?')}" + (f" ({status['side']})" if status.get("side") else "")
            started[identifier] = (label, float(t))
        elif status.get("status") in ("finished", "aborted") and identifier in started:
            label, start = started.pop(identifier)
            intervals.append((label, start, float(t)))
    return intervals


def plot_recorded_joints(path: Path, run, model: RobotModel | None = None) -> Path:
    """The composed joint trajectories of a recorded run (``recording.RecordedRun``): the
    leg joints of both sides over time, with the interval of every primitive that ran
    (the recorded counterpart of the paper's Fig. 4)."""
    model = model or RobotModel.load()
    index = {name: k for k, name in enumerate(run.joint_names)}
    intervals = _primitive_intervals(run.statuses)
    labels = sorted({label for label, _, _ in intervals})
    colours = dict(zip(labels, plt.cm.tab20(np.linspace(0, 1, max(len(labels), 1)))))
    figure, axes = plt.subplots(len(RECORDED_JOINTS), 1, figsize=(10, 8), sharex=True)
    for axis, joint in zip(axes, RECORDED_JOINTS):
        for side, style in zip(SIDES, ("-", "--")):
            name = f"{side}_{joint}"
            if name in index:
                axis.plot(run.t, np.degrees(run.q[:, index[name]]), style, label=side, color="black", linewidth=1.2)
        for label, start, end in intervals:
            axis.axvspan(start, end, alpha=0.12, color=colours[label])
        axis.set_ylabel(f"{joint} (deg)")
        axis.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper right")
    handles = [plt.Rectangle((0, 0), 1, 1, color=colours[label], alpha=0.4) for label in labels]
    rows = -(-len(handles) // LEGEND_COLUMNS)  # the primitives' legend, under the time axis's label
    figure.subplots_adjust(bottom=0.08 + 0.03 * rows)
    if handles:
        figure.legend(handles, labels, fontsize=7, loc="lower center", ncol=LEGEND_COLUMNS, bbox_to_anchor=(0.5, 0.0))
    axes[-1].set_xlabel("sim time (s)")
    axes[0].set_title("recorded leg joints (solid left, dashed right) and the primitives that ran")
    save_figure(figure, path)
    return Path(path)


def write_animation(path: Path, run, fps: float = 15.0, width: int = 480, height: int = 360) -> Path:
    """An animated GIF of a recorded run rendered headless with pybullet's TinyRenderer,
    ``fps`` frames per second of sim time (played at that rate)."""
    from PIL import Image

    from humanoid_primitives.core.simulator import HumanoidSim, SimConfig

    times = np.arange(run.t[0], run.t[-1] + 1e-9, 1.0 / fps)
    rows = np.clip(np.searchsorted(run.t, times), 0, len(run.t) - 1)
    positions, orientations = run.base_at(run.t[rows])
    frames = []
    with HumanoidSim(SimConfig.from_yaml()) as sim:
        for row, position, orientation in zip(rows, positions, orientations):
            sim.show_pose(run.q[row], position, orientation)
            frames.append(Image.fromarray(sim.render(width, height)))
    if not frames:
        raise ValueError("the recording has no frames to animate")
    path = Path(path)
    partial = path.with_name(path.name + ".partial")
    frames[0].save(partial, format="GIF", save_all=True, append_images=frames[1:], duration=int(1000 / fps), loop=0)
    partial.replace(path)
    return path


def figures_from_recording(recording: Path, directory: Path, animate: bool = True) -> list[Path]:
    """Stick diagram, joint trajectories and (``animate``) a GIF of a recorded run, written
    into ``directory``; returns their paths."""
    from humanoid_primitives.recording import read_recording

    model = RobotModel.load()
    run = read_recording(recording, model.joint_names)
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    positions, orientations = run.base_at(run.t)
    title = (
        f"recorded run {Path(recording).name}: {run.t[-1] - run.t[0]:.1f} s, "
        f"pelvis x {positions[0, 0]:+.2f} -> {positions[-1, 0]:+.2f} m, lowest pelvis {positions[:, 2].min():.2f} m"
    )
    written = [
        plot_stick(directory / "stick.png", run.t, run.q, positions, orientations, 0.5, title),
        plot_recorded_joints(directory / "joints.png", run, model),
    ]
    if animate:
        written.append(write_animation(directory / "walk.gif", run))
    return written
