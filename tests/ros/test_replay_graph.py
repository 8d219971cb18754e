"""Replay over real DDS between separate OS processes (no mocks)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.bags import MEASURED_TOPIC, bag_info, read_bag, write_bag
from coach_rig_ros.graph import Graph, GraphError, NodeSpec
from coach_rig_ros.sample_data import random_channels

pytestmark = pytest.mark.ros


def _record_replay(tmp_path: Path, bag: Path, replay_args: tuple[str, ...],
                   topic: str = MEASURED_TOPIC, mode: str = "processes") -> Path:
    out = tmp_path / "recorded"
    specs = [NodeSpec("recorder", ("--topics", topic, "--out", str(out),
                                   "--lockstep-ack", "true")),
             NodeSpec("replay", ("--bag", str(bag), *replay_args))]
    with Graph(specs, mode=mode, echo=False) as g:
        codes = g.wait(timeout=120)
    assert set(codes.values()) == {0}, codes
    return out


def test_lockstep_replay_of_a_60s_58_channel_bag_is_exact(tmp_path: Path) -> None:
    th = random_channels(60.0, 512.0, seed=11)
    assert len(th.names) == 58
    bag = write_bag(tmp_path / "measured", {MEASURED_TOPIC: th}, block_size=128)
    out = _record_replay(tmp_path, bag, ("--rate", "0", "--lockstep", "true"))
    back = read_bag(out)
    assert back.names == th.names and back.units == th.units
    assert back.sample_rate == th.sample_rate
    assert np.array_equal(back.data, th.data)  # exact float equality, every sample
    assert bag_info(out).message_count == bag_info(bag).message_count == 240


def test_start_offset_remap_and_pacing(tmp_path: Path) -> None:
    th = random_channels(3.0, 512.0, ("ACFNHZ", "DFAVZ"), seed=5)
    bag = write_bag(tmp_path / "m", {MEASURED_TOPIC: th}, block_size=64)
    t0 = time.monotonic()
    out = _record_replay(tmp_path, bag, ("--rate", "4", "--start-offset", "1.0",
                                         "--remap", f"{MEASURED_TOPIC}:=/target",
                                         "--lockstep", "true"), topic="/target")
    wall = time.monotonic() - t0
    back = read_bag(out, topic="/target")
    assert np.array_equal(back.data, th.data[512:])
    assert wall >= 2.0 / 4 * 0.9  # 2 s of data at 4x real time


def test_threads_mode_gives_the_same_data(tmp_path: Path) -> None:
    th = random_channels(2.0, 512.0, ("ACFNHZ", "FFAHX"), seed=6)
    bag = write_bag(tmp_path / "m", {MEASURED_TOPIC: th})
    out = _record_replay(tmp_path, bag, ("--rate", "0", "--lockstep", "true"), mode="threads")
    assert np.array_equal(read_bag(out).data, th.data)


def test_failing_node_error_is_shown(tmp_path: Path) -> None:
    graph = Graph([NodeSpec("replay", ("--bag", str(tmp_path / "nope")))], echo=False,
                  startup_timeout=20)
    with pytest.raises(GraphError, match=r"(?s)node replay exited with code 2:.*nope: bag not "
                                         r"found"), graph:
        pass


def test_topics_echo_hz_understand_channels(tmp_path: Path) -> None:
    th = random_channels(20.0, 512.0, ("ACFNHZ", "DFAVZ", "FFAHZ"), seed=7)
    bag = write_bag(tmp_path / "m", {MEASURED_TOPIC: th})
    env = dict(os.environ)
    env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)
    spec = NodeSpec("replay", ("--bag", str(bag), "--rate", "1", "--loop", "true",
                               "--min-subscribers", "0"))
    with Graph([spec], echo=False):
        cli = [sys.executable, "-m", "coach_rig_ros.cli"]
        echo = subprocess.run([*cli, "echo", MEASURED_TOPIC, "--channels", "DFAVZ,FFAHZ"],
                              capture_output=True, text=True, timeout=60, env=env)
        assert echo.returncode == 0, echo.stderr
        assert "DFAVZ        [mm   ]" in echo.stdout and "FFAHZ        [N    ]" in echo.stdout
        hz = subprocess.run([*cli, "hz", MEASURED_TOPIC, "--duration", "3"],
                            capture_output=True, text=True, timeout=60, env=env)
        assert hz.returncode == 0, hz.stderr
        rate = float(hz.stdout.split("msg/s")[0].split(":")[1])
        samples = float(hz.stdout.split("msg/s,")[1].split("samples/s")[0])
        assert 3.0 < rate < 5.0  # 512 Hz / 128 samples per block = 4 blocks/s
        assert 400 < samples < 650
        topics = subprocess.run([*cli, "topics", "--duration", "2"], capture_output=True,
                                text=True, timeout=60, env=env)
        assert topics.returncode == 0, topics.stderr
        line = next(ln for ln in topics.stdout.splitlines() if ln.startswith(MEASURED_TOPIC))
        assert "coach_rig_msgs/msg/ChannelBlock" in line
