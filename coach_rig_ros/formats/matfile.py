"""MATLAB ``.mat`` time histories (MAT v5/v7 through :mod:`scipy.io`; v7.3/HDF5 is rejected).

Two layouts are read; the first is also written:

1. **Matrix layout** (written by :func:`write_mat`)::

       data   n x m double   samples x channels
       names  1 x m cell     channel names (char)
       units  1 x m cell     channel units (char)
       fs     scalar         sample rate [Hz]
       t0     scalar         time of the first sample [s] (optional, default 0)

2. **Per-channel layout**: one real numeric vector per channel, all of one length ``n``, the
   variable name being the channel name, plus either ``fs`` [Hz] or a time vector ``time``/``t``
   [s] (equidistant within 1 % of dt, as for CSV); optional ``units``: a struct with one char
   field per channel. Variables that are not numeric vectors of length ``n`` are ignored.

Float64 data round-trip bit-exact. ``start_time_ns = round(t0 * 1e9)``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import scipy.io

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.formats.atomic import atomic_write
from coach_rig_ros.formats.resample import snap_rate
from coach_rig_ros.timehistory import TimeHistory

JITTER_TOL = 0.01
RESERVED = ("data", "names", "units", "fs", "t0", "time", "t")


class MatError(CoachRigError):
    """Unreadable or inconsistent .mat time history."""


def _strings(src: str, key: str, value: Any, m: int) -> list[str]:
    if isinstance(value, str):
        value = [value]
    if isinstance(value, np.ndarray):
        value = value.ravel().tolist()
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise MatError(f"{src}: variable {key!r} must be a cell array of strings")
    if len(value) != m:
        raise MatError(f"{src}: variable {key!r} has {len(value)} entries for {m} channels")
    return [v.strip() for v in value]


def _scalar(src: str, key: str, value: Any) -> float:
    arr = np.asarray(value)
    if arr.size != 1 or not np.issubdtype(arr.dtype, np.number):
        raise MatError(f"{src}: variable {key!r} must be a numeric scalar")
    v = float(arr.ravel()[0])
    if not np.isfinite(v):
        raise MatError(f"{src}: variable {key!r} is not finite")
    return v


def _rate_from_time(src: str, key: str, t: np.ndarray) -> tuple[float, float]:
    if t.size < 2:
        raise MatError(f"{src}: time vector {key!r} needs at least 2 samples")
    dt = (t[-1] - t[0]) / (t.size - 1)
    if not dt > 0:
        raise MatError(f"{src}: time vector {key!r} is not increasing")
    dev = np.abs(t - (t[0] + np.arange(t.size) * dt))
    k = int(np.argmax(dev))
    if dev[k] > JITTER_TOL * dt:
        raise MatError(f"{src}: time vector {key!r} is not equidistant at index {k}")
    return snap_rate(1.0 / dt), float(t[0])


def _finite(src: str, names: list[str], data: np.ndarray) -> None:
    ok = np.isfinite(data).all(axis=0)
    if not ok.all():
        bad = [n for n, good in zip(names, ok, strict=True) if not good]
        raise MatError(f"{src}: channel(s) {bad} contain NaN/inf samples")


def read_mat(path: str | Path, rate: float | None = None,
             channels: list[str] | tuple[str, ...] | None = None) -> TimeHistory:
    """Read a .mat time history (either layout). ``rate`` is used when the file has neither
    ``fs`` nor a time vector; if the file has one, they must agree (1e-6 relative)."""
    src = str(path)
    try:
        mat = scipy.io.loadmat(str(path), simplify_cells=True)
    except NotImplementedError:
        raise MatError(f"{src}: MATLAB v7.3 (HDF5) files are not supported; save with "
                       f"-v7") from None
    except (OSError, ValueError, TypeError) as exc:
        raise MatError(f"{src}: cannot read: {exc}") from None
    mat = {k: v for k, v in mat.items() if not k.startswith("__")}
    t0 = _scalar(src, "t0", mat["t0"]) if "t0" in mat else 0.0
    file_rate = _scalar(src, "fs", mat["fs"]) if "fs" in mat else None
    if "data" in mat and "names" in mat:
        data = np.asarray(mat["data"])
        if not np.issubdtype(data.dtype, np.number) or np.iscomplexobj(data):
            raise MatError(f"{src}: variable 'data' must be a real numeric matrix")
        names_raw = mat["names"]
        m = 1 if isinstance(names_raw, str) else len(np.ravel(np.asarray(names_raw,
                                                                         dtype=object)))
        names = _strings(src, "names", names_raw, m)
        if data.ndim <= 1:  # simplify_cells squeezes n x 1 and 1 x m matrices
            data = data.reshape(-1, m) if m > 1 else data.reshape(-1, 1)
        if data.ndim != 2 or data.shape[1] != m:
            raise MatError(f"{src}: variable 'data' has shape {data.shape}, 'names' has "
                           f"{m} entries")
        units = _strings(src, "units", mat["units"], m) if "units" in mat else [""] * m
        data = data.astype(np.float64)
    else:
        tkey = next((k for k in ("time", "t") if k in mat), None)
        t = None if tkey is None else np.asarray(mat[tkey], dtype=np.float64).ravel()
        cand = {k: np.asarray(v) for k, v in mat.items() if k not in RESERVED
                and isinstance(v, np.ndarray) and v.ndim == 1 and v.size > 1
                and np.issubdtype(v.dtype, np.number) and not np.iscomplexobj(v)}
        if t is not None:
            cand = {k: v for k, v in cand.items() if v.size == t.size}
        if not cand:
            raise MatError(f"{src}: no channel variables (numeric vectors) and no "
                           f"'data'+'names' matrix")
        lengths = {v.size for v in cand.values()}
        if len(lengths) > 1:
            raise MatError(f"{src}: channel vectors have different lengths "
                           f"{ {k: v.size for k, v in cand.items()} }")
        names = list(cand)
        data = np.column_stack([cand[k].astype(np.float64) for k in names])
        units_struct = mat.get("units", {})
        if not isinstance(units_struct, dict):
            raise MatError(f"{src}: variable 'units' must be a struct with one field per "
                           f"channel in the per-channel layout")
        units = [str(units_struct.get(k, "")).strip() for k in names]
        if t is not None:
            tr, t0 = _rate_from_time(src, tkey or "time", t)
            if file_rate is not None and abs(tr - file_rate) > 1e-6 * file_rate:
                raise MatError(f"{src}: time vector gives {tr:g} Hz but fs = {file_rate:g}")
            file_rate = tr
    if file_rate is not None and rate is not None and abs(file_rate - rate) > 1e-6 * rate:
        raise MatError(f"{src}: file sample rate {file_rate:g} Hz but rate={rate:g} Hz given")
    fs = file_rate if file_rate is not None else rate
    if fs is None:
        raise MatError(f"{src}: no 'fs', no time vector and no sample rate given")
    if not fs > 0:
        raise MatError(f"{src}: sample rate must be > 0, got {fs}")
    _finite(src, names, data)
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise MatError(f"{src}: duplicate channel names {dup}")
    if channels is not None:
        missing = [c for c in channels if c not in names]
        if missing:
            raise MatError(f"{src}: no channel(s) {missing} (file has {names})")
        cols = [names.index(c) for c in channels]
        names, units, data = [names[c] for c in cols], [units[c] for c in cols], data[:, cols]
    return TimeHistory(tuple(names), tuple(units), float(fs), data, round(t0 * 1e9), src)


def write_mat(th: TimeHistory, path: str | Path) -> Path:
    """Write ``th`` atomically in the matrix layout (MAT v5, compressed); returns the path."""
    src = str(path)
    content = {
        "data": np.asarray(th.data, dtype=np.float64).reshape(th.n_samples, len(th.names)),
        "names": np.array(list(th.names), dtype=object).reshape(1, -1),
        "units": np.array(list(th.units), dtype=object).reshape(1, -1),
        "fs": float(th.sample_rate),
        "t0": th.start_time_ns * 1e-9,
    }
    try:
        with atomic_write(path, "wb") as fh:
            scipy.io.savemat(fh, content, do_compression=True, oned_as="column")
    except OSError as exc:
        raise MatError(f"{src}: cannot write: {exc.strerror or exc}") from None
    return Path(path)
