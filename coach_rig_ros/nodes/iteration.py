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
4. With ``action:=true`` the node serves the ``~/run`` action (``coach_rig_msgs/RunIteration``)
   instead: each goal names the measured bag (targets read from the file), the job directory
   and the stopping criteria; feedback is the :class:`IterationStatus` of every iteration,
   cancelling ends the run after the current iteration (checkpoint kept, a later goal with
   ``resume`` continues it), the result carries the final numbers and the drive bag. Goals
   run one at a time; a goal for another rig layout or control mode than the node's is
   rejected (the rig node runs that one).
5. Publishes the response of the final drive as one run on the result topic (when set, e.g.
   ``/iteration/response``; run id ``response``; the same samples as the response bag), so
   an ``analyzer`` node correlates it against the replayed targets -- the report of the run.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Mapping
from typing import Any

import numpy as np
from coach_rig_msgs.action import RunIteration
from coach_rig_msgs.msg import ChannelBlock, IterationStatus
from coach_rig_msgs.srv import Command
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.duration import Duration
from rclpy.parameter import Parameter
from rclpy.task import Future

from coach_rig_ros.bags import read_bag
from coach_rig_ros.blocks import BlockAssembler, BlockError, split
from coach_rig_ros.errors import ExitCode
from coach_rig_ros.iteration.job import load_iteration_config, run_job
from coach_rig_ros.iteration.plants import select_targets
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
    Param("action", False, "serve the ~/run action (targets from each goal's measured bag) "
                           "instead of taking one target run from target_topic"),
    Param("plant", "vehicle", "what the graph closes around the drive: vehicle (rig + "
                              "simulator) or rig (the actuator chain alone)"),
    Param("targets", [], "target channels: catalog selections (vehicle) or actuator names "
                         "(rig); empty = the plant's default, as coach-rig iterate: the "
                         "recorded accelerations, or the actuator channels"),
    Param("drive_topic", "/rig/drive", "output: drive ChannelBlocks to the rig"),
    Param("response_topic", "/coach/sensors", "input: response ChannelBlocks of the plant"),
    Param("status_topic", "/iteration/status", "IterationStatus output (latched)"),
    Param("result_topic", "", "output: response of the final drive as one run, e.g. "
                              "/iteration/response for an analyzer (empty = not published)"),
    Param("result_timeout", 60.0, "wait this long for a subscriber / delivery of the result [s]"),
    Param("out_dir", "", "job directory: checkpoint, bags, iteration.json (required; with "
                         "action:=true the default for goals without out_dir)"),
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
        if not self.cfg["out_dir"] and not self.cfg["action"]:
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
        self.inbox = (None if self.cfg["action"] else
                      RunInbox(self, [self.cfg["target_topic"]], self.cfg, lambda: None))
        self.goals: list[Any] = []  # accepted RunIteration goals waiting to run
        self.goal_handle: Any = None  # the goal running now
        # goal id -> the future of its (outcome, Result), set by the main loop when run
        self._outcomes: dict[bytes, Future[tuple[str, Any]]] = {}
        if self.cfg["action"]:
            self.action_server = ActionServer(
                self, RunIteration, "~/run", execute_callback=self._execute_goal,
                goal_callback=self._on_goal, handle_accepted_callback=self.goals.append,
                cancel_callback=lambda _gh: CancelResponse.ACCEPT)
        self.create_subscription(ChannelBlock, self.cfg["response_topic"], self._on_response,
                                 BLOCK_QOS)
        self.result_pub = (GatedPublisher(self, ChannelBlock, self.cfg["result_topic"],
                                          BLOCK_QOS) if self.cfg["result_topic"] else None)
        self.stop_requested = False
        self.last_status: dict[str, Any] = {}
        self.create_service(Command, "~/command", self._on_command)
        self._status("idle", 0, {}, "waiting for a RunIteration goal" if self.cfg["action"]
                     else "waiting for the target run")

    # -- callbacks -----------------------------------------------------------------------
    def _on_response(self, msg: ChannelBlock) -> None:
        if self.plant is not None:
            try:
                self.plant.on_response(msg)
            except BlockError as exc:
                self.finish(ExitCode.BAD_INPUT, f"iteration: {exc}")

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
        if self.goal_handle is not None:
            self.goal_handle.publish_feedback(RunIteration.Feedback(status=st))
        self.get_logger().info(f"iteration {rec.iteration}: mean TDDI {rec.mean_tddi:.4f}, "
                               f"max {rec.max_tddi:.4f} ({st.message})")

    def _publish_result(self, response: TimeHistory) -> None:
        """The final drive's response as one run on the result topic, delivered before the
        node may exit (a subscriber must appear within ``result_timeout``)."""
        if self.result_pub is None:
            return
        for block in split(response, int(self.cfg["block_size"]), run_id="response"):
            self.result_pub.publish(block_to_ros(block))
        timeout = float(self.cfg["result_timeout"])
        t_end = time.monotonic() + timeout
        pub = self.result_pub
        while pub.queue or not pub.pub.wait_for_all_acked(Duration(seconds=0.5)):
            if self.done.is_set():
                raise KeyboardInterrupt
            if time.monotonic() > t_end:
                raise TimeoutError(
                    f"iteration: the result run on {self.cfg['result_topic']} was not "
                    f"delivered within {timeout:g} s (no analyzer subscribed?); the response "
                    f"is in {self.cfg['out_dir']}/response")
            self.spin_once(0.05)

    # -- main ----------------------------------------------------------------------------
    def run(self) -> None:
        if self.cfg["action"]:
            self._serve_goals()
            return
        assert self.inbox is not None
        while not self.inbox.complete:
            if self.done.is_set():
                return
            self.spin_once(0.1)
        job = self._iterate(self.inbox.result(self.cfg["target_topic"]),
                            list(self.cfg["targets"]),
                            self.cfg["out_dir"], self.it_config, bool(self.cfg["resume"]),
                            f"topic {self.cfg['target_topic']}")
        res = job.result
        if job.stopped:
            self.finish(ExitCode.OK, "iteration: stopped on request (checkpoint kept)")
            return
        self.finish(ExitCode.OK, f"iteration: {res.status} after {len(res.history.records)} runs "
                       f"(resumed after {job.resumed_from})")

    def _iterate(self, target: TimeHistory, targets: list[str], out_dir: str, config: Any,
                 resume: bool, where: str) -> Any:
        """Select the target channels (:func:`~coach_rig_ros.iteration.plants.select_targets`,
        as the CLI does), run (or resume) the job through the graph, publish the result run
        and the final status; returns the :class:`JobResult`."""
        target = select_targets(target, targets, self.cfg["plant"], self.layout, where)
        self.plant = GraphPlant(self, self.layout.names, self.drive_units, target.names,
                                target.sample_rate)
        job = run_job(self.plant, target, config, out_dir, self.layout.names,
                      self.drive_units, resume=resume,
                      callback=lambda ph, i, m: self._status(ph, i, m),
                      after_step=self._publish_record,
                      should_stop=lambda: self.stop_requested or (
                          self.goal_handle is not None and self.goal_handle.is_cancel_requested))
        res = job.result
        last = res.history.records[-1]
        if job.stopped:
            self._status("stopped", last.iteration, {"mean_tddi": last.mean_tddi},
                         f"stopped on request; resumable from {job.out_dir / 'checkpoint'}")
            return job
        self._publish_result(TimeHistory(target.names, target.units, target.sample_rate,
                                         res.response, target.start_time_ns))
        self._status("done", last.iteration, {"converged": res.status == "converged",
                                              "mean_tddi": last.mean_tddi},
                     f"{res.status}; outputs in {job.out_dir}")
        return job

    # -- action --------------------------------------------------------------------------
    def _on_goal(self, goal: RunIteration.Goal) -> GoalResponse:
        problems = []
        if self.goal_handle is not None or self.goals:
            problems.append("a run is in progress (goals run one at a time)")
        if goal.rig_layout and goal.rig_layout != self.cfg["layout"]:
            problems.append(f"rig_layout {goal.rig_layout!r}: this node drives "
                            f"{self.cfg['layout']!r}")
        if goal.control_mode and goal.control_mode != self.cfg["control"]:
            problems.append(f"control_mode {goal.control_mode!r}: this node drives "
                            f"{self.cfg['control']!r}")
        if not (goal.out_dir or self.cfg["out_dir"]):
            problems.append("no out_dir in the goal and no out_dir parameter")
        if not goal.measured_bag:
            problems.append("measured_bag is empty")
        for p in problems:
            self.get_logger().error(f"RunIteration goal rejected: {p}")
        return GoalResponse.REJECT if problems else GoalResponse.ACCEPT

    async def _execute_goal(self, goal_handle: Any) -> RunIteration.Result:
        """Runs in the executor while the main loop works the goal: awaits its outcome."""
        done = await self._outcome(goal_handle)
        assert done is not None  # the main loop sets an (outcome, Result) pair
        outcome, result = done
        del self._outcomes[goal_handle.goal_id.uuid.tobytes()]
        getattr(goal_handle, outcome)()  # succeed | canceled | abort
        return result

    def _outcome(self, goal_handle: Any) -> Future[tuple[str, Any]]:
        """The future of ``goal_handle``'s (outcome, Result), set by the main loop."""
        return self._outcomes.setdefault(goal_handle.goal_id.uuid.tobytes(), Future())

    def _serve_goals(self) -> None:
        while not self.done.is_set():
            if not self.goals:
                self.spin_once(0.1)
                continue
            gh = self.goals.pop(0)
            self.goal_handle = gh
            gh.execute()
            result = RunIteration.Result()
            outcome = "abort"
            try:
                outcome, result = self._run_goal(gh.request)
            except Exception as exc:  # the node keeps serving; the goal reports why it failed
                result.message = f"{type(exc).__name__}: {exc}"
                self.get_logger().error(f"RunIteration failed: {result.message}")
                self._status("failed", 0, {}, result.message)
            self._outcome(gh).set_result((outcome, result))
            while gh.goal_id.uuid.tobytes() in self._outcomes and not self.done.is_set():
                self.spin_once(0.05)  # the execute callback collects it
            self.goal_handle = None

    def _run_goal(self, goal: RunIteration.Goal) -> tuple[str, RunIteration.Result]:
        overrides: dict[str, Any] = {}
        if goal.max_iterations > 0:
            overrides["max_iterations"] = int(goal.max_iterations)
        if goal.target_tddi > 0:
            overrides["target_tddi"] = float(goal.target_tddi)
        config = dataclasses.replace(self.it_config, **overrides)
        self.stop_requested = False  # a stop command ends one run; the next goal starts anew
        out_dir = goal.out_dir or self.cfg["out_dir"]
        targets = list(goal.targets) or list(self.cfg["targets"])
        job = self._iterate(read_bag(goal.measured_bag), targets, out_dir, config,
                            bool(goal.resume), goal.measured_bag)
        res = job.result
        best = min((r for r in res.history.records if r.accepted),
                   key=lambda r: r.mean_tddi)
        result = RunIteration.Result(
            converged=res.status == "converged", iterations=int(best.iteration),
            mean_tddi=float(best.mean_tddi), max_tddi=float(best.max_tddi),
            drive_bag=str(job.out_dir / "drive"),
            message=("cancelled after the current iteration; resumable from "
                     f"{job.out_dir / 'checkpoint'}" if job.stopped else
                     f"{res.status} after {len(res.history.records)} runs (resumed after "
                     f"{job.resumed_from})"))
        return ("canceled" if job.stopped else "succeed"), result


NODE_CLASS = IterationNode


def main(argv: list[str] | None = None) -> int:
    return node_main(IterationNode, "iteration", __doc__.split("\n\n")[0], PARAMS, argv)


if __name__ == "__main__":
    raise SystemExit(main())
