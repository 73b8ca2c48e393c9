"""Lint and format checks (ruff, configured in ruff.toml) on all Python in the repository."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PATHS = ["humanoid_primitives", "test", "benchmarks", "examples", "setup.py"]


@pytest.mark.parametrize("command", [["check"], ["format", "--check"]], ids=["check", "format"])
def test_ruff(command):
    ruff = Path(sys.executable).parent / "ruff"
    result = subprocess.run([str(ruff), *command, *PATHS], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
