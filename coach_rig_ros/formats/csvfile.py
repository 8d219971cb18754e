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
* Every data cell must be a finite number; the error names file, row and channel.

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


def _parse_rows(src: str, rows: list[list[str]], first_line: int,
                header: list[str]) -> np.ndarray:
    """Rows of strings -> float array; the error names line and column of the first bad cell."""
    n_col = len(header)
    text = "\n".join(",".join(r) for r in rows)
    try:
        arr = np.loadtxt(io.StringIO(text), delimiter=",", ndmin=2, dtype=np.float64)
        if arr.shape == (len(rows), n_col) and np.isfinite(arr).all():
            return arr
    except ValueError:
        pass
    for i, row in enumerate(rows):
        if len(row) != n_col:
            raise CsvError(f"{src}: line {first_line + i}: {len(row)} fields, header has "
                           f"{n_col}")
        for j, cell in enumerate(row):
            try:
                v = float(cell)
            except ValueError:
                raise CsvError(f"{src}: line {first_line + i}, channel {header[j]!r}: "
                               f"not a number: {cell!r}") from None
            if not np.isfinite(v):
                raise CsvError(f"{src}: line {first_line + i}, channel {header[j]!r}: "
                               f"non-finite value {cell!r}")
    raise CsvError(f"{src}: cannot parse data rows")  # pragma: no cover - loadtxt disagreed


def read_csv(path: str | Path, rate: float | None = None,
             channels: list[str] | tuple[str, ...] | None = None, *, delimiter: str = ",",
             time_column: str | None = None, units_row: bool | None = None) -> TimeHistory:
    """Read a CSV time history (layout in the module docstring).

    Args:
        path: the file.
        rate: sample rate [Hz]; required without a time column.
        channels: channel names to return (in that order); all non-time columns if ``None``.
        delimiter: field separator.
        time_column: name of the time column; default: auto-detect by name.
        units_row: whether line 2 holds units; default: auto-detect.
    """
    src = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise CsvError(f"{src}: cannot read: {exc}") from None
    rows = [[c.strip() for c in r] for r in csv.reader(io.StringIO(text), delimiter=delimiter)]
    rows = [r for r in rows if any(r)]
    if not rows:
        raise CsvError(f"{src}: empty file")
    header = rows[0]
    if any(not h for h in header):
        raise CsvError(f"{src}: header row has an empty column name at column "
                       f"{header.index('') + 1}")
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise CsvError(f"{src}: duplicate column names {dup}")
    body = rows[1:]
    has_units = (bool(body) and any(not _is_number(c) for c in body[0] if c)) \
        if units_row is None else units_row
    if has_units:
        if not body or len(body[0]) != len(header):
            raise CsvError(f"{src}: units row (line 2) must have {len(header)} fields")
        units = body[0]
        body = body[1:]
    else:
        units = [""] * len(header)
    first_line = 3 if has_units else 2
    if time_column is None:
        tcol = next((i for i, h in enumerate(header) if h.lower() in TIME_COLUMN_NAMES), None)
    else:
        if time_column not in header:
            raise CsvError(f"{src}: no time column {time_column!r} (columns: {header})")
        tcol = header.index(time_column)
    values = _parse_rows(src, body, first_line, header) if body \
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
                               f"{first_line + k} (t={t[k]!r}) is {dev[k] / dt:.3g} sample "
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
