"""CSV time histories.

Layout (read and written)::

    time,ACFNHX,DFAHZ        <- header row: channel names (a time column is optional)
    s,g,mm                   <- optional units row
    0.0,0.0123,-1.5          <- one row per sample, ``delimiter``-separated
    0.001953125,...

* The units row is recognised when a field of the second row is not a number (or forced
  with ``units_row=True/False``). Without one, every unit is ``""``; give the unit in the
  mapping file then.
* Time column: the column named ``time_column`` or, by default, the first header matching
  ``time``/``t``/``time_s``/``zeit`` (case-insensitive) — values in seconds. The samples must be
  equidistant: with :math:`\\Delta t = (t_{n-1} - t_0)/(n-1)`, every
  :math:`|t_k - (t_0 + k\\Delta t)| \\le 0.01\\,\\Delta t` (1 % jitter), else :class:`CsvError`
  names the row. :math:`f_s = 1/\\Delta t`, snapped to 0.001 Hz
  (:func:`~coach_rig_ros.formats.resample.snap_rate`); ``start_time_ns = round(t_0 \\cdot 10^9)``.
* Without a time column ``rate`` [Hz] is required; with both, they must agree (1e-6 relative).
* Every data cell must be a finite number; the error names file, line and channel. Text is
  read as UTF-8 (BOM allowed), falling back to Windows-1252; ``decimal=","`` reads
  ``1,5;2,25``-style files (with ``delimiter=";"``).

The writer emits ``time`` + channels, a units row (``s`` for time), and values printed with
``%.17g`` so float64 data read back bit-exact. Time is
:math:`t_k = \\mathrm{start\\_time\\_ns}\\cdot 10^{-9} + k/f_s`.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.formats.atomic import atomic_write
from coach_rig_ros.formats.resample import snap_rate
from coach_rig_ros.timehistory import TimeHistory

TIME_COLUMN_NAMES = ("time", "t", "time_s", "zeit")
JITTER_TOL = 0.01
"""Largest allowed deviation of a time stamp from the equidistant grid [fraction of dt]."""


class CsvError(CoachRigError):
    """Unreadable or inconsistent CSV time history."""


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def _parse_body(src: str, lines: list[str], numbers: list[int], header: list[str],
                delimiter: str, decimal: str) -> np.ndarray:
    """Data lines -> float array (fast path: :func:`numpy.loadtxt`; on failure a cell-by-cell
    pass that handles quoted cells and names the line and channel of the first bad one)."""
    n_col = len(header)
    body = "\n".join(lines[i] for i in numbers)
    if decimal != ".":
        body = body.replace(decimal, ".")
    try:
        arr = np.loadtxt(io.StringIO(body), delimiter=delimiter, ndmin=2, comments=None,
                         dtype=np.float64)
        if arr.shape == (len(numbers), n_col) and np.isfinite(arr).all():
            return arr
    except ValueError:
        pass
    out = np.empty((len(numbers), n_col))
    for r, i in enumerate(numbers):
        row = next(csv.reader([lines[i]], delimiter=delimiter))
        if len(row) != n_col:
            raise CsvError(f"{src}: line {i + 1}: {len(row)} fields, header has {n_col}")
        for j, cell in enumerate(row):
            try:
                v = float(cell.strip().replace(decimal, "."))
            except ValueError:
                raise CsvError(f"{src}: line {i + 1}, channel {header[j]!r}: not a number: "
                               f"{cell.strip()!r}") from None
            if not np.isfinite(v):
                raise CsvError(f"{src}: line {i + 1}, channel {header[j]!r}: non-finite value "
                               f"{cell.strip()!r}")
            out[r, j] = v
    return out


def _decode(raw: bytes) -> str:
    """UTF-8 (with or without BOM), else Windows-1252, else Latin-1 (never fails)."""
    for enc in ("utf-8-sig", "cp1252"):
        try:
            return raw.decode(enc)
        except UnicodeDecodeError:
            continue
    return raw.decode("latin-1")


def read_csv(path: str | Path, rate: float | None = None,
             channels: list[str] | tuple[str, ...] | None = None, *, delimiter: str = ",",
             time_column: str | None = None, units_row: bool | None = None,
             decimal: str = ".") -> TimeHistory:
    """Read a CSV time history (layout in the module docstring).

    Args:
        path: the file.
        rate: sample rate [Hz]; required without a time column.
        channels: channel names to return (in that order); all non-time columns if ``None``.
        delimiter: field separator.
        time_column: name of the time column; default: auto-detect by name.
        units_row: whether line 2 holds units; default: auto-detect.
        decimal: decimal separator, ``"."`` or ``","`` (then use another delimiter, e.g. ``;``).
    """
    src = str(path)
    if decimal not in (".", ","):
        raise CsvError(f"{src}: decimal separator must be '.' or ',', got {decimal!r}")
    if decimal == delimiter:
        raise CsvError(f"{src}: decimal separator and delimiter are both {delimiter!r}")
    try:
        lines = _decode(Path(path).read_bytes()).splitlines()
    except OSError as exc:
        raise CsvError(f"{src}: cannot read: {exc.strerror or exc}") from None
    numbers = [i for i, line in enumerate(lines) if line.strip()]
    if not numbers:
        raise CsvError(f"{src}: empty file")
    header = [c.strip() for c in next(csv.reader([lines[numbers[0]]], delimiter=delimiter))]
    if any(not h for h in header):
        raise CsvError(f"{src}: header row has an empty column name at column "
                       f"{header.index('') + 1}")
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise CsvError(f"{src}: duplicate column names {dup}")
    numbers = numbers[1:]
    second = [c.strip() for c in next(csv.reader([lines[numbers[0]]], delimiter=delimiter))] \
        if numbers else []
    if units_row is None:
        units_row = any(not _is_number(c.replace(decimal, ".")) for c in second if c)
    if units_row:
        if len(second) != len(header):
            raise CsvError(f"{src}: units row must have {len(header)} fields")
        units = second
        numbers = numbers[1:]
    else:
        units = [""] * len(header)
    if time_column is None:
        tcol = next((i for i, h in enumerate(header) if h.lower() in TIME_COLUMN_NAMES), None)
    else:
        if time_column not in header:
            raise CsvError(f"{src}: no time column {time_column!r} (columns: {header})")
        tcol = header.index(time_column)
    values = _parse_body(src, lines, numbers, header, delimiter, decimal) if numbers \
        else np.zeros((0, len(header)))
    start_ns = 0
    if tcol is not None:
        t = values[:, tcol]
        if len(t) >= 2:
            dt = (t[-1] - t[0]) / (len(t) - 1)
            if not dt > 0:
                raise CsvError(f"{src}: time column {header[tcol]!r} is not increasing")
            dev = np.abs(t - (t[0] + np.arange(len(t)) * dt))
            k = int(np.argmax(dev))
            if dev[k] > JITTER_TOL * dt:
                raise CsvError(f"{src}: time column {header[tcol]!r} is not equidistant: line "
                               f"{numbers[k] + 1} (t={t[k]!r}) is {dev[k] / dt:.3g} sample "
                               f"intervals off the grid of dt={dt:.6g} s")
            file_rate = snap_rate(1.0 / dt)
            if rate is not None and abs(file_rate - rate) > 1e-6 * rate:
                raise CsvError(f"{src}: time column gives {file_rate:g} Hz but rate={rate:g} "
                               f"Hz was given")
            rate = file_rate if rate is None else rate
        if len(t):
            start_ns = round(float(t[0]) * 1e9)
    if rate is None:
        raise CsvError(f"{src}: no time column ({'/'.join(TIME_COLUMN_NAMES)}) and no sample "
                       f"rate given")
    data_cols = [i for i in range(len(header)) if i != tcol]
    names = [header[i] for i in data_cols]
    if channels is not None:
        missing = [c for c in channels if c not in names]
        if missing:
            raise CsvError(f"{src}: no channel(s) {missing} (file has {names})")
        data_cols = [header.index(c) for c in channels]
    return TimeHistory(tuple(header[i] for i in data_cols), tuple(units[i] for i in data_cols),
                       float(rate), values[:, data_cols], start_ns, src)


def write_csv(th: TimeHistory, path: str | Path, *, delimiter: str = ",") -> Path:
    """Write ``th`` atomically as CSV with a time column and a units row; returns the path."""
    src = str(path)
    bad = [n for n in th.names if delimiter in n or '"' in n or "\n" in n]
    if "time" in th.names or bad:
        raise CsvError(f"{src}: channel names {bad or ['time']} cannot be written as CSV "
                       f"columns")
    t = th.start_time_ns * 1e-9 + np.arange(th.n_samples) / th.sample_rate
    table = np.column_stack([t, th.data]) if th.n_samples else np.zeros((0, len(th.names) + 1))
    try:
        with atomic_write(path, "w", encoding="utf-8", newline="") as fh:
            fh.write(delimiter.join(("time", *th.names)) + "\n")
            fh.write(delimiter.join(("s", *th.units)) + "\n")
            np.savetxt(fh, table, fmt="%.17g", delimiter=delimiter)
    except OSError as exc:
        raise CsvError(f"{src}: cannot write: {exc.strerror or exc}") from None
    return Path(path)
