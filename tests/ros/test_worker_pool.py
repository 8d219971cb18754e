"""DOE runs on a pool of worker nodes over DDS: same results as serial, and a worker killed
mid-run has its run reassigned."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from scipy import signal as sps

from coach_rig_ros.bags import write_bag
from coach_rig_ros.graph import Graph, NodeSpec
from coach_rig_ros.rig.layout import load_layout
from coach_rig_ros.tasks import run_task
from coach_rig_ros.timehistory import TimeHistory
from tests.ros.pool_kill import kill_when_busy

pytestmark = pytest.mark.ros


def _runs(tmp_path: Path, n: int, seconds: float = 8.0) -> list[dict]:
    layout = load_layout("10ch")
    rng = np.random.default_rng(6)
    sos = sps.butter(2, [0.5, 15.0], btype="bandpass", fs=512.0, output="sos")
    x = sps.sosfiltfilt(sos, rng.standard_normal((int(512 * seconds), 10)), axis=0)
    bag = write_bag(tmp_path / "spindle", {"/rig/spindle": TimeHistory(
        layout.names, ("m",) * 10, 512.0, x * 0.002 / x.std(axis=0))})
    model = {"element_length": 1.0, "cb_modes": 40, "cache_dir": str(tmp_path / "cache")}
    return [{"model": {**model, "damping": d}, "spindle_bag": str(bag)}
            for d in np.linspace(0.01, 0.06, n)]


def _workers() -> list[NodeSpec]:
    return [NodeSpec("worker", ("--lease-s", "1.0"), namespace="/w1"),
            NodeSpec("worker", ("--lease-s", "1.0"), namespace="/w2")]


def test_pool_equals_serial_and_survives_a_killed_worker(tmp_path: Path) -> None:
    from coach_rig_ros.nodes.pool import DDSPool

    runs = _runs(tmp_path, 6)
    serial = [run_task("simulate_band_energies", a) for a in runs]
    assert serial[0]["energies"] != serial[-1]["energies"]  # damping matters
    with Graph(_workers(), echo=False) as g, DDSPool(["/w1", "/w2"], lease_s=1.0) as pool:
        pooled = pool.map("simulate_band_energies", runs)
        assert pooled == serial  # bit-identical numbers
        assert all(w.done for w in pool.workers)  # both workers took runs

        # long runs, and the kill lands while /w2 is busy with one of them
        long_runs = _runs(tmp_path / "long", 4, seconds=60.0)
        long_serial = [run_task("simulate_band_energies", a) for a in long_runs]

        killer = kill_when_busy(pool, g, "/w2", timeout_s=60.0)
        t0 = time.monotonic()
        again = pool.map("simulate_band_energies", long_runs)
        killer.join()
        assert again == long_serial
        assert any("reassigned" in line for line in pool.log), pool.log
        assert time.monotonic() - t0 < 120
