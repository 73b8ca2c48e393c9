"""The main job for now: `hp stand` prints a summary and writes a picture."""

from __future__ import annotations

import subprocess
import sys

import matplotlib.image
import pytest

from humanoid_primitives.stand_demo import stand


def test_hp_stand_prints_a_summary_and_writes_a_picture(tmp_path):
    picture = tmp_path / "stand.png"
    result = subprocess.run(
        [sys.executable, "-m", "humanoid_primitives", "stand", "--duration", "1", "--picture", str(picture)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "fell             no" in result.stdout
    assert "contact forces" in result.stdout and "real-time factor" in result.stdout
    image = matplotlib.image.imread(picture)
    assert image.shape[:2] == (600, 800)
    assert image.std() > 0.05, "the picture shows something"


def test_stand_summary_numbers():
    summary = stand(2.0)
    assert not summary.fell
    assert summary.pelvis_height_max_m - summary.pelvis_height_min_m < 0.01
    assert summary.mean_contact_force_last_s_n == pytest.approx(summary.weight_n, rel=0.02)


def test_stand_refuses_a_bad_duration():
    with pytest.raises(ValueError, match="positive number of seconds"):
        stand(-1.0)
