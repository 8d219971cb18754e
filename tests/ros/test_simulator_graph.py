"""The simulator node over real DDS (replay -> rig -> simulator -> recorder) equals the offline
``coach-rig simulate`` on the rig's output, to the last bit."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from coach_rig_ros.bags import read_bag, write_bag
from coach_rig_ros.cli import main
from coach_rig_ros.graph import Graph, NodeSpec
from coach_rig_ros.rig.chain import ActuatorChain
from coach_rig_ros.rig.layout import load_layout
from coach_rig_ros.timehistory import TimeHistory

pytestmark = pytest.mark.ros
MESH = "1.0"  # coarse test mesh (~3.7k dof) with 60 fixed-interface modes


def test_simulator_node_equals_offline(tmp_path: Path) -> None:
    layout = load_layout("10ch")
    rng = np.random.default_rng(4)
    sos = signal.butter(2, [0.5, 15.0], btype="bandpass", fs=512.0, output="sos")
    x = signal.sosfiltfilt(sos, rng.standard_normal((512 * 4, 10)), axis=0)
    drive = TimeHistory(layout.names, ("m",) * 10, 512.0, x * 0.002 / x.std(axis=0))
    dbag = write_bag(tmp_path / "drive", {"/rig/drive": drive})
    model = ("--element-length", MESH, "--cb-modes", "60", "--cache-dir", str(tmp_path / "c"))
    specs = [NodeSpec("recorder", ("--topics", "/coach/sensors", "--out", str(tmp_path / "g"))),
             NodeSpec("simulator", model),
             NodeSpec("rig", ()),
             NodeSpec("replay", ("--bag", str(dbag), "--rate", "0"))]
    with Graph(specs, echo=False, startup_timeout=240) as g:
        codes = g.wait(nodes=["recorder", "replay"], timeout=300)
    assert codes == {"recorder": 0, "replay": 0}
    online = read_bag(tmp_path / "g")
    assert len(online.names) == 58

    actuated, _ = ActuatorChain(layout, "displacement", 512.0).actuated(drive.data)
    sbag = write_bag(tmp_path / "spindle", {"/rig/spindle": TimeHistory(
        layout.names, ("m",) * 10, 512.0, actuated)})
    assert main(["simulate", "--spindle", str(sbag), "--out", str(tmp_path / "off"),
                 "--element-length", MESH, "--cb-modes", "60",
                 "--cache-dir", str(tmp_path / "c")]) == 0
    offline = read_bag(tmp_path / "off")
    assert online.names == offline.names and online.units == offline.units
    np.testing.assert_array_equal(online.data, offline.data)
    assert np.std(online.channel("ACFOHZ")) > 0.0 and np.isfinite(online.data).all()
