"""The simulator node over real DDS (replay -> rig -> simulator -> recorder) equals the offline
``coach-rig simulate`` on the rig's output, to the last bit."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from coach_rig_ros.bags import read_bag, write_bag
from coach_rig_ros.cli import main
from coach_rig_ros.graph import Graph, NodeSpec
from coach_rig_ros.rig.chain import ActuatorChain
from coach_rig_ros.rig.layout import load_layout
from coach_rig_ros.timehistory import TimeHistory

pytestmark = pytest.mark.ros
MESH = "1.0"  # coarse test mesh (~3.7k dof) with 60 fixed-interface modes


@pytest.mark.parametrize("effect", ["", "mounts:scale=0.5,mount=all"])
def test_simulator_node_equals_offline(tmp_path: Path, effect: str) -> None:
    """Nominal, and extended by an effect (``--effects`` of the node, ``--effect`` of the CLI:
    e.g. the cause a diagnosis named) -- the same numbers to the last bit."""
    layout = load_layout("10ch")
    rng = np.random.default_rng(4)
    sos = signal.butter(2, [0.5, 15.0], btype="bandpass", fs=512.0, output="sos")
    x = signal.sosfiltfilt(sos, rng.standard_normal((512 * 4, 10)), axis=0)
    drive = TimeHistory(layout.names, ("m",) * 10, 512.0, x * 0.002 / x.std(axis=0))
    dbag = write_bag(tmp_path / "drive", {"/rig/drive": drive})
    model = ("--element-length", MESH, "--cb-modes", "60", "--cache-dir", str(tmp_path / "c"))
    specs = [NodeSpec("recorder", ("--topics", "/coach/sensors", "--out", str(tmp_path / "g"))),
             NodeSpec("simulator", (*model, *(("--effects", effect) if effect else ()))),
             NodeSpec("rig", ()),
             NodeSpec("replay", ("--bag", str(dbag), "--rate", "0"))]
    with Graph(specs, echo=False, startup_timeout=240) as g:
        codes = g.wait(nodes=["recorder", "replay"], timeout=300)
    assert codes == {"recorder": 0, "replay": 0}
    online = read_bag(tmp_path / "g")
    assert len(online.names) == 58

    actuated, _ = ActuatorChain(layout, "displacement", 512.0).actuated(drive.data)
    sbag = write_bag(tmp_path / "spindle", {"/rig/spindle": TimeHistory(
        layout.names, ("m",) * 10, 512.0, actuated)})
    def offline(out: str, *extra: str) -> TimeHistory:
        assert main(["simulate", "--spindle", str(sbag), "--out", str(tmp_path / out),
                     "--element-length", MESH, "--cb-modes", "60",
                     "--cache-dir", str(tmp_path / "c"), *extra]) == 0
        return read_bag(tmp_path / out)

    off = offline("off", *(("--effect", effect) if effect else ()))
    assert online.names == off.names and online.units == off.units
    np.testing.assert_array_equal(online.data, off.data)
    assert np.std(online.channel("ACFOHZ")) > 0.0 and np.isfinite(online.data).all()
    if effect:   # and the extension is really in the model: softer mounts move the powertrain
        nominal = offline("nominal")
        assert not np.array_equal(off.data, nominal.data)


def test_reset_in_the_middle_of_a_run_is_refused_and_between_runs_accepted(
        tmp_path: Path) -> None:
    """A reset mid-run used to answer success and then stop the node on the run's next block
    (``expected seq 0 of run ''``): now it is refused with the reason, the run goes on, and
    after the run's last block the same reset is done."""
    from coach_rig_msgs.msg import ChannelBlock
    from coach_rig_msgs.srv import Command

    from coach_rig_ros.blocks import Block
    from coach_rig_ros.nodes.common import BLOCK_QOS, block_to_ros
    from tests.faults.live import live_node, wait_matched

    layout = load_layout("10ch")
    model = ("--element-length", MESH, "--cb-modes", "60", "--cache-dir", str(tmp_path / "c"))
    with Graph([NodeSpec("simulator", model)], echo=False, startup_timeout=240) as g, \
            live_node("reset_client") as (node, executor):
        pub = node.create_publisher(ChannelBlock, "/rig/spindle", BLOCK_QOS)
        out: list[int] = []
        node.create_subscription(ChannelBlock, "/coach/sensors",
                                 lambda m: out.append(int(m.seq)), BLOCK_QOS)
        client = node.create_client(Command, "/simulator/command")
        assert client.wait_for_service(timeout_sec=60.0)
        wait_matched(pub, timeout=60.0)

        def block(seq: int, last: bool) -> None:
            pub.publish(block_to_ros(Block(seq, 256 * seq, 512.0, layout.names, ("m",) * 10,
                                           np.zeros((256, 10)), seq * 500_000_000, "r1", last)))

        def reset() -> Command.Response:
            future = client.call_async(Command.Request(command="reset", argument_json=""))
            executor.spin_until_future_complete(future, timeout_sec=120.0)
            assert future.done()
            return future.result()

        def simulated(seq: int) -> None:   # the simulator's output of block seq arrived
            t_end = time.monotonic() + 120.0
            while seq not in out and time.monotonic() < t_end:
                executor.spin_once(timeout_sec=0.1)
            assert seq in out, (out, g.output("simulator"))

        block(0, False)
        block(1, False)
        simulated(1)
        mid = reset()
        assert not mid.success and "reset refused: run 'r1' is in progress" in mid.message
        block(2, True)
        simulated(2)
        assert reset().success
        # one clock owner per graph: the replay; the simulator publishes none by default
        assert node.count_publishers("/clock") == 0
        assert g.returncodes()["simulator"] is None, g.output("simulator")
