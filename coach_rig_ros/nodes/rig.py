"""``rig`` node: the spindle-coupled actuator rig between the drive signal and the vehicle.

Subscribes to drive ChannelBlocks (``/rig/drive``; channels = the layout's actuators, e.g. the
10-channel ``FL_Z FL_X FR_Z FR_X FR_Y RL_Z RL_X RR_Z RR_X RR_Y``; [m] for displacement-
controlled actuators, [N] for the force-holding partners of pairwise control), runs them
through the actuator chain (:class:`coach_rig_ros.rig.chain.ActuatorChain`: stroke / velocity
/ acceleration limits, servo dynamics) and publishes the actuated motion on ``/rig/spindle``
(same channel names: achieved actuator displacement [m], force command [N] passed on for the
simulator's force loop). Limit violations are never silent: logged with channel and time span
and, with ``strict``, the run stops. State carries over between blocks and is reset at the
start of every run, so the output equals the offline chain on the whole signal.
"""

from __future__ import annotations

import json
from typing import Any

from coach_rig_msgs.msg import ChannelBlock
from coach_rig_msgs.srv import Command
from rclpy.parameter import Parameter

from coach_rig_ros.blocks import Block, BlockError, RunStream
from coach_rig_ros.errors import ExitCode
from coach_rig_ros.nodes.common import (
    BLOCK_QOS,
    GatedPublisher,
    Param,
    ShellNode,
    block_to_ros,
    declare,
    node_main,
    ros_to_block,
)
from coach_rig_ros.rig.chain import ActuatorChain
from coach_rig_ros.rig.layout import load_layout
from coach_rig_ros.rig.limits import LimitReport

PARAMS = (
    Param("min_subscribers", 1, "hold outputs until this many subscribers are matched "
                                "(no block lost to a late-joining downstream node)"),
    Param("layout", "10ch", "actuator layout from config/rig.yaml: 10ch | 11ch"),
    Param("control", "displacement", "control mode: displacement | pairwise"),
    Param("rig_config", "", "rig YAML (empty = bundled config/rig.yaml)"),
    Param("drive_topic", "/rig/drive", "input: drive ChannelBlocks"),
    Param("spindle_topic", "/rig/spindle", "output: actuated motion / force commands"),
    Param("strict", False, "stop the run on a limit violation instead of clipping"),
)


class RigNode(ShellNode):
    def __init__(self, overrides: dict[str, Any], **node_kwargs: Any) -> None:
        super().__init__("rig", parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()], **node_kwargs)
        self.cfg = declare(self, PARAMS)
        self.layout = load_layout(self.cfg["layout"], self.cfg["rig_config"] or None)
        self.mode = self.cfg["control"]
        if self.mode not in ("displacement", "pairwise"):
            raise ValueError(f"parameter control: {self.mode!r} not allowed; "
                             "allowed: displacement, pairwise")
        self.units = tuple(self.layout.drive_units(self.mode))
        self.chain: ActuatorChain | None = None
        self.report: LimitReport | None = None
        self.stream = RunStream(f"topic {self.cfg['drive_topic']}")
        self.pub = GatedPublisher(self, ChannelBlock, self.cfg["spindle_topic"], BLOCK_QOS,
                                  int(self.cfg["min_subscribers"]))
        self.create_subscription(ChannelBlock, self.cfg["drive_topic"], self._on_drive,
                                 BLOCK_QOS)
        self.create_service(Command, "~/command", self._on_command)

    def _on_drive(self, msg: ChannelBlock) -> None:
        where = f"topic {self.cfg['drive_topic']}"
        try:
            block = ros_to_block(msg, where)
            data, new_run = self.stream.accept(block)  # seq, samples, run, channels, NaN
            if new_run:  # actuators at rest
                self.chain = ActuatorChain(self.layout, self.mode, block.sample_rate,
                                           strict=bool(self.cfg["strict"]))
                self.report = None
            assert self.chain is not None   # RunStream refuses a block before any seq 0
            if block.names != self.layout.names:
                raise BlockError(f"{where} seq {block.seq}: drive channels {block.names} do "
                                 f"not match layout {self.layout.name} {self.layout.names}")
            y, report = self.chain.actuated(data)
        except Exception as exc:
            self.finish(ExitCode.BAD_INPUT, f"rig: {exc}")
            return
        self.report = report if self.report is None else self.report.merge(report)
        if not report.ok:
            self.get_logger().warning(f"rig: limits: {report.summary(3)}")
        self.pub.publish(block_to_ros(Block(block.seq, block.first_sample, block.sample_rate,
                                            block.names, self.units, y, block.stamp_ns,
                                            block.run_id, block.end_of_run)))

    def _on_command(self, req: Command.Request, resp: Command.Response) -> Command.Response:
        if req.command == "limits":
            r = self.report
            resp.success = True
            resp.message = "no run yet" if r is None else r.summary(20)
            resp.result_json = json.dumps({"ok": r is None or r.ok,
                                           "violations": 0 if r is None else len(r.violations)})
        else:
            resp.success, resp.message = False, f"unknown command {req.command!r} (known: limits)"
        return resp


NODE_CLASS = RigNode


def main(argv: list[str] | None = None) -> int:
    return node_main(RigNode, "rig", __doc__.split("\n\n")[0], PARAMS, argv)


if __name__ == "__main__":
    raise SystemExit(main())
