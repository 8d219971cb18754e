"""One entry point for lab files: read any supported format, merge files, export.

Formats by extension (case-insensitive):

=====================  ==========================================  =========================
extension              reader                                      writer (``export``)
=====================  ==========================================  =========================
.rsp .drv .tim .rpc    :func:`~coach_rig_ros.formats.rpc3.read_rpc3`  ``rpc3``
.mf4 .mdf              :func:`~coach_rig_ros.formats.mdf.read_mdf`    —
.csv                   :func:`~coach_rig_ros.formats.csvfile.read_csv`  ``csv``
.mat                   :func:`~coach_rig_ros.formats.matfile.read_mat`  ``mat``
=====================  ==========================================  =========================

Merging: channels of several files side by side. All inputs must have one sample rate, or a
common ``rate`` is given and each input is resampled to it
(:func:`~coach_rig_ros.formats.resample.resample`, polyphase, rational ratio). Time alignment:
inputs are aligned on their ``start_time_ns``; the offset of each input from the latest start
must be a whole number of samples (within 1 % of a sample), and the merged history covers the
common interval (later start, earlier end). Files without absolute time (RPC III) have start 0,
i.e. they are aligned on their first sample.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.formats.csvfile import read_csv, write_csv
from coach_rig_ros.formats.matfile import read_mat, write_mat
from coach_rig_ros.formats.mdf import read_mdf
from coach_rig_ros.formats.resample import resample, same_rate
from coach_rig_ros.formats.rpc3 import read_rpc3, write_rpc3
from coach_rig_ros.timehistory import TimeHistory

RPC3_EXTENSIONS = (".rsp", ".drv", ".tim", ".rpc")
MDF_EXTENSIONS = (".mf4", ".mdf")
EXPORT_FORMATS = ("rpc3", "csv", "mat")


class ImporterError(CoachRigError):
    """Unsupported file type, or files that cannot be merged."""


def read_any(path: str | Path, rate: float | None = None,
             channels: list[str] | tuple[str, ...] | None = None) -> TimeHistory:
    """Read a lab file by extension (table in the module docstring).

    ``rate``: for MDF the common rate of the channels; for CSV/MAT the sample rate when the file
    carries none; for RPC III (which always carries DELTA_T) the file is resampled to it.
    Format-specific errors (:class:`Rpc3Error`, :class:`MdfError`, :class:`CsvError`,
    :class:`MatError`) pass through; all subclass :class:`CoachRigError`.
    """
    ext = Path(path).suffix.lower()
    if ext in RPC3_EXTENSIONS:
        th = read_rpc3(path, channels)
        return th if rate is None else resample(th, rate)
    if ext in MDF_EXTENSIONS:
        return read_mdf(path, channels, rate)
    if ext == ".csv":
        return read_csv(path, rate, channels)
    if ext == ".mat":
        return read_mat(path, rate, channels)
    raise ImporterError(f"{path}: unsupported file type {ext!r} (supported: "
                        f"{', '.join(RPC3_EXTENSIONS + MDF_EXTENSIONS + ('.csv', '.mat'))})")


def merge(histories: list[TimeHistory] | tuple[TimeHistory, ...],
          rate: float | None = None) -> TimeHistory:
    """Merge several histories (e.g. one per lab file) into one (rules: module docstring).

    Raises:
        ImporterError: no input; mixed sample rates without ``rate`` (names every file and its
            rate); a channel in several files (names channel and files); start times not a
            whole number of samples apart; no common time interval.
    """
    if not histories:
        raise ImporterError("merge: no time histories given")
    if rate is None:
        r0 = histories[0].sample_rate
        if not all(same_rate(h.sample_rate, r0) for h in histories):
            rates = ", ".join(f"{h.source or '?'}: {h.sample_rate:g} Hz" for h in histories)
            raise ImporterError(f"mixed sample rates ({rates}); give a common rate to "
                                f"resample to")
        hs = list(histories)
        fs = r0
    else:
        hs = [resample(h, rate) for h in histories]
        fs = float(rate)
    owner: dict[str, str] = {}
    for h in hs:
        for n in h.names:
            if n in owner:
                raise ImporterError(f"channel {n!r} is in both {owner[n] or '?'} and "
                                    f"{h.source or '?'}")
            owner[n] = h.source
    latest = max(hs, key=lambda h: h.start_time_ns)
    t_start = latest.start_time_ns
    offsets = []
    for h in hs:
        k = (t_start - h.start_time_ns) * 1e-9 * fs
        if abs(k - round(k)) > 0.01:
            raise ImporterError(f"{h.source or '?'} starts {k:.3f} samples before "
                                f"{latest.source or '?'}: not a whole number of samples, the "
                                f"files are not on a common sample grid")
        offsets.append(round(k))
    n = min(h.n_samples - o for h, o in zip(hs, offsets, strict=True))
    if n <= 0:
        raise ImporterError("files do not overlap in time: "
                            + ", ".join(h.source or "?" for h in hs))
    data = np.concatenate([h.data[o:o + n] for h, o in zip(hs, offsets, strict=True)], axis=1)
    names = tuple(nm for h in hs for nm in h.names)
    units = tuple(u for h in hs for u in h.units)
    source = " + ".join(h.source for h in hs if h.source)
    return TimeHistory(names, units, fs, data, t_start, source)


def read_many(paths: list[str | Path] | tuple[str | Path, ...], rate: float | None = None,
              channels: list[str] | tuple[str, ...] | None = None, *,
              file_rate: float | None = None) -> TimeHistory:
    """Read each file and :func:`merge` them; ``channels`` selects from the merged result.

    Args:
        paths: lab files (any supported extension).
        rate: common output rate [Hz]; required when the files' rates differ. MDF files are
            interpolated onto it directly (:func:`read_mdf`), others resampled in the merge.
        channels: channel names to keep, in that order (all if ``None``).
        file_rate: sample rate of CSV/MAT files that carry no time base of their own.
    """
    hs = []
    for p in paths:
        ext = Path(p).suffix.lower()
        if ext in MDF_EXTENSIONS:
            hs.append(read_mdf(p, None, rate))
        elif ext in (".csv", ".mat"):
            hs.append(read_any(p, file_rate))
        else:
            hs.append(read_any(p))
    merged = merge(hs, rate)
    return merged if channels is None else merged.select(list(channels))


def export(th: TimeHistory, path: str | Path, format: str | None = None, *,
           data_type: str = "SHORT_INTEGER", time_type: str | None = None) -> Path:
    """Write ``th`` atomically as ``rpc3``, ``csv`` or ``mat``.

    ``format=None`` takes it from the extension. ``data_type``/``time_type`` apply to RPC III
    (TIME_TYPE defaults from the extension: ``.drv`` -> DRIVE, else RESPONSE).
    """
    ext = Path(path).suffix.lower()
    fmt = format or ("rpc3" if ext in RPC3_EXTENSIONS else ext.lstrip("."))
    if fmt == "rpc3":
        return write_rpc3(th, path, data_type=data_type, time_type=time_type)
    if fmt == "csv":
        return write_csv(th, path)
    if fmt == "mat":
        return write_mat(th, path)
    raise ImporterError(f"{path}: unsupported export format {fmt!r} (one of "
                        f"{', '.join(EXPORT_FORMATS)})")
