"""rosbag2 directories with MCAP storage, through ``rosbags`` (no ROS runtime needed).

A *measured bag* holds one or more ``coach_rig_msgs/msg/ChannelBlock`` topics (by default
``/measured/sensors``). Each message is one block of samples (default 128) of all channels of
the topic. Bags are written to a temporary directory next to the target and renamed into place
when complete, so a crash never leaves a half bag where a good one is expected.

Reading validates everything a durability engineer would otherwise discover too late and names
the file and topic: missing directory or ``metadata.yaml``, truncated or corrupt MCAP, unknown
message type, requested channels missing, ``seq`` / ``first_sample`` gaps, inconsistent channel
sets or sample rates between blocks, and NaN/Inf samples (reported with channel and sample
ranges, never imported silently).
"""

from __future__ import annotations

import functools
import os
import shutil
import struct
import tempfile
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
import yaml
from rosbags.rosbag2 import Reader, ReaderError, StoragePlugin, Writer, WriterError
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

from coach_rig_ros import __version__
from coach_rig_ros.blocks import DEFAULT_BLOCK_SIZE, Block, BlockAssembler, BlockError, split
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.msgdefs import CHANNEL_BLOCK, typestore
from coach_rig_ros.timehistory import TimeHistory

MEASURED_TOPIC = "/measured/sensors"


class BagError(CoachRigError):
    """A bag cannot be read or written; the message names the file/topic and the problem."""


#: What the MCAP/CDR layers raise on damaged files (besides rosbags' own ReaderError);
#: TypeError: rosbags' MCAP reader takes ``ord()`` of a byte that a file cut right after its
#: magic does not have.
_CORRUPTION = (OSError, ValueError, KeyError, IndexError, EOFError, OverflowError,
               MemoryError, struct.error, UnicodeDecodeError, TypeError)


# --------------------------------------------------------------------------- messages <-> blocks
def block_to_msg(block: Block) -> Any:
    """rosbags ChannelBlock message of a :class:`Block`."""
    ts = typestore()
    header_t = ts.types["std_msgs/msg/Header"]
    time_t = ts.types["builtin_interfaces/msg/Time"]
    cls = ts.types[CHANNEL_BLOCK]
    sec, nsec = divmod(int(block.stamp_ns), 1_000_000_000)
    return cls(header=header_t(stamp=time_t(sec=sec, nanosec=nsec), frame_id=""),
               run_id=block.run_id, seq=block.seq, first_sample=block.first_sample,
               sample_rate=float(block.sample_rate), names=list(block.names),
               units=list(block.units), samples=block.samples,
               data=np.ascontiguousarray(block.data, dtype=np.float64).reshape(-1),
               end_of_run=block.end_of_run)


def msg_to_block(msg: Any, where: str) -> Block:
    """:class:`Block` of a decoded ChannelBlock (rosbags or rclpy message object)."""
    names = tuple(msg.names)
    data = np.asarray(msg.data, dtype=np.float64)
    n = int(msg.samples)
    if data.size != n * len(names):
        raise BlockError(f"{where} seq {msg.seq}: data has {data.size} values, expected "
                         f"samples x channels = {n} x {len(names)}")
    stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
    return Block(seq=int(msg.seq), first_sample=int(msg.first_sample),
                 sample_rate=float(msg.sample_rate), names=names, units=tuple(msg.units),
                 data=data.reshape(n, len(names)), stamp_ns=stamp, run_id=str(msg.run_id),
                 end_of_run=bool(msg.end_of_run))


# --------------------------------------------------------------------------------- writing
class BagWriter:
    """Write ChannelBlock topics into a new rosbag2/MCAP bag directory, atomically.

    Usage::

        with BagWriter(path) as bag:
            bag.write_history("/measured/sensors", th)

    The bag appears at ``path`` only when the context exits without error.
    """

    def __init__(self, path: str | Path, *, compress: bool = False, overwrite: bool = False,
                 producer: str = f"coach_rig_ros {__version__}") -> None:
        self.path = Path(path)
        if self.path.exists() and not overwrite:
            raise BagError(f"{self.path}: already exists (pass overwrite to replace it)")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._tmp_parent = Path(tempfile.mkdtemp(prefix=f".{self.path.name}.",
                                                 dir=self.path.parent))
        self._tmp = self._tmp_parent / self.path.name
        self._writer = Writer(self._tmp, version=9, storage_plugin=StoragePlugin.MCAP)
        if compress:
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._writer.set_custom_data("producer", producer)
        self._overwrite = overwrite
        self._connections: dict[str, Any] = {}
        self._open = False

    def __enter__(self) -> BagWriter:
        try:
            self._writer.open()
        except WriterError as exc:
            shutil.rmtree(self._tmp_parent, ignore_errors=True)
            raise BagError(f"{self.path}: cannot create bag: {exc}") from None
        self._open = True
        return self

    def set_custom_data(self, key: str, value: str) -> None:
        self._writer.set_custom_data(key, value)

    def write_block(self, topic: str, block: Block) -> None:
        conn = self._connections.get(topic)
        if conn is None:
            conn = self._writer.add_connection(topic, CHANNEL_BLOCK, typestore=typestore())
            self._connections[topic] = conn
        raw = typestore().serialize_cdr(block_to_msg(block), CHANNEL_BLOCK)
        self._writer.write(conn, block.stamp_ns, raw)

    def write_blocks(self, topic: str, blocks: Iterable[Block]) -> None:
        for b in blocks:
            self.write_block(topic, b)

    def write_history(self, topic: str, th: TimeHistory, block_size: int = DEFAULT_BLOCK_SIZE,
                      run_id: str = "") -> None:
        self.write_blocks(topic, split(th, block_size, run_id=run_id))

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        try:
            if exc_type is None:
                self._writer.close()
                if self.path.exists():
                    if not self._overwrite:
                        raise BagError(f"{self.path}: appeared while writing")
                    shutil.rmtree(self.path)
                os.replace(self._tmp, self.path)
            else:
                self._writer.close()
        finally:
            shutil.rmtree(self._tmp_parent, ignore_errors=True)


def write_bag(path: str | Path, histories: dict[str, TimeHistory],
              block_size: int = DEFAULT_BLOCK_SIZE, overwrite: bool = False,
              run_id: str = "", custom_data: dict[str, str] | None = None) -> Path:
    """Write topic -> time history as ChannelBlock topics; returns the bag path."""
    with BagWriter(path, overwrite=overwrite) as bag:
        for k, v in (custom_data or {}).items():
            bag.set_custom_data(k, v)
        for topic, th in histories.items():
            bag.write_history(topic, th, block_size, run_id=run_id)
    return Path(path)


# --------------------------------------------------------------------------------- reading
@dataclass(frozen=True)
class TopicInfo:
    name: str
    msgtype: str
    message_count: int
    rihs01: str


@dataclass(frozen=True)
class BagInfo:
    path: Path
    duration_s: float
    start_time_ns: int
    message_count: int
    topics: tuple[TopicInfo, ...]
    custom_data: dict[str, str]


def _open_reader(path: Path) -> Reader:
    if not path.exists():
        raise BagError(f"{path}: bag not found")
    if path.is_dir() and not (path / "metadata.yaml").is_file():
        raise BagError(f"{path}: not a rosbag2 directory (metadata.yaml missing)")
    try:
        reader = Reader(path)
        reader.open()
    except ReaderError as exc:
        raise BagError(f"{path}: cannot open bag: {exc}") from None
    except _CORRUPTION as exc:
        raise BagError(f"{path}: corrupt bag: {type(exc).__name__}: {exc}") from None
    return reader


def _custom_data(path: Path) -> dict[str, str]:
    """``custom_data`` of metadata.yaml (rosbags' Reader does not expose it)."""
    try:
        meta = yaml.safe_load((path / "metadata.yaml").read_text(encoding="utf-8"))
        custom = meta["rosbag2_bagfile_information"].get("custom_data") or {}
    except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError):
        return {}
    return {str(k): str(v) for k, v in custom.items()}


def bag_info(path: str | Path) -> BagInfo:
    p = Path(path)
    reader = _open_reader(p)
    try:
        topics = tuple(TopicInfo(c.topic, c.msgtype, c.msgcount, getattr(c, "digest", "") or "")
                       for c in reader.connections)
        custom = _custom_data(p)
        return BagInfo(p, reader.duration / 1e9, reader.start_time, reader.message_count,
                       topics, custom)
    finally:
        reader.close()


def iter_blocks(path: str | Path, topic: str | None = None) -> Iterator[tuple[str, Block]]:
    """(topic, block) in bag order for the ChannelBlock topics (all, or ``topic``)."""
    p = Path(path)
    reader = _open_reader(p)
    try:
        conns = [c for c in reader.connections if topic is None or c.topic == topic]
        if topic is not None and not conns:
            raise BagError(f"{p}: no topic {topic!r} (topics: "
                           f"{', '.join(sorted({c.topic for c in reader.connections}))})")
        for c in conns:
            if c.msgtype != CHANNEL_BLOCK and topic is not None:
                raise BagError(f"{p}: topic {c.topic} has message type {c.msgtype}, "
                               f"expected {CHANNEL_BLOCK}")
        conns = [c for c in conns if c.msgtype == CHANNEL_BLOCK]
        if not conns:
            raise BagError(f"{p}: no {CHANNEL_BLOCK} topic in bag")
        ts = typestore()
        try:
            for conn, _t, raw in reader.messages(connections=conns):
                try:
                    msg = ts.deserialize_cdr(raw, conn.msgtype)
                except Exception as exc:
                    raise BagError(f"{p}: topic {conn.topic}: corrupt message: {exc}") from None
                yield conn.topic, msg_to_block(msg, f"{p}: topic {conn.topic}")
        except ReaderError as exc:
            raise BagError(f"{p}: corrupt or truncated bag: {exc}") from None
        except _CORRUPTION as exc:
            raise BagError(f"{p}: corrupt or truncated bag: {type(exc).__name__}: "
                           f"{exc}") from None
    finally:
        reader.close()


def read_topics(path: str | Path, allow_nonfinite: bool = False) -> dict[str, TimeHistory]:
    """Every ChannelBlock topic of a bag as a time history, continuity-checked."""
    p = Path(path)
    assemblers: dict[str, BlockAssembler] = {}
    try:
        for topic, block in iter_blocks(p):
            asm = assemblers.get(topic)
            if asm is None:
                asm = assemblers[topic] = BlockAssembler(f"{p}: topic {topic}", allow_nonfinite)
            asm.add(block)
    except BlockError as exc:
        raise BagError(str(exc)) from None
    return {t: a.result() for t, a in assemblers.items()}


def read_bag(path: str | Path, topic: str | None = None,
             channels: list[str] | tuple[str, ...] | None = None,
             allow_nonfinite: bool = False) -> TimeHistory:
    """One ChannelBlock topic of a bag (the only one, or ``topic``), optionally selected channels.

    Raises :class:`BagError` naming file and topic for every problem listed in the module
    docstring; missing channels are listed all at once.
    """
    p = Path(path)
    asm = None
    chosen = topic
    try:
        for t, block in iter_blocks(p, topic):
            if chosen is None:
                chosen = t
            if t != chosen:
                raise BagError(f"{p}: several ChannelBlock topics ({chosen}, {t}, ...); "
                               "say which one")
            if asm is None:
                asm = BlockAssembler(f"{p}: topic {t}", allow_nonfinite)
            asm.add(block)
    except BlockError as exc:
        raise BagError(str(exc)) from None
    if asm is None:
        raise BagError(f"{p}: topic {chosen} has no messages")
    th = asm.result()
    if channels is not None:
        missing = [c for c in channels if c not in th.names]
        if missing:
            raise BagError(f"{p}: topic {chosen}: missing channels {missing}")
        th = th.select(list(channels))
    return th


def bag_version(path: str | Path) -> tuple[int, int]:
    """``(mtime_ns, size)`` of the bag path: what :func:`read_bag_cached` keys on."""
    try:
        st = Path(path).stat()
    except OSError as exc:
        raise BagError(f"{path}: cannot read the bag ({exc})") from None
    return st.st_mtime_ns, st.st_size


@functools.lru_cache(maxsize=4)
def _read_version(path: str, mtime_ns: int, size: int) -> TimeHistory:
    return read_bag(path)


def read_bag_cached(path: str | Path) -> TimeHistory:
    """:func:`read_bag` of the only topic, remembered per file version (the last four bags):
    a worker's successive tasks on one measured bag or rig drive read it once."""
    return _read_version(str(path), *bag_version(path))
