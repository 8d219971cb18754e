"""The simulator node on a diverging input: it publishes nothing for the block that blew up,
reports topic, seq, block, sample and dof, and exits non-zero (code 4)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from coach_rig_ros.blocks import Block
from coach_rig_ros.graph import Graph, NodeSpec
from coach_rig_ros.nodes.common import BLOCK_QOS, ChannelBlock, block_to_ros
from coach_rig_ros.rig.layout import load_layout
from tests.faults.live import live_node, wait_matched

pytestmark = pytest.mark.ros


def test_simulator_node_stops_on_divergence() -> None:
    names = tuple(load_layout("10ch").names)
    ok = np.zeros((128, 10))
    absurd = np.zeros((128, 10))
    absurd[20:, names.index("FL_Z")] = 2.0  # a 2 m step within one sample
    blocks = [Block(0, 0, 512.0, names, ("m",) * 10, ok, run_id="r1"),
              Block(1, 128, 512.0, names, ("m",) * 10, absurd, run_id="r1"),
              Block(2, 256, 512.0, names, ("m",) * 10, ok, run_id="r1", end_of_run=True)]
    g = Graph([NodeSpec("simulator", ("--element-length", "1.0", "--cb-modes", "60"))],
              echo=False, startup_timeout=120)
    got: list[int] = []
    with live_node("divergence_probe") as (node, executor), g:
        node.create_subscription(ChannelBlock, "/coach/sensors", lambda m: got.append(m.seq),
                                 BLOCK_QOS)
        pub = node.create_publisher(ChannelBlock, "/rig/spindle", BLOCK_QOS)
        wait_matched(pub)
        for b in blocks:
            pub.publish(block_to_ros(b))
        t_end = time.monotonic() + 15.0
        while g.returncodes()["simulator"] is None and time.monotonic() < t_end:
            executor.spin_once(timeout_sec=0.05)
        t_end = time.monotonic() + 1.0
        while time.monotonic() < t_end:  # whatever was sent before the exit
            executor.spin_once(timeout_sec=0.05)
        code = g.returncodes()["simulator"]
        text = "\n".join(g.output("simulator"))
    assert code == 4, text
    assert ("simulator: topic /rig/spindle seq 1 run 'r1': simulation diverged in block 1 at "
            "sample 148" in text), text
    assert "runaway energy" in text and "nothing published for this block" in text, text
    assert 1 not in got and 2 not in got, got
