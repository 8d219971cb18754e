"""MTS RPC III time-history files (``.rsp`` responses, ``.drv`` drive files, ``.tim``).

File layout (MTS "RPC III file formats"; cross-checked against public Python/C readers)::

    header   NUM_HEADER_BLOCKS x 512 bytes = 4 records per block, each record 128 bytes:
             32-byte keyword + 96-byte value, ASCII (read as Latin-1), NUL padded.
             Records 1-3 are position-sensitive: FORMAT, NUM_HEADER_BLOCKS, NUM_PARAMS.
             NUM_PARAMS counts every keyword record including those three; unused records at
             the end of the last block are all-NUL.
    data     G = ceil(FRAMES / F) groups, F = PTS_PER_GROUP / PTS_PER_FRAME frames per group.
             Each group is channel-major (demultiplexed): channel 1's PTS_PER_GROUP points,
             then channel 2's, ... A channel's samples are its groups' blocks in order.

So sample ``k`` of channel ``c`` (0-based) lives in group ``g = k // P`` at element
``(g * C + c) * P + k % P`` (``P`` = PTS_PER_GROUP, ``C`` = CHANNELS).

Keywords read: FORMAT (``BINARY`` = ``BINARY_IEEE_LITTLE_END`` little endian,
``BINARY_IEEE_BIG_END``; ``ASCII`` is rejected), NUM_HEADER_BLOCKS, NUM_PARAMS, FILE_TYPE (must
be ``TIME_HISTORY`` if present), TIME_TYPE (``DRIVE``/``RESPONSE``/...; kept, not interpreted),
DATA_TYPE (``SHORT_INTEGER``, the default, or ``FLOATING_POINT``), CHANNELS, DELTA_T [s],
PTS_PER_FRAME, PTS_PER_GROUP, FRAMES, INT_FULL_SCALE (default 32752), and per channel ``n``
(1-based) DESC.CHAN_n (the channel name), UNITS.CHAN_n, SCALE.CHAN_n, UPPER_LIMIT.CHAN_n,
LOWER_LIMIT.CHAN_n. Other keywords are kept in :attr:`Rpc3Header.params`.

Values:

* ``SHORT_INTEGER``: 16-bit two's complement integers ``q`` (2 bytes a sample); engineering
  value :math:`x = q \\cdot \\mathrm{SCALE}_n` in ``UNITS.CHAN_n``.
* ``FLOATING_POINT``: IEEE 754 binary32 ("real32", 4 bytes a sample) already in engineering
  units; ``SCALE.CHAN_n`` is not applied (this writer stores 1.0 there).

Both in the byte order FORMAT names: ``BINARY`` and ``BINARY_IEEE_LITTLE_END`` little endian,
``BINARY_IEEE_BIG_END`` big endian; the reader never guesses it from the data. The writer
writes both byte orders (``byte_order``) and both data types.

Sample count: the data hold ``FRAMES * PTS_PER_FRAME`` samples per channel; the last frame is
padded. This writer pads by repeating each channel's last value (a drive file played out to the
end then holds its last command instead of stepping to zero) and records the true length in the
keyword ``SAMPLES``, an extension also used by other Python RPC tools and ignored by MTS
software. If ``SAMPLES`` is absent the reader returns all ``FRAMES * PTS_PER_FRAME`` samples
(no guessing of padding). The last *group* is normally stored complete (padded to
PTS_PER_GROUP points per channel, as this writer does); some writers store only its frames — the
reader accepts both, decided by the file size, and rejects anything else as truncated.

Sample rate: :math:`f_s = 1/\\Delta t`. DELTA_T is usually printed with 7 significant digits
(``4.882812E-03``), so :math:`1/\\Delta t` is snapped to the nearest multiple of 0.001 Hz when
within a relative 1e-6 of it (204.80002 Hz -> 204.8 Hz). This writer prints DELTA_T with
``repr`` (17 digits), so its own files round-trip exactly.

Writer scale choice (SHORT_INTEGER): for channel ``n`` with data ``x``,
:math:`\\mathrm{SCALE}_n = \\max_k |x_k| / \\mathrm{INT\\_FULL\\_SCALE}` (1.0 for an all-zero
channel) and :math:`q = \\mathrm{round}(x / \\mathrm{SCALE}_n)`, so the largest sample maps to
±INT_FULL_SCALE and the quantisation error is at most :math:`\\mathrm{SCALE}_n/2` (half a step).
A caller may fix the scale per channel (``scales=``, e.g. a drive file's actuator full scale);
any sample with :math:`|x| / \\mathrm{SCALE}_n > \\mathrm{INT\\_FULL\\_SCALE}` then raises
:class:`Rpc3Error` naming the file and channel — values are never wrapped or clipped.
UPPER_LIMIT/LOWER_LIMIT are written as the representable full-scale range
:math:`\\pm\\mathrm{INT\\_FULL\\_SCALE} \\cdot \\mathrm{SCALE}_n` (int16) or the data's min/max
(float).

Every failure raises :class:`Rpc3Error` with the file, and the keyword or channel, in the message.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.formats.atomic import atomic_write
from coach_rig_ros.formats.resample import snap_rate
from coach_rig_ros.timehistory import TimeHistory

BLOCK_BYTES = 512
RECORD_BYTES = 128
KEY_BYTES = 32
VALUE_BYTES = 96
RECORDS_PER_BLOCK = BLOCK_BYTES // RECORD_BYTES
INT_FULL_SCALE_DEFAULT = 32752
"""MTS default full scale of 16-bit data (2^15 - 16), the largest |q| a writer uses."""

FORMATS = {"BINARY": "<", "BINARY_IEEE_LITTLE_END": "<", "BINARY_IEEE_BIG_END": ">"}
DATA_TYPES = {"SHORT_INTEGER": "i2", "FLOATING_POINT": "f4"}
TIME_TYPES = ("DRIVE", "RESPONSE", "MULT_DRIVE", "MULT_RESP", "CONFIG_DRIVE", "CONFIG_RESP",
              "PEAK_PICK")
EXTENSION_TIME_TYPES = {".drv": "DRIVE", ".rsp": "RESPONSE", ".tim": "RESPONSE",
                        ".rpc": "RESPONSE"}
"""TIME_TYPE written for each extension unless given explicitly."""


_CHAN_KEY = re.compile(r"(DESC|UNITS|SCALE)\.CHAN_(\d+)", re.ASCII)


class Rpc3Error(CoachRigError):
    """Invalid, truncated or unwritable RPC III file."""


@dataclass(frozen=True)
class Rpc3Channel:
    """One channel's header entries (``n`` is the 1-based RPC channel number)."""

    n: int
    name: str
    unit: str
    scale: float
    lower_limit: float | None
    upper_limit: float | None


@dataclass(frozen=True)
class Rpc3Header:
    """Parsed and validated RPC III header.

    ``params`` holds every keyword record in file order as (keyword, raw value) pairs.
    ``padded_last_group`` tells whether the file stores its last group complete.
    """

    path: str
    format: str
    byte_order: str
    data_type: str
    time_type: str | None
    delta_t: float
    sample_rate: float
    pts_per_frame: int
    pts_per_group: int
    frames: int
    n_samples: int
    int_full_scale: int
    header_bytes: int
    channels: tuple[Rpc3Channel, ...]
    params: tuple[tuple[str, str], ...]
    padded_last_group: bool

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.channels)

    @property
    def units(self) -> tuple[str, ...]:
        return tuple(c.unit for c in self.channels)

    def param(self, key: str) -> str | None:
        """Raw value of a keyword, ``None`` if absent."""
        for k, v in self.params:
            if k == key:
                return v
        return None


# --------------------------------------------------------------------------------------------
# reading


def _field(raw: bytes) -> str:
    """A NUL-terminated Latin-1 header field, stripped of blanks."""
    return raw.split(b"\0", 1)[0].decode("latin-1").strip()


def _records(buf: bytes, start: int, count: int) -> list[tuple[str, str]]:
    out = []
    for i in range(start, count):
        rec = buf[i * RECORD_BYTES:(i + 1) * RECORD_BYTES]
        out.append((_field(rec[:KEY_BYTES]), _field(rec[KEY_BYTES:])))
    return out


def _int(src: str, key: str, value: str, lo: int | None = None) -> int:
    try:
        f = float(value.replace("D", "E").replace("d", "e"))
    except ValueError:
        raise Rpc3Error(f"{src}: keyword {key}: not a number: {value!r}") from None
    if not math.isfinite(f) or f != int(f):
        raise Rpc3Error(f"{src}: keyword {key}: not an integer: {value!r}")
    n = int(f)
    if lo is not None and n < lo:
        raise Rpc3Error(f"{src}: keyword {key}: must be >= {lo}, got {n}")
    return n


def _float(src: str, key: str, value: str) -> float:
    try:
        f = float(value.replace("D", "E").replace("d", "e"))
    except ValueError:
        raise Rpc3Error(f"{src}: keyword {key}: not a number: {value!r}") from None
    if not math.isfinite(f):
        raise Rpc3Error(f"{src}: keyword {key}: not a finite number: {value!r}")
    return f


def _unquote(s: str) -> str:
    return s[1:-1].strip() if len(s) >= 2 and s[0] == s[-1] and s[0] in "\"'" else s


def parse_header(buf: bytes, source: str = "<bytes>") -> Rpc3Header:
    """Parse and validate the header of an RPC III file held in ``buf`` (the whole file).

    Raises:
        Rpc3Error: missing or misplaced keyword, bad number, inconsistent sizes, channel count
            not matching the channel keywords, data shorter than the header promises.
    """
    src = source
    if len(buf) < 3 * RECORD_BYTES:
        raise Rpc3Error(f"{src}: {len(buf)} bytes is too short for an RPC III header")
    first = _records(buf, 0, 3)
    for i, expected in enumerate(("FORMAT", "NUM_HEADER_BLOCKS", "NUM_PARAMS")):
        if first[i][0] != expected:
            raise Rpc3Error(f"{src}: header record {i + 1} must be keyword {expected}, "
                            f"found {first[i][0]!r}")
    fmt = first[0][1].upper()
    if fmt not in FORMATS:
        raise Rpc3Error(f"{src}: keyword FORMAT: unsupported {first[0][1]!r} "
                        f"(supported: {', '.join(FORMATS)})")
    n_blocks = _int(src, "NUM_HEADER_BLOCKS", first[1][1], lo=1)
    header_bytes = n_blocks * BLOCK_BYTES
    if header_bytes > len(buf):
        raise Rpc3Error(f"{src}: keyword NUM_HEADER_BLOCKS={n_blocks} needs {header_bytes} "
                        f"header bytes, file has {len(buf)} (truncated)")
    n_params = _int(src, "NUM_PARAMS", first[2][1], lo=3)
    if n_params > n_blocks * RECORDS_PER_BLOCK:
        raise Rpc3Error(f"{src}: keyword NUM_PARAMS={n_params} exceeds the "
                        f"{n_blocks * RECORDS_PER_BLOCK} records of {n_blocks} header blocks")
    params: dict[str, str] = {}
    for key, value in first + _records(buf, 3, n_params):
        if not key:
            continue
        if key in params:
            raise Rpc3Error(f"{src}: keyword {key} appears twice in the header")
        params[key] = value

    def need(key: str, context: str = "") -> str:
        try:
            return params[key]
        except KeyError:
            raise Rpc3Error(f"{src}: missing keyword {key}{context}") from None

    file_type = params.get("FILE_TYPE", "TIME_HISTORY").upper()
    if file_type != "TIME_HISTORY":
        raise Rpc3Error(f"{src}: keyword FILE_TYPE: only TIME_HISTORY is supported, "
                        f"got {params['FILE_TYPE']!r}")
    data_type = params.get("DATA_TYPE", "SHORT_INTEGER").upper()
    if data_type not in DATA_TYPES:
        raise Rpc3Error(f"{src}: keyword DATA_TYPE: unsupported {params['DATA_TYPE']!r} "
                        f"(supported: {', '.join(DATA_TYPES)})")
    n_ch = _int(src, "CHANNELS", need("CHANNELS"), lo=1)
    delta_t = _float(src, "DELTA_T", need("DELTA_T"))
    if delta_t <= 0:
        raise Rpc3Error(f"{src}: keyword DELTA_T must be > 0, got {delta_t}")
    ppf = _int(src, "PTS_PER_FRAME", need("PTS_PER_FRAME"), lo=1)
    ppg = _int(src, "PTS_PER_GROUP", need("PTS_PER_GROUP"), lo=1)
    if ppg % ppf:
        raise Rpc3Error(f"{src}: keyword PTS_PER_GROUP={ppg} is not a multiple of "
                        f"PTS_PER_FRAME={ppf}")
    frames = _int(src, "FRAMES", need("FRAMES"), lo=0)
    full_scale = _int(src, "INT_FULL_SCALE", params.get("INT_FULL_SCALE",
                                                        str(INT_FULL_SCALE_DEFAULT)), lo=1)
    if full_scale > 32767:
        raise Rpc3Error(f"{src}: keyword INT_FULL_SCALE={full_scale} exceeds 32767")
    stored = frames * ppf
    n_samples = stored
    if "SAMPLES" in params:
        n_samples = _int(src, "SAMPLES", params["SAMPLES"], lo=0)
        if n_samples > stored:
            raise Rpc3Error(f"{src}: keyword SAMPLES={n_samples} exceeds FRAMES*PTS_PER_FRAME"
                            f"={stored}")
    channels = []
    chan_keys = [k for k in params if ".CHAN_" in k]
    for n in range(1, n_ch + 1):
        ctx = f" (channel {n} of CHANNELS={n_ch})"
        name = _unquote(need(f"DESC.CHAN_{n}", ctx)) or f"CHAN_{n}"
        ctx = f" (channel {n} {name!r} of CHANNELS={n_ch})"
        unit = _unquote(need(f"UNITS.CHAN_{n}", ctx))
        if data_type == "SHORT_INTEGER":
            scale = _float(src, f"SCALE.CHAN_{n}", need(f"SCALE.CHAN_{n}", ctx))
            if scale == 0:
                raise Rpc3Error(f"{src}: keyword SCALE.CHAN_{n} (channel {name!r}) is zero")
        else:
            scale = 1.0
        lims = []
        for kw in ("LOWER_LIMIT", "UPPER_LIMIT"):
            raw = params.get(f"{kw}.CHAN_{n}")
            lims.append(None if raw is None else _float(src, f"{kw}.CHAN_{n}", raw))
        channels.append(Rpc3Channel(n, name, unit, scale, lims[0], lims[1]))
    extra = sorted(k for k in chan_keys
                   if (m := _CHAN_KEY.fullmatch(k)) and int(m.group(2)) > n_ch)
    if extra:
        raise Rpc3Error(f"{src}: keyword CHANNELS={n_ch} but the header describes more "
                        f"channels ({', '.join(extra[:4])}{' ...' if len(extra) > 4 else ''})")
    names = [c.name for c in channels]
    dup = sorted({x for x in names if names.count(x) > 1})
    if dup:
        raise Rpc3Error(f"{src}: duplicate channel names (DESC.CHAN_n) {dup}")

    # data size: complete last group (standard) or only its frames
    itemsize = 2 if data_type == "SHORT_INTEGER" else 4
    fpg = ppg // ppf
    groups = -(-frames // fpg)
    padded = groups * n_ch * ppg * itemsize
    last_pts = (frames - (groups - 1) * fpg) * ppf if groups else 0
    unpadded = ((groups - 1) * ppg + last_pts) * n_ch * itemsize if groups else 0
    available = len(buf) - header_bytes
    if available >= padded:
        padded_last = True
    elif available == unpadded:
        padded_last = False
    else:
        group_bytes = n_ch * ppg * itemsize
        g, c = available // group_bytes, (available % group_bytes) // (ppg * itemsize)
        raise Rpc3Error(
            f"{src}: data truncated in group {g + 1} of {groups}, channel {c + 1} "
            f"{names[c]!r}: CHANNELS={n_ch}, FRAMES={frames}, PTS_PER_FRAME={ppf}, "
            f"PTS_PER_GROUP={ppg}, DATA_TYPE={data_type} need {padded} data bytes, file has "
            f"{available}")
    time_type = params.get("TIME_TYPE")
    try:
        rate = snap_rate(1.0 / delta_t)
    except (OverflowError, ZeroDivisionError):
        rate = math.inf
    if not math.isfinite(rate):
        raise Rpc3Error(f"{src}: keyword DELTA_T={delta_t!r} gives no finite sample rate")
    return Rpc3Header(path=src, format=fmt, byte_order=FORMATS[fmt], data_type=data_type,
                      time_type=time_type, delta_t=delta_t, sample_rate=rate,
                      pts_per_frame=ppf, pts_per_group=ppg, frames=frames,
                      n_samples=n_samples, int_full_scale=full_scale,
                      header_bytes=header_bytes, channels=tuple(channels),
                      params=tuple(params.items()), padded_last_group=padded_last)


def decode_rpc3(buf: bytes, source: str = "<bytes>",
                channels: list[str] | tuple[str, ...] | None = None) -> TimeHistory:
    """Decode a whole RPC III file held in memory into a :class:`TimeHistory`.

    Args:
        buf: the file's bytes.
        source: file name for messages and :attr:`TimeHistory.source`.
        channels: channel names (DESC.CHAN_n) to return, in that order; all if ``None``.
    """
    hdr = parse_header(buf, source)
    names = list(hdr.names)
    if channels is None:
        cols = list(range(len(names)))
    else:
        missing = [c for c in channels if c not in names]
        if missing:
            raise Rpc3Error(f"{source}: no channel(s) {missing} (file has {names})")
        if len(set(channels)) != len(channels):
            raise Rpc3Error(f"{source}: channel selection {list(channels)} repeats a channel")
        cols = [names.index(c) for c in channels]
    n_ch = len(hdr.channels)
    ppg = hdr.pts_per_group
    dtype = np.dtype(hdr.byte_order + DATA_TYPES[hdr.data_type])
    stored = hdr.frames * hdr.pts_per_frame
    groups = -(-stored // ppg) if stored else 0
    raw = np.frombuffer(buf, dtype=dtype, offset=hdr.header_bytes,
                        count=(groups * ppg if hdr.padded_last_group else stored) * n_ch)
    if hdr.padded_last_group:
        per_ch = raw.reshape(groups, n_ch, ppg).transpose(1, 0, 2).reshape(n_ch, groups * ppg)
    else:
        full = (groups - 1) * ppg
        head = raw[:full * n_ch].reshape(groups - 1, n_ch, ppg).transpose(1, 0, 2)
        tail = raw[full * n_ch:].reshape(n_ch, stored - full)
        per_ch = np.concatenate([head.reshape(n_ch, full), tail], axis=1)
    with np.errstate(invalid="ignore"):  # signalling-NaN float32 patterns; rejected below
        data = per_ch[cols, :hdr.n_samples].T.astype(np.float64)
    if hdr.data_type == "SHORT_INTEGER":
        with np.errstate(over="ignore"):
            data *= np.array([hdr.channels[c].scale for c in cols])
    finite = np.asarray(np.isfinite(data).all(axis=0), dtype=bool)
    if not finite.all():
        bad = [hdr.channels[c].name for c, ok in zip(cols, finite.tolist(), strict=True)
               if not ok]
        raise Rpc3Error(f"{source}: non-finite samples in channel(s) {bad} "
                        f"(NaN/inf FLOATING_POINT data or SCALE overflow)")
    return TimeHistory(tuple(names[c] for c in cols), tuple(hdr.channels[c].unit for c in cols),
                       hdr.sample_rate, data, 0, source)


def _read_bytes(path: str | Path) -> bytes:
    try:
        return Path(path).read_bytes()
    except OSError as exc:
        raise Rpc3Error(f"{path}: cannot read: {exc.strerror or exc}") from None


def read_rpc3_header(path: str | Path) -> Rpc3Header:
    """Header of the RPC III file ``path`` (validated against the file size)."""
    return parse_header(_read_bytes(path), str(path))


def read_rpc3(path: str | Path,
              channels: list[str] | tuple[str, ...] | None = None) -> TimeHistory:
    """Read an RPC III time-history file. Units are the file's UNITS.CHAN_n as written.

    ``start_time_ns`` is 0: RPC III stores no absolute start time.
    """
    return decode_rpc3(_read_bytes(path), str(path), channels)


# --------------------------------------------------------------------------------------------
# writing


def _record(key: str, value: str, src: str) -> bytes:
    k = key.encode("latin-1")
    try:
        v = value.encode("latin-1")
    except UnicodeEncodeError:
        raise Rpc3Error(f"{src}: keyword {key}: value {value!r} is not Latin-1 text") from None
    if len(k) >= KEY_BYTES or len(v) >= VALUE_BYTES:
        raise Rpc3Error(f"{src}: keyword {key}: value {value!r} longer than "
                        f"{VALUE_BYTES - 1} bytes")
    return k.ljust(KEY_BYTES, b"\0") + v.ljust(VALUE_BYTES, b"\0")


def _quantise(th: TimeHistory, src: str, scales: list[float | None] | None,
              full_scale: int) -> tuple[np.ndarray, list[float]]:
    n_ch = len(th.names)
    if scales is not None and len(scales) != n_ch:
        raise Rpc3Error(f"{src}: {len(scales)} scales given for {n_ch} channels")
    out = np.empty(th.data.shape, dtype=np.int16)
    used = []
    for c, name in enumerate(th.names):
        x = th.data[:, c]
        peak = float(np.max(np.abs(x))) if x.size else 0.0
        given = None if scales is None else scales[c]
        if given is None:
            scale = peak / full_scale if peak > 0 else 1.0
            if scale == 0.0:
                raise Rpc3Error(f"{src}: channel {name!r}: peak {peak:.3g} too small to scale")
        else:
            scale = float(given)
            if not (math.isfinite(scale) and scale > 0):
                raise Rpc3Error(f"{src}: channel {name!r}: scale must be > 0, got {given}")
        q = np.rint(x / scale)
        over = np.abs(q) > full_scale
        if np.any(over):
            k = int(np.argmax(over))
            raise Rpc3Error(
                f"{src}: channel {name!r}: full-scale violation: sample {k} = {x[k]:.6g} "
                f"{th.units[c]} exceeds INT_FULL_SCALE*SCALE = {full_scale * scale:.6g}")
        out[:, c] = q.astype(np.int16)
        used.append(scale)
    return out, used


def encode_rpc3(th: TimeHistory, *, data_type: str = "SHORT_INTEGER",
                time_type: str = "RESPONSE", pts_per_frame: int = 1024,
                frames_per_group: int = 1, scales: list[float | None] | None = None,
                int_full_scale: int = INT_FULL_SCALE_DEFAULT, byte_order: str = "<",
                source: str = "<bytes>") -> bytes:
    """Encode ``th`` as RPC III file bytes (layout and scale choice: see module docstring).

    Args:
        data_type: ``SHORT_INTEGER`` (int16 with per-channel SCALE) or ``FLOATING_POINT``.
        time_type: TIME_TYPE keyword (``DRIVE``, ``RESPONSE``, ...).
        pts_per_frame: PTS_PER_FRAME, a power of two (MTS: 256 ... 8192).
        frames_per_group: frames per group, a power of two; PTS_PER_GROUP = product.
        scales: optional fixed SCALE per channel (``None`` entries: automatic).
        int_full_scale: INT_FULL_SCALE, the largest |q| allowed (<= 32767).
        byte_order: ``"<"`` (FORMAT BINARY_IEEE_LITTLE_END) or ``">"`` (BINARY_IEEE_BIG_END).
    """
    src = source
    data_type = data_type.upper()
    if data_type not in DATA_TYPES:
        raise Rpc3Error(f"{src}: unsupported DATA_TYPE {data_type!r}")
    time_type = time_type.upper()
    if time_type not in TIME_TYPES:
        raise Rpc3Error(f"{src}: unsupported TIME_TYPE {time_type!r} (one of {TIME_TYPES})")
    for label, v in (("pts_per_frame", pts_per_frame), ("frames_per_group", frames_per_group)):
        if v < 1 or v & (v - 1):
            raise Rpc3Error(f"{src}: {label} must be a power of two, got {v}")
    if not 1 <= int_full_scale <= 32767:
        raise Rpc3Error(f"{src}: INT_FULL_SCALE must be in 1..32767, got {int_full_scale}")
    if byte_order not in ("<", ">"):
        raise Rpc3Error(f"{src}: byte_order must be '<' or '>', got {byte_order!r}")
    finite = np.isfinite(th.data).all(axis=0)
    if not finite.all():
        bad = [n for n, ok in zip(th.names, finite, strict=True) if not ok]
        raise Rpc3Error(f"{src}: channel(s) {bad} contain NaN/inf samples")
    n_ch = len(th.names)
    if n_ch == 0:
        raise Rpc3Error(f"{src}: no channels to write")
    n = th.n_samples
    ppg = pts_per_frame * frames_per_group
    frames = -(-n // pts_per_frame)
    groups = -(-frames // frames_per_group)
    total = groups * ppg

    if data_type == "SHORT_INTEGER":
        values, used_scales = _quantise(th, src, scales, int_full_scale)
        limits = [(-int_full_scale * s, int_full_scale * s) for s in used_scales]
    else:
        if np.any(np.abs(th.data) > np.finfo(np.float32).max):
            raise Rpc3Error(f"{src}: samples exceed the float32 range")
        values = th.data.astype(np.float32)
        used_scales = [1.0] * n_ch
        limits = [(float(values[:, c].min()), float(values[:, c].max())) if n else (0.0, 0.0)
                  for c in range(n_ch)]
    dtype = np.dtype(byte_order + DATA_TYPES[data_type])
    padded = np.empty((total, n_ch), dtype=dtype)
    padded[:n] = values
    padded[n:] = values[-1] if n else 0
    body = padded.T.reshape(n_ch, groups, ppg).transpose(1, 0, 2).tobytes()

    fmt = "BINARY_IEEE_LITTLE_END" if byte_order == "<" else "BINARY_IEEE_BIG_END"
    recs: list[tuple[str, str]] = [
        ("FILE_TYPE", "TIME_HISTORY"), ("TIME_TYPE", time_type),
        ("DATA_TYPE", data_type), ("CHANNELS", str(n_ch)), ("DELTA_T", repr(1.0 / th.sample_rate)),
        ("PTS_PER_FRAME", str(pts_per_frame)), ("PTS_PER_GROUP", str(ppg)),
        ("FRAMES", str(frames)), ("SAMPLES", str(n)), ("INT_FULL_SCALE", str(int_full_scale)),
        ("HALF_FRAMES", "0"), ("REPEATS", "1"), ("BYPASS_FILTER", "0"),
        ("DATE", datetime.now(UTC).strftime("%d-%b-%Y %H:%M:%S")),
        ("OPERATION", "coach_rig_ros"),
    ]
    for c, (name, unit) in enumerate(zip(th.names, th.units, strict=True), start=1):
        recs += [(f"DESC.CHAN_{c}", name), (f"UNITS.CHAN_{c}", unit),
                 (f"SCALE.CHAN_{c}", repr(used_scales[c - 1])),
                 (f"LOWER_LIMIT.CHAN_{c}", repr(limits[c - 1][0])),
                 (f"UPPER_LIMIT.CHAN_{c}", repr(limits[c - 1][1]))]
    n_params = len(recs) + 3
    n_blocks = -(-n_params // RECORDS_PER_BLOCK)
    head = [("FORMAT", fmt), ("NUM_HEADER_BLOCKS", str(n_blocks)), ("NUM_PARAMS", str(n_params))]
    header = b"".join(_record(k, v, src) for k, v in head + recs)
    header = header.ljust(n_blocks * BLOCK_BYTES, b"\0")
    return header + body


def write_rpc3(th: TimeHistory, path: str | Path, *, data_type: str = "SHORT_INTEGER",
               time_type: str | None = None, pts_per_frame: int = 1024,
               frames_per_group: int = 1, scales: list[float | None] | None = None,
               int_full_scale: int = INT_FULL_SCALE_DEFAULT, byte_order: str = "<") -> Path:
    """Write ``th`` to ``path`` atomically (nothing is written if encoding fails).

    TIME_TYPE defaults from the extension: ``.drv`` -> DRIVE, ``.rsp``/``.tim``/``.rpc`` ->
    RESPONSE. Other arguments: see :func:`encode_rpc3`. Returns the path written.
    """
    path = Path(path)
    if time_type is None:
        time_type = EXTENSION_TIME_TYPES.get(path.suffix.lower(), "RESPONSE")
    buf = encode_rpc3(th, data_type=data_type, time_type=time_type, pts_per_frame=pts_per_frame,
                      frames_per_group=frames_per_group, scales=scales,
                      int_full_scale=int_full_scale, byte_order=byte_order, source=str(path))
    try:
        with atomic_write(path, "wb") as fh:
            fh.write(buf)
    except OSError as exc:
        raise Rpc3Error(f"{path}: cannot write: {exc.strerror or exc}") from None
    return path
