"""``replay`` node: plays a bag's ChannelBlock topics onto the graph.

Options: rate (1 = real time, 0 = as fast as possible), loop, start offset, topic filter,
remapping, ``/clock`` publishing (the stamp of each block, for sim-time consumers) and a
lock-step mode in which the next block goes out only after every expected consumer has
acknowledged the last one on the ack topic (``coach_rig_msgs/BlockAck``) -- no block is ever
dropped, whatever the consumer's speed.

Each replayed pass is one run: ``seq`` and ``first_sample`` count from 0 at the start offset,
``end_of_run`` marks its last block, ``run_id`` is ``<run_id>`` (+ ``-loopN`` for N >= 1).
"""

from __future__ import annotations

import time
from typing import Any

from coach_rig_msgs.msg import BlockAck, ChannelBlock
from rclpy.duration import Duration
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from coach_rig_ros.bags import iter_blocks
from coach_rig_ros.blocks import Block
from coach_rig_ros.errors import ExitCode
from coach_rig_ros.nodes.common import (
    BLOCK_QOS,
    CONTROL_QOS,
    LOSS_GRACE_S,
    Absence,
    Param,
    ShellNode,
    block_to_ros,
    declare,
    node_main,
)

PARAMS = (
    Param("bag", "", "rosbag2 directory to replay (MCAP storage, ChannelBlock topics)"),
    Param("rate", 1.0, "playback rate: 1 = real time, 2 = twice as fast, 0 = as fast as possible"),
    Param("loop", False, "start again at the end (each pass is a new run)"),
    Param("loops", 0, "number of passes when loop is true (0 = until stopped)"),
    Param("start_offset", 0.0, "skip the first seconds of the bag [s]"),
    Param("topics", [], "topics to play (empty = all ChannelBlock topics)"),
    Param("remap", [], "topic remappings FROM:=TO, e.g. /measured/sensors:=/target"),
    Param("publish_clock", True, "publish /clock with the stamp of each block"),
    Param("lockstep", False, "send the next block only after the consumers acknowledged"),
    Param("ack_topic", "/replay/ack", "topic of BlockAck messages in lock-step mode"),
    Param("ack_consumers", 1, "number of distinct consumers that must acknowledge each block"),
    Param("min_subscribers", 1, "wait for this many subscribers on every topic before playing"),
    Param("discovery_timeout", 60.0, "seconds to wait for min_subscribers before playing (DDS "
                                     "discovery of a slow-starting consumer)"),
    Param("wait_timeout", 30.0, "seconds to wait for each acknowledgement (lock-step) and for "
                                "the delivery of the last blocks"),
    Param("run_id", "replay", "run identifier written into every block"),
)


class ReplayNode(ShellNode):
    def __init__(self, overrides: dict[str, Any], **node_kwargs: Any) -> None:
        super().__init__("replay", parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()], **node_kwargs)
        self.cfg = declare(self, PARAMS)
        if not self.cfg["bag"]:
            raise ValueError("parameter 'bag' is required (a rosbag2 directory)")
        remap = {}
        for r in self.cfg["remap"]:
            if r:
                src, sep, dst = r.partition(":=")
                if not sep or not src or not dst:
                    raise ValueError(f"remap {r!r}: expected FROM:=TO")
                remap[src] = dst
        wanted = {t for t in self.cfg["topics"] if t}
        self.blocks: list[tuple[str, Block]] = []
        offset = float(self.cfg["start_offset"])
        for topic, block in iter_blocks(self.cfg["bag"]):
            if wanted and topic not in wanted:
                continue
            if (block.first_sample + block.samples) / block.sample_rate <= offset:
                continue
            skip = max(0, round(offset * block.sample_rate) - block.first_sample)
            if skip:
                block = Block(block.seq, block.first_sample + skip, block.sample_rate,
                              block.names, block.units, block.data[skip:],
                              block.stamp_ns + round(skip * 1e9 / block.sample_rate))
            self.blocks.append((remap.get(topic, topic), block))
        if not self.blocks:
            raise ValueError(f"{self.cfg['bag']}: nothing to replay (topics {sorted(wanted)}, "
                             f"start offset {offset} s)")
        self.blocks.sort(key=lambda tb: tb[1].stamp_ns)
        self.topics = sorted({t for t, _ in self.blocks})
        self.pubs = {t: self.create_publisher(ChannelBlock, t, BLOCK_QOS) for t in self.topics}
        self.clock_pub = (self.create_publisher(Clock, "/clock", CONTROL_QOS)
                          if self.cfg["publish_clock"] else None)
        self.acks: dict[tuple[str, str, int], set[str]] = {}
        if self.cfg["lockstep"]:
            self.create_subscription(BlockAck, self.cfg["ack_topic"], self._on_ack, CONTROL_QOS)

    def _on_ack(self, msg: BlockAck) -> None:
        if msg.topic in self.pubs:  # acknowledgements of other replays' topics are not ours
            self.acks.setdefault((msg.topic, msg.run_id, int(msg.seq)), set()).add(msg.consumer)

    def _spin_until(self, cond: Any, timeout: float, what: str) -> None:
        t_end = time.monotonic() + timeout
        while not cond():
            if self.done.is_set():
                raise KeyboardInterrupt
            if time.monotonic() > t_end:
                raise TimeoutError(f"replay: timed out after {timeout:.0f} s waiting for {what}")
            self.spin_once(0.01)

    def run(self) -> None:
        n_min = int(self.cfg["min_subscribers"])
        timeout = float(self.cfg["discovery_timeout"])
        self._spin_until(lambda: all(p.get_subscription_count() >= n_min
                                     for p in self.pubs.values()),
                         timeout, f"{n_min} subscriber(s) on {', '.join(self.topics)}")
        loops = int(self.cfg["loops"]) if self.cfg["loop"] else 1
        k = 0
        while loops == 0 or k < loops:
            self._play_once(k)
            k += 1
        self.finish(ExitCode.OK, f"replayed {len(self.blocks)} blocks x {k} pass(es)")

    def _play_once(self, loop_index: int) -> None:
        run_id = self.cfg["run_id"] + (f"-loop{loop_index}" if loop_index else "")
        rate = float(self.cfg["rate"])
        lockstep = bool(self.cfg["lockstep"])
        n_ack = int(self.cfg["ack_consumers"])
        timeout = float(self.cfg["wait_timeout"])
        absent = Absence()
        seq = dict.fromkeys(self.topics, 0)
        first = dict.fromkeys(self.topics, 0)
        last_index = {t: max(i for i, (tt, _) in enumerate(self.blocks) if tt == t)
                      for t in self.topics}
        t0_stamp = self.blocks[0][1].stamp_ns
        t0_wall = time.monotonic()
        for i, (topic, block) in enumerate(self.blocks):
            if rate > 0:
                due = t0_wall + (block.stamp_ns - t0_stamp) / 1e9 / rate
                while (wait := due - time.monotonic()) > 0:
                    self.spin_once(min(wait, 0.05))
            out = Block(seq[topic], first[topic], block.sample_rate, block.names, block.units,
                        block.data, block.stamp_ns, run_id, end_of_run=i == last_index[topic])
            self.pubs[topic].publish(block_to_ros(out))
            if self.clock_pub is not None:
                c = Clock()
                c.clock.sec, c.clock.nanosec = divmod(block.stamp_ns, 1_000_000_000)
                self.clock_pub.publish(c)
            if lockstep:
                key = (topic, run_id, out.seq)
                pub = self.pubs[topic]

                def acked(key: tuple[str, str, int] = key, pub: Any = pub,
                          seq: int = out.seq, topic: str = topic) -> bool:
                    if len(self.acks.get(key, ())) >= n_ack:
                        return True
                    if absent.longer_than(key, pub.get_subscription_count() > 0, LOSS_GRACE_S):
                        raise ConnectionError(f"replay: consumer of {topic} disappeared while "
                                              f"waiting for the acknowledgement of seq {seq}")
                    return False

                self._spin_until(acked, timeout, f"acknowledgement of {topic} seq {out.seq}")
                self.acks.pop(key, None)
            seq[topic] += 1
            first[topic] += block.samples
            if self.done.is_set():
                raise KeyboardInterrupt
        if not lockstep:
            # let reliable delivery drain before the process may exit
            self._spin_until(lambda: all(p.wait_for_all_acked(
                Duration(seconds=1.0)) for p in self.pubs.values()), timeout,
                "delivery of the last blocks")


NODE_CLASS = ReplayNode


def main(argv: list[str] | None = None) -> int:
    return node_main(ReplayNode, "replay", __doc__.split("\n\n")[0], PARAMS, argv)


if __name__ == "__main__":
    raise SystemExit(main())
