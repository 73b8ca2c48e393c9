"""The launcher: the simulator, the primitive executor and the planner as three processes.

``hp launch`` or ``python -m humanoid_primitives.launch``. Each node runs as
``python -m humanoid_primitives.nodes.<node> --ros-args --params-file config/<node>.yaml``
(plus ``use_sim_time`` for the executor and the planner, and the launcher's own
overrides), with ``ROS_DOMAIN_ID`` (``--domain-id``, default: the environment's or 0) and
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` unless the environment sets it. Every line a
node prints is prefixed with its name. Ctrl-C (or SIGTERM) stops all nodes with SIGINT,
then SIGTERM, then SIGKILL after a grace period; if one node dies, the others are stopped
and the launcher exits non-zero, naming it.

Without a scenario it runs until stopped, for other processes (a user's rclpy script,
``hp topic``) to drive over the topics; ``--record`` records the graph's topics meanwhile
into ``OUTPUT/run.mcap`` (``hp plot run`` draws its figures). ``--walk N`` is a scenario: wait for the graph,
send ``{"op": "walk", "steps": N}`` on /walk_commands, follow /walk_status and the pelvis
until the walk ends, print a summary (``--report FILE`` writes it as JSON), stop the nodes,
and exit 0 only if the walk finished without a fall.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from humanoid_primitives import paths
from humanoid_primitives.core import protocol

NODES = (
    # name (node and config file), module, uses sim time
    ("simulator", "humanoid_primitives.nodes.simulator_node", False),
    ("primitive_executor", "humanoid_primitives.nodes.executor_node", True),
    ("planner", "humanoid_primitives.nodes.planner_node", True),
)
STOP_GRACE_S = 10.0


@dataclass
class NodeProcess:
    name: str
    command: list[str]
    process: subprocess.Popen | None = None
    reader: threading.Thread | None = None


@dataclass
class LaunchOptions:
    domain_id: int | None = None
    clock_mode: str = "lockstep"
    spin_executor: str = "single_threaded"
    gui: bool = False
    overrides: dict[str, list[str]] = field(default_factory=dict)  # node name -> ["name:=value", ...]


def node_command(name: str, module: str, sim_time: bool, options: LaunchOptions) -> list[str]:
    command = [sys.executable, "-u", "-m", module, "--ros-args", "-r", f"__node:={name}"]
    command += ["--params-file", str(paths.config_path(f"{name}.yaml"))]
    parameters = [f"spin_executor:={options.spin_executor}"]
    if sim_time:
        parameters.append("use_sim_time:=true")
    if name == "simulator":
        parameters += [f"clock_mode:={options.clock_mode}", f"gui:={'true' if options.gui else 'false'}"]
        parameters.append("wait_for_first_command:=true")
    parameters += options.overrides.get(name, [])
    for parameter in parameters:
        command += ["-p", parameter]
    return command


def launch_environment(domain_id: int | None) -> dict[str, str]:
    env = dict(os.environ)
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env["PYTHONUNBUFFERED"] = "1"
    return env


class Launcher:
    """Starts, watches and stops the node processes (see the module text)."""

    def __init__(self, options: LaunchOptions, out=None) -> None:
        self.options = options
        self.out = out or sys.stdout
        self.env = launch_environment(options.domain_id)
        self.nodes = [NodeProcess(name, node_command(name, module, t, options)) for name, module, t in NODES]
        self._print_lock = threading.Lock()
        self.failed: tuple[str, int] | None = None

    def say(self, prefix: str, line: str) -> None:
        with self._print_lock:
            print(f"[{prefix}] {line}", file=self.out, flush=True)

    def start(self) -> None:
        for node in self.nodes:
            node.process = subprocess.Popen(
                node.command,
                env=self.env,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
                bufsize=1,
                start_new_session=True,  # Ctrl-C reaches the launcher only; it stops the nodes in order
            )
            node.reader = threading.Thread(target=self._forward, args=(node,), daemon=True)
            node.reader.start()
            self.say("launch", f"started {node.name} (pid {node.process.pid})")

    def _forward(self, node: NodeProcess) -> None:
        for line in node.process.stdout:
            self.say(node.name, line.rstrip("\n"))

    def dead_node(self) -> tuple[str, int] | None:
        """(name, exit code) of the first node that has exited, if any."""
        for node in self.nodes:
            if node.process is not None and node.process.poll() is not None:
                return node.name, node.process.returncode
        return None

    def node_died(self) -> bool:
        """True once a node has exited (the first time: remember which and say so)."""
        if self.failed is None:
            self.failed = self.dead_node()
            if self.failed is not None:
                self.say("launch", f"{self.failed[0]} exited with code {self.failed[1]}; stopping the others")
        return self.failed is not None

    def watch(self, stop: threading.Event) -> None:
        """Block until ``stop`` is set or a node dies (then remember which)."""
        while not stop.wait(0.1) and not self.node_died():
            pass

    def stop(self) -> None:
        """SIGINT to every running node, then SIGTERM and SIGKILL for those that linger."""
        running = [n for n in self.nodes if n.process is not None and n.process.poll() is None]
        for sig, grace in ((signal.SIGINT, STOP_GRACE_S), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            for node in running:
                if node.process.poll() is None:
                    try:
                        node.process.send_signal(sig)
                    except ProcessLookupError:
                        pass
            deadline = time.monotonic() + grace
            for node in running:
                try:
                    node.process.wait(timeout=max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass
            running = [n for n in running if n.process.poll() is None]
            if not running:
                break
            self.say("launch", f"{', '.join(n.name for n in running)} still running after {sig.name}")
        for node in self.nodes:
            if node.reader is not None:
                node.reader.join(timeout=2.0)


def node_parameters(node: str) -> dict[str, object]:
    """The parameters ``node`` declares and their defaults: those of its YAML file, which
    lists every one."""
    document = yaml.safe_load(paths.config_path(f"{node}.yaml").read_text())
    return dict(document[node]["ros__parameters"])


# the spellings rcl reads as booleans in a ``-p NAME:=VALUE`` (others, e.g. ``tRuE``, stay strings)
ROS_BOOLEANS = {spelling for word in ("true", "yes", "on", "false", "no", "off") for spelling in
                (word, word.capitalize(), word.upper())} | {"y", "Y", "n", "N"}  # fmt: skip
ROS_SPECIAL_FLOATS = {sign + name for sign in ("", "+", "-") for name in (".inf", ".Inf", ".INF")}
ROS_SPECIAL_FLOATS |= {".nan", ".NaN", ".NAN"}


def ros_value_type(text: str) -> type:
    """The type rcl gives ``text`` as a ``-p`` value: bool, int (decimal or 0x hex), float
    (also ``1e3``, ``inf``, ``.inf``) or str (``1_000``, ``0o7``, ``tRuE``)."""
    if text in ROS_BOOLEANS:
        return bool
    if "_" in text or not text.strip():
        return str
    hexadecimal = text.strip().lstrip("+-")[:2] in ("0x", "0X")
    try:
        int(text, 16 if hexadecimal else 10)
        return int
    except ValueError:
        pass
    try:
        float(text)
        return float
    except ValueError:
        return float if text in ROS_SPECIAL_FLOATS else str


def value_problem(default: object, text: str) -> str | None:
    """Why ``text`` as a ``-p`` value is not of the type of a parameter whose default is
    ``default`` (the nodes would refuse it, but only once started), else None. Integers
    are taken for floats, as the nodes take them."""
    kind = ros_value_type(text)
    if isinstance(default, bool):
        return None if kind is bool else "must be true or false"
    if isinstance(default, int):
        return None if kind is int else "must be an integer"
    if isinstance(default, float):
        return None if kind in (int, float) else "must be a number"
    return None if kind is str else f"must be a string (this reads as {kind.__name__}; quote it: \"'{text}'\")"


def parse_overrides(values: list[str]) -> dict[str, list[str]]:
    """``NODE:NAME:=VALUE`` options into {node: ["NAME:=VALUE"]}; a parameter the node does
    not have is refused (rclpy would ignore it without a word), and so is one the launcher
    sets from its own options (:data:`LAUNCHER_PARAMETERS`), and a value not of the
    parameter's type (:func:`value_problem`)."""
    overrides: dict[str, list[str]] = {}
    names = {name for name, _, _ in NODES}
    declared: dict[str, dict[str, object]] = {}  # node -> its parameters, each YAML file read once
    for value in values:
        node, _, parameter = value.partition(":")
        if node not in names or ":=" not in parameter:
            raise argparse.ArgumentTypeError(f"--param wants NODE:NAME:=VALUE with NODE one of {sorted(names)}")
        name = parameter.partition(":=")[0]
        if name in LAUNCHER_PARAMETERS:
            raise argparse.ArgumentTypeError(f"--param {value}: the launcher sets {name}: {LAUNCHER_PARAMETERS[name]}")
        if node not in declared:
            declared[node] = node_parameters(node)
        known = declared[node]
        if name not in known:
            raise argparse.ArgumentTypeError(f"--param {value}: {node} has no parameter {name!r}; "
                                             f"its parameters: {', '.join(sorted(known))}")  # fmt: skip
        problem = value_problem(known[name], parameter.partition(":=")[2])
        if problem is not None:
            raise argparse.ArgumentTypeError(f"--param {value}: {name} {problem} (default {json.dumps(known[name])})")
        overrides.setdefault(node, []).append(parameter)
    return overrides


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--walk", type=int, metavar="N", help="scenario: walk N half-steps, print a summary, exit")
    parser.add_argument("--intensity", type=float, help="step intensity of the --walk scenario (0, 1]")
    parser.add_argument(
        "--gait", choices=protocol.GAITS, help=f"gait of the --walk scenario (default {protocol.DEFAULT_GAIT})"
    )
    parser.add_argument("--duration", type=float, help="s per half-step of the --walk scenario")
    parser.add_argument(
        "--change-after",
        type=int,
        metavar="K",
        help="--walk: after K half-steps send a set command with --new-intensity / --new-duration",
    )
    parser.add_argument("--new-intensity", type=float, help="step intensity sent by --change-after")
    parser.add_argument("--new-duration", type=float, help="s per half-step sent by --change-after")
    parser.add_argument(
        "--stand-after",
        type=int,
        metavar="K",
        help="--walk: after K half-steps send stand (the walk then ends stopped; exit 0 if no fall)",
    )
    parser.add_argument("--report", metavar="FILE", help="write the --walk summary as JSON")
    parser.add_argument(
        "--output",
        metavar="DIR",
        default="walk_output",
        help="directory for the run's recording (run.mcap) and the --walk figures (default walk_output)",
    )
    parser.add_argument("--no-figures", action="store_true", help="--walk: record, but draw no figures")
    parser.add_argument(
        "--record",
        action="store_true",
        help="without --walk: record the graph's topics into OUTPUT/run.mcap until stopped (--walk always records)",
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=None,
        help="s of wall time before the scenario gives up (default: 60 + 10 per s of planned walk)",
    )
    parser.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID for the nodes (default: the environment's)")
    parser.add_argument(
        "--clock-mode", choices=("lockstep", "realtime"), default="lockstep", help="simulator clock (default lockstep)"
    )
    parser.add_argument("--spin-executor", choices=("single_threaded", "events"), default="single_threaded")
    parser.add_argument("--gui", action="store_true", help="open pybullet's window (needs a display)")
    parser.add_argument(
        "--param", action="append", default=[], metavar="NODE:NAME:=VALUE", help="override a node parameter"
    )


WALK_ONLY_OPTIONS = ("intensity", "gait", "duration", "change_after", "new_intensity", "new_duration", "stand_after",
                     "timeout", "report")  # fmt: skip
# parameters the launcher sets from its own options: a --param for them is refused, naming the option
LAUNCHER_PARAMETERS = {"spin_executor": "--spin-executor", "use_sim_time": "(always true for the executor and the "
                       "planner)", "clock_mode": "--clock-mode", "gui": "--gui",
                       "wait_for_first_command": "(always true: the simulator waits for the executor)"}  # fmt: skip


def without_walk_problem(args: argparse.Namespace) -> str | None:
    """Without ``--walk``: an option that only a ``--walk`` scenario uses (it would be
    ignored), else None."""
    given = [name for name in WALK_ONLY_OPTIONS if getattr(args, name, None) is not None]
    if getattr(args, "no_figures", False):
        given.append("no_figures")
    if given:
        flags = ", ".join("--" + name.replace("_", "-") for name in given)
        return f"{flags}: only a --walk scenario uses {'it' if len(given) == 1 else 'them'}"
    return None


def scenario_problem(args: argparse.Namespace) -> str | None:
    """What is wrong with the ``--walk`` scenario's options (in their own terms), else None:
    the planner would reject it, or a change or stand would never be sent."""
    if not 1 <= args.walk <= protocol.MAX_WALK_STEPS:
        return f"--walk must be in [1, {protocol.MAX_WALK_STEPS}], got {args.walk}"
    gait = args.gait or protocol.DEFAULT_GAIT
    low, high = protocol.HALF_STEP_DURATION_RANGE_S[gait]
    others = protocol.gait_ranges("--gait {gait} takes [{low:g}, {high:g}]", skip=gait)
    for flag, value in (("--intensity", args.intensity), ("--new-intensity", args.new_intensity)):
        if value is not None and not 0.0 < value <= 1.0:
            return f"{flag} must be in (0, 1], got {value:g}"
    for flag, value in (("--duration", args.duration), ("--new-duration", args.new_duration)):
        if value is not None and not low <= value <= high:
            return (
                f"{flag} must be in [{low:g}, {high:g}] s per half-step for the {gait} gait ({others}), got {value:g}"
            )
    if args.change_after is not None:
        if args.new_intensity is None and args.new_duration is None:
            return "--change-after needs --new-intensity or --new-duration"
        if not 0 <= args.change_after < args.walk:
            return f"--change-after must be in [0, --walk), got {args.change_after}"
    elif args.new_intensity is not None or args.new_duration is not None:
        return "--new-intensity and --new-duration need --change-after"
    if args.stand_after is not None and not 0 <= args.stand_after < args.walk:
        return f"--stand-after must be in [0, --walk), got {args.stand_after}"
    if args.timeout is not None and not 0 < args.timeout < float("inf"):
        return f"--timeout must be a positive number of seconds, got {args.timeout:g}"
    return None


def output_problem(args: argparse.Namespace) -> str | None:
    """Where the run is to write (``--output`` for a recording or a ``--walk``, the
    ``--report`` file) but could not, else None. Nothing is made here: a missing
    directory is made by the run, so it needs its nearest existing parent writable."""
    targets = []
    if args.walk is not None or args.record:
        targets.append(("--output", Path(args.output), True))
    if getattr(args, "report", None):
        targets.append(("--report", Path(args.report), False))
    for flag, path, is_directory in targets:
        if path.exists() and path.is_dir() != is_directory:
            return f"{flag}: {path} is {'not ' if is_directory else ''}a directory"
        existing = path if is_directory and path.exists() else path.parent
        while not existing.exists():
            existing = existing.parent
        if not existing.is_dir():
            return f"{flag}: cannot write in {path}: {existing} is not a directory"
        try:
            tempfile.TemporaryFile(dir=existing).close()  # (gone again at once)
        except OSError as error:
            return f"{flag}: cannot write in {existing}: {error.strerror or error}"
        if path.is_file() and not os.access(path, os.W_OK):
            return f"{flag}: cannot write {path}: permission denied"
    return None


def run(args: argparse.Namespace, out=None) -> int:
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        print(f"hp launch: --domain-id must be in [0, 232], got {args.domain_id}", file=sys.stderr)
        return 2
    try:
        overrides = parse_overrides(args.param)
    except argparse.ArgumentTypeError as error:
        print(f"hp launch: {error}", file=sys.stderr)
        return 2
    problem = scenario_problem(args) if args.walk is not None else without_walk_problem(args)
    if problem is None and args.gui and not os.environ.get("DISPLAY"):  # pybullet's window is an X11 one
        problem = "--gui opens pybullet's window, which needs a display: DISPLAY is not set"
    if problem is None:
        problem = output_problem(args)
    if problem is not None:
        print(f"hp launch: {problem}", file=sys.stderr)
        return 2
    options = LaunchOptions(args.domain_id, args.clock_mode, args.spin_executor, args.gui, overrides)
    launcher = Launcher(options, out)
    stop = threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        launcher.start()
        code = _run_mode(launcher, args, stop)
    except OSError as error:  # the output cannot be written, a node cannot be started
        launcher.say("launch", f"failed: {error}")
        code = 1
    finally:
        launcher.stop()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if launcher.failed is not None:
        name, returncode = launcher.failed
        launcher.say("launch", f"failed: {name} exited with code {returncode}")
        return 1
    return code


def _run_mode(launcher: Launcher, args: argparse.Namespace, stop: threading.Event) -> int:
    """Until stopped (recording with ``--record``), or the ``--walk`` scenario; the exit code."""
    if args.walk is not None:
        from humanoid_primitives.scenario import walk_scenario

        return walk_scenario(launcher, args, stop)
    launcher.say("launch", "running; Ctrl-C stops")
    if args.record:
        from humanoid_primitives.scenario import record_until_stopped

        record_until_stopped(launcher, Path(args.output) / "run.mcap", stop)
    else:
        launcher.watch(stop)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="hp launch", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
