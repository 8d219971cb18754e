"""Topic inspection that understands channels: ``coach-rig topics``, ``echo``, ``hz``."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, TextIO

import numpy as np

from coach_rig_ros import ros_env

ros_env.apply_defaults()

import rclpy  # noqa: E402
from coach_rig_msgs.msg import ChannelBlock  # noqa: E402
from rclpy.node import Node  # noqa: E402

from coach_rig_ros.nodes.common import BLOCK_QOS, ros_to_block  # noqa: E402

CHANNEL_BLOCK_TYPE = "coach_rig_msgs/msg/ChannelBlock"


class _Probe:
    def __init__(self) -> None:
        self.own = not rclpy.ok()
        if self.own:
            rclpy.init()
        self.node = Node(f"coach_rig_inspect_{int(time.time() * 1000) % 100000}")

    def spin_for(self, seconds: float, until: Callable[[], bool] | None = None) -> None:
        t_end = time.monotonic() + seconds
        while time.monotonic() < t_end and not (until and until()):
            rclpy.spin_once(self.node, timeout_sec=0.05)

    def close(self) -> None:
        self.node.destroy_node()
        if self.own:
            rclpy.shutdown()


DISCOVERY_S = 3.5
"""Discovery wait of ``topics``: a new participant finds an existing one either at once
(~0.1 s) or at that one's next periodic announcement (Fast DDS: every 3 s); measured on this
machine 0.1 s or 1.8-2.8 s, so 2.5 s missed a running node about one time in six."""


def topics(out: TextIO, duration: float = 2.0, discovery: float = DISCOVERY_S,
           ) -> list[dict[str, Any]]:
    """Topics with types, publisher/subscriber counts and measured rates (msg/s, samples/s),
    after ``discovery`` seconds of listening for the graph."""
    probe = _Probe()
    try:
        probe.spin_for(discovery)
        rows = []
        counters: dict[str, list[int]] = {}
        for name, types in sorted(probe.node.get_topic_names_and_types()):
            row = {"topic": name, "type": ",".join(types),
                   "publishers": probe.node.count_publishers(name),
                   "subscribers": probe.node.count_subscribers(name)}
            rows.append(row)
            if CHANNEL_BLOCK_TYPE in types and row["publishers"]:
                counters[name] = [0, 0]
                probe.node.create_subscription(
                    ChannelBlock, name,
                    lambda m, c=counters[name]: c.__setitem__(slice(0, 2),
                                                              [c[0] + 1, c[1] + m.samples]),
                    BLOCK_QOS)
        probe.spin_for(duration)
        for row in rows:
            c = counters.get(str(row["topic"]))
            row["msg_per_s"] = c[0] / duration if c else None
            row["samples_per_s"] = c[1] / duration if c else None
        out.write(f"{'topic':32s} {'type':36s} pub sub  msg/s  samples/s\n")
        for r in rows:
            rate = (f"{r['msg_per_s']:6.1f} {r['samples_per_s']:10.1f}"
                    if r["msg_per_s"] is not None else "")
            out.write(f"{r['topic']:32s} {r['type']:36s} {r['publishers']:3d} "
                      f"{r['subscribers']:3d} {rate}\n")
        return rows
    finally:
        probe.close()


def echo(topic: str, out: TextIO, channels: list[str] | None = None, count: int = 1,
         timeout: float = 10.0) -> int:
    """Print decoded blocks of ``topic``: per channel min/mean/max with units."""
    probe = _Probe()
    got = [0]
    failed = [False]

    def on_block(msg: ChannelBlock) -> None:
        b = ros_to_block(msg, f"topic {topic}")
        sel = channels if channels else list(b.names)
        missing = [c for c in sel if c not in b.names]
        if missing:
            out.write(f"{topic}: channels not on topic: {missing}\n")
            got[0] = count
            failed[0] = True
            return
        t = b.stamp_ns / 1e9
        out.write(f"{topic} run={b.run_id} seq={b.seq} first_sample={b.first_sample} "
                  f"samples={b.samples} rate={b.sample_rate:g} Hz t={t:.3f} s"
                  f"{' END' if b.end_of_run else ''}\n")
        for c in sel:
            x = b.data[:, b.names.index(c)]
            out.write(f"  {c:12s} [{b.units[b.names.index(c)]:5s}] first {x[0]: .6g}  "
                      f"min {x.min(): .6g}  mean {x.mean(): .6g}  max {x.max(): .6g}\n")
        got[0] += 1

    try:
        probe.node.create_subscription(ChannelBlock, topic, on_block, BLOCK_QOS)
        probe.spin_for(timeout, lambda: got[0] >= count)
        if got[0] == 0:
            out.write(f"{topic}: no message within {timeout:g} s\n")
            return 1
        return 1 if failed[0] else 0
    finally:
        probe.close()


def hz(topic: str, out: TextIO, duration: float = 5.0) -> dict[str, float]:
    """Message rate, sample rate (samples/s) and block-arrival jitter of a ChannelBlock topic."""
    probe = _Probe()
    arrivals: list[float] = []
    samples = [0]
    first_samples = [0]

    def on_block(msg: ChannelBlock) -> None:
        arrivals.append(time.monotonic())
        samples[0] += msg.samples
        if len(arrivals) == 1:
            first_samples[0] = msg.samples

    try:
        probe.node.create_subscription(ChannelBlock, topic, on_block, BLOCK_QOS)
        probe.spin_for(10.0, lambda: bool(arrivals))  # discovery: wait for the first block
        probe.spin_for(duration)
        if len(arrivals) < 2:
            out.write(f"{topic}: fewer than 2 messages in {duration:g} s\n")
            return {"msg_per_s": 0.0, "samples_per_s": 0.0, "jitter_s": float("nan")}
        span = arrivals[-1] - arrivals[0]
        d = np.diff(arrivals)
        res = {"msg_per_s": (len(arrivals) - 1) / span,
               "samples_per_s": (samples[0] - first_samples[0]) / span,
               "jitter_s": float(np.std(d))}
        out.write(f"{topic}: {res['msg_per_s']:.1f} msg/s, {res['samples_per_s']:.0f} samples/s, "
                  f"inter-arrival std {res['jitter_s'] * 1e3:.2f} ms\n")
        return res
    finally:
        probe.close()


class StatusFollower:
    """Calls ``on_status(msg)`` for every ``coach_rig_msgs/IterationStatus`` on ``topic``,
    from a background thread, while the ``with`` block runs (``coach-rig iterate --graph``
    drives its progress bar with it). The status QoS is latched: the last status published
    before the follower started is delivered too."""

    def __init__(self, topic: str, on_status: Callable[[Any], None]) -> None:
        import threading

        from coach_rig_msgs.msg import IterationStatus

        from coach_rig_ros.nodes.common import STATUS_QOS

        self.probe = _Probe()
        self.probe.node.create_subscription(IterationStatus, topic, on_status, STATUS_QOS)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True, name="status")

    def _spin(self) -> None:
        while not self._stop.is_set():
            rclpy.spin_once(self.probe.node, timeout_sec=0.1)

    def __enter__(self) -> StatusFollower:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.probe.close()
