"""``analyzer`` node: correlates a simulated run against a measured run (thesis 2.10).

Subscribes to the measured and simulated ChannelBlock topics, accumulates both runs (every
block continuity-checked), and when both have delivered their ``end_of_run`` block -- or on
request through the ``~/command`` service (``report``) -- calls the same core as
``coach-rig analyze`` (:func:`coach_rig_ros.analysis.analyze`), publishes a
``coach_rig_msgs/CorrelationReport`` on the report topic (latched) and writes the report files.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
from coach_rig_msgs.msg import CorrelationReport
from coach_rig_msgs.srv import Command
from rclpy.parameter import Parameter

from coach_rig_ros.analysis import Analysis, analyze, load_correlation_config
from coach_rig_ros.blocks import BlockError
from coach_rig_ros.errors import CoachRigError, ExitCode
from coach_rig_ros.nodes.common import (
    INBOX_PARAMS,
    STATUS_QOS,
    Param,
    RunInbox,
    ShellNode,
    declare,
    node_main,
)

PARAMS = (
    Param("measured_topic", "/measured/sensors", "ChannelBlock topic of the measured run"),
    Param("simulated_topic", "/coach/sensors", "ChannelBlock topic of the simulated run"),
    Param("report_topic", "/analysis/report", "CorrelationReport output topic (latched)"),
    Param("out_dir", "", "directory for report.json / report.html / PNGs (empty = none)"),
    Param("config", "", "correlation YAML (empty = bundled config/correlation.yaml)"),
    Param("channels", "", "catalog selection to correlate (empty = common channels)"),
    Param("exit_on_report", True, "exit after the report of a complete run"),
    *INBOX_PARAMS,
)


def report_message(analysis: Analysis, run_id: str) -> CorrelationReport:
    """CorrelationReport of an analysis (the full result JSON included)."""
    r = analysis.result
    msg = CorrelationReport()
    msg.run_id = run_id
    msg.channels = list(r.names)
    msg.units = [c.unit for c in r.channels]
    msg.tddi = [float(c.tddi) for c in r.channels]
    msg.drel = [float(c.drel) for c in r.channels]
    msg.bands = [f"{lo:g}-{hi:g}" for lo, hi in r.bands]
    msg.band_ratio = [float(v) for v in np.asarray([c.band_ratio for c in r.channels]).ravel()]
    msg.mean_tddi = float(r.summary.mean_tddi)
    msg.max_tddi = float(r.summary.max_tddi)
    msg.mean_drel = float(r.summary.mean_drel)
    msg.n_drel_in_band = int(r.summary.n_drel_in_band)
    msg.report_dir = str(analysis.report_html.parent) if analysis.report_html else ""
    msg.json = r.to_json(indent=None)
    return msg


class AnalyzerNode(ShellNode):
    def __init__(self, overrides: dict[str, Any], **node_kwargs: Any) -> None:
        super().__init__("analyzer", parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()], **node_kwargs)
        self.cfg = declare(self, PARAMS)
        self.corr_config = load_correlation_config(self.cfg["config"] or None)
        self.topics = {"measured": self.cfg["measured_topic"],
                       "simulated": self.cfg["simulated_topic"]}
        self.report_pub = self.create_publisher(CorrelationReport, self.cfg["report_topic"],
                                                STATUS_QOS)
        self.inbox = RunInbox(self, list(self.topics.values()), self.cfg, self._on_complete)
        self.create_service(Command, "~/command", self._on_command)

    def _on_complete(self) -> None:
        try:
            self._report()
        except CoachRigError as exc:
            self.finish(ExitCode.REPORT_FAILED, f"analyzer: {exc}")
            return
        if self.cfg["exit_on_report"]:
            self.finish(ExitCode.OK, "analyzer: report published")
        else:
            self.inbox.reset()

    def _report(self, partial: bool = False) -> Analysis:
        measured = self.inbox.result(self.topics["measured"])
        simulated = self.inbox.result(self.topics["simulated"])
        if partial:  # on request mid-run: the common prefix of both runs
            n = min(measured.n_samples, simulated.n_samples)
            measured, simulated = measured.slice_samples(0, n), simulated.slice_samples(0, n)
        analysis = analyze(measured, simulated, self.corr_config, self.cfg["channels"] or None,
                           self.cfg["out_dir"] or None)
        msg = report_message(analysis, self.inbox.assemblers[self.topics["simulated"]].run_id)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.report_pub.publish(msg)
        s = analysis.result.summary
        self.get_logger().info(f"analyzer: {s.n_channels} channels, mean TDDI "
                               f"{s.mean_tddi:.4f}, mean Drel {s.mean_drel:.4f}")
        return analysis

    def _on_command(self, req: Command.Request, resp: Command.Response) -> Command.Response:
        if req.command != "report":
            resp.success, resp.message = False, f"unknown command {req.command!r} (known: report)"
            return resp
        try:
            analysis = self._report(partial=True)
        except (CoachRigError, BlockError) as exc:
            resp.success, resp.message = False, str(exc)
            return resp
        resp.success, resp.message = True, "report published"
        resp.result_json = json.dumps(analysis.result.to_dict()["summary"], allow_nan=False)
        return resp


NODE_CLASS = AnalyzerNode


def main(argv: list[str] | None = None) -> int:
    return node_main(AnalyzerNode, "analyzer", __doc__.split("\n\n")[0], PARAMS, argv)


if __name__ == "__main__":
    raise SystemExit(main())
