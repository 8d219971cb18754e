"""A pool of ``worker`` nodes over DDS: map independent evaluations onto them.

``DDSPool(["/w1", "/w2"]).map(task, [args, ...])`` sends each run to an idle worker's
``<ns>/worker/evaluate`` service and returns the results in input order -- identical to running
:func:`coach_rig_ros.tasks.run_task` serially, since every run is a pure function of its
arguments. A worker whose DDS liveliness lapses (killed, host gone: the ``<ns>/worker/alive``
lease) or that does not answer within ``timeout`` is dropped and its run is reassigned to
another worker; only when no worker is left does the map fail. DDS does the distribution:
workers may sit on other hosts of the same ROS domain (discovery range SUBNET).
"""

from __future__ import annotations

import json
import time
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from coach_rig_ros import ros_env
from coach_rig_ros.errors import CoachRigError

ros_env.apply_defaults()

import rclpy  # noqa: E402
from coach_rig_msgs.srv import Command  # noqa: E402
from rclpy.event_handler import SubscriptionEventCallbacks  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from coach_rig_ros.nodes.worker import alive_qos  # noqa: E402


class PoolError(CoachRigError):
    """No worker left, or a run failed on a worker (its error is quoted)."""


@dataclass
class _Worker:
    ns: str
    client: Any
    alive: bool = True
    busy: int | None = None  # index of the run it is doing
    future: Any = None
    started: float = 0.0
    done: list[int] = field(default_factory=list)


class DDSPool:
    """Workers by namespace; see the module docstring."""

    def __init__(self, namespaces: Sequence[str], timeout: float = 600.0,
                 discover_timeout: float = 60.0, lease_s: float = 2.0) -> None:
        if not namespaces:
            raise PoolError("a pool needs at least one worker namespace")
        self.own_context = not rclpy.ok()
        if self.own_context:
            rclpy.init()
        self.node = Node(f"coach_rig_pool_{int(time.time() * 1e3) % 10**6}")
        self.timeout = timeout
        self.log: list[str] = []
        self.workers = []
        for ns in namespaces:
            base = f"{ns.rstrip('/')}/worker"
            w = _Worker(ns, self.node.create_client(Command, f"{base}/evaluate"))
            self.node.create_subscription(
                String, f"{base}/alive", lambda _m: None, alive_qos(lease_s),
                event_callbacks=SubscriptionEventCallbacks(
                    liveliness=lambda info, w=w: self._liveliness(w, info)))
            self.workers.append(w)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        t_end = time.monotonic() + discover_timeout
        while not all(w.client.service_is_ready() for w in self.workers):
            if time.monotonic() > t_end:
                missing = [w.ns for w in self.workers if not w.client.service_is_ready()]
                self.close()
                raise PoolError(f"workers not found after {discover_timeout:g} s: {missing}")
            self.executor.spin_once(timeout_sec=0.1)

    def _liveliness(self, w: _Worker, info: Any) -> None:
        if info.alive_count == 0 and info.not_alive_count > 0 and w.alive:
            w.alive = False
            self.log.append(f"worker {w.ns}: liveliness lost")

    def map(self, task: str, args_list: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
        """Run ``task`` on every argument set; results in input order (module docstring)."""
        pending = deque(range(len(args_list)))
        results: list[dict[str, Any] | None] = [None] * len(args_list)
        remaining = len(args_list)
        while remaining:
            for w in self.workers:
                if w.busy is not None and not w.alive:
                    pending.appendleft(w.busy)
                    self.log.append(f"run {w.busy} reassigned (worker {w.ns} lost)")
                    w.busy, w.future = None, None
                if w.busy is not None and time.monotonic() - w.started > self.timeout:
                    w.alive = False
                    pending.appendleft(w.busy)
                    self.log.append(f"run {w.busy} reassigned (worker {w.ns} timed out after "
                                    f"{self.timeout:g} s)")
                    w.busy, w.future = None, None
            live = [w for w in self.workers if w.alive]
            if not live:
                raise PoolError(f"no worker left ({'; '.join(self.log)})")
            for w in live:
                if w.busy is None and pending:
                    i = pending.popleft()
                    req = Command.Request(command=task, argument_json=json.dumps(args_list[i]))
                    w.busy, w.future, w.started = i, w.client.call_async(req), time.monotonic()
            self.executor.spin_once(timeout_sec=0.05)
            for w in live:
                if w.future is not None and w.future.done():
                    resp = w.future.result()
                    i = w.busy
                    w.busy, w.future = None, None
                    if not resp.success:
                        raise PoolError(f"run {i} failed on worker {w.ns}: {resp.message}")
                    results[i] = json.loads(resp.result_json)
                    w.done.append(i)
                    remaining -= 1
        return [r for r in results if r is not None]

    def close(self) -> None:
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        if self.own_context and rclpy.ok():
            rclpy.shutdown()

    def __enter__(self) -> DDSPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
