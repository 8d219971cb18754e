"""A pool of ``worker`` nodes over DDS: map independent evaluations onto them.

``DDSPool(["/w1", "/w2"]).map(task, [args, ...])`` sends each run to an idle worker's
``<ns>/worker/evaluate`` service and returns the results in input order -- identical to running
:func:`coach_rig_ros.tasks.run_task` serially, since every run is a pure function of its
arguments. :meth:`DDSPool.submit` / :meth:`DDSPool.call` do the same for one run from any
thread (a thread pool of fits blocking on remote runs); :meth:`DDSPool.map` is built on them.

One dispatcher thread owns the ROS node: it hands queued runs to idle workers, spins, and
completes the runs' futures. A worker whose DDS liveliness lapses (killed, host gone: the
``<ns>/worker/alive`` lease) or that does not answer within ``timeout`` is dropped and its run
is put back at the head of the queue for another worker; only when no worker is left do the
queued runs fail (:class:`PoolError`). DDS does the distribution: workers may sit on other
hosts of the same ROS domain (discovery range SUBNET) -- file paths in task arguments (bags)
must then be valid on every host.
"""

from __future__ import annotations

import functools
import json
import threading
import time
from collections import deque
from collections.abc import Sequence
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Any

from coach_rig_ros import ros_env
from coach_rig_ros.errors import CoachRigError

ros_env.apply_defaults()

import rclpy  # noqa: E402
from coach_rig_msgs.srv import Command  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.event_handler import SubscriptionEventCallbacks  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from coach_rig_ros.nodes.worker import alive_qos  # noqa: E402


class PoolError(CoachRigError):
    """No worker left, or a run failed on a worker (its error is quoted)."""


@dataclass
class _Run:
    index: int
    task: str
    args_json: str
    result: Future[dict[str, Any]]


@dataclass
class _Worker:
    ns: str
    client: Any
    alive: bool = True
    busy: _Run | None = None
    future: Any = None
    started: float = 0.0
    done: list[int] = field(default_factory=list)


class DDSPool:
    """Workers by namespace; see the module docstring."""

    def __init__(self, namespaces: Sequence[str], timeout: float = 600.0,
                 discover_timeout: float = 60.0, lease_s: float = 2.0) -> None:
        if not namespaces:
            raise PoolError("a pool needs at least one worker namespace")
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = Node(f"coach_rig_pool_{int(time.time() * 1e3) % 10**6}",
                         context=self.context)
        self.timeout = timeout
        self.log: list[str] = []
        self.workers = []
        for ns in namespaces:
            base = f"{ns.rstrip('/')}/worker"
            w = _Worker(ns, self.node.create_client(Command, f"{base}/evaluate"))
            self.node.create_subscription(
                String, f"{base}/alive", lambda _m: None, alive_qos(lease_s),
                event_callbacks=SubscriptionEventCallbacks(liveliness=functools.partial(
                    self._liveliness, w)))
            self.workers.append(w)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._queue: deque[_Run] = deque()
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._closing = False
        self._submitted = 0
        t_end = time.monotonic() + discover_timeout
        while not all(w.client.service_is_ready() for w in self.workers):
            if time.monotonic() > t_end:
                missing = [w.ns for w in self.workers if not w.client.service_is_ready()]
                self._shutdown()
                raise PoolError(f"workers not found after {discover_timeout:g} s: {missing}")
            self.executor.spin_once(timeout_sec=0.1)
        self._thread = threading.Thread(target=self._dispatch, name="dds-pool", daemon=True)
        self._thread.start()

    # --------------------------------------------------------------------- public API

    def submit(self, task: str, args: dict[str, Any]) -> Future[dict[str, Any]]:
        """Queue one run; its future holds the task's result (or :class:`PoolError`)."""
        fut: Future[dict[str, Any]] = Future()
        with self._lock:
            if self._closing:
                raise PoolError("pool is closed")
            run = _Run(self._submitted, task, json.dumps(args), fut)
            self._submitted += 1
            self._queue.append(run)
        self._wake.set()
        return fut

    def call(self, task: str, args: dict[str, Any]) -> dict[str, Any]:
        """Run ``task`` on some worker and wait for its result (thread-safe)."""
        return self.submit(task, args).result()

    def map(self, task: str, args_list: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
        """Run ``task`` on every argument set; results in input order (module docstring)."""
        futures = [self.submit(task, a) for a in args_list]
        return [f.result() for f in futures]

    # --------------------------------------------------------------------- dispatcher

    def _liveliness(self, w: _Worker, info: Any) -> None:
        if info.alive_count == 0 and info.not_alive_count > 0 and w.alive:
            w.alive = False
            self.log.append(f"worker {w.ns}: liveliness lost")

    def _requeue(self, w: _Worker, why: str) -> None:
        run = w.busy
        assert run is not None
        with self._lock:
            self._queue.appendleft(run)
        self.log.append(f"run {run.index} reassigned (worker {w.ns} {why})")
        w.busy, w.future = None, None

    def _dispatch(self) -> None:
        while True:
            with self._lock:
                if self._closing:
                    break
            for w in self.workers:
                if w.busy is not None and not w.alive:
                    self._requeue(w, "lost")
                elif w.busy is not None and time.monotonic() - w.started > self.timeout:
                    w.alive = False
                    self._requeue(w, f"timed out after {self.timeout:g} s")
            live = [w for w in self.workers if w.alive]
            if not live:
                self._fail_queued(PoolError(f"no worker left ({'; '.join(self.log)})"))
            for w in live:
                if w.busy is None:
                    with self._lock:
                        run = self._queue.popleft() if self._queue else None
                    if run is not None:
                        req = Command.Request(command=run.task, argument_json=run.args_json)
                        w.busy, w.future = run, w.client.call_async(req)
                        w.started = time.monotonic()
            if any(w.busy is not None for w in live):
                self.executor.spin_once(timeout_sec=0.05)
            else:
                self._wake.wait(0.05)
                self._wake.clear()
                self.executor.spin_once(timeout_sec=0.0)
            for w in live:
                if w.future is not None and w.future.done():
                    resp, run = w.future.result(), w.busy
                    assert run is not None
                    w.busy, w.future = None, None
                    w.done.append(run.index)
                    if resp.success:
                        run.result.set_result(json.loads(resp.result_json))
                    else:
                        run.result.set_exception(PoolError(
                            f"run {run.index} ({run.task}) failed on worker {w.ns}: "
                            f"{resp.message}"))
        self._fail_queued(PoolError("pool closed"))

    def _fail_queued(self, exc: PoolError) -> None:
        with self._lock:
            runs = list(self._queue)
            self._queue.clear()
        runs += [w.busy for w in self.workers if w.busy is not None]
        for w in self.workers:
            w.busy, w.future = None, None
        for r in runs:
            if not r.result.done():
                r.result.set_exception(exc)

    # --------------------------------------------------------------------- lifetime

    def _shutdown(self) -> None:
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        self.executor.shutdown(timeout_sec=1.0)
        if self.context.ok():
            rclpy.shutdown(context=self.context)

    def close(self) -> None:
        """Stop the dispatcher (queued runs fail with :class:`PoolError`) and leave DDS."""
        with self._lock:
            if self._closing:
                return
            self._closing = True
        self._wake.set()
        self._thread.join(timeout=10.0)
        self._shutdown()

    def __enter__(self) -> DDSPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
