"""Soak (``make soak``, excluded from ``make test``): 100 runs of rig + simulator over DDS in
end-to-end lock-step. Zero lost or reordered blocks (every run continuity-checked by the
recorder) and flat memory of the rig and simulator processes (RSS growth < 5 %)."""

from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from coach_rig_ros.bags import read_bag, write_bag
from coach_rig_ros.graph import Graph, NodeSpec
from coach_rig_ros.rig.layout import load_layout
from coach_rig_ros.timehistory import TimeHistory

pytestmark = [pytest.mark.soak, pytest.mark.ros]
RUNS = 100


def _rss_kb(pid: int) -> int:
    text = Path(f"/proc/{pid}/status").read_text()
    return int(re.search(r"VmRSS:\s+(\d+) kB", text).group(1))  # type: ignore[union-attr]


def _completed(g: Graph) -> int:
    runs = [int(m.group(1)) for line in g.output("recorder")
            if (m := re.search(r"run (\d+) complete", line))]
    return max(runs, default=0)


def test_100_runs_of_rig_and_simulator(tmp_path: Path) -> None:
    layout = load_layout("10ch")
    rng = np.random.default_rng(1)
    sos = signal.butter(2, [0.5, 15.0], btype="bandpass", fs=512.0, output="sos")
    x = signal.sosfiltfilt(sos, rng.standard_normal((512 * 4, 10)), axis=0)
    bag = write_bag(tmp_path / "drive", {"/rig/drive": TimeHistory(
        layout.names, ("m",) * 10, 512.0, x * 0.002 / x.std(axis=0))})
    specs = [NodeSpec("recorder", ("--topics", "/coach/sensors", "--out", str(tmp_path / "last"),
                                   "--runs", str(RUNS), "--lockstep-ack", "true",
                                   "--ack-as", "/rig/drive")),
             NodeSpec("simulator", ("--element-length", "1.0", "--cb-modes", "60")),
             NodeSpec("rig", ()),
             NodeSpec("replay", ("--bag", str(bag), "--rate", "0", "--lockstep", "true",
                                 "--loop", "true", "--loops", str(RUNS)))]
    with Graph(specs, echo=False, startup_timeout=240) as g:
        pids = g.pids()
        t_end = time.monotonic() + 600
        while _completed(g) < 10 and time.monotonic() < t_end:
            g.check()  # a node that died fails the test at once
            time.sleep(0.2)
        rss0 = {k: _rss_kb(pids[k]) for k in ("rig", "simulator")}
        codes = g.wait(nodes=["recorder", "replay"], timeout=1800)
        rss1 = {k: _rss_kb(pids[k]) for k in ("rig", "simulator")}
    assert codes == {"recorder": 0, "replay": 0}
    assert read_bag(tmp_path / "last").n_samples == 512 * 4
    growth = {k: rss1[k] / rss0[k] - 1 for k in rss0}
    print(f"RSS after 10 runs {rss0} kB, after {RUNS}: {rss1} kB, growth {growth}")
    assert all(v < 0.05 for v in growth.values()), growth
