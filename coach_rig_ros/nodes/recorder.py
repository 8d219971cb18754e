"""``recorder`` node: subscribes to ChannelBlock topics and writes what it receives to a bag.

Every block is checked on arrival (:class:`~coach_rig_ros.nodes.common.RunInbox`: seq and
first_sample continuity, channel set, sample rate, NaN/Inf, liveliness of the producer); a fault
stops the node with a non-zero exit code and a message naming topic, seq and channel. In
lock-step mode each block is acknowledged on the ack topic after it has been checked. When every
topic has delivered its ``end_of_run`` block the bag is written atomically and the node exits
(``exit_on_end``).
"""

from __future__ import annotations

from typing import Any

from rclpy.parameter import Parameter

from coach_rig_ros.bags import BagWriter
from coach_rig_ros.blocks import split
from coach_rig_ros.errors import ExitCode
from coach_rig_ros.nodes.common import (
    INBOX_PARAMS,
    Param,
    RunInbox,
    ShellNode,
    declare,
    node_main,
)

PARAMS = (
    Param("topics", ["/measured/sensors"], "ChannelBlock topics to record"),
    Param("out", "", "bag directory to write when every topic has ended (empty = do not write)"),
    Param("overwrite", False, "replace an existing bag at 'out'"),
    Param("exit_on_end", True, "exit after the end_of_run block of every topic"),
    Param("runs", 1, "complete runs to receive before exiting (each checked; the bag holds "
                     "the last)"),
    Param("block_size", 128, "samples per message in the written bag"),
    *INBOX_PARAMS,
)


class RecorderNode(ShellNode):
    def __init__(self, overrides: dict[str, Any], **node_kwargs: Any) -> None:
        super().__init__("recorder", parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()], **node_kwargs)
        self.cfg = declare(self, PARAMS)
        topics = [t for t in self.cfg["topics"] if t]
        if not topics:
            raise ValueError("parameter 'topics' is empty")
        self.inbox = RunInbox(self, topics, self.cfg, self._on_complete)
        self.completed = 0

    def _on_complete(self) -> None:
        self.completed += 1
        if self.completed < int(self.cfg["runs"]):
            self.get_logger().info(f"recorder: run {self.completed} complete")
            self.inbox.reset()
            return
        if self.cfg["out"]:
            with BagWriter(self.cfg["out"], overwrite=self.cfg["overwrite"]) as bag:
                for topic, asm in self.inbox.assemblers.items():
                    bag.write_blocks(topic, split(asm.result(), int(self.cfg["block_size"]),
                                                  run_id=asm.run_id))
            self.get_logger().info(f"recorder: wrote {self.cfg['out']}")
        if self.cfg["exit_on_end"]:
            self.finish(ExitCode.OK, "recorder: all topics complete")
        else:
            self.inbox.reset()


NODE_CLASS = RecorderNode


def main(argv: list[str] | None = None) -> int:
    return node_main(RecorderNode, "recorder", __doc__.split("\n\n")[0], PARAMS, argv)


if __name__ == "__main__":
    raise SystemExit(main())
