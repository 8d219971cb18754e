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

Mapped import (:func:`import_mapped`, what ``coach-rig import`` does): of an MDF file only the
channels the mapping can use are read — those it names and, with passthrough, those named like a
catalog channel — so unusable channels the mapping does not name (text, NaN/inf, empty) do not
stop the import; a mapped channel that is unusable is an error naming file, channel and reason.
RPC III, CSV and MAT files are read whole. An import in which no channel maps is refused
(:class:`ImporterError` naming the unmapped source channels) instead of writing an empty bag.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.formats.csvfile import read_csv, write_csv
from coach_rig_ros.formats.mapping import ChannelMapping, apply_mapping
from coach_rig_ros.formats.matfile import read_mat, write_mat
from coach_rig_ros.formats.mdf import SkippedChannel, read_mdf, read_mdf_report
from coach_rig_ros.formats.resample import resample, same_rate
from coach_rig_ros.formats.rpc3 import read_rpc3, write_rpc3
from coach_rig_ros.timehistory import TimeHistory

RPC3_EXTENSIONS = (".rsp", ".drv", ".tim", ".rpc")
MDF_EXTENSIONS = (".mf4", ".mdf")
EXPORT_FORMATS = ("rpc3", "csv", "mat")
MAX_NAMED = 40
"""At most this many channel names are spelled out in one message (then "... and N more")."""


class ImporterError(CoachRigError):
    """Unsupported file type, files that cannot be merged, or an import in which nothing maps."""


@dataclass(frozen=True)
class ImportResult:
    """Outcome of :func:`read_files`: the merged history and what was left out of it."""

    history: TimeHistory
    skipped: tuple[SkippedChannel, ...] = ()
    """MDF all-channels mode: unusable channels left out, with the reason."""
    unselected: tuple[str, ...] = ()
    """MDF select mode: channels not selected (and not read), in file order."""


@dataclass(frozen=True)
class MappedImport:
    """Outcome of :func:`import_mapped`."""

    history: TimeHistory
    """Catalog channels in catalog units."""
    unmapped: tuple[str, ...]
    """Source channels not imported (no mapping entry, not a catalog name)."""


def name_list(names: list[str] | tuple[str, ...]) -> str:
    """Comma-separated names, at most :data:`MAX_NAMED` of them, then ``... and N more``."""
    shown = ", ".join(names[:MAX_NAMED])
    return shown + (f" ... and {len(names) - MAX_NAMED} more" if len(names) > MAX_NAMED else "")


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
        for name in h.names:
            if name in owner:
                raise ImporterError(f"channel {name!r} is in both {owner[name] or '?'} and "
                                    f"{h.source or '?'}")
            owner[name] = h.source
    latest = max(hs, key=lambda h: h.start_time_ns)
    t_start = latest.start_time_ns
    offsets: list[int] = []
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
    merged = read_files(paths, rate, file_rate=file_rate).history
    return merged if channels is None else merged.select(list(channels))


def read_files(paths: list[str | Path] | tuple[str | Path, ...], rate: float | None = None, *,
               file_rate: float | None = None,
               select: Callable[[str], bool] | None = None) -> ImportResult:
    """Read each file and :func:`merge` them, reporting what was left out.

    Args:
        paths, rate, file_rate: as for :func:`read_many`.
        select: predicate on channel names; MDF files read only the channels it accepts
            (:func:`~coach_rig_ros.formats.mdf.read_mdf_report` select mode), other formats
            are read whole. ``None``: MDF files are read in all-channels mode, their unusable
            channels skipped and reported.

    Raises:
        ImporterError: ``select`` accepted no channel of any file (names the channels), or
            the files cannot be merged (see :func:`merge`).
    """
    hs: list[TimeHistory] = []
    skipped: list[SkippedChannel] = []
    unselected: list[str] = []
    for p in paths:
        ext = Path(p).suffix.lower()
        if ext in MDF_EXTENSIONS:
            res = read_mdf_report(p, None, rate, select=select)
            skipped += res.skipped
            unselected += res.unselected
            if res.history is not None:
                hs.append(res.history)
        elif ext in (".csv", ".mat"):
            hs.append(read_any(p, file_rate))
        else:
            hs.append(read_any(p))
    if not hs:
        raise ImporterError(f"nothing to import: no channel of {', '.join(map(str, paths))} "
                            f"is mapped (unmapped source channels: {name_list(unselected)})")
    return ImportResult(merge(hs, rate), tuple(skipped), tuple(unselected))


def import_mapped(paths: list[str | Path] | tuple[str | Path, ...],
                  mapping: ChannelMapping | None, catalog_units: Mapping[str, str], *,
                  rate: float | None = None, file_rate: float | None = None,
                  required: list[str] | tuple[str, ...] = (),
                  catalog_directions: Mapping[str, str] | None = None) -> MappedImport:
    """Lab files -> catalog channels: read what the mapping uses, merge, map (module docstring).

    Args:
        paths: lab files; rate, file_rate: as for :func:`read_many`.
        mapping: the channel mapping (``None``: passthrough of catalog names only).
        catalog_units, catalog_directions: as for
            :func:`~coach_rig_ros.formats.mapping.apply_mapping`.
        required: catalog channels that must be present afterwards.

    Raises:
        ImporterError: no source channel maps to a catalog channel (names the unmapped ones);
            a required catalog channel is missing (names it and the unmapped channels).
        MappingError, MdfError, Rpc3Error, ...: from mapping and the readers.
    """
    m = mapping or ChannelMapping((), True)

    def wanted(name: str) -> bool:
        return m.get(name) is not None or (m.passthrough and name in catalog_units)

    read = read_files(paths, rate, file_rate=file_rate, select=wanted)
    result = apply_mapping(read.history, m, catalog_units,
                           catalog_directions=catalog_directions)
    unmapped = read.unselected + result.unmapped
    files = ", ".join(map(str, paths))
    if not result.history.names:
        raise ImporterError(f"nothing to import: no channel of {files} maps to a catalog "
                            f"channel (unmapped source channels: {name_list(unmapped)})")
    missing = [r for r in required if r not in result.history.names]
    if missing:
        absent = [c.source for c in m.channels
                  if c.source not in read.history.names and c.source not in read.unselected]
        hint = f"; mapping entries without data: {absent}" if absent else ""
        raise ImporterError(f"{files}: required catalog channels missing after mapping: "
                            f"{missing} (unmapped source channels: {name_list(unmapped)}){hint}")
    return MappedImport(result.history, unmapped)


def export(th: TimeHistory, path: str | Path, format: str | None = None, *,
           data_type: str = "SHORT_INTEGER", time_type: str | None = None,
           byte_order: str = "<") -> Path:
    """Write ``th`` atomically as ``rpc3``, ``csv`` or ``mat``.

    ``format=None`` takes it from the extension. ``data_type`` (``SHORT_INTEGER`` int16 with
    per-channel scale, or ``FLOATING_POINT`` IEEE real32), ``time_type`` and ``byte_order``
    (``"<"`` FORMAT BINARY_IEEE_LITTLE_END, ``">"`` BINARY_IEEE_BIG_END) apply to RPC III
    (TIME_TYPE defaults from the extension: ``.drv`` -> DRIVE, else RESPONSE).
    """
    ext = Path(path).suffix.lower()
    fmt = format or ("rpc3" if ext in RPC3_EXTENSIONS else ext.lstrip("."))
    if fmt == "rpc3":
        return write_rpc3(th, path, data_type=data_type, time_type=time_type,
                          byte_order=byte_order)
    if fmt == "csv":
        return write_csv(th, path)
    if fmt == "mat":
        return write_mat(th, path)
    raise ImporterError(f"{path}: unsupported export format {fmt!r} (one of "
                        f"{', '.join(EXPORT_FORMATS)})")
