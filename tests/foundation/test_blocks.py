"""The block-stream stages every receiver shares (no ROS): :class:`RunStream`, the runs on the
topic of a node that transforms block by block (rig, simulator)."""

from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.blocks import Block, BlockError, RunStream

N = 16


def blk(seq: int, run: str = "r1", end: bool = False, first: int | None = None) -> Block:
    data = np.full((N, 2), float(seq))
    return Block(seq, seq * N if first is None else first, 512.0, ("A", "B"), ("m", "m"),
                 data, run_id=run, end_of_run=end)


def test_seq_0_starts_a_run_and_the_rest_continue_it() -> None:
    stream = RunStream("topic /t")
    flags = []
    for b in (blk(0), blk(1), blk(2, end=True), blk(0, run="r2"), blk(1, run="r2")):
        data, new_run = stream.accept(b)
        assert data.dtype == np.float64 and data[0, 0] == b.seq
        flags.append(new_run)
    assert flags == [True, False, False, True, False]
    assert stream.checker is not None and stream.checker.run_id == "r2"


def test_a_block_before_any_run_is_refused_by_name() -> None:
    with pytest.raises(BlockError, match=r"topic /t seq 3 run 'r1': expected seq 0 of a new "
                                         r"run"):
        RunStream("topic /t").accept(blk(3))


@pytest.mark.parametrize(("blocks", "message"), [
    ((blk(0), blk(2)), "topic /t seq 2: expected seq 1, gap"),
    ((blk(0), blk(1, run="r2")), "topic /t seq 1: run 'r2' inside run 'r1'"),
    ((blk(0), blk(1, first=20)), "topic /t seq 1: first_sample 20 but 16 samples"),
    ((blk(0, end=True), blk(1)), "topic /t seq 1: block after end of run"),
])
def test_every_further_block_gets_the_checks_of_every_receiver(blocks: tuple[Block, ...],
                                                               message: str) -> None:
    stream = RunStream("topic /t")
    stream.accept(blocks[0])
    with pytest.raises(BlockError, match=message):
        stream.accept(blocks[1])
