"""ament_python package coach_rig_ros (pip and colcon).

Besides the Python package and the ``coach-rig`` CLI, this lays the package out the way
``ros2 run`` expects: an ament index marker, ``share/coach_rig_ros/package.xml`` and one
executable per node under ``lib/coach_rig_ros/`` (a two-line wrapper around the console script).
"""

from __future__ import annotations

import os
import stat
import sys
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "coach_rig_ros"
HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from coach_rig_ros.graph import NODE_MODULES as NODES  # noqa: E402  (one table of nodes)

WRAPPER_DIR = HERE / "build" / "ros_lib"


WRAPPER = """#!/bin/sh
# ros2 run coach_rig_ros {node}: the console script of this prefix's Python. Started from another
# ROS environment, its wheels' bootstrap has set LD_LIBRARY_PATH to that environment's libraries
# and _ROS_WHEELS_BOOTSTRAP_COMPLETE=1, which would stop this prefix's own bootstrap from setting
# its paths: drop both, so that the node runs on this prefix's ROS libraries alone.
unset _ROS_WHEELS_BOOTSTRAP_COMPLETE LD_LIBRARY_PATH
exec "$(dirname "$0")/../../bin/coach-rig-{node}" "$@"
"""


def _node_wrappers() -> list[str]:
    """Write lib/coach_rig_ros/<node> wrappers (:data:`WRAPPER`)."""
    WRAPPER_DIR.mkdir(parents=True, exist_ok=True)
    paths = []
    for node in NODES:
        p = WRAPPER_DIR / node
        p.write_text(WRAPPER.format(node=node))
        p.chmod(p.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
        paths.append(os.path.relpath(p, HERE))
    return paths


setup(
    name=PACKAGE,
    version="0.1.0",
    description="Full-vehicle virtual durability testing of a coach on a ROS 2 node graph",
    python_requires=">=3.11",
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]),
    package_data={PACKAGE: ["signals/*.json", "diagnosis/*.json"]},
    install_requires=[
        "numpy>=2.0,<3", "scipy>=1.13", "pyyaml>=6", "matplotlib>=3.8", "numba>=0.60",
        "rosbags>=0.11.9", "asammdf>=8", "tqdm>=4.60", "threadpoolctl>=3",
    ],
    extras_require={"test": ["pytest>=8", "hypothesis>=6", "fatpack", "rainflow", "ruff",
                             "mcap>=1.2", "mcap-ros2-support>=0.5"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", sorted(str(p.relative_to(HERE))
                                          for p in (HERE / "config").glob("*.yaml"))),
        (f"lib/{PACKAGE}", _node_wrappers()),
    ],
    entry_points={
        "console_scripts": [
            "coach-rig = coach_rig_ros.cli:main",
            *[f"coach-rig-{node} = {mod}:main" for node, mod in NODES.items()],
        ],
    },
    zip_safe=False,
)
