"""``recorder`` node: subscribes to ChannelBlock topics and writes what it receives to a bag.

Every block is checked on arrival (:class:`~coach_rig_ros.blocks.BlockAssembler`: seq and
first_sample continuity, channel set, sample rate, NaN/Inf); a fault stops the node with a
non-zero exit code and a message naming topic, seq and channel. In lock-step mode each block is
acknowledged on the ack topic after it has been checked. When every topic has delivered its
``end_of_run`` block the bag is written atomically and the node exits (``exit_on_end``).
"""

from __future__ import annotations

from typing import Any

from coach_rig_msgs.msg import BlockAck, ChannelBlock
from rclpy.parameter import Parameter

from coach_rig_ros.bags import BagWriter
from coach_rig_ros.blocks import BlockAssembler, BlockError, split
from coach_rig_ros.nodes.common import (
    BLOCK_QOS,
    CONTROL_QOS,
    Param,
    ShellNode,
    StreamWatch,
    declare,
    node_main,
    ros_to_block,
)

PARAMS = (
    Param("topics", ["/measured/sensors"], "ChannelBlock topics to record"),
    Param("out", "", "bag directory to write when every topic has ended (empty = do not write)"),
    Param("overwrite", False, "replace an existing bag at 'out'"),
    Param("lockstep_ack", False, "acknowledge every block on ack_topic (lock-step replay)"),
    Param("ack_topic", "/replay/ack", "topic of BlockAck messages"),
    Param("exit_on_end", True, "exit after the end_of_run block of every topic"),
    Param("allow_nonfinite", False, "accept NaN/Inf samples (reported) instead of failing"),
    Param("block_size", 128, "samples per message in the written bag"),
    Param("stall_timeout", 60.0, "fail when a started run gets no block for this long [s]"),
)


class RecorderNode(ShellNode):
    def __init__(self, overrides: dict[str, Any], **node_kwargs: Any) -> None:
        super().__init__("recorder", parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()], **node_kwargs)
        self.cfg = declare(self, PARAMS)
        topics = [t for t in self.cfg["topics"] if t]
        if not topics:
            raise ValueError("parameter 'topics' is empty")
        self.assemblers = {t: BlockAssembler(f"topic {t}", self.cfg["allow_nonfinite"])
                           for t in topics}
        self.ack_pub = (self.create_publisher(BlockAck, self.cfg["ack_topic"], CONTROL_QOS)
                        if self.cfg["lockstep_ack"] else None)
        for t in topics:
            self.create_subscription(ChannelBlock, t, lambda m, t=t: self._on_block(t, m),
                                     BLOCK_QOS)
        self.watch = StreamWatch(self, self.assemblers, float(self.cfg["stall_timeout"]))

    def _on_block(self, topic: str, msg: ChannelBlock) -> None:
        if self.done.is_set():
            return
        self.watch.arrived(topic)
        try:
            self.assemblers[topic].add(ros_to_block(msg, f"topic {topic}"))
        except BlockError as exc:
            self.finish(3, f"recorder: {exc}")
            return
        if self.ack_pub is not None:
            ack = BlockAck(topic=topic, run_id=msg.run_id, seq=msg.seq, consumer=self.get_name())
            ack.header.stamp = msg.header.stamp
            self.ack_pub.publish(ack)
        if all(a.finished for a in self.assemblers.values()):
            self._write()
            if self.cfg["exit_on_end"]:
                self.finish(0, "recorder: all topics complete")

    def _write(self) -> None:
        if not self.cfg["out"]:
            return
        with BagWriter(self.cfg["out"], overwrite=self.cfg["overwrite"]) as bag:
            for topic, asm in self.assemblers.items():
                bag.write_blocks(topic, split(asm.result(), int(self.cfg["block_size"]),
                                              run_id=asm.run_id))
        self.get_logger().info(f"recorder: wrote {self.cfg['out']}")


NODE_CLASS = RecorderNode


def main(argv: list[str] | None = None) -> int:
    return node_main(RecorderNode, "recorder", __doc__.split("\n\n")[0], PARAMS, argv)


if __name__ == "__main__":
    raise SystemExit(main())
