"""A real rclpy node in the test process (own context), for injecting faults into a live graph.

Create it after the :class:`~coach_rig_ros.graph.Graph` (which puts its DDS settings — domain,
localhost discovery range — into this process's environment)."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any


@contextmanager
def live_node(name: str) -> Iterator[tuple[Any, Any]]:
    """``(node, executor)`` of a node in a private rclpy context, shut down on exit."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node(name, context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    try:
        yield node, executor
    finally:
        executor.remove_node(node)
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def wait_matched(pub: Any, timeout: float = 8.0, settle: float = 0.5) -> None:
    """Until ``pub`` has a subscriber, then ``settle`` s for the reader side to match too."""
    t_end = time.monotonic() + timeout
    while pub.get_subscription_count() < 1:
        if time.monotonic() > t_end:
            raise AssertionError(f"no subscriber on {pub.topic_name} after {timeout} s")
        time.sleep(0.05)
    time.sleep(settle)
