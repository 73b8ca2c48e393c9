"""`hp plot composition` and `hp plot stick` write legible PNGs."""

from __future__ import annotations

import subprocess
import sys

import matplotlib.image
import numpy as np
import pytest

from humanoid_primitives import plots
from humanoid_primitives.core.primitives import PrimitiveLibrary

HP = [sys.executable, "-m", "humanoid_primitives"]


def test_composition_figure(tmp_path):
    result = subprocess.run(
        HP + ["plot", "composition", "--output", str(tmp_path / "c.png")], capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr
    image = matplotlib.image.imread(tmp_path / "c.png")
    assert image.shape[0] > 400 and image.shape[1] > 600 and image.std() > 0.05


def test_composition_follows_the_papers_fig4(robot_model):
    schedule = plots.composition_schedule(robot_model, PrimitiveLibrary.load(model=robot_model))
    sequence = [(i.definition.name, i.activation.intensity) for i in schedule.instances]
    assert sequence == [
        ("leg_bending", 0.6),
        ("leg_stretching", 0.15),
        ("support_stretching", 1.0),
        ("inclination", 0.35),
    ]
    stretching, support = schedule.instances[1], schedule.instances[2]
    assert support.activation.start - stretching.activation.end == pytest.approx(0.5), "0.5 s hold"
    assert max(i.activation.end for i in schedule.instances) == pytest.approx(4.0)


def test_stick_figure_of_a_short_walk(tmp_path):
    output = tmp_path / "s.png"
    result = subprocess.run(
        HP + ["plot", "stick", "--steps", "1", "--spacing", "0.5", "--output", str(output)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "pelvis" in result.stdout and "FELL" not in result.stdout
    image = matplotlib.image.imread(output)
    assert image.shape[1] > 800 and np.asarray(image).std() > 0.05


def test_stick_refuses_a_bad_spacing(tmp_path):
    t = np.array([0.0, 0.1])
    with pytest.raises(ValueError, match="frame spacing"):
        plots.plot_stick(
            tmp_path / "x.png", t, np.zeros((2, 32)), np.zeros((2, 3)), np.tile([0, 0, 0, 1.0], (2, 1)), 0.0
        )
