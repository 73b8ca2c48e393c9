"""ament_python package definition (colcon and pip both build from it)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "humanoid_primitives"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "benchmarks"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/urdf", glob("urdf/*.urdf")),
        (f"share/{PACKAGE}/models", glob("models/*.npz") + glob("models/*.json")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="humanoid_primitives developers",
    maintainer_email="dev@humanoid-primitives.invalid",
    description="A simulated humanoid walking from motion primitives learned by SVM regression (ROS 2 Jazzy).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "simulator_node = humanoid_primitives.nodes.simulator_node:main",
            "executor_node = humanoid_primitives.nodes.executor_node:main",
            "planner_node = humanoid_primitives.nodes.planner_node:main",
            "launch = humanoid_primitives.launch:main",
            "hp = humanoid_primitives.cli:main",
        ],
    },
)
