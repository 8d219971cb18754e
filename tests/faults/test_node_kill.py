"""A node killed mid-run (SIGKILL) is detected and reported by its peers; nothing is left
half-written and no process is orphaned."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest

from coach_rig_ros.bags import MEASURED_TOPIC, write_bag
from coach_rig_ros.graph import Graph, NodeSpec
from coach_rig_ros.sample_data import random_channels

pytestmark = pytest.mark.ros


def _bag(tmp_path: Path) -> Path:
    th = random_channels(30.0, 512.0, ("ACFNHZ", "DFAVZ"), seed=8)
    return write_bag(tmp_path / "m", {MEASURED_TOPIC: th})


def _wait_exit(g: Graph, label: str, timeout: float) -> int:
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        code = g.returncodes()[label]
        if code is not None:
            return code
        time.sleep(0.1)
    raise AssertionError(f"{label} still running after {timeout} s")


def _gone(pids: dict[str, int]) -> bool:
    for pid in pids.values():
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            continue
        return False
    return True


@pytest.mark.parametrize("victim", ["recorder", "replay"])
def test_killed_node_is_reported_by_its_peer(tmp_path: Path, victim: str) -> None:
    bag = _bag(tmp_path)
    out = tmp_path / "recorded"
    # DDS notices a SIGKILLed participant only after its lease (~20 s in Fast DDS); the
    # configurable stall / acknowledgement timeouts catch it sooner.
    specs = [NodeSpec("recorder", ("--topics", MEASURED_TOPIC, "--out", str(out),
                                   "--lockstep-ack", "true", "--stall-timeout", "4")),
             NodeSpec("replay", ("--bag", str(bag), "--rate", "2", "--lockstep", "true",
                                 "--wait-timeout", "4"))]
    survivor = "replay" if victim == "recorder" else "recorder"
    g = Graph(specs, echo=False)
    with g:
        time.sleep(3.0)  # mid-run: 30 s of data at 2x real time takes 15 s
        os.kill(g.pids()[victim], signal.SIGKILL)
        code = _wait_exit(g, survivor, 20.0)
        text = "\n".join(g.output(survivor))
        pids = g.pids()
    assert code != 0
    if victim == "recorder":
        assert ("consumer of /measured/sensors disappeared while waiting for the "
                "acknowledgement of seq" in text
                or "timed out after 4 s waiting for acknowledgement of /measured/sensors seq"
                in text), text
    else:
        assert ("publisher of /measured/sensors disappeared after seq" in text
                or "no block on /measured/sensors for" in text), text
    assert not out.exists()  # no partial bag
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".recorded")]
    assert _gone(pids)  # no orphan process
