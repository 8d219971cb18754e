"""The analyzer node over real DDS, fed by two replay nodes, equals the offline CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.bags import MEASURED_TOPIC, write_bag
from coach_rig_ros.cli import main
from coach_rig_ros.graph import Graph, NodeSpec
from coach_rig_ros.sample_data import random_channels
from coach_rig_ros.timehistory import TimeHistory

pytestmark = pytest.mark.ros
CHANNELS = ("ACFNHZ", "ACDOVY", "DFAVZ", "FFAHX", "TCX03_HB")


def _numbers(report: dict) -> np.ndarray:
    return np.array([[c["tddi"], c["drel"], c["d_meas"], c["d_sim"], *c["band_ratio"]]
                     for c in report["channels"]], dtype=float)


def test_analyzer_node_matches_offline_cli(tmp_path: Path) -> None:
    m = random_channels(12.0, 512.0, CHANNELS, seed=21)
    noise = random_channels(12.0, 512.0, CHANNELS, seed=22)
    s = TimeHistory(m.names, m.units, 512.0, 0.9 * m.data + 0.3 * noise.data, m.start_time_ns)
    mbag = write_bag(tmp_path / "measured", {MEASURED_TOPIC: m})
    sbag = write_bag(tmp_path / "simulated", {"/coach/sensors": s})

    assert main(["analyze", "--measured", str(mbag), "--simulated", str(sbag),
                 "--out", str(tmp_path / "offline")]) == 0
    offline = json.loads((tmp_path / "offline" / "report.json").read_text())

    specs = [
        NodeSpec("analyzer", ("--out-dir", str(tmp_path / "graph"), "--lockstep-ack", "true")),
        NodeSpec("replay", ("--bag", str(mbag), "--rate", "0", "--lockstep", "true",
                            "--publish-clock", "false"), name="replay_measured"),
        NodeSpec("replay", ("--bag", str(sbag), "--rate", "0", "--lockstep", "true",
                            "--publish-clock", "false", "--run-id", "sim"),
                 name="replay_simulated"),
    ]
    with Graph(specs, echo=False) as g:
        codes = g.wait(timeout=180)
    assert set(codes.values()) == {0}, codes
    online = json.loads((tmp_path / "graph" / "report.json").read_text())
    assert [c["name"] for c in online["channels"]] == list(CHANNELS)
    np.testing.assert_allclose(_numbers(online), _numbers(offline), rtol=1e-12, atol=0)
    assert online["summary"]["mean_tddi"] == pytest.approx(offline["summary"]["mean_tddi"],
                                                           rel=1e-12)
    html = (tmp_path / "graph" / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= 5
