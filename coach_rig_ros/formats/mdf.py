"""ASAM MDF (v3/v4, ``.mf4``/``.mdf``) import through :mod:`asammdf`.

Which channels are read
-----------------------
A *signal channel* is a non-master channel of a channel group that is neither a VLSD group
(MDF4 ``cg_flags`` bit 0) nor a bus-event group (``cg_flags`` bit 1: raw CAN/LIN/... frames
of a bus logger). Channels are known by their MDF channel name (``cn_tx_name``); CANape's
display-name aliases (``DI.*``, kept by asammdf as extra names of the same channel) are not
channels of their own and are never imported twice. A name that occurs in several channel
groups is taken from its first occurrence (lowest group index).

* ``channels`` given (e.g. the channels a mapping names): exactly those are read, in that order
  (a display-name alias is accepted and returned under the name asked for). A missing or
  unusable one raises :class:`MdfError` naming file, channel and the reason.
* ``select`` given (a predicate on channel names): only the signal channels it accepts are
  read; the others are listed in :attr:`MdfRead.unselected`, unread. An accepted channel that is
  unusable raises :class:`MdfError` as above.
* neither (all-channels mode): every signal channel is read; unusable ones are skipped and
  listed in :attr:`MdfRead.skipped` with the reason, and the import continues.

A channel is unusable when it cannot be decoded, is not a numeric scalar (text from a
value-to-text conversion, byte arrays, structures), has fewer than 2 samples, has NaN/inf
samples (e.g. a rational conversion dividing by zero), or its time stamps do not increase.

A file whose only channels are bus-event groups is an undecoded bus log (e.g. a CANedge
``.MF4``): it holds raw frames (ID, DLC, data bytes), not physical signals, and is refused with
a message saying so; its signals first need decoding with the bus's DBC file.

Common time base
----------------
MDF channel groups have their own (not necessarily equidistant) time stamps
:math:`\\tau_i` [s]. The result covers the overlap of all selected channels,
:math:`[t_a, t_b] = [\\max_c \\tau_{c,0}, \\min_c \\tau_{c,end}]`:

* ``rate=None``: allowed only when every selected channel shares one equidistant raster (same
  time stamps); those samples are returned unchanged. Otherwise :class:`MdfError` lists the
  channels and their rates and asks for ``rate``.
* ``rate`` [Hz] given: the grid is :math:`t_k = t_a + k/f_s`, :math:`k = 0 \\ldots
  \\lfloor (t_b - t_a) f_s \\rfloor`, and each channel is linearly interpolated onto it
  (:func:`numpy.interp`). A channel whose native rate (median of :math:`1/\\Delta\\tau`) exceeds
  :math:`1.25 f_s` is first low-pass filtered — 8th-order Butterworth, cut-off
  :math:`0.4 f_s`, applied forward and backward (:func:`scipy.signal.sosfiltfilt`, zero phase)
  on its own samples — so down-sampling does not alias.

Values are the physical values (asammdf applies the channel conversion); units are the MDF
channel units as stored. ``start_time_ns`` = MDF header start time (ns since the Unix epoch)
+ :math:`t_a`.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import signal

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.formats.resample import snap_rate
from coach_rig_ros.timehistory import TimeHistory

ANTIALIAS_RATIO = 1.25
ANTIALIAS_CUTOFF = 0.4
ANTIALIAS_ORDER = 8

CG_FLAG_VLSD = 0x01
"""MDF4 ``cg_flags`` bit 0: the group holds variable-length signal data of another group."""
CG_FLAG_BUS_EVENT = 0x02
"""MDF4 ``cg_flags`` bit 1: the group's records are bus events (raw frames of a bus logger)."""
BUS_TYPES = {2: "CAN", 3: "LIN", 4: "MOST", 5: "FlexRay", 6: "K-Line", 7: "Ethernet",
             8: "USB"}
"""MDF4 source information ``si_bus_type`` codes."""
MASTER_CHANNEL_TYPES = (2, 3)
"""MDF4 ``cn_type`` master (2) and virtual master (3)."""


class MdfError(CoachRigError):
    """Unreadable MDF file, missing or unusable channel, bus log, or no common time base."""


@dataclass(frozen=True)
class SkippedChannel:
    """A channel left out of an all-channels import, and why."""

    source: str
    channel: str
    reason: str

    def __str__(self) -> str:
        return f"{self.channel}: {self.reason}"


@dataclass(frozen=True)
class MdfRead:
    """Outcome of :func:`read_mdf_report`.

    ``history`` is ``None`` only when ``select`` accepted no channel of the file.
    """

    history: TimeHistory | None
    skipped: tuple[SkippedChannel, ...] = ()
    """All-channels mode: unusable channels left out, each with the reason."""
    unselected: tuple[str, ...] = ()
    """``select`` mode: signal channels of the file that were not selected (not read)."""


@dataclass(frozen=True)
class _Entry:
    """A signal channel of the file: MDF channel name and its (group, index)."""

    name: str
    group: int
    index: int


class _Unusable(Exception):  # noqa: N818 - internal signal, always turned into MdfError/skip
    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def _load(path: str | Path) -> Any:
    try:
        from asammdf import MDF
    except ImportError as exc:  # pragma: no cover - asammdf is a dependency
        raise MdfError(f"{path}: reading MDF needs the 'asammdf' package") from exc
    if not Path(path).is_file():
        raise MdfError(f"{path}: no such file")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return MDF(str(path))
    except Exception as exc:  # asammdf raises many types for corrupt files
        raise MdfError(f"{path}: not a readable MDF file: {exc}") from None


def _native_rate(t: np.ndarray) -> float:
    d = np.diff(t)
    d = d[d > 0]
    return float(1.0 / np.median(d)) if d.size else 0.0


def _bus_group(group: Any) -> str | None:
    """``"CAN"``, ``"LIN"``, ... for a bus-event channel group, else ``None``."""
    cg = group.channel_group
    if not int(getattr(cg, "flags", 0) or 0) & CG_FLAG_BUS_EVENT:
        return None
    source = getattr(cg, "acq_source", None)
    bus = BUS_TYPES.get(int(getattr(source, "bus_type", 0) or 0))
    if bus is None:
        name = str(getattr(cg, "acq_name", "") or "")
        bus = next((b for b in BUS_TYPES.values() if name.upper().startswith(b.upper())),
                   "bus")
    return bus


@dataclass(frozen=True)
class _Inventory:
    """What a file holds, found from its blocks without reading any samples."""

    entries: list[_Entry]
    """Signal channels in file order, the first occurrence of each name."""
    bus_groups: dict[str, tuple[str, int]]
    """Acquisition name of each bus-event group -> (bus type, number of frames)."""
    bus_group_indices: set[int]
    duplicates: list[str]
    """Later occurrences of a channel name (not read)."""


def _inventory(mdf: Any) -> _Inventory:
    inv = _Inventory([], {}, set(), [])
    seen: set[str] = set()
    for g, group in enumerate(mdf.groups):
        cg = group.channel_group
        if int(getattr(cg, "flags", 0) or 0) & CG_FLAG_VLSD:
            continue
        bus = _bus_group(group)
        if bus is not None:
            label = str(getattr(cg, "acq_name", "") or "") or f"group {g}"
            n_frames = int(getattr(cg, "cycles_nr", 0) or 0)
            inv.bus_groups[label] = (bus, inv.bus_groups.get(label, (bus, 0))[1] + n_frames)
            inv.bus_group_indices.add(g)
            continue
        master = mdf.masters_db.get(g)
        for i, ch in enumerate(group.channels):
            if i == master or int(getattr(ch, "channel_type", 0) or 0) in MASTER_CHANNEL_TYPES:
                continue
            name = str(ch.name)
            if name in seen:
                inv.duplicates.append(name)
                continue
            seen.add(name)
            inv.entries.append(_Entry(name, g, i))
    return inv


def _bus_log_error(src: str, bus_groups: dict[str, tuple[str, int]]) -> MdfError:
    buses = sorted({b for b, _ in bus_groups.values()})
    groups = ", ".join(f"{name} ({n} frames)" for name, (_, n) in bus_groups.items())
    return MdfError(
        f"{src}: undecoded {'/'.join(buses)} bus log: it holds raw bus frames (channel groups "
        f"{groups}), no physical signals; decode it with the bus's DBC file first (e.g. "
        f"asammdf MDF.extract_bus_logging) and import the decoded file")


def _read_channel(mdf: Any, entry: _Entry) -> tuple[np.ndarray, np.ndarray, str]:
    """Time stamps [s], values (float64) and unit of one channel; :class:`_Unusable` if bad."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sig = mdf.get(group=entry.group, index=entry.index)
    except Exception as exc:  # asammdf raises many types for undecodable channels
        raise _Unusable(f"cannot be read: {exc}") from None
    samples = np.asarray(sig.samples)
    if samples.dtype.kind in "SUO":
        raise _Unusable(f"text, not numbers (dtype {samples.dtype.str.lstrip('|<>')}; e.g. a "
                        f"value-to-text conversion)")
    if samples.dtype.names is not None:
        raise _Unusable(f"structure channel (fields {', '.join(samples.dtype.names)}), not a "
                        f"scalar")
    if samples.ndim != 1:
        raise _Unusable(f"array channel (samples of shape {samples.shape[1:]}), not a scalar")
    if not np.issubdtype(samples.dtype, np.number) or np.iscomplexobj(samples):
        raise _Unusable(f"not a real numeric channel (dtype {samples.dtype})")
    t = np.asarray(sig.timestamps, dtype=np.float64)
    if t.size < 2:
        raise _Unusable(f"{t.size} samples")
    x = samples.astype(np.float64)
    bad = ~np.isfinite(x)
    if bad.any():
        k = int(np.argmax(bad))
        raise _Unusable(f"{int(bad.sum())} of {x.size} samples are NaN/inf (first at "
                        f"t = {t[k]:.6g} s)")
    if not np.isfinite(t).all() or np.any(np.diff(t) <= 0):
        raise _Unusable("time stamps not increasing")
    return t, x, str(sig.unit or "").strip()


def read_mdf_report(path: str | Path, channels: list[str] | tuple[str, ...] | None = None,
                    rate: float | None = None, *,
                    select: Callable[[str], bool] | None = None) -> MdfRead:
    """Read channels of an MDF file onto a common time base, with a report of what was left out.

    Selection modes, unusable channels and the time base: module docstring.

    Args:
        path: the ``.mf4``/``.mdf`` file.
        channels: channel names to read, in that order (explicit mode).
        rate: common output rate [Hz]; ``None`` = the channels' own common raster.
        select: predicate on channel names (select mode); not together with ``channels``.

    Raises:
        MdfError: file unreadable; undecoded bus log; channel missing or unusable (explicit or
            select mode; names file, channel and reason); no usable channel; no time overlap;
            differing rasters without ``rate``.
    """
    src = str(path)
    if rate is not None and not (np.isfinite(rate) and rate > 0):
        raise MdfError(f"{src}: rate must be > 0, got {rate}")
    if channels is not None and select is not None:
        raise MdfError(f"{src}: give either channels or select, not both")
    mdf = _load(path)
    skipped: list[SkippedChannel] = []
    unselected: list[str] = []
    try:
        inv = _inventory(mdf)
        entries, bus_groups = inv.entries, inv.bus_groups
        if not entries and bus_groups:
            raise _bus_log_error(src, bus_groups)
        by_name = {e.name: e for e in entries}
        strict = True
        if channels is not None:
            wanted = []
            missing = []
            for c in channels:
                entry = by_name.get(c) or _alias(mdf, c, entries)
                if entry is None:
                    missing.append(c)
                else:
                    wanted.append((c, entry))
            if missing:
                bus_fields = [c for c in missing if mdf.channels_db.get(c)
                              and all(g in inv.bus_group_indices
                                      for g, _ in mdf.channels_db[c])]
                if bus_fields:
                    raise MdfError(f"{src}: channel(s) {bus_fields} are fields of raw bus "
                                   f"frames (undecoded bus log), not signals; decode the file "
                                   f"with the bus's DBC file first")
                raise MdfError(f"{src}: no channel(s) {missing} in the MDF file")
        elif select is not None:
            wanted = [(e.name, e) for e in entries if select(e.name)]
            unselected = [e.name for e in entries if not select(e.name)]
            if not wanted:
                return MdfRead(None, (), tuple(unselected))
        else:
            strict = False
            wanted = [(e.name, e) for e in entries]
            skipped += [SkippedChannel(src, label, f"raw {bus} bus frames, undecoded (needs a "
                                                   f"DBC file)")
                        for label, (bus, _) in bus_groups.items()]
            skipped += [SkippedChannel(src, d, "name repeats a channel of an earlier channel "
                                               "group (first occurrence taken)")
                        for d in dict.fromkeys(inv.duplicates)]
        sigs: dict[str, tuple[np.ndarray, np.ndarray, str]] = {}
        for name, entry in wanted:
            try:
                sigs[name] = _read_channel(mdf, entry)
            except _Unusable as exc:
                if strict:
                    raise MdfError(f"{src}: channel {name!r}: {exc.reason}") from None
                skipped.append(SkippedChannel(src, name, exc.reason))
        start = mdf.header.start_time
    finally:
        mdf.close()
    if not sigs:
        why = "; ".join(str(s) for s in skipped)
        raise MdfError(f"{src}: no usable numeric channel" + (f" (skipped: {why})" if why else ""))
    return MdfRead(_common_time_base(src, sigs, rate, start), tuple(skipped), tuple(unselected))


def _alias(mdf: Any, name: str, entries: list[_Entry]) -> _Entry | None:
    """The signal channel a display-name alias (e.g. CANape ``DI.*``) stands for, if any."""
    index = {(e.group, e.index): e for e in entries}
    for g, i in mdf.channels_db.get(name, ()):
        entry = index.get((g, i))
        if entry is not None:
            return entry
    return None


def _common_time_base(src: str, sigs: dict[str, tuple[np.ndarray, np.ndarray, str]],
                      rate: float | None, start: Any) -> TimeHistory:
    t_a = max(t[0] for t, _, _ in sigs.values())
    t_b = min(t[-1] for t, _, _ in sigs.values())
    if t_b < t_a:
        raise MdfError(f"{src}: the channels' time ranges do not overlap")
    names = list(sigs)
    units = tuple(sigs[n][2] for n in names)
    start_ns = round(start.timestamp() * 1e9) if start is not None else 0
    if rate is None:
        t0 = sigs[names[0]][0]
        same = all(sigs[n][0].shape == t0.shape and np.allclose(sigs[n][0], t0, rtol=0,
                                                                atol=1e-9) for n in names)
        d = np.diff(t0)
        equidistant = np.max(np.abs(d - d.mean())) <= 0.01 * d.mean()
        if not (same and equidistant):
            rates = {n: round(_native_rate(sigs[n][0]), 6) for n in names}
            if same or len(set(rates.values())) > 1:
                raise MdfError(f"{src}: channels have different or non-equidistant time "
                               f"rasters (rates {rates} Hz); give a common rate")
            starts = {n: round(float(sigs[n][0][0]), 9) for n in names}
            raise MdfError(f"{src}: channels are sampled at {rates[names[0]]:g} Hz but at "
                           f"different time stamps (channel groups of their own; first samples "
                           f"at {starts} s); give a common rate")
        fs = float((t0.size - 1) / (t0[-1] - t0[0]))
        return TimeHistory(tuple(names), units, snap_rate(fs),
                           np.column_stack([sigs[n][1] for n in names]),
                           start_ns + round(float(t0[0]) * 1e9), src)
    n_out = int(np.floor((t_b - t_a) * rate * (1 + 1e-12))) + 1
    grid = t_a + np.arange(n_out) / rate
    cols = []
    for n in names:
        t, x, _ = sigs[n]
        native = _native_rate(t)
        if native > ANTIALIAS_RATIO * rate and x.size > 3 * (ANTIALIAS_ORDER + 1):
            sos = signal.butter(ANTIALIAS_ORDER, ANTIALIAS_CUTOFF * rate, fs=native,
                                output="sos")
            x = signal.sosfiltfilt(sos, x)
        cols.append(np.interp(grid, t, x))
    return TimeHistory(tuple(names), units, float(rate), np.column_stack(cols),
                       start_ns + round(t_a * 1e9), src)


def read_mdf(path: str | Path, channels: list[str] | tuple[str, ...] | None = None,
             rate: float | None = None) -> TimeHistory:
    """Read channels of an MDF file onto a common time base (method: module docstring).

    Like :func:`read_mdf_report` without ``select``, returning only the history (the report of
    channels skipped in all-channels mode is dropped; use :func:`read_mdf_report` to see it).
    """
    history = read_mdf_report(path, channels, rate).history
    assert history is not None  # only select mode can leave it empty
    return history
