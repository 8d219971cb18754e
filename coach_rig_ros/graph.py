"""Launch-free startup of a set of nodes (``coach-rig up`` and the Python API).

Two modes:

* ``processes`` (default): every node is its own OS process (``python -m
  coach_rig_ros.nodes.<node>``), talking over real DDS. Output of each node is prefixed with its
  name; a node that exits with an error has its last output lines shown in the raised
  :class:`GraphError`.
* ``threads``: all nodes in this process, each in its own thread with its own executor (one
  rclpy context), for quick interactive use.

``Graph.start()`` returns once every node is up (its DDS endpoints exist),
``Graph.wait()`` waits for nodes that finish by themselves, ``Graph.stop()`` (also on context
exit, Ctrl-C and SIGTERM) sends SIGINT, then SIGTERM, then SIGKILL after timeouts, so no orphan
process is left.
"""

from __future__ import annotations

import collections
import contextlib
import importlib
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

from coach_rig_ros import ros_env
from coach_rig_ros.errors import CoachRigError

NODE_MODULES = {
    "replay": "coach_rig_ros.nodes.replay",
    "recorder": "coach_rig_ros.nodes.recorder",
    "analyzer": "coach_rig_ros.nodes.analyzer",
    "rig": "coach_rig_ros.nodes.rig",
    "iteration": "coach_rig_ros.nodes.iteration",
    "simulator": "coach_rig_ros.nodes.simulator",
    "worker": "coach_rig_ros.nodes.worker",
}
SOURCE_ROOT = Path(__file__).resolve().parent.parent
READY_PREFIX = "READY "  # printed by nodes.common.node_main once a node's endpoints exist


class GraphError(CoachRigError):
    """A node failed to start, died or did not become discoverable."""


@dataclass(frozen=True)
class NodeSpec:
    """One node to start: kind (``replay``, ...), CLI options, namespace, expected ROS name."""

    kind: str
    args: tuple[str, ...] = ()
    namespace: str = ""
    name: str = ""

    @property
    def ros_name(self) -> str:
        return self.name or self.kind

    @property
    def label(self) -> str:
        return f"{self.namespace.rstrip('/')}/{self.ros_name}" if self.namespace else \
            self.ros_name


@dataclass
class _Proc:
    spec: NodeSpec
    popen: subprocess.Popen[str]
    tail: collections.deque[str] = field(default_factory=lambda: collections.deque(maxlen=40))
    reader: threading.Thread | None = None
    ready: threading.Event = field(default_factory=threading.Event)


class Graph:
    """A running set of nodes; use as a context manager."""

    def __init__(self, specs: list[NodeSpec], mode: str = "processes",
                 domain_id: int | None = None, echo: bool = True,
                 startup_timeout: float = 30.0, stop_timeout: float = 5.0) -> None:
        for s in specs:
            if s.kind not in NODE_MODULES:
                raise GraphError(f"unknown node kind {s.kind!r}; known: "
                                 f"{', '.join(sorted(NODE_MODULES))}")
        if mode not in ("processes", "threads"):
            raise GraphError(f"mode must be 'processes' or 'threads', got {mode!r}")
        self.specs = specs
        self.mode = mode
        self.echo = echo
        self.startup_timeout = startup_timeout
        self.stop_timeout = stop_timeout
        self.env = dict(os.environ)
        ros_env.apply_defaults(self.env, domain_id)
        ros_env.apply_defaults(os.environ, domain_id)
        self._procs: list[_Proc] = []
        self._threads: list[tuple[NodeSpec, Any, threading.Thread]] = []
        self._errors: dict[str, str] = {}

    # ------------------------------------------------------------------ lifecycle
    def __enter__(self) -> Graph:
        try:
            self.start()
        except BaseException:
            self.stop()  # __exit__ does not run when __enter__ raises: no orphan nodes
            raise
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.stop()

    def start(self) -> Graph:
        if self.mode == "processes":
            for s in self.specs:
                self._spawn(s)
        else:
            self._start_threads()
        self.wait_discoverable()
        return self

    def _spawn(self, spec: NodeSpec) -> None:
        cmd = [sys.executable, "-m", NODE_MODULES[spec.kind], *spec.args]
        ros = []
        if spec.namespace:
            ros += ["-r", f"__ns:={spec.namespace}"]
        if spec.name:
            ros += ["-r", f"__node:={spec.name}"]
        if ros:
            cmd += ["--ros-args", *ros]
        env = dict(self.env)
        if (SOURCE_ROOT / "setup.py").is_file():  # running from a checkout: children use it too
            env["PYTHONPATH"] = os.pathsep.join(
                [str(SOURCE_ROOT), *filter(None, [env.get("PYTHONPATH")])])
        env["PYTHONUNBUFFERED"] = "1"
        # the ROS wheels' bootstrapper re-execs python once per venv; let the child redo it
        env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)
        popen = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE,
                                 stderr=subprocess.STDOUT, text=True, bufsize=1,
                                 start_new_session=True)
        proc = _Proc(spec, popen)
        proc.reader = threading.Thread(target=self._pump, args=(proc,), daemon=True)
        proc.reader.start()
        self._procs.append(proc)

    def _pump(self, proc: _Proc) -> None:
        assert proc.popen.stdout is not None
        for line in proc.popen.stdout:
            if line.startswith(READY_PREFIX):
                proc.ready.set()
                continue
            proc.tail.append(line.rstrip())
            if self.echo:
                print(f"[{proc.spec.label}] {line.rstrip()}", flush=True)

    def _start_threads(self) -> None:
        import rclpy

        from coach_rig_ros.nodes.common import parse_cli

        if not rclpy.ok():
            rclpy.init()
        for spec in self.specs:
            mod = importlib.import_module(NODE_MODULES[spec.kind])
            overrides, _ros_args = parse_cli(spec.kind, "", mod.PARAMS, list(spec.args))
            node = mod.NODE_CLASS(overrides, namespace=spec.namespace)

            def target(spec: NodeSpec = spec, node: Any = node) -> None:
                try:
                    node.run()
                except Exception as exc:
                    self._errors[spec.label] = f"{type(exc).__name__}: {exc}"

            t = threading.Thread(target=target, name=spec.label, daemon=True)
            t.start()
            self._threads.append((spec, node, t))

    def wait_discoverable(self) -> None:
        """Block until every node is up with its DDS endpoints created (or raise, showing why).

        Processes report ``READY <name>`` on stdout once their publishers, subscriptions and
        services exist (``nodes.common.node_main``); in-process nodes are ready when
        constructed. Matching between nodes is then checked by the nodes themselves (replay
        waits for its subscribers, lock-step consumers acknowledge every block).
        """
        t_end = time.monotonic() + self.startup_timeout
        while True:
            self.check()
            missing = [p.spec.label for p in self._procs if not p.ready.is_set()]
            if not missing:
                return
            if time.monotonic() > t_end:
                raise GraphError(f"nodes not up after {self.startup_timeout:.0f} s: "
                                 f"{', '.join(missing)}")
            time.sleep(0.05)

    def check(self) -> None:
        """Raise :class:`GraphError` if a node died with an error."""
        for p in self._procs:
            code = p.popen.poll()
            if code not in (None, 0):
                if p.reader is not None:
                    p.reader.join(timeout=2.0)
                raise GraphError(f"node {p.spec.label} exited with code {code}:\n  " +
                                 "\n  ".join(list(p.tail)[-15:]))
        if self._errors:
            raise GraphError("; ".join(f"node {k}: {v}" for k, v in self._errors.items()))

    def wait(self, nodes: list[str] | None = None, timeout: float | None = None) -> dict[str, int]:
        """Wait until the given nodes (labels; default all) have exited; returns exit codes.

        Polls every node while waiting, so a peer that dies with an error is reported at once
        (:class:`GraphError`) instead of the wait blocking on a node that can no longer finish.
        """
        t_end = None if timeout is None else time.monotonic() + timeout
        targets = [p for p in self._procs if nodes is None or p.spec.label in nodes]
        threads = [(s, n, t) for s, n, t in self._threads if nodes is None or s.label in nodes]
        while True:
            self.check()
            if all(p.popen.poll() is not None for p in targets) and \
                    all(not t.is_alive() for _s, _n, t in threads):
                break
            if t_end is not None and time.monotonic() > t_end:
                running = [p.spec.label for p in targets if p.popen.poll() is None]
                running += [s.label for s, _n, t in threads if t.is_alive()]
                raise GraphError(f"nodes {', '.join(running)} still running after {timeout} s")
            time.sleep(0.1)
        codes: dict[str, int] = {}
        for p in targets:
            codes[p.spec.label] = int(p.popen.returncode)
            if p.reader is not None:
                p.reader.join(timeout=2.0)
        for spec, node, _t in threads:
            codes[spec.label] = node.exit_code
        return codes

    def output(self, label: str) -> list[str]:
        """The last lines a node process printed (for error reports and tests)."""
        for p in self._procs:
            if p.spec.label == label:
                if p.popen.poll() is not None and p.reader is not None:
                    p.reader.join(timeout=2.0)
                return list(p.tail)
        raise GraphError(f"no node {label!r} in this graph")

    def returncodes(self) -> dict[str, int | None]:
        return {p.spec.label: p.popen.poll() for p in self._procs}

    def pids(self) -> dict[str, int]:
        return {p.spec.label: p.popen.pid for p in self._procs}

    def stop(self) -> None:
        """Stop every node: SIGINT, then SIGTERM, then SIGKILL (each after stop_timeout)."""
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            alive = [p for p in self._procs if p.popen.poll() is None]
            if not alive:
                break
            for p in alive:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.popen.pid, sig)
            t_end = time.monotonic() + self.stop_timeout
            while time.monotonic() < t_end and any(p.popen.poll() is None for p in alive):
                time.sleep(0.05)
        for p in self._procs:
            if p.popen.poll() is None:
                p.popen.wait()
            if p.reader is not None:
                p.reader.join(timeout=2.0)
        for _spec, node, t in self._threads:
            node.done.set()
            t.join(timeout=self.stop_timeout)
            node.destroy_node()
        self._threads.clear()


def iteration_specs(target_bag: str | Path, out_dir: str | Path, config_overrides: str, *,
                    layout: str = "10ch", control: str = "displacement",
                    plant: str = "vehicle", simulator_args: tuple[str, ...] = (),
                    config: str | None = None, targets: Sequence[str] = ()) -> list[NodeSpec]:
    """The drive-iteration graph of ``coach-rig iterate --graph`` (thesis 2.9,
    docs/architecture.md §4).

    ``replay`` plays the target bag once, lock-step, to the ``iteration`` node (and the
    ``analyzer``); the iteration node plays every drive through ``rig`` (and ``simulator`` for
    the vehicle plant: ``/rig/drive -> rig -> /rig/spindle -> simulator -> /coach/sensors``),
    checkpointing in ``out_dir``, and at the end publishes the final drive's response on
    ``/iteration/response``, which the ``analyzer`` correlates against the targets into
    ``out_dir/report``. ``config_overrides`` is the iteration config's JSON overrides.
    """
    rig = ("--layout", layout, "--control", control)
    specs = [NodeSpec("rig", rig)]
    if plant == "vehicle":
        specs.append(NodeSpec("simulator", (*simulator_args, "--rig-layout", layout)))
    elif plant != "rig":
        raise GraphError(f"plant must be 'vehicle' or 'rig', got {plant!r}")
    specs += [
        NodeSpec("iteration", (
            "--out-dir", str(out_dir),
            "--response-topic", "/rig/spindle" if plant == "rig" else "/coach/sensors", *rig,
            "--plant", plant, *(("--targets", *targets) if targets else ()),
            "--config-overrides", config_overrides, "--lockstep-ack", "true",
            "--result-topic", "/iteration/response",
            *(("--config", config) if config else ()))),
        NodeSpec("analyzer", ("--simulated-topic", "/iteration/response", "--out-dir",
                              str(Path(out_dir) / "report"), "--lockstep-ack", "true")),
        NodeSpec("replay", ("--bag", str(target_bag), "--rate", "0", "--lockstep", "true",
                            "--min-subscribers", "2", "--ack-consumers", "2"))]
    return specs
