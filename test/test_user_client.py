"""From outside, as a user would: the example controller in its own process drives the
simulator node in another, over the documented topics."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_example_client_holds_the_robot_standing_over_topics():
    simulator = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "humanoid_primitives.nodes.simulator_node",
            "--ros-args",
            "--params-file",
            str(ROOT / "config" / "simulator.yaml"),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        result = subprocess.run(
            [sys.executable, str(ROOT / "examples" / "stand_client.py"), "--seconds", "1.5"],
            capture_output=True,
            text=True,
            timeout=180,
        )
    finally:
        simulator.terminate()
        simulator.wait(timeout=10)
    assert result.returncode == 0, result.stderr
    match = re.search(
        r"(\d+) steps to t=([0-9.]+) s; pelvis height ([0-9.]+)\.\.([0-9.]+) m; "
        r"foot loads left ([0-9.]+) N, right ([0-9.]+) N",
        result.stdout,
    )
    assert match, result.stdout
    steps, t_end, low, high, left, right = (float(g) for g in match.groups())
    assert t_end >= 1.5 and steps >= 1400
    assert high - low < 0.02
    assert left > 200 and right > 200, "both feet carry the robot"
