"""The rig node over real DDS equals the offline actuator chain."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from coach_rig_ros.bags import read_bag, write_bag
from coach_rig_ros.graph import Graph, NodeSpec
from coach_rig_ros.rig.chain import ActuatorChain
from coach_rig_ros.rig.layout import load_layout
from coach_rig_ros.timehistory import TimeHistory

pytestmark = pytest.mark.ros


@pytest.mark.parametrize("mode", ["displacement", "pairwise"])
def test_rig_node_equals_offline_chain(tmp_path: Path, mode: str) -> None:
    layout = load_layout("10ch")
    rng = np.random.default_rng(3)
    n = 512 * 6
    t = np.arange(n) / 512.0
    drive = 0.01 * np.sin(2 * np.pi * 1.3 * t)[:, None] * rng.uniform(0.5, 1.5, 10)
    drive += 0.002 * rng.standard_normal((n, 10))
    drive[1000:1010, 0] = 0.2  # beyond the Z stroke: clipped and reported, never silent
    units = layout.drive_units(mode)
    drive[:, [i for i, u in enumerate(units) if u == "N"]] *= 1e5  # force commands [N]
    th = TimeHistory(layout.names, units, 512.0, drive)
    bag = write_bag(tmp_path / "drive", {"/rig/drive": th}, block_size=100)
    specs = [NodeSpec("recorder", ("--topics", "/rig/spindle", "--out", str(tmp_path / "out"))),
             NodeSpec("rig", ("--control", mode)),
             NodeSpec("replay", ("--bag", str(bag), "--rate", "0"))]
    with Graph(specs, echo=False) as g:
        codes = g.wait(nodes=["recorder", "replay"], timeout=120)
    assert codes == {"recorder": 0, "replay": 0}
    online = read_bag(tmp_path / "out")
    expected, report = ActuatorChain(layout, mode, 512.0).actuated(drive)
    assert not report.ok and report.violations[0].channel == "FL_Z"
    assert online.names == layout.names and online.units == units
    np.testing.assert_array_equal(online.data, expected)


def _call(node: Any, executor: Any, srv: type, name: str, request: object) -> Any:
    """One call of service ``name`` from ``node``, spun on ``executor``."""
    client = node.create_client(srv, name)
    assert client.wait_for_service(timeout_sec=30.0), name
    future = client.call_async(request)
    executor.spin_until_future_complete(future, timeout_sec=30.0)
    assert future.done(), name
    return future.result()


def test_an_empty_list_parameter_is_a_string_array() -> None:
    """``ros2 param get /iteration targets`` said "Byte values are: []" (rclpy types an empty
    list as bytes, which refuses channel names): an empty list parameter is an empty string
    array, read-only; one given on the command line keeps its value."""
    from rcl_interfaces.msg import ParameterType
    from rcl_interfaces.srv import DescribeParameters, GetParameters

    from tests.faults.live import live_node

    specs = [NodeSpec("iteration", ("--action", "true"), namespace="/empty"),
             NodeSpec("iteration", ("--action", "true", "--targets", "ACFNHZ", "ACFNVZ"),
                      namespace="/given")]
    with Graph(specs, echo=False), live_node("param_client") as (node, executor):
        for ns, want in (("/empty", []), ("/given", ["ACFNHZ", "ACFNVZ"])):
            got = _call(node, executor, GetParameters, f"{ns}/iteration/get_parameters",
                        GetParameters.Request(names=["targets"]))
            (value,) = got.values
            assert value.type == ParameterType.PARAMETER_STRING_ARRAY, (ns, value.type)
            assert list(value.string_array_value) == want
            (d,) = _call(node, executor, DescribeParameters,
                         f"{ns}/iteration/describe_parameters",
                         DescribeParameters.Request(names=["targets"])).descriptors
            assert d.read_only and d.type == ParameterType.PARAMETER_STRING_ARRAY


def test_a_parameter_set_on_a_running_node_is_refused_not_ignored(tmp_path: Path) -> None:
    """``ros2 param set /rig layout 11ch`` used to be accepted and ignored (the node reads its
    parameters once): every parameter is read-only, so the set is refused with the reason,
    over the node's real parameter services."""
    from rcl_interfaces.srv import DescribeParameters, SetParameters
    from rclpy.parameter import Parameter

    from tests.faults.live import live_node

    with Graph([NodeSpec("rig", ("--layout", "10ch"))], echo=False), \
            live_node("param_client") as (node, executor):
        described = _call(node, executor, DescribeParameters, "/rig/describe_parameters",
                          DescribeParameters.Request(names=["layout", "control"]))
        assert [d.read_only for d in described.descriptors] == [True, True]
        result = _call(node, executor, SetParameters, "/rig/set_parameters",
                       SetParameters.Request(parameters=[
                           Parameter("layout", value="11ch").to_parameter_msg()]))
        (r,) = result.results
        assert not r.successful and "read-only" in r.reason


def test_an_introspection_subscriber_does_not_open_the_gate() -> None:
    """``ros2 topic echo /rig/spindle`` (a hidden node, ``_ros2cli_<pid>``) running before the
    consumer used to receive the rig's held blocks, and the consumer started later got none:
    the gate waits for a subscriber of a node that is not hidden, which then gets every block."""
    from coach_rig_ros.blocks import Block
    from coach_rig_ros.nodes.common import BLOCK_QOS, ChannelBlock, block_to_ros
    from tests.faults.live import live_node, wait_matched

    layout = load_layout("10ch")
    n_blocks = 5
    with Graph([NodeSpec("rig", ())], echo=False), \
            live_node("_echo_like_ros2cli") as (echo, echo_ex):
        echoed: list[int] = []
        echo.create_subscription(ChannelBlock, "/rig/spindle",
                                 lambda m: echoed.append(int(m.seq)), BLOCK_QOS)
        pub = echo.create_publisher(ChannelBlock, "/rig/drive", BLOCK_QOS)
        wait_matched(pub, timeout=30.0)
        for k in range(n_blocks):
            pub.publish(block_to_ros(Block(k, 64 * k, 512.0, layout.names, ("m",) * 10,
                                           np.zeros((64, 10)), run_id="r",
                                           end_of_run=k == n_blocks - 1)))
        t_end = time.monotonic() + 4.0
        while time.monotonic() < t_end:
            echo_ex.spin_once(timeout_sec=0.1)
        assert echoed == [], "the hidden subscriber opened the gate"
        with live_node("consumer") as (node, ex):
            got: list[int] = []
            node.create_subscription(ChannelBlock, "/rig/spindle",
                                     lambda m: got.append(int(m.seq)), BLOCK_QOS)
            t_end = time.monotonic() + 30.0
            while len(got) < n_blocks and time.monotonic() < t_end:
                ex.spin_once(timeout_sec=0.05)
                echo_ex.spin_once(timeout_sec=0.0)
        assert got == list(range(n_blocks))
