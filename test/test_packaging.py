"""The package as ROS 2 sees it: package.xml, colcon build, executables where `ros2 run`
looks, and the data files found through the ament index after install."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXECUTABLES = ("simulator_node", "executor_node", "planner_node", "launch", "hp")


def test_package_xml_is_format_3_ament_python():
    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.get("format") == "3"
    assert root.findtext("name") == "humanoid_primitives"
    assert root.find("export/build_type").text == "ament_python"
    exec_depends = {e.text for e in root.findall("exec_depend")}
    assert {"rclpy", "sensor_msgs", "std_msgs", "nav_msgs", "rosgraph_msgs"} <= exec_depends
    assert (ROOT / "resource" / "humanoid_primitives").is_file()


def test_setup_cfg_installs_scripts_where_ros2_run_looks():
    text = (ROOT / "setup.cfg").read_text()
    assert "install_scripts=$base/lib/humanoid_primitives" in text
    assert "script_dir=$base/lib/humanoid_primitives" in text


@pytest.mark.slow
def test_colcon_build_installs_the_nodes(tmp_path):
    colcon = shutil.which("colcon", path=str(Path(sys.executable).parent))
    if colcon is None:
        pytest.fail("colcon is not installed in this environment (make venv installs requirements-colcon.txt)")
    source = tmp_path / "src" / "humanoid_primitives"
    source.parent.mkdir(parents=True)
    shutil.copytree(
        ROOT,
        source,
        ignore=shutil.ignore_patterns(
            ".venv", ".git", "build", "install", "log", "*.egg-info", "__pycache__", ".pytest_cache"
        ),
    )
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    result = subprocess.run(
        [colcon, "build", "--base-paths", "src"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
    )
    assert result.returncode == 0, result.stdout + result.stderr
    prefix = tmp_path / "install" / "humanoid_primitives"
    for name in EXECUTABLES:
        assert os.access(prefix / "lib" / "humanoid_primitives" / name, os.X_OK), f"{name} not installed"
    share = prefix / "share" / "humanoid_primitives"
    for relative in ("package.xml", "urdf/humanoid.urdf", "config/simulator.yaml"):
        assert (share / relative).is_file()
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / "humanoid_primitives").is_file()
    # The installed package finds its data through the ament index, not the source tree.
    site = next(prefix.glob("lib/python3*/site-packages"))
    probe = subprocess.run(
        [sys.executable, "-c", "from humanoid_primitives import paths; print(paths.share_dir())"],
        cwd=tmp_path,
        env=dict(env, AMENT_PREFIX_PATH=str(prefix), PYTHONPATH=str(site)),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert probe.returncode == 0, probe.stderr
    assert Path(probe.stdout.strip()) == share
