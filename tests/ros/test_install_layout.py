"""The package is laid out so that ``ros2 run coach_rig_ros <node>`` would find every node."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from coach_rig_ros.graph import NODE_MODULES

PREFIX = Path(sys.prefix)


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["AMENT_PREFIX_PATH"] = str(PREFIX)
    env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)
    return env


def test_ament_index_finds_the_package() -> None:
    code = ("from ament_index_python.packages import get_package_prefix, "
            "get_package_share_directory as s; "
            "print(get_package_prefix('coach_rig_ros')); print(s('coach_rig_ros'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=_env(), timeout=60, check=True).stdout.split()
    assert Path(out[0]).resolve() == PREFIX.resolve()
    assert (Path(out[1]) / "package.xml").is_file()
    assert (Path(out[1]) / "config" / "channels.yaml").is_file()


@pytest.mark.parametrize("node", sorted(NODE_MODULES))
def test_every_node_executable_runs_help(node: str) -> None:
    exe = PREFIX / "lib" / "coach_rig_ros" / node
    assert exe.is_file() and os.access(exe, os.X_OK), f"{exe} missing or not executable"
    res = subprocess.run([str(exe), "--help"], capture_output=True, text=True, env=_env(),
                         timeout=60)
    assert res.returncode == 0, res.stderr
    assert f"usage: {node}" in res.stdout and "--ros-args" in res.stdout


def test_cli_help() -> None:
    res = subprocess.run([str(PREFIX / "bin" / "coach-rig"), "--help"], capture_output=True,
                         text=True, env=_env(), timeout=60)
    assert res.returncode == 0 and "demo" in res.stdout


@pytest.mark.parametrize("node", sorted(NODE_MODULES))
def test_every_node_parameter_is_declared_with_a_description(node: str) -> None:
    import importlib

    mod = importlib.import_module(NODE_MODULES[node])
    names = [p.name for p in mod.PARAMS]
    assert len(names) == len(set(names)), f"{node}: duplicate parameters"
    for p in mod.PARAMS:
        assert len(p.description) > 10, f"{node}.{p.name}: no real description"
    assert mod.__doc__ and len(mod.__doc__) > 200, f"{node}: module docstring missing"


def test_installed_package_finds_its_bundled_config(tmp_path: Path) -> None:
    """Outside the checkout (``-I``: no cwd, no PYTHONPATH) the installed package reads its
    YAML from ``share/coach_rig_ros/config`` -- every module-level default path."""
    code = ("import coach_rig_ros, pathlib; "
            "from coach_rig_ros.structure.bodyinwhite import DEFAULT_CONFIG_PATH as a; "
            "from coach_rig_ros.vehicle.road import DEFAULT_TRACKS_FILE as b; "
            "from coach_rig_ros.vehicle.driver import DEFAULT_DRIVER_FILE as c; "
            "from coach_rig_ros.vehicle.tyre import DEFAULT_TYRE_FILE as d; "
            "from coach_rig_ros.vehicle.assembly import DEFAULT_CONFIG as e; "
            "print(coach_rig_ros.__file__); "
            "[print(p, p.is_file()) for p in (a, b, c, d, e)]")
    res = subprocess.run([sys.executable, "-I", "-c", code], capture_output=True, text=True,
                         env=_env(), timeout=60, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert "site-packages" in lines[0], lines[0]
    for line in lines[1:]:
        assert line.endswith(" True") and "share/coach_rig_ros/config" in line, line
