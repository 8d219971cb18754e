"""Message faults over a live topic: a publisher in the test process (real rclpy, real DDS) sends
ChannelBlocks with a seq gap, a duplicate, a reordered pair, a changed channel set, a changed
sample rate or a NaN to a recorder node process; each makes the recorder exit non-zero with a
message naming topic, seq and (where one is at fault) channel, and write no bag."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.blocks import Block
from coach_rig_ros.graph import Graph, NodeSpec
from coach_rig_ros.nodes.common import BLOCK_QOS, ChannelBlock, block_to_ros
from tests.faults.live import live_node, wait_matched

pytestmark = pytest.mark.ros
TOPIC = "/fault/sensors"
NAMES = ("ACFNHZ", "DFAVZ")
N = 64  # samples per block


def _blocks(case: str) -> list[Block]:
    rng = np.random.default_rng(1)

    def blk(seq: int, names: tuple[str, ...] = NAMES, rate: float = 512.0,
            data: np.ndarray | None = None) -> Block:
        d = rng.standard_normal((N, len(names))) if data is None else data
        return Block(seq, seq * N, rate, names, ("m/s^2", "m"), d, run_id="r1",
                     end_of_run=seq == 3)

    nan = rng.standard_normal((N, 2))
    nan[5, 1] = np.nan
    return {
        "gap": [blk(0), blk(1), blk(3)],
        "duplicate": [blk(0), blk(1), blk(1)],
        "reordered": [blk(0), blk(2), blk(1)],
        "channel_set": [blk(0), blk(1), blk(2, names=("ACFNHZ", "DFAVY"))],
        "sample_rate": [blk(0), blk(1), blk(2, rate=256.0)],
        "nan": [blk(0), blk(1), blk(2, data=nan)],
    }[case]


EXPECTED = {
    "gap": f"topic {TOPIC} seq 3: expected seq 2, gap (1 blocks missing)",
    "duplicate": f"topic {TOPIC} seq 1: expected seq 2, duplicate or reordered",
    "reordered": f"topic {TOPIC} seq 2: expected seq 1, gap",
    "channel_set": f"topic {TOPIC} seq 2: channel set changed (new ['DFAVY'], missing "
                   "['DFAVZ'])",
    "sample_rate": f"topic {TOPIC} seq 2: sample rate 256.0 Hz differs from 512.0 Hz",
    "nan": f"topic {TOPIC} seq 2: non-finite values: DFAVZ samples 133 (1 values)",
}


def _publish_to(spec: NodeSpec, topic: str, blocks: list[Block], timeout: float
                ) -> tuple[int | None, str]:
    """Start ``spec``'s node, publish ``blocks`` to it on ``topic``; its exit code (None:
    still running after ``timeout`` s) and output."""
    g = Graph([spec], echo=False)
    with live_node("fault_publisher") as (node, _), g:
        pub = node.create_publisher(ChannelBlock, topic, BLOCK_QOS)
        wait_matched(pub)
        for b in blocks:
            pub.publish(block_to_ros(b))
        t_end = time.monotonic() + timeout
        while g.returncodes()[spec.label] is None and time.monotonic() < t_end:
            time.sleep(0.05)
        return g.returncodes()[spec.label], "\n".join(g.output(spec.label))


@pytest.mark.parametrize("case", list(EXPECTED))
def test_message_fault_is_reported(tmp_path: Path, case: str) -> None:
    out = tmp_path / "rec"
    code, text = _publish_to(NodeSpec("recorder", ("--topics", TOPIC, "--out", str(out),
                                                    "--stall-timeout", "5")),
                             TOPIC, _blocks(case), 6.0)
    assert code not in (None, 0), text
    assert EXPECTED[case] in text, text
    assert not out.exists()


RIG_FAULTS = {
    "nan": "rig: topic /rig/drive seq 2: non-finite values: FL_Z samples 133 (1 values)",
    "sample_gap": "rig: topic /rig/drive seq 2: first_sample 150 but 128 samples received",
    "run_changed": "rig: topic /rig/drive seq 2: run 'r2' inside run 'r1'",
}


@pytest.mark.parametrize("case", list(RIG_FAULTS))
def test_the_rig_checks_every_block_like_every_receiver(case: str) -> None:
    """The nodes that transform block by block (rig; the simulator the same way) use the
    shared block checks, not only seq and run: a NaN, a sample gap or another run's block
    stops the rig naming topic, seq and channel."""
    from coach_rig_ros.rig.layout import load_layout

    layout = load_layout("10ch")
    rng = np.random.default_rng(2)

    def blk(seq: int, first: int | None = None, run: str = "r1", nan: bool = False) -> Block:
        d = 1e-6 * rng.standard_normal((N, 10))
        if nan:
            d[5, 0] = np.nan
        return Block(seq, seq * N if first is None else first, 512.0, layout.names,
                     ("m",) * 10, d, run_id=run)

    third = {"nan": blk(2, nan=True), "sample_gap": blk(2, first=150),
             "run_changed": blk(2, run="r2")}[case]
    code, text = _publish_to(NodeSpec("rig", ()), "/rig/drive", [blk(0), blk(1), third], 10.0)
    assert code not in (None, 0), text
    assert RIG_FAULTS[case] in text, text
