"""``ros2 run coach_rig_ros <node>`` and a ``ros2 topic echo``-style subscriber started from
*another* ROS 2 environment, the way a user's own ROS tools start them.

Another environment's ROS wheels bootstrap every Python start with ``LD_LIBRARY_PATH`` holding
*its* ``lib`` (and its wheels' ``ros_*.libs``) and ``_ROS_WHEELS_BOOTSTRAP_COMPLETE=1``, which
every child inherits. The tests reproduce exactly those variables: a library directory with
every ROS library of this prefix except the ``coach_rig_msgs`` ones (what a venv with only the
ROS wheels has), the guard set, and this prefix on ``AMENT_PREFIX_PATH``. There, ``ros2 run``
used to fail (``UnsupportedTypeSupport: Could not import 'rosidl_typesupport_c' for package
'coach_rig_msgs'``): the node inherited the other environment's library path. The node wrappers
now drop it, and the other environment's tools reach the interfaces by sourcing
``.venv/share/coach_rig_msgs/local_setup.bash`` (what the README says), which the subscriber
here does for real.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

import pytest

from coach_rig_ros.bags import MEASURED_TOPIC, write_bag
from coach_rig_ros.sample_data import random_channels

pytestmark = pytest.mark.ros

PREFIX = Path(sys.prefix)

# A subscriber that resolves the message type the way ros2cli does (rosidl_runtime_py's
# get_message: the package's ``rosidl_interfaces`` resource in the ament index names the
# interface, its Python module is ``<package>.msg``), and prints the seq numbers it received.
SUBSCRIBER = """
import importlib, json, sys, time
import rclpy
from ament_index_python.packages import get_resource
from rclpy.qos import QoSProfile, ReliabilityPolicy

topic, want = sys.argv[1], int(sys.argv[2])
content, prefix = get_resource("rosidl_interfaces", "coach_rig_msgs")
assert "msg/ChannelBlock.msg" in content.split(), content
ChannelBlock = getattr(importlib.import_module("coach_rig_msgs.msg"), "ChannelBlock")
rclpy.init()
node = rclpy.create_node("foreign_echo")
got = []
node.create_subscription(ChannelBlock, topic, lambda m: got.append([m.seq, list(m.names)]),
                         QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
end = time.monotonic() + 60
while len(got) < want and time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.2)
print(json.dumps({"prefix": prefix, "blocks": got}))
"""


def _foreign_env(tmp_path: Path) -> dict[str, str]:
    """The variables another ROS environment's bootstrap leaves for its children."""
    lib = tmp_path / "other_env" / "lib"
    lib.mkdir(parents=True)
    for so in (PREFIX / "lib").glob("*.so*"):
        if not so.name.startswith("libcoach_rig_msgs"):
            (lib / so.name).symlink_to(so)
    wheels = sorted(str(p) for p in Path(sysconfig.get_paths()["purelib"]).glob("ros_*.libs"))
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    env.update(LD_LIBRARY_PATH=":".join([str(lib), *wheels]),
               _ROS_WHEELS_BOOTSTRAP_COMPLETE="1", AMENT_PREFIX_PATH=str(PREFIX))
    return env


def _sourced(*command: str) -> list[str]:
    """``command`` after sourcing the interface package's ``local_setup.bash`` (the README's
    step for another environment's tools)."""
    setup = PREFIX / "share" / "coach_rig_msgs" / "local_setup.bash"
    assert setup.is_file(), setup
    return ["bash", "-c", f'source "{setup}" && exec "$@"', "sourced", *command]


def _ros2_run(node: str, env: dict[str, str], *args: str) -> subprocess.Popen[str]:
    """What ``ros2 run coach_rig_ros <node>`` executes: ``<prefix>/lib/<package>/<node>`` of
    the package's prefix in the ament index."""
    code = ("from ament_index_python.packages import get_package_prefix as p; "
            "print(p('coach_rig_ros'))")
    prefix = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            env=env, timeout=60, check=True).stdout.strip()
    exe = Path(prefix) / "lib" / "coach_rig_ros" / node
    return subprocess.Popen([str(exe), *args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _python_environment(pid: int) -> dict[str, str]:
    """The environment of ``pid``'s Python, after any bootstrap re-exec (same pid)."""
    raw = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
    return dict(kv.decode().split("=", 1) for kv in raw if b"=" in kv)


def test_a_node_started_from_another_ros_environment_publishes_to_its_subscribers(
        tmp_path: Path) -> None:
    env = _foreign_env(tmp_path)
    th = random_channels(20.0, 512.0, ("ACFNHZ", "DFAVZ"), seed=21)
    bag = write_bag(tmp_path / "m", {MEASURED_TOPIC: th}, block_size=128)
    replay = _ros2_run("replay", env, "--bag", str(bag), "--rate", "2", "--loop", "true",
                       "--min-subscribers", "0")
    try:
        time.sleep(2.0)
        assert replay.poll() is None, replay.communicate(timeout=10)
        # the node runs on its own prefix's libraries, not the other environment's
        own = _python_environment(replay.pid)["LD_LIBRARY_PATH"].split(":")
        assert str(PREFIX / "lib") in own, own
        script = tmp_path / "echo.py"
        script.write_text(SUBSCRIBER)
        echo = subprocess.run(_sourced(sys.executable, str(script), MEASURED_TOPIC, "5"),
                              env=env, capture_output=True, text=True, timeout=120)
        assert echo.returncode == 0, echo.stderr
        out = json.loads(echo.stdout.strip().splitlines()[-1])
        assert Path(out["prefix"]).resolve() == PREFIX.resolve()
        blocks = out["blocks"]
        assert len(blocks) >= 5, blocks
        assert all(ch == ["ACFNHZ", "DFAVZ"] for _, ch in blocks)
        seqs = [s for s, _ in blocks]
        assert seqs == sorted(seqs) or min(seqs) == 0   # in order (a loop restarts at 0)
        assert replay.poll() is None
    finally:
        replay.terminate()
        try:
            replay.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            replay.kill()
            replay.communicate()


PROBE = ("import rclpy; from coach_rig_msgs.msg import ChannelBlock, BlockAck; "
         "from coach_rig_msgs.srv import Command; "
         "from coach_rig_msgs.action import RunIteration; rclpy.init(); "
         "n = rclpy.create_node('probe'); n.create_publisher(ChannelBlock, '/p', 1); "
         "n.create_subscription(BlockAck, '/a', lambda m: None, 1); "
         "n.create_service(Command, '/c', lambda q, r: r); "
         "from rclpy.action import ActionServer; "
         "ActionServer(n, RunIteration, '/r', lambda g: None); print('loaded')")


def test_every_interface_loads_in_the_other_environment_after_local_setup(
        tmp_path: Path) -> None:
    """Publisher, subscription, service and action server of every ``coach_rig_msgs`` type
    (their typesupports are looked up on the library path at run time)."""
    res = subprocess.run(_sourced(sys.executable, "-c", PROBE), env=_foreign_env(tmp_path),
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0 and "loaded" in res.stdout, res.stderr[-2000:]


def test_messages_import_with_the_python_path_alone(tmp_path: Path) -> None:
    """``ros2 interface proto``: importing a message with its C typesupport and building one
    needs no library path -- the interface libraries find each other by their RUNPATH
    (without it: ``UnsupportedTypeSupport: Could not import 'rosidl_typesupport_c' for
    package 'coach_rig_msgs'``)."""
    env = _foreign_env(tmp_path)
    code = ("from coach_rig_msgs.msg import ChannelBlock; "
            "type(ChannelBlock).__import_type_support__(); "
            "assert type(ChannelBlock)._TYPE_SUPPORT is not None; m = ChannelBlock(); "
            "m.names = ['ACFNHZ']; print(m.names)")
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 0 and "['ACFNHZ']" in res.stdout, res.stderr[-2000:]
