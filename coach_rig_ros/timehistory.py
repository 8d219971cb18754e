"""Multichannel time history: the one in-memory form of measured and simulated data."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from coach_rig_ros.errors import CoachRigError


class TimeHistoryError(CoachRigError):
    """Inconsistent time-history contents."""


@dataclass(frozen=True, eq=False)
class TimeHistory:
    """Equidistantly sampled multichannel signal.

    Attributes:
        names: channel names (catalog names once imported), one per column.
        units: channel units, one per column (catalog units: g, mm, N, um/m, m, ...).
        sample_rate: sampling rate [Hz].
        data: float64 array, samples along axis 0, channels along axis 1.
        start_time_ns: time of the first sample [ns since epoch or since start of run].
        source: where the data came from (file path, topic), for error messages.

    Equality is identity (arrays do not compare to one bool); compare ``data`` explicitly.
    """

    names: tuple[str, ...]
    units: tuple[str, ...]
    sample_rate: float
    data: np.ndarray
    start_time_ns: int = 0
    source: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        data = np.asarray(self.data, dtype=np.float64)
        if data.ndim != 2:
            raise TimeHistoryError(f"{self.source or 'time history'}: data must be 2-D "
                                   f"(samples x channels), got shape {data.shape}")
        if len(self.names) != data.shape[1] or len(self.units) != data.shape[1]:
            raise TimeHistoryError(
                f"{self.source or 'time history'}: {len(self.names)} names and "
                f"{len(self.units)} units for {data.shape[1]} data columns")
        if len(set(self.names)) != len(self.names):
            dup = sorted({n for n in self.names if self.names.count(n) > 1})
            raise TimeHistoryError(f"{self.source or 'time history'}: duplicate channels {dup}")
        if not (np.isfinite(self.sample_rate) and self.sample_rate > 0):
            raise TimeHistoryError(
                f"{self.source or 'time history'}: sample rate must be > 0, got {self.sample_rate}")
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "units", tuple(self.units))
        object.__setattr__(self, "data", data)

    @property
    def n_samples(self) -> int:
        return int(self.data.shape[0])

    @property
    def duration(self) -> float:
        """Duration [s] = n_samples / sample_rate."""
        return self.n_samples / self.sample_rate

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise TimeHistoryError(
                f"{self.source or 'time history'}: no channel {name!r}") from None

    def channel(self, name: str) -> np.ndarray:
        """One channel as a 1-D array."""
        return self.data[:, self.index(name)]

    def select(self, names: list[str] | tuple[str, ...]) -> TimeHistory:
        """The channels ``names`` in that order; error lists every missing one."""
        missing = [n for n in names if n not in self.names]
        if missing:
            raise TimeHistoryError(
                f"{self.source or 'time history'}: missing channels {missing}")
        cols = [self.names.index(n) for n in names]
        return TimeHistory(tuple(names), tuple(self.units[c] for c in cols), self.sample_rate,
                           self.data[:, cols], self.start_time_ns, self.source)

    def slice_samples(self, start: int, stop: int | None = None) -> TimeHistory:
        stop = self.n_samples if stop is None else stop
        t0 = self.start_time_ns + round(start / self.sample_rate * 1e9)
        return TimeHistory(self.names, self.units, self.sample_rate, self.data[start:stop],
                           t0, self.source)
