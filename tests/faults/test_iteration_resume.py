"""A killed plant (the rig node) is reported by the iteration node instead of hanging, and the
completed work is kept. (A SIGKILLed *iteration* node resuming from its checkpoint with no
iteration lost: tests/ros/test_iteration_e2e.py, with the coach in the loop.)"""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from scipy import signal as sps

from coach_rig_ros.bags import write_bag
from coach_rig_ros.graph import Graph, NodeSpec
from coach_rig_ros.rig.layout import load_layout
from coach_rig_ros.timehistory import TimeHistory

pytestmark = pytest.mark.ros
OVERRIDES = {"max_iterations": 6, "target_tddi": 1e-6, "welch": {"nperseg": 1024},
             "noise": {"duration": 40.0, "rms": [0.003]}, "frf_update": False}


def _target() -> TimeHistory:
    layout = load_layout("10ch")
    rng = np.random.default_rng(12)
    sos = sps.butter(4, [0.5, 20.0], btype="bandpass", fs=512.0, output="sos")
    x = sps.sosfiltfilt(sos, rng.standard_normal((40 * 512, 10)), axis=0)
    return TimeHistory(layout.names, ("m",) * 10, 512.0, x * 0.004 / x.std(axis=0))


def _specs(bag: Path, out: Path, **iteration_opts: str) -> list[NodeSpec]:
    extra = [a for k, v in iteration_opts.items() for a in (f"--{k.replace('_', '-')}", v)]
    return [NodeSpec("rig", ()),
            NodeSpec("iteration", ("--out-dir", str(out), "--plant", "rig",
                                   "--response-topic", "/rig/spindle", "--config-overrides",
                                   json.dumps(OVERRIDES), "--lockstep-ack", "true", *extra)),
            NodeSpec("replay", ("--bag", str(bag), "--rate", "0", "--lockstep", "true"))]


def _records(out: Path) -> int:
    try:
        return len(json.loads((out / "iteration.json").read_text())["history"]["records"])
    except (OSError, ValueError, KeyError):
        return 0


def test_killed_plant_is_reported_by_the_iteration_node(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "target", {"/measured/sensors": _target()})
    out = tmp_path / "job"
    g = Graph(_specs(bag, out, response_timeout="5"), echo=False)
    with g:
        t_end = time.monotonic() + 120
        while not (out / "checkpoint" / "checkpoint.json").exists() and \
                time.monotonic() < t_end:
            time.sleep(0.05)
        os.kill(g.pids()["rig"], signal.SIGKILL)
        t_end = time.monotonic() + 60
        while g.returncodes()["iteration"] is None and time.monotonic() < t_end:
            time.sleep(0.1)
        code = g.returncodes()["iteration"]
        log = "\n".join(g.output("iteration"))
    assert code == 2, log
    assert "no response on /rig/spindle for 5 s" in log and "rig/simulator chain" in log
    assert (out / "checkpoint" / "checkpoint.json").exists()  # completed work kept
