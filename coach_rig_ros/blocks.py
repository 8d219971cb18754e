"""Blocks of multichannel samples and their continuity checks (no ROS import).

A :class:`Block` mirrors ``coach_rig_msgs/msg/ChannelBlock``: ~100 samples of all channels per
message (one message per sample is ~50x slower to write and read). Bags, ROS topics and the
offline core all go through :func:`split` (time history -> blocks) and :class:`BlockAssembler`
(blocks -> time history), so a gap, a duplicate, a reordering, a changed channel set or sample
rate, or a non-finite value is detected the same way everywhere, and reported with the topic,
``seq`` and channel.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.timehistory import TimeHistory

DEFAULT_BLOCK_SIZE = 128


class BlockError(CoachRigError):
    """A block stream is not continuous or not consistent."""


@dataclass(frozen=True)
class Block:
    """One block: ``data`` is samples x channels; ``stamp_ns`` is the time of the first sample."""

    seq: int
    first_sample: int
    sample_rate: float
    names: tuple[str, ...]
    units: tuple[str, ...]
    data: np.ndarray
    stamp_ns: int = 0
    run_id: str = ""
    end_of_run: bool = False

    @property
    def samples(self) -> int:
        return int(self.data.shape[0])


def stamp_of(start_time_ns: int, first_sample: int, sample_rate: float) -> int:
    """Time of sample ``first_sample`` [ns]: start + first_sample / rate, rounded to 1 ns."""
    return int(start_time_ns) + round(first_sample * 1e9 / sample_rate)


def split(th: TimeHistory, block_size: int = DEFAULT_BLOCK_SIZE, run_id: str = "",
          first_seq: int = 0, first_sample: int = 0, final: bool = True) -> Iterator[Block]:
    """Cut a time history into consecutive blocks of ``block_size`` samples (last may be short).

    ``end_of_run`` is set on the last block when ``final``.
    """
    if block_size < 1:
        raise BlockError(f"block size must be >= 1, got {block_size}")
    n = th.n_samples
    starts = range(0, n, block_size) if n else range(0)
    last = len(starts) - 1
    for k, s in enumerate(starts):
        fs = first_sample + s
        yield Block(seq=first_seq + k, first_sample=fs, sample_rate=th.sample_rate,
                    names=th.names, units=th.units, data=th.data[s:s + block_size],
                    stamp_ns=stamp_of(th.start_time_ns, s, th.sample_rate), run_id=run_id,
                    end_of_run=final and k == last)


def nonfinite_report(data: np.ndarray, names: tuple[str, ...], first_sample: int = 0,
                     max_ranges: int = 5) -> str:
    """Human text naming channels with NaN/Inf and their sample ranges ('' if all finite)."""
    bad = ~np.isfinite(data)
    if not bad.any():
        return ""
    parts = []
    for c in np.flatnonzero(bad.any(axis=0)):
        idx = np.flatnonzero(bad[:, c])
        # contiguous runs
        breaks = np.flatnonzero(np.diff(idx) > 1)
        run_starts = np.concatenate(([idx[0]], idx[breaks + 1]))
        run_ends = np.concatenate((idx[breaks], [idx[-1]]))
        ranges = [f"{first_sample + a}-{first_sample + b}" if b > a else f"{first_sample + a}"
                  for a, b in zip(run_starts[:max_ranges], run_ends[:max_ranges], strict=True)]
        more = f" (+{len(run_starts) - max_ranges} more)" if len(run_starts) > max_ranges else ""
        parts.append(f"{names[c]} samples {', '.join(ranges)}{more} ({idx.size} values)")
    return "; ".join(parts)


class BlockChecker:
    """The checks every receiver makes on a stream of blocks, one run at a time.

    Each raises :class:`BlockError` naming ``where`` (topic or file), ``seq`` and channel:
    first block must have ``seq == first_seq`` (0) and ``first_sample == 0``; every further
    block ``seq + 1`` and ``first_sample`` = previous + samples (gap, duplicate or reorder
    otherwise); the same ``run_id``, names, units and sample rate in every block; data shape
    samples x channels; NaN/Inf values (unless ``allow_nonfinite``, in which case they are
    collected in :attr:`nonfinite`); no block after the ``end_of_run`` one. Nodes that
    transform block by block (rig, simulator) check with it; :class:`BlockAssembler` also keeps
    the data.
    """

    def __init__(self, where: str, allow_nonfinite: bool = False, first_seq: int = 0) -> None:
        self.where = where
        self.allow_nonfinite = allow_nonfinite
        self._next_seq = first_seq
        self._next_sample = 0
        self._n_blocks = 0
        self.names: tuple[str, ...] | None = None
        self.units: tuple[str, ...] = ()
        self.sample_rate = 0.0
        self.start_time_ns = 0
        self.run_id = ""
        self.finished = False
        self.nonfinite: list[str] = []

    @property
    def n_samples(self) -> int:
        return self._next_sample

    @property
    def n_blocks(self) -> int:
        return self._n_blocks

    def check(self, block: Block) -> np.ndarray:
        """Check ``block`` against the stream so far and advance; returns its data as a
        ``float64`` (samples x channels) array."""
        where = f"{self.where} seq {block.seq}"
        if self.finished:
            raise BlockError(f"{where}: block after end of run")
        if block.seq != self._next_seq:
            kind = ("duplicate or reordered" if block.seq < self._next_seq
                    else f"gap ({block.seq - self._next_seq} blocks missing)")
            raise BlockError(f"{where}: expected seq {self._next_seq}, {kind}")
        if block.first_sample != self._next_sample:
            raise BlockError(f"{where}: first_sample {block.first_sample} but "
                             f"{self._next_sample} samples received so far (sample gap/overlap)")
        names = tuple(block.names)
        data = np.asarray(block.data, dtype=np.float64)
        if data.ndim != 2 or data.shape[1] != len(names):
            raise BlockError(f"{where}: data shape {data.shape} does not fit "
                             f"{len(names)} channels")
        if len(block.units) != len(names):
            raise BlockError(f"{where}: {len(block.units)} units for {len(names)} channels")
        if self.names is None:
            self.names, self.units = names, tuple(block.units)
            self.sample_rate = float(block.sample_rate)
            self.start_time_ns = int(block.stamp_ns)
            self.run_id = block.run_id
            if not (np.isfinite(self.sample_rate) and self.sample_rate > 0):
                raise BlockError(f"{where}: invalid sample rate {block.sample_rate}")
        else:
            if block.run_id != self.run_id:
                raise BlockError(f"{where}: run {block.run_id!r} inside run {self.run_id!r} "
                                 f"(a new run starts at seq 0)")
            if names != self.names:
                added = sorted(set(names) - set(self.names))
                lost = sorted(set(self.names) - set(names))
                raise BlockError(f"{where}: channel set changed (new {added}, missing {lost}"
                                 f"{', order changed' if not added and not lost else ''})")
            if tuple(block.units) != self.units:
                diff = [f"{n}: {a}->{b}" for n, a, b in
                        zip(names, self.units, block.units, strict=False) if a != b]
                raise BlockError(f"{where}: units changed ({', '.join(diff)})")
            if block.sample_rate != self.sample_rate:
                raise BlockError(f"{where}: sample rate {block.sample_rate} Hz differs from "
                                 f"{self.sample_rate} Hz of the first block")
        report = nonfinite_report(data, names, block.first_sample)
        if report:
            if not self.allow_nonfinite:
                raise BlockError(f"{where}: non-finite values: {report}")
            self.nonfinite.append(report)
        self._n_blocks += 1
        self._next_seq += 1
        self._next_sample += data.shape[0]
        self.finished = bool(block.end_of_run)
        return data


class RunStream:
    """The runs on one topic of a node that transforms block by block (rig, simulator): a
    block with ``seq == 0`` starts a new run -- a fresh :class:`BlockChecker` -- and every
    other block must continue the current run; no run yet is an error naming ``where``, seq
    and run."""

    def __init__(self, where: str) -> None:
        self.where = where
        self.checker: BlockChecker | None = None

    def accept(self, block: Block) -> tuple[np.ndarray, bool]:
        """Check ``block`` (:meth:`BlockChecker.check`); returns its data and whether it
        starts a new run (the caller resets its own per-run state then)."""
        new_run = block.seq == 0
        if new_run:
            self.checker = BlockChecker(self.where)
        if self.checker is None:
            raise BlockError(f"{self.where} seq {block.seq} run {block.run_id!r}: expected "
                             "seq 0 of a new run")
        return self.checker.check(block), new_run


class BlockAssembler(BlockChecker):
    """Accumulate a stream of blocks into one time history, with the checks of
    :class:`BlockChecker`."""

    def __init__(self, where: str, allow_nonfinite: bool = False, first_seq: int = 0) -> None:
        super().__init__(where, allow_nonfinite, first_seq)
        self._chunks: list[np.ndarray] = []

    def add(self, block: Block) -> None:
        self._chunks.append(self.check(block))

    def result(self) -> TimeHistory:
        if self.names is None:
            raise BlockError(f"{self.where}: no blocks received")
        data = np.concatenate(self._chunks, axis=0) if self._chunks else np.zeros(
            (0, len(self.names)))
        return TimeHistory(self.names, self.units, self.sample_rate, data,
                           self.start_time_ns, self.where)
