"""Stopping a drive iteration over real DDS through the node's ``~/command`` service.

The plant here is the rig alone (servo + limits): the iteration finds the drive whose actuated
displacement reproduces a target displacement -- the servo-compensation iteration a test lab
runs on actuator feedback. Graph == offline with the rig plant: tests/cli/test_iterate.py; the
five-process run with the coach in the loop: tests/ros/test_iteration_e2e.py.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from coach_rig_ros.bags import write_bag
from coach_rig_ros.graph import Graph, NodeSpec
from coach_rig_ros.rig.layout import load_layout
from coach_rig_ros.timehistory import TimeHistory

pytestmark = pytest.mark.ros
OVERRIDES = {"max_iterations": 2, "target_tddi": 1e-4, "welch": {"nperseg": 1024},
             "noise": {"duration": 40.0, "rms": [0.003]}, "frf_update": False}


def _target() -> TimeHistory:
    """16 s of band-limited (0.5-20 Hz) actuator displacement targets, 5 mm rms [m]."""
    layout = load_layout("10ch")
    rng = np.random.default_rng(9)
    sos = signal.butter(4, [0.5, 20.0], btype="bandpass", fs=512.0, output="sos")
    x = signal.sosfiltfilt(sos, rng.standard_normal((16 * 512, 10)), axis=0)
    return TimeHistory(layout.names, ("m",) * 10, 512.0, x * 0.005 / x.std(axis=0))


def test_stop_on_request_then_resume(tmp_path: Path) -> None:
    """``~/command stop`` ends the run after the current iteration with its checkpoint kept;
    a new iteration node resumes from it and finishes the run."""
    import rclpy
    from coach_rig_msgs.srv import Command
    from rclpy.node import Node

    overrides = {**OVERRIDES, "max_iterations": 5}
    bag = write_bag(tmp_path / "target", {"/measured/sensors": _target()})
    out = tmp_path / "job"

    def specs() -> list[NodeSpec]:
        return [NodeSpec("rig", ()),
                NodeSpec("iteration", ("--out-dir", str(out), "--plant", "rig",
                                       "--response-topic", "/rig/spindle", "--config-overrides",
                                       json.dumps(overrides), "--lockstep-ack", "true")),
                NodeSpec("replay", ("--bag", str(bag), "--rate", "0", "--lockstep", "true"))]

    with Graph(specs(), echo=False) as g:
        if not rclpy.ok():
            rclpy.init()
        node = Node("stopper")
        client = node.create_client(Command, "/iteration/command")
        assert client.wait_for_service(timeout_sec=30)
        future = client.call_async(Command.Request(command="stop"))
        rclpy.spin_until_future_complete(node, future, timeout_sec=30)
        assert future.result().success
        node.destroy_node()
        codes = g.wait(nodes=["iteration"], timeout=120)
        log = "\n".join(g.output("iteration"))
    assert codes == {"iteration": 0}
    assert "stopped on request" in log
    done = len(json.loads((out / "iteration.json").read_text())["history"]["records"])
    assert 1 <= done < overrides["max_iterations"] + 1
    with Graph(specs(), echo=False) as g2:
        assert g2.wait(nodes=["iteration", "replay"], timeout=300) == {"iteration": 0,
                                                                       "replay": 0}
    records = json.loads((out / "iteration.json").read_text())["history"]["records"]
    assert [r["iteration"] for r in records] == list(range(overrides["max_iterations"] + 1))


def test_run_iteration_action(tmp_path: Path) -> None:
    """``action:=true``: a RunIteration goal names the measured bag and the job; feedback is
    one IterationStatus per iteration, the result the numbers of iteration.json; a goal for
    another layout is rejected, one with a flat target channel aborted naming it; cancelling
    ends the run resumably and a second goal with ``resume`` finishes it."""
    import rclpy
    from coach_rig_msgs.action import RunIteration
    from rclpy.action import ActionClient
    from rclpy.node import Node

    bag = write_bag(tmp_path / "target", {"/measured/sensors": _target()})
    out = tmp_path / "job"
    specs = [NodeSpec("rig", ()),
             NodeSpec("iteration", ("--action", "true", "--plant", "rig",
                                    "--response-topic", "/rig/spindle",
                                    "--config-overrides", json.dumps(OVERRIDES)))]
    with Graph(specs, echo=False) as g:
        if not rclpy.ok():
            rclpy.init()
        node = Node("action_client")
        client = ActionClient(node, RunIteration, "/iteration/run")
        assert client.wait_for_server(timeout_sec=30)

        def send(goal: RunIteration.Goal, feedback: list, cancel_after: int = 0) -> object:
            def on_feedback(fb: object) -> None:
                feedback.append(fb.feedback.status)
            fut = client.send_goal_async(goal, feedback_callback=on_feedback)
            rclpy.spin_until_future_complete(node, fut, timeout_sec=30)
            handle = fut.result()
            if not handle.accepted:
                return None
            res = handle.get_result_async()
            t_end = time.monotonic() + 120
            cancelled = False
            while not res.done() and time.monotonic() < t_end:
                rclpy.spin_once(node, timeout_sec=0.05)
                if cancel_after and len(feedback) >= cancel_after and not cancelled:
                    handle.cancel_goal_async()
                    cancelled = True
            assert res.done(), "no result in time"
            return res.result()

        assert send(RunIteration.Goal(measured_bag=str(bag), out_dir=str(out),
                                      rig_layout="11ch"), []) is None  # rejected
        # a flat target channel is refused by name (the default targets -- empty -- are the
        # plant's, as in coach-rig iterate: here the rig's actuator channels)
        flat = _target()
        flat.data[:, 3] = 0.0
        fbag = write_bag(tmp_path / "flat", {"/measured/sensors": flat})
        refused = send(RunIteration.Goal(measured_bag=str(fbag), out_dir=str(tmp_path / "f"),
                                         targets=[flat.names[3], flat.names[0]]), [])
        assert refused.status == 6  # GoalStatus.STATUS_ABORTED
        assert f"['{flat.names[3]}'] are flat or not finite" in refused.result.message
        feedback: list = []
        first = send(RunIteration.Goal(measured_bag=str(bag), out_dir=str(out),
                                       max_iterations=4, target_tddi=1e-4), feedback,
                     cancel_after=2)
        assert first.status == 5  # GoalStatus.STATUS_CANCELED
        assert "resumable" in first.result.message
        done_first = len(json.loads((out / "iteration.json").read_text())["history"]["records"])
        assert 2 <= done_first < 5
        feedback2: list = []
        second = send(RunIteration.Goal(measured_bag=str(bag), out_dir=str(out),
                                        max_iterations=4, target_tddi=1e-4, resume=True),
                      feedback2)
        node.destroy_node()
        assert g.returncodes()["iteration"] is None  # still serving
    assert second.status == 4  # GoalStatus.STATUS_SUCCEEDED
    r = second.result
    records = json.loads((out / "iteration.json").read_text())["history"]["records"]
    assert [x["iteration"] for x in records] == list(range(5))  # none lost, none redone
    assert [f.iteration for f in feedback2] == list(range(done_first, 5))
    assert [f.mean_tddi for f in feedback + feedback2] == pytest.approx(
        [x["mean_tddi"] for x in records], rel=1e-12)
    best = min((x for x in records if x["accepted"]), key=lambda x: x["mean_tddi"])
    assert (r.iterations, r.mean_tddi) == (best["iteration"], pytest.approx(best["mean_tddi"]))
    assert r.drive_bag == str(out / "drive") and (out / "drive").is_dir()
    assert f"resumed after {done_first}" in r.message
