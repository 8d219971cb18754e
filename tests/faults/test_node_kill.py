"""A node killed mid-run (SIGKILL) is detected and reported by its peers; nothing is left
half-written and no process is orphaned. Victims: recorder, replay, simulator (in the chain
replay -> rig -> simulator -> recorder) and analyzer (fed by two lock-step replays)."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.bags import MEASURED_TOPIC, write_bag
from coach_rig_ros.graph import Graph, NodeSpec
from coach_rig_ros.rig.layout import load_layout
from coach_rig_ros.sample_data import random_channels
from coach_rig_ros.timehistory import TimeHistory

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
    tail = "\n  ".join(g.output(label)[-15:])  # did it report and then hang in shut-down?
    raise AssertionError(f"{label} still running after {timeout} s; its last output:\n  {tail}")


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


def test_killed_simulator_is_reported_by_the_recorder(tmp_path: Path) -> None:
    """replay -> rig -> simulator -> recorder; SIGKILL the simulator mid-run."""
    layout = load_layout("10ch")
    t = np.arange(30 * 512)[:, None] / 512.0
    x = 0.002 * np.sin(2 * np.pi * (1.0 + 0.5 * np.arange(10)) * t) * np.minimum(t, 1.0)
    dbag = write_bag(tmp_path / "drive", {"/rig/drive": TimeHistory(
        layout.names, ("m",) * 10, 512.0, x)})
    out = tmp_path / "recorded"
    specs = [NodeSpec("recorder", ("--topics", "/coach/sensors", "--out", str(out),
                                   "--stall-timeout", "3")),
             # 2 subscribers (recorder + the watcher below) before the first block goes out:
             # discovery may pair the simulator with the watcher first (~0.1 s or up to the
             # 3 s announcement period), and a recorder matched late would have no block and
             # no publisher to lose when the simulator dies
             NodeSpec("simulator", ("--element-length", "1.0", "--cb-modes", "60",
                                    "--min-subscribers", "2")),
             NodeSpec("rig", ()),
             NodeSpec("replay", ("--bag", str(dbag), "--rate", "1", "--wait-timeout", "10"))]
    g = Graph(specs, echo=False, startup_timeout=120)
    with g:
        # mid-run: wait until the simulator's blocks flow (its first block may take a while on a
        # fresh checkout: numba compiles the integrator), then kill it
        from coach_rig_msgs.msg import ChannelBlock

        from coach_rig_ros.nodes.common import BLOCK_QOS
        from tests.faults.live import live_node

        seen: list[int] = []
        with live_node("watcher") as (node, executor):
            node.create_subscription(ChannelBlock, "/coach/sensors",
                                     lambda m: seen.append(int(m.seq)), BLOCK_QOS)
            t_end = time.monotonic() + 120
            while len(seen) < 3 and time.monotonic() < t_end:
                executor.spin_once(timeout_sec=0.1)
        assert len(seen) >= 3, "the simulator never produced blocks"
        assert g.returncodes()["recorder"] is None, g.output("recorder")
        os.kill(g.pids()["simulator"], signal.SIGKILL)
        # stall timeout (3 s) if blocks had arrived; else DDS's lease reports the publisher gone
        code = _wait_exit(g, "recorder", 60.0)
        text = "\n".join(g.output("recorder"))
        pids = g.pids()
    assert code != 0
    assert ("publisher of /coach/sensors disappeared" in text
            or "no block on /coach/sensors for" in text), text
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".recorded")]
    assert _gone(pids)


def test_killed_analyzer_is_reported_by_the_lockstep_replays(tmp_path: Path) -> None:
    m = random_channels(30.0, 512.0, ("ACFNHZ", "DFAVZ"), seed=8)
    s = random_channels(30.0, 512.0, ("ACFNHZ", "DFAVZ"), seed=9)
    mbag = write_bag(tmp_path / "m", {MEASURED_TOPIC: m})
    sbag = write_bag(tmp_path / "s", {"/coach/sensors": s})
    specs = [NodeSpec("analyzer", ("--out-dir", str(tmp_path / "report"),
                                   "--lockstep-ack", "true", "--stall-timeout", "4")),
             NodeSpec("replay", ("--bag", str(mbag), "--rate", "2", "--lockstep", "true",
                                 "--publish-clock", "false", "--wait-timeout", "4"),
                      name="replay_measured"),
             NodeSpec("replay", ("--bag", str(sbag), "--rate", "2", "--lockstep", "true",
                                 "--publish-clock", "false", "--wait-timeout", "4",
                                 "--run-id", "sim"), name="replay_simulated")]
    g = Graph(specs, echo=False)
    with g:
        time.sleep(3.0)  # mid-run: 30 s at 2x real time
        os.kill(g.pids()["analyzer"], signal.SIGKILL)
        codes = {r: _wait_exit(g, r, 20.0) for r in ("replay_measured", "replay_simulated")}
        texts = {r: "\n".join(g.output(r)) for r in codes}
        pids = g.pids()
    for r, topic in (("replay_measured", MEASURED_TOPIC),
                     ("replay_simulated", "/coach/sensors")):
        assert codes[r] != 0, texts[r]
        assert (f"consumer of {topic} disappeared while waiting for the acknowledgement of seq"
                in texts[r]
                or f"timed out after 4 s waiting for acknowledgement of {topic} seq"
                in texts[r]), texts[r]
    assert not (tmp_path / "report" / "report.json").exists()
    assert _gone(pids)


def test_run_that_never_starts_is_reported(tmp_path: Path) -> None:
    """A consumer whose producer never comes up stops after its start timeout, not never."""
    g = Graph([NodeSpec("recorder", ("--topics", "/nobody", "--out", str(tmp_path / "r"),
                                     "--start-timeout", "3"))], echo=False)
    with g:
        code = _wait_exit(g, "recorder", 20.0)
        text = "\n".join(g.output("recorder"))
    assert code == 5
    assert "no block on /nobody within 3 s (start timeout)" in text
    assert not (tmp_path / "r").exists()
