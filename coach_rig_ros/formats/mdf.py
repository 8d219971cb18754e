"""ASAM MDF (v3/v4, ``.mf4``/``.mdf``) import through :mod:`asammdf`.

Channels are selected by name (``channels=None``: every numeric, non-master channel of every
channel group). A name that occurs in several channel groups is taken from its first occurrence
(lowest group index). Values are the physical values (asammdf applies the channel conversion);
units are the MDF channel units as stored.

Common time base. MDF channel groups have their own (not necessarily equidistant) time stamps
:math:`\\tau_i`. The result covers the overlap of all selected channels,
:math:`[t_a, t_b] = [\\max_c \\tau_{c,0}, \\min_c \\tau_{c,end}]`:

* ``rate=None``: allowed only when every selected channel shares one equidistant raster (same
  time stamps); those samples are returned unchanged. Otherwise :class:`MdfError` lists the
  channels and their rates and asks for ``rate``.
* ``rate`` given: the grid is :math:`t_k = t_a + k/f_s`, :math:`k = 0 \\ldots
  \\lfloor (t_b - t_a) f_s \\rfloor`, and each channel is linearly interpolated onto it
  (:func:`numpy.interp`). A channel whose native rate (median of :math:`1/\\Delta\\tau`) exceeds
  :math:`1.25 f_s` is first low-pass filtered — 8th-order Butterworth, cut-off
  :math:`0.4 f_s`, applied forward and backward (:func:`scipy.signal.sosfiltfilt`, zero phase)
  on its own samples — so down-sampling does not alias.

``start_time_ns`` = MDF header start time (ns since the Unix epoch) + :math:`t_a`.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
from scipy import signal

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.formats.resample import snap_rate
from coach_rig_ros.timehistory import TimeHistory

ANTIALIAS_RATIO = 1.25
ANTIALIAS_CUTOFF = 0.4
ANTIALIAS_ORDER = 8


class MdfError(CoachRigError):
    """Unreadable MDF file, missing or unusable channel, or no common time base."""


def _load(path: str | Path):  # type: ignore[no-untyped-def]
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


def read_mdf(path: str | Path, channels: list[str] | tuple[str, ...] | None = None,
             rate: float | None = None) -> TimeHistory:
    """Read channels of an MDF file onto a common time base (method: module docstring).

    Raises:
        MdfError: file unreadable, channel missing (message names file and channel),
            non-numeric channel, no time overlap, differing rasters without ``rate``.
    """
    src = str(path)
    if rate is not None and not (np.isfinite(rate) and rate > 0):
        raise MdfError(f"{src}: rate must be > 0, got {rate}")
    mdf = _load(path)
    try:
        db = mdf.channels_db
        masters = set(mdf.masters_db.items())
        if channels is None:
            names = []
            for name, occ in db.items():
                if all((g, i) in masters for g, i in occ) or name in names:
                    continue
                names.append(name)
        else:
            missing = [c for c in channels if c not in db]
            if missing:
                raise MdfError(f"{src}: no channel(s) {missing} in the MDF file")
            names = list(channels)
        sigs = {}
        for name in names:
            group, index = next(((g, i) for g, i in db[name] if (g, i) not in masters),
                                db[name][0])
            try:
                sig = mdf.get(name, group=group, index=index)
            except Exception as exc:
                raise MdfError(f"{src}: channel {name!r}: cannot read: {exc}") from None
            samples = np.asarray(sig.samples)
            if samples.ndim != 1 or not np.issubdtype(samples.dtype, np.number) \
                    or np.iscomplexobj(samples):
                if channels is None:
                    continue
                raise MdfError(f"{src}: channel {name!r} is not a numeric scalar channel")
            t = np.asarray(sig.timestamps, dtype=np.float64)
            if t.size < 2:
                raise MdfError(f"{src}: channel {name!r} has {t.size} samples")
            x = samples.astype(np.float64)
            if not np.isfinite(x).all():
                raise MdfError(f"{src}: channel {name!r} contains NaN/inf samples")
            if np.any(np.diff(t) <= 0):
                raise MdfError(f"{src}: channel {name!r}: time stamps not increasing")
            sigs[name] = (t, x, str(sig.unit or "").strip())
        start = mdf.header.start_time
    finally:
        mdf.close()
    if not sigs:
        raise MdfError(f"{src}: no numeric channels")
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
            raise MdfError(f"{src}: channels have different or non-equidistant time rasters "
                           f"(rates {rates} Hz); give a common rate")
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
