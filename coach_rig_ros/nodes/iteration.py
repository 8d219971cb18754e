"""``iteration`` node: RPC-style drive-signal iteration through the real rig + vehicle nodes.

1. Collects the target run from the target topic (the replay of a measured bag; lock-step
   acknowledgements optional), selects the target channels.
2. Runs :func:`coach_rig_ros.iteration.job.run_job` with a plant that plays every drive signal
   through the graph: drive blocks out on the drive topic (``/rig/drive`` -> rig ->
   ``/rig/spindle`` -> simulator), response blocks back on the response topic
   (``/coach/sensors``), with at most ``window`` blocks in flight, every block
   continuity-checked (no sample lost or reordered), a timeout if the chain stops answering.
3. Publishes :class:`coach_rig_msgs/IterationStatus` on the status topic (latched) at every
   phase change and iteration, checkpoints after every iteration (``<out_dir>/checkpoint``),
   resumes from it after a restart, and writes the job's files (drive and response bags,
   ``iteration.json``, ``convergence.png``).
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping
from typing import Any

import numpy as np
from coach_rig_msgs.msg import ChannelBlock, IterationStatus
from coach_rig_msgs.srv import Command
from rclpy.parameter import Parameter

from coach_rig_ros.blocks import BlockAssembler, BlockError, split
from coach_rig_ros.channels import load_catalog
from coach_rig_ros.iteration.job import load_iteration_config, run_job
from coach_rig_ros.nodes.common import (
    BLOCK_QOS,
    INBOX_PARAMS,
    STATUS_QOS,
    GatedPublisher,
    Param,
    RunInbox,
    ShellNode,
    block_to_ros,
    declare,
    node_main,
    ros_to_block,
)
from coach_rig_ros.rig.layout import load_layout
from coach_rig_ros.timehistory import TimeHistory

PARAMS = (
    Param("target_topic", "/measured/sensors", "ChannelBlock topic of the target run"),
    Param("targets", "", "target channels (catalog selection; empty = every target channel)"),
    Param("drive_topic", "/rig/drive", "output: drive ChannelBlocks to the rig"),
    Param("response_topic", "/coach/sensors", "input: response ChannelBlocks of the plant"),
    Param("status_topic", "/iteration/status", "IterationStatus output (latched)"),
    Param("out_dir", "", "job directory: checkpoint, bags, iteration.json (required)"),
    Param("config", "", "iteration YAML (empty = bundled config/iteration.yaml)"),
    Param("config_overrides", "", "JSON object merged into the iteration config"),
    Param("layout", "10ch", "rig layout (drive channels): 10ch | 11ch"),
    Param("control", "displacement", "rig control mode: displacement | pairwise"),
    Param("resume", True, "continue from <out_dir>/checkpoint when it exists"),
    Param("block_size", 128, "samples per drive block"),
    Param("window", 8, "drive blocks in flight before waiting for responses"),
    Param("response_timeout", 60.0, "fail when the plant does not answer for this long [s]"),
    *INBOX_PARAMS,
)


class GraphPlant:
    """Plays a drive through the graph and returns the response (samples x targets)."""

    def __init__(self, node: IterationNode, names: tuple[str, ...], units: tuple[str, ...],
                 targets: tuple[str, ...], sample_rate: float) -> None:
        self.node = node
        self.names, self.units, self.targets = names, units, targets
        self.sample_rate = sample_rate
        self.runs = 0
        self.collector: BlockAssembler | None = None
        self.run_id = ""

    def on_response(self, msg: ChannelBlock) -> None:
        if self.collector is None or msg.run_id != self.run_id:
            return  # not the run being evaluated (e.g. an earlier, abandoned run)
        self.collector.add(ros_to_block(msg, f"topic {self.node.cfg['response_topic']}"))
        self.node.last_response = time.monotonic()

    def __call__(self, drive: np.ndarray) -> np.ndarray:
        self.runs += 1
        self.run_id = f"{self.node.get_name()}-{self.runs}"
        th = TimeHistory(self.names, self.units, self.sample_rate, drive)
        blocks = list(split(th, int(self.node.cfg["block_size"]), run_id=self.run_id))
        self.collector = BlockAssembler(f"topic {self.node.cfg['response_topic']} run "
                                        f"{self.run_id}")
        window = max(1, int(self.node.cfg["window"]))
        timeout = float(self.node.cfg["response_timeout"])
        self.node.last_response = time.monotonic()
        sent = 0
        while not self.collector.finished:
            while sent < len(blocks) and sent - self.collector.n_blocks < window:
                self.node.drive_pub.publish(block_to_ros(blocks[sent]))
                sent += 1
            self.node.spin_once(0.05)
            if self.node.done.is_set():
                raise KeyboardInterrupt
            if time.monotonic() - self.node.last_response > timeout:
                raise TimeoutError(
                    f"iteration: no response on {self.node.cfg['response_topic']} for "
                    f"{timeout:g} s (run {self.run_id}, {self.collector.n_blocks}/"
                    f"{len(blocks)} blocks answered): is the rig/simulator chain running?")
        resp = self.collector.result()
        self.collector = None
        if resp.n_samples != drive.shape[0]:
            raise BlockError(f"run {self.run_id}: {resp.n_samples} response samples for "
                             f"{drive.shape[0]} drive samples")
        return resp.select(list(self.targets)).data


class IterationNode(ShellNode):
    def __init__(self, overrides: dict[str, Any], **node_kwargs: Any) -> None:
        super().__init__("iteration", parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()], **node_kwargs)
        self.cfg = declare(self, PARAMS)
        if not self.cfg["out_dir"]:
            raise ValueError("parameter 'out_dir' is required (job directory)")
        ov = json.loads(self.cfg["config_overrides"]) if self.cfg["config_overrides"] else {}
        self.layout = load_layout(self.cfg["layout"])
        self.drive_units = self.layout.drive_units(self.cfg["control"])
        ov.setdefault("n_drives", self.layout.n_channels)
        self.it_config = load_iteration_config(self.cfg["config"] or None, ov)
        self.last_response = 0.0
        self.plant: GraphPlant | None = None
        self.drive_pub = GatedPublisher(self, ChannelBlock, self.cfg["drive_topic"], BLOCK_QOS)
        self.status_pub = self.create_publisher(IterationStatus, self.cfg["status_topic"],
                                                STATUS_QOS)
        self.inbox = RunInbox(self, [self.cfg["target_topic"]], self.cfg, lambda: None)
        self.create_subscription(ChannelBlock, self.cfg["response_topic"], self._on_response,
                                 BLOCK_QOS)
        self.stop_requested = False
        self.last_status: dict[str, Any] = {}
        self.create_service(Command, "~/command", self._on_command)
        self._status("idle", 0, {}, "waiting for the target run")

    # -- callbacks -----------------------------------------------------------------------
    def _on_response(self, msg: ChannelBlock) -> None:
        if self.plant is not None:
            try:
                self.plant.on_response(msg)
            except BlockError as exc:
                self.finish(3, f"iteration: {exc}")

    def _status(self, phase: str, iteration: int, metrics: Mapping[str, Any],
                message: str = "") -> None:
        st = IterationStatus(phase=phase, iteration=max(0, iteration),
                             max_iterations=self.it_config.max_iterations, message=message)
        st.header.stamp = self.get_clock().now().to_msg()
        st.run_id = self.get_name()
        for key in ("mean_tddi", "max_tddi", "gain"):
            v = metrics.get(key)
            if isinstance(v, int | float):
                setattr(st, key, float(v))
        st.progress = (0.0 if iteration < 0 else
                       min(1.0, (iteration + 1) / (self.it_config.max_iterations + 1)))
        st.converged = phase == "done" and bool(metrics.get("converged", False))
        self.status_pub.publish(st)
        self.last_status = {"phase": phase, "iteration": int(st.iteration),
                            "mean_tddi": float(st.mean_tddi), "message": message}

    def _on_command(self, req: Command.Request, resp: Command.Response) -> Command.Response:
        """``stop``: end after the current iteration (checkpoint kept, resumable);
        ``status``: the latest status as JSON."""
        if req.command == "stop":
            self.stop_requested = True
            resp.success, resp.message = True, "stopping after the current iteration"
        elif req.command == "status":
            resp.success, resp.message = True, "ok"
            resp.result_json = json.dumps(self.last_status)
        else:
            resp.success, resp.message = False, (f"unknown command {req.command!r} "
                                                 "(known: stop, status)")
        return resp

    def _publish_record(self, it: Any) -> None:
        rec = it.state.history.records[-1]
        st = IterationStatus(phase="iterating", iteration=rec.iteration,
                             max_iterations=it.config.max_iterations)
        st.header.stamp = self.get_clock().now().to_msg()
        st.run_id = self.get_name()
        st.channels = list(it.state.history.channels)
        st.tddi = [float(x) for x in rec.tddi]
        st.rms_error = [float(x) for x in rec.rms_error]
        st.drel = [float(x) for x in rec.drel] if rec.drel is not None else []
        st.mean_tddi, st.max_tddi = float(rec.mean_tddi), float(rec.max_tddi)
        st.mean_drel = float(np.nanmean(st.drel)) if st.drel else float("nan")
        st.gain = float(it.state.gain)
        st.progress = min(1.0, (rec.iteration + 1) / (it.config.max_iterations + 1))
        st.message = "accepted" if rec.accepted else "reverted by the divergence guard"
        self.status_pub.publish(st)
        self.get_logger().info(f"iteration {rec.iteration}: mean TDDI {rec.mean_tddi:.4f}, "
                               f"max {rec.max_tddi:.4f} ({st.message})")

    # -- main ----------------------------------------------------------------------------
    def run(self) -> None:
        while not self.inbox.complete:
            if self.done.is_set():
                return
            self.spin_once(0.1)
        target = self.inbox.result(self.cfg["target_topic"])
        names = (load_catalog().resolve(self.cfg["targets"]) if self.cfg["targets"]
                 else target.names)
        missing = [n for n in names if n not in target.names]
        if missing:
            raise BlockError(f"topic {self.cfg['target_topic']}: target channels {missing} "
                             "not in the target run")
        target = target.select(list(names))
        self.plant = GraphPlant(self, self.layout.names, self.drive_units, target.names,
                                target.sample_rate)
        job = run_job(self.plant, target, self.it_config, self.cfg["out_dir"], self.layout.names,
                      self.drive_units, resume=bool(self.cfg["resume"]),
                      callback=lambda ph, i, m: self._status(ph, i, m),
                      after_step=self._publish_record,
                      should_stop=lambda: self.stop_requested)
        res = job.result
        if job.stopped:
            self._status("stopped", res.history.records[-1].iteration,
                         {"mean_tddi": res.history.records[-1].mean_tddi},
                         f"stopped on request; resumable from {job.out_dir / 'checkpoint'}")
            self.finish(0, "iteration: stopped on request (checkpoint kept)")
            return
        self._status("done", res.history.records[-1].iteration,
                     {"converged": res.status == "converged",
                      "mean_tddi": res.history.records[-1].mean_tddi},
                     f"{res.status}; outputs in {job.out_dir}")
        self.finish(0, f"iteration: {res.status} after {len(res.history.records)} runs "
                       f"(resumed after {job.resumed_from})")


NODE_CLASS = IterationNode


def main(argv: list[str] | None = None) -> int:
    return node_main(IterationNode, "iteration", __doc__.split("\n\n")[0], PARAMS, argv)


if __name__ == "__main__":
    raise SystemExit(main())
