"""Drive iteration over real DDS (iteration node -> rig node -> back) equals the offline job.

The plant here is the rig alone (servo + limits): the iteration finds the drive whose actuated
displacement reproduces a target displacement -- the servo-compensation iteration a test lab
runs on actuator feedback. The vehicle simulator joins the same chain once it exists.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from coach_rig_ros.bags import read_bag, write_bag
from coach_rig_ros.graph import Graph, NodeSpec
from coach_rig_ros.iteration.job import load_iteration_config, run_job
from coach_rig_ros.rig.chain import ActuatorChain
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


def test_graph_iteration_equals_offline(tmp_path: Path) -> None:
    layout = load_layout("10ch")
    target = _target()
    cfg = load_iteration_config(None, OVERRIDES)

    def offline_plant(drive: np.ndarray) -> np.ndarray:
        return ActuatorChain(layout, "displacement", 512.0).actuated(drive)[0]

    off = run_job(offline_plant, target, cfg, tmp_path / "offline", layout.names,
                  layout.drive_units("displacement"))
    means = [r.mean_tddi for r in off.result.history.records]
    print("offline mean TDDI per iteration:", means)
    assert means[-1] < means[0] < 0.5  # the iteration improves on u0 = J w

    bag = write_bag(tmp_path / "target", {"/measured/sensors": target})
    specs = [NodeSpec("rig", ()),
             NodeSpec("iteration", ("--out-dir", str(tmp_path / "graph"),
                                    "--response-topic", "/rig/spindle",
                                    "--config-overrides", json.dumps(OVERRIDES),
                                    "--lockstep-ack", "true")),
             NodeSpec("replay", ("--bag", str(bag), "--rate", "0", "--lockstep", "true"))]
    with Graph(specs, echo=False) as g:
        codes = g.wait(nodes=["iteration", "replay"], timeout=300)
    assert codes == {"iteration": 0, "replay": 0}
    online = read_bag(tmp_path / "graph" / "drive")
    offline = read_bag(tmp_path / "offline" / "drive")
    np.testing.assert_allclose(online.data, offline.data, rtol=1e-9,
                               atol=1e-9 * np.abs(offline.data).max())
    hist = json.loads((tmp_path / "graph" / "iteration.json").read_text())
    assert [r["mean_tddi"] for r in hist["history"]["records"]] == pytest.approx(means,
                                                                                rel=1e-9)
    assert (tmp_path / "graph" / "convergence.png").stat().st_size > 1000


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
                NodeSpec("iteration", ("--out-dir", str(out), "--response-topic",
                                       "/rig/spindle", "--config-overrides",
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
