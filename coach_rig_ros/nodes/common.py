"""What every node shares: QoS profiles, parameter declaration, message conversion, ``main``.

Nodes are thin shells: they convert messages <-> :class:`~coach_rig_ros.blocks.Block` and
parameters <-> config objects and call the core. A node's parameters are declared once, as a
tuple of :class:`Param`; the same list generates its command-line options (``--help``), its
ROS parameter descriptors and its documentation.
"""

from __future__ import annotations

import argparse
import array
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from coach_rig_ros import ros_env
from coach_rig_ros.blocks import Block, BlockAssembler, BlockError
from coach_rig_ros.errors import ExitCode

ros_env.apply_defaults()

import rclpy  # noqa: E402
from coach_rig_msgs.msg import BlockAck, ChannelBlock  # noqa: E402
from rcl_interfaces.msg import ParameterDescriptor  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import (  # noqa: E402
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

#: Sample blocks: reliable, deep enough that a whole run is never dropped by a slow reader.
BLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=4000,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
#: Acknowledgements and commands: reliable, small.
CONTROL_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
#: Status and reports: latched, so a late subscriber sees the latest.
STATUS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)


@dataclass(frozen=True)
class Param:
    """A node parameter: name, default (its type is the parameter's type), description."""

    name: str
    default: Any
    description: str

    @property
    def cli(self) -> str:
        return "--" + self.name.replace("_", "-")


def declare(node: Node, params: Sequence[Param]) -> dict[str, Any]:
    """Declare ``params`` with descriptors on ``node``; returns their current values.

    Every parameter is **read-only**: a node reads its parameters once, when it starts (they
    shape its publishers, its model, its run), so a ``ros2 param set`` on a running node is
    refused ("Trying to set a read-only parameter") instead of being accepted and ignored.
    Set them at start-up (``--name value`` or ``--ros-args -p name:=value``).

    An empty list default is a **string array** (every list parameter here names channels or
    topics): rclpy would infer a byte array from ``[]`` (``ros2 param get`` then says "Byte
    values are: []" and a list of names is refused), and ``[""]`` shows a phantom empty entry.
    So it is declared with its type, set to ``[]`` unless the command line gave a value, and
    then made read-only."""
    values = {}
    for p in params:
        if isinstance(p.default, list | tuple) and not p.default:
            _declare_empty_string_array(node, p)
        else:
            node.declare_parameter(p.name, p.default, ParameterDescriptor(
                description=p.description, read_only=True))
        values[p.name] = node.get_parameter(p.name).value
    return values


def _declare_empty_string_array(node: Node, p: Param) -> None:
    from rclpy.exceptions import ParameterUninitializedException
    from rclpy.parameter import Parameter

    kind = Parameter.Type.STRING_ARRAY
    node.declare_parameter(p.name, kind, ParameterDescriptor(description=p.description))
    try:
        node.get_parameter(p.name)
    except ParameterUninitializedException:   # no override on the command line
        node.set_parameters([Parameter(p.name, kind, [])])
    node.set_descriptor(p.name, ParameterDescriptor(description=p.description, read_only=True,
                                                    type=kind.value))


def parse_cli(prog: str, description: str, params: Sequence[Param],
               argv: Sequence[str]) -> tuple[dict[str, Any], list[str]]:
    """Split ``argv`` into our options (-> parameter overrides) and ``--ros-args ...``."""
    argv = list(argv)
    ros_args: list[str] = []
    if "--ros-args" in argv:
        k = argv.index("--ros-args")
        argv, ros_args = argv[:k], argv[k:]
    parser = argparse.ArgumentParser(
        prog=prog, description=description,
        epilog="ROS arguments may follow --ros-args (e.g. -p name:=value, -r from:=to, "
               "-r __ns:=/worker1).")
    for p in params:
        kw: dict[str, Any] = {"dest": p.name, "default": None,
                              "help": f"{p.description} (default: {p.default!r})"}
        if isinstance(p.default, bool):
            parser.add_argument(p.cli, **kw, type=_bool, metavar="BOOL")
        elif isinstance(p.default, list | tuple):
            parser.add_argument(p.cli, **kw, nargs="*")
        else:
            parser.add_argument(p.cli, **kw, type=type(p.default))
    ns = parser.parse_args(argv)
    overrides = {k: v for k, v in vars(ns).items() if v is not None}
    return overrides, ros_args


def _bool(text: str) -> bool:
    t = text.strip().lower()
    if t in ("1", "true", "yes", "on"):
        return True
    if t in ("0", "false", "no", "off"):
        return False
    raise argparse.ArgumentTypeError(f"expected true/false, got {text!r}")


class ShellNode(Node):
    """Base class: a node that may finish by itself (``finish``) with an exit code."""

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.done = threading.Event()
        self.exit_code = 0
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self)
        self.gates: list[GatedPublisher] = []

    def spin_once(self, timeout: float = 0.1) -> None:
        """Process pending callbacks of this node (its own executor, thread-safe per node),
        then let held messages of its gated publishers go out."""
        self._executor.spin_once(timeout_sec=timeout)
        for gate in self.gates:
            gate.flush()

    def destroy_node(self) -> None:
        self._executor.remove_node(self)
        self._executor.shutdown(timeout_sec=1.0)
        super().destroy_node()

    def finish(self, code: int = ExitCode.OK, message: str = "") -> None:
        if message:
            (self.get_logger().error if code else self.get_logger().info)(message)
        self.exit_code = code
        self.done.set()

    def run(self) -> None:
        """Work done after construction, in the main thread (default: just spin)."""
        while self.context.ok() and not self.done.is_set():
            self.spin_once(0.1)


class GatedPublisher:
    """Publisher that holds messages until ``min_subscribers`` subscriptions are matched.

    A volatile reliable writer delivers (and retransmits) what it writes to the readers it has
    matched -- but discovery is not symmetric in time: a reader that has not yet matched the
    writer drops what arrives before it does. Nodes in the middle of a chain (rig, simulator)
    may get input before their downstream peer is up, so their outputs wait here, in order,
    until the writer sees the subscribers -- of nodes that are not hidden (:meth:`consumers`:
    an introspection tool listening in is not the consumer) -- and a settle time
    (``settle_s``, for the reader side to match too) has passed; then they go out.
    """

    def __init__(self, node: ShellNode, msg_type: Any, topic: str, qos: QoSProfile,
                 min_subscribers: int = 1, settle_s: float = 0.5) -> None:
        self.node = node
        self.pub = node.create_publisher(msg_type, topic, qos)
        self.min_subscribers = min_subscribers
        self.settle_s = settle_s
        self.matched_at: float | None = None
        self.queue: list[Any] = []
        node.gates.append(self)  # flushed after every spin of the node

    def consumers(self) -> int:
        """Subscriptions on the topic by nodes that are not hidden: a name beginning with
        ``_`` is ROS's convention for introspection nodes (``ros2 topic echo`` runs as
        ``_ros2cli_<pid>``), which must not open the gate for the consumer the graph has."""
        infos = self.node.get_subscriptions_info_by_topic(self.pub.topic_name)
        return sum(1 for i in infos if not i.node_name.startswith("_"))

    def publish(self, msg: Any) -> None:
        self.queue.append(msg)
        self.flush()

    def flush(self) -> None:
        if self.pub.get_subscription_count() < self.min_subscribers:
            self.matched_at = None
            return
        if self.matched_at is None:
            if self.consumers() < self.min_subscribers:
                return
            self.matched_at = time.monotonic()
        if self.queue and time.monotonic() - self.matched_at >= self.settle_s:
            for m in self.queue:
                self.pub.publish(m)
            self.queue.clear()


#: How long a matched peer must stay absent from the DDS graph before it counts as gone [s].
#: The graph cache is eventually consistent: a ghost participant of an earlier graph (still
#: within its lease) expiring while the live peer's entry has not arrived yet reads as a count
#: of zero for a moment, so one reading of zero is not a death.
LOSS_GRACE_S = 3.0


class Absence:
    """How long each watched peer has been continuously absent (monotonic clock)."""

    def __init__(self) -> None:
        self.since: dict[Any, float] = {}

    def longer_than(self, key: Any, present: bool, grace_s: float) -> bool:
        """Record one observation of ``key``; True once it has been absent for > ``grace_s``."""
        if present:
            self.since.pop(key, None)
            return False
        now = time.monotonic()
        return now - self.since.setdefault(key, now) > grace_s


class StreamWatch:
    """Liveliness of incoming block streams: a run that stops arriving is an error, not a hang.

    Checked once per second by a timer on ``node``: for every stream that has started but not
    ended, (a) no publisher left on its topic for ``LOSS_GRACE_S`` and no block meanwhile ->
    the producer died; (b) no block for
    ``stall_timeout`` seconds -> stalled; and for a stream that has not started, (c) no first
    block within ``start_timeout`` seconds of the watch starting (0 = wait for ever). Each
    calls ``node.finish(ExitCode.STREAM_LOST, message)`` naming the topic and the last ``seq``
    received.
    """

    def __init__(self, node: ShellNode, assemblers: dict[str, Any], stall_timeout: float,
                 start_timeout: float = 0.0) -> None:
        self.node = node
        self.assemblers = assemblers  # topic -> BlockAssembler
        self.stall_timeout = stall_timeout
        self.start_timeout = start_timeout
        self.started = time.monotonic()
        self.last_arrival: dict[str, float] = {}
        self.publisher_seen: set[str] = set()
        self.absence = Absence()
        node.create_timer(1.0, self._check)

    def _lost(self, what: str) -> None:
        self.node.finish(ExitCode.STREAM_LOST, f"{self.node.get_name()}: {what}")

    def arrived(self, topic: str) -> None:
        self.last_arrival[topic] = time.monotonic()

    def _check(self) -> None:
        if self.node.done.is_set():
            return
        now = time.monotonic()
        for topic, asm in self.assemblers.items():
            if asm.n_blocks == 0 and not self.last_arrival and self.start_timeout > 0 \
                    and now - self.started > self.start_timeout:
                self._lost(f"no block on {topic} within "
                           f"{self.start_timeout:g} s (start timeout): is its "
                           "producer running?")
                return
            n_pub = self.node.count_publishers(topic)
            if n_pub > 0:
                self.publisher_seen.add(topic)
            idle = now - self.last_arrival.get(topic, self.started)
            # gone = seen in the graph before, absent from it for LOSS_GRACE_S, and silent
            # meanwhile (data can arrive before the graph cache knows the publisher, so an
            # unseen publisher is not a dead one, nor is one whose blocks still arrive)
            gone = topic in self.publisher_seen and self.absence.longer_than(
                topic, n_pub > 0 or idle < LOSS_GRACE_S, LOSS_GRACE_S)
            if asm.n_blocks == 0 and not asm.finished and gone:
                self._lost(f"publisher of {topic} disappeared "
                           "before the first block (nothing written)")
                return
            if asm.finished or asm.n_blocks == 0:
                continue
            last = asm.n_blocks - 1
            if gone:
                self._lost(f"publisher of {topic} disappeared "
                           f"after seq {last} (run incomplete, nothing written)")
                return
            if self.stall_timeout > 0 and idle > self.stall_timeout:
                self._lost(f"no block on {topic} for "
                           f"{idle:.0f} s after seq {last} (stall timeout "
                           f"{self.stall_timeout:g} s)")
                return


#: Parameters of every node that receives runs through a :class:`RunInbox`.
INBOX_PARAMS = (
    Param("lockstep_ack", False, "acknowledge every received block on ack_topic (lock-step "
                                 "replay)"),
    Param("ack_topic", "/replay/ack", "topic of BlockAck messages"),
    Param("ack_as", "", "acknowledge as this (upstream) topic, for end-to-end lock-step "
                        "through a chain of nodes (empty = the received topic)"),
    Param("stall_timeout", 60.0, "fail when a started run gets no block for this long [s]"),
    Param("start_timeout", 600.0, "fail when no run has started this long after start-up [s] "
                                  "(0 = wait for ever)"),
    Param("allow_nonfinite", False, "accept NaN/Inf samples (reported) instead of failing"),
)


class RunInbox:
    """Receives one complete run on each of ``topics`` for ``node``.

    Subscribes, checks every block on arrival (:class:`~coach_rig_ros.blocks.BlockAssembler`:
    seq / first_sample continuity, channel set, rate, NaN/Inf), watches liveliness
    (:class:`StreamWatch`), acknowledges each checked block when ``cfg['lockstep_ack']``, and
    calls ``on_complete()`` once every topic has delivered its ``end_of_run`` block. A fault
    stops the node (``finish(ExitCode.BAD_INPUT, ...)``) naming topic, seq and channel.
    ``cfg`` holds the
    :data:`INBOX_PARAMS` values.
    """

    def __init__(self, node: ShellNode, topics: Sequence[str], cfg: dict[str, Any],
                 on_complete: Callable[[], None]) -> None:
        self.node = node
        self.topics = tuple(topics)
        self.cfg = cfg
        self.on_complete = on_complete
        # gated: an acknowledgement written before the replay's reader matched would be lost
        self.ack_pub = (GatedPublisher(node, BlockAck, cfg["ack_topic"], CONTROL_QOS)
                        if cfg["lockstep_ack"] else None)
        self.assemblers: dict[str, BlockAssembler] = {}
        self.watch = StreamWatch(node, self.assemblers, float(cfg["stall_timeout"]),
                                 float(cfg["start_timeout"]))
        self.reset()
        for t in self.topics:
            node.create_subscription(ChannelBlock, t, lambda m, t=t: self._on_block(t, m),
                                     BLOCK_QOS)

    def reset(self) -> None:
        """Forget the received runs; the next blocks start new runs (seq 0)."""
        self.assemblers.clear()
        self.assemblers.update({t: BlockAssembler(f"topic {t}", self.cfg["allow_nonfinite"])
                                for t in self.topics})

    @property
    def complete(self) -> bool:
        return all(a.finished for a in self.assemblers.values())

    def result(self, topic: str) -> Any:
        return self.assemblers[topic].result()

    def _on_block(self, topic: str, msg: ChannelBlock) -> None:
        if self.node.done.is_set() or self.assemblers[topic].finished:
            return
        self.watch.arrived(topic)
        try:
            self.assemblers[topic].add(ros_to_block(msg, f"topic {topic}"))
        except BlockError as exc:
            self.node.finish(ExitCode.BAD_INPUT, f"{self.node.get_name()}: {exc}")
            return
        if self.ack_pub is not None:
            ack = BlockAck(topic=self.cfg["ack_as"] or topic, run_id=msg.run_id,
                           seq=msg.seq, consumer=self.node.get_fully_qualified_name())
            ack.header.stamp = msg.header.stamp
            self.ack_pub.publish(ack)
        if self.complete:
            self.on_complete()


def node_main(factory: Callable[[dict[str, Any]], ShellNode], prog: str, description: str,
              params: Sequence[Param], argv: Sequence[str] | None = None) -> int:
    """``main()`` of a node: parse CLI, init rclpy, build, run, shut down cleanly."""
    overrides, ros_args = parse_cli(prog, description, params,
                                     sys.argv[1:] if argv is None else argv)
    rclpy.init(args=[prog, *ros_args])
    node: ShellNode | None = None

    def _term(_signum: int, _frame: Any) -> None:
        # ask the node to stop (its loops check ``done``); before it exists, just unwind
        if node is None:
            raise KeyboardInterrupt
        node.done.set()

    signal.signal(signal.SIGTERM, _term)
    try:
        node = factory(overrides)
        print(f"READY {node.get_fully_qualified_name()}", flush=True)  # graph.READY_PREFIX
        node.run()
        return node.exit_code
    except KeyboardInterrupt:
        return 0 if node is None else node.exit_code
    except Exception as exc:
        name = prog if node is None else node.get_name()
        print(f"[{name}] error: {type(exc).__name__}: {exc}", file=sys.stderr, flush=True)
        return ExitCode.USAGE
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


# ------------------------------------------------------------------- message conversion
def block_to_ros(block: Block) -> ChannelBlock:
    msg = ChannelBlock()
    sec, nsec = divmod(int(block.stamp_ns), 1_000_000_000)
    msg.header.stamp.sec = sec
    msg.header.stamp.nanosec = nsec
    msg.run_id = block.run_id
    msg.seq = int(block.seq)
    msg.first_sample = int(block.first_sample)
    msg.sample_rate = float(block.sample_rate)
    msg.names = list(block.names)
    msg.units = list(block.units)
    msg.samples = int(block.samples)
    buf = array.array("d")
    buf.frombytes(np.ascontiguousarray(block.data, dtype=np.float64).tobytes())
    msg.data = buf
    msg.end_of_run = bool(block.end_of_run)
    return msg


def ros_to_block(msg: ChannelBlock, where: str) -> Block:
    names = tuple(msg.names)
    data = np.frombuffer(msg.data, dtype=np.float64) if len(msg.data) else np.zeros(0)
    if data.size != int(msg.samples) * len(names):
        raise BlockError(f"{where} seq {msg.seq}: {data.size} values for "
                         f"{msg.samples} samples x {len(names)} channels")
    return Block(seq=int(msg.seq), first_sample=int(msg.first_sample),
                 sample_rate=float(msg.sample_rate), names=names, units=tuple(msg.units),
                 data=data.reshape(int(msg.samples), len(names)).copy(),
                 stamp_ns=msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec,
                 run_id=msg.run_id, end_of_run=bool(msg.end_of_run))
