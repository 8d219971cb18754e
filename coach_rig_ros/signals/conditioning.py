r"""Signal conditioning shared by every measured-vs-simulated comparison.

Order of operations in :func:`condition` (per channel, samples along axis 0):

1. mean removal (``remove_mean``): :math:`x \leftarrow x - \bar x` (the gravity-free /
   static-offset-free convention of the thesis's evaluation; a static offset carries no fatigue
   damage in a range-based count but would dominate TDDI's denominator otherwise);
2. zero-phase low-pass at the evaluation cut-off ``lowpass_hz`` (thesis: 0-45 Hz evaluation band):
   Butterworth of order ``filter_order`` as second-order sections, applied forward and backward
   (``scipy.signal.sosfiltfilt``). The forward-backward pass has zero phase, magnitude
   :math:`|H(f)|^2`, i.e. twice the attenuation in dB of one pass and -6.02 dB (not -3 dB) at
   the cut-off, effective roll-off ``2 * filter_order * 20`` dB/decade.

:func:`check_alignment` refuses to compare histories that differ in sample rate, length, channel
names or units, with an error naming what differs. :func:`estimate_shifts` estimates, per
channel, the time shift of simulated against measured by cross-correlation; it is only reported
(the caller decides), never applied.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import scipy.fft as sfft
import scipy.signal as ss

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.timehistory import TimeHistory


class ConditioningError(CoachRigError):
    """Invalid conditioning config, misaligned histories, or a signal too short to filter."""


@dataclass(frozen=True)
class ConditioningConfig(ConfigModel):
    """Conditioning before correlation.

    Attributes:
        remove_mean: subtract each channel's mean.
        lowpass_hz: zero-phase low-pass cut-off [Hz]; ``None`` disables the filter. Default 45 Hz
            (the evaluation band of the thesis).
        filter_order: Butterworth order of one pass (the zero-phase result has twice the order).
        estimate_shift: estimate the per-channel time shift sim vs meas (reported only).
        max_shift_s: largest shift searched by the estimate [s].
    """

    read_error: ClassVar[type[Exception]] = ConditioningError
    config_key: ClassVar[str] = "conditioning"

    remove_mean: bool = True
    lowpass_hz: float | None = 45.0
    filter_order: int = 4
    estimate_shift: bool = True
    max_shift_s: float = 2.0

    def __post_init__(self) -> None:
        if self.lowpass_hz is not None and not (
                math.isfinite(self.lowpass_hz) and self.lowpass_hz > 0):
            raise ConditioningError(
                f"conditioning.lowpass_hz must be > 0 or null, got {self.lowpass_hz}")
        if isinstance(self.filter_order, bool) or not isinstance(self.filter_order, int) \
                or not 1 <= self.filter_order <= 16:
            raise ConditioningError(
                f"conditioning.filter_order must be an integer 1..16, got {self.filter_order!r}")
        if not (math.isfinite(self.max_shift_s) and self.max_shift_s > 0):
            raise ConditioningError(
                f"conditioning.max_shift_s must be > 0, got {self.max_shift_s}")


@dataclass(frozen=True, eq=False)  # holds arrays: no elementwise ==
class ShiftEstimate:
    """Per-channel time shift of simulated vs measured.

    Attributes:
        shift_s: :math:`\\tau` [s] maximising :math:`r(\\tau) = \\sum_t a(t) f(t + \\tau)`;
            positive = the simulation lags (is late), i.e. :math:`f(t) \\approx a(t - \\tau)`.
            Sub-sample by a parabola through the peak and its neighbours.
        correlation: normalised cross-correlation at the peak, :math:`r / (\\|a\\|\\|f\\|)`
            in [-1, 1] (nan for a flat channel).
    """

    shift_s: np.ndarray
    correlation: np.ndarray


def lowpass_sos(sample_rate: float, config: ConditioningConfig) -> np.ndarray | None:
    """Butterworth SOS of the low-pass, or ``None`` if disabled. Error if above Nyquist."""
    if config.lowpass_hz is None:
        return None
    nyq = 0.5 * sample_rate
    if config.lowpass_hz >= nyq:
        raise ConditioningError(
            f"conditioning.lowpass_hz = {config.lowpass_hz} Hz is not below the Nyquist "
            f"frequency {nyq} Hz of sample rate {sample_rate} Hz")
    return np.asarray(ss.butter(config.filter_order, config.lowpass_hz, btype="low",
                                fs=sample_rate, output="sos"))


def condition(data: np.ndarray, sample_rate: float, config: ConditioningConfig,
              source: str = "signal") -> np.ndarray:
    """Mean removal and zero-phase low-pass of ``data`` (samples x channels, or 1-D)."""
    x = np.array(data, dtype=np.float64, copy=True)
    if not np.isfinite(x).all():
        bad = np.argwhere(~np.isfinite(x.reshape(x.shape[0], -1)))[0]
        raise ConditioningError(f"{source}: non-finite sample at index {int(bad[0])}"
                                + (f", column {int(bad[1])}" if x.ndim == 2 else ""))
    if config.remove_mean:
        x -= x.mean(axis=0)
    sos = lowpass_sos(sample_rate, config)
    if sos is not None:
        padlen = 3 * (2 * sos.shape[0] + 1)
        if x.shape[0] <= padlen:
            raise ConditioningError(
                f"{source}: {x.shape[0]} samples are too few for the zero-phase low-pass "
                f"(need more than {padlen})")
        x = ss.sosfiltfilt(sos, x, axis=0)
    return x


def check_alignment(measured: TimeHistory, simulated: TimeHistory,
                    channels: list[str] | tuple[str, ...] | None = None) -> tuple[str, ...]:
    """Check that the two histories can be compared sample by sample; return the channels.

    Same sample rate (relative 1e-9), same number of samples, the channels present in both with
    the same unit. Without ``channels`` both must hold the same set of names (order free); the
    measured order is returned. Every difference is listed in one :class:`ConditioningError`.
    """
    m, s = measured.source or "measured", simulated.source or "simulated"
    problems: list[str] = []
    if not math.isclose(measured.sample_rate, simulated.sample_rate, rel_tol=1e-9):
        problems.append(f"sample rate {measured.sample_rate} Hz ({m}) != "
                        f"{simulated.sample_rate} Hz ({s})")
    if measured.n_samples != simulated.n_samples:
        problems.append(f"length {measured.n_samples} samples ({m}) != "
                        f"{simulated.n_samples} samples ({s})")
    if channels is None:
        names = measured.names
        only_m = [n for n in measured.names if n not in simulated.names]
        only_s = [n for n in simulated.names if n not in measured.names]
        if only_m:
            problems.append(f"channels missing in {s}: {only_m}")
        if only_s:
            problems.append(f"channels missing in {m}: {only_s}")
    else:
        names = tuple(channels)
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            problems.append(f"channels requested twice: {dup}")
        for th, label in ((measured, m), (simulated, s)):
            miss = [n for n in names if n not in th.names]
            if miss:
                problems.append(f"channels missing in {label}: {miss}")
    for n in names:
        if n in measured.names and n in simulated.names:
            um, us = measured.units[measured.index(n)], simulated.units[simulated.index(n)]
            if um != us:
                problems.append(f"channel {n}: unit {um!r} ({m}) != {us!r} ({s})")
    if problems:
        raise ConditioningError("measured and simulated are not aligned: " + "; ".join(problems))
    if not names:
        raise ConditioningError(f"no channels to compare between {m} and {s}")
    return tuple(n for n in names if n in measured.names and n in simulated.names)


def estimate_shifts(measured: np.ndarray, simulated: np.ndarray, sample_rate: float,
                    max_shift_s: float) -> ShiftEstimate:
    """Time shift per channel by FFT cross-correlation (see :class:`ShiftEstimate`).

    One real FFT per channel and signal (batched along axis 0), zero-padded to at least
    ``2N - 1`` so the correlation is linear, not circular; lags limited to ``max_shift_s``.
    """
    a = np.asarray(measured, dtype=np.float64)
    f = np.asarray(simulated, dtype=np.float64)
    if a.shape != f.shape:
        raise ConditioningError(f"estimate_shifts: shapes {a.shape} and {f.shape} differ")
    one_d = a.ndim == 1
    if one_d:
        a, f = a[:, None], f[:, None]
    n, nch = a.shape
    nfft = sfft.next_fast_len(2 * n - 1, real=True)
    maxlag = max(1, min(n - 1, round(max_shift_s * sample_rate)))
    lags = np.concatenate((np.arange(-maxlag, 0), np.arange(0, maxlag + 1)))
    shift = np.full(nch, np.nan)
    corr = np.full(nch, np.nan)
    step = max(1, int(2**24 // nfft))  # bound each FFT work array to ~130 MB
    for c0 in range(0, nch, step):
        aa, ff = a[:, c0:c0 + step], f[:, c0:c0 + step]
        r = sfft.irfft(np.conj(sfft.rfft(aa, nfft, axis=0)) * sfft.rfft(ff, nfft, axis=0),
                       nfft, axis=0)
        rr = r[lags % nfft]  # lag-ordered window, shape (2 maxlag + 1, channels)
        k = np.argmax(rr, axis=0)
        cols = np.arange(rr.shape[1])
        y0 = rr[np.clip(k - 1, 0, rr.shape[0] - 1), cols]
        y1 = rr[k, cols]
        y2 = rr[np.clip(k + 1, 0, rr.shape[0] - 1), cols]
        denom = y0 - 2.0 * y1 + y2
        inner = (k > 0) & (k < rr.shape[0] - 1) & (denom < 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            delta = np.where(inner, 0.5 * (y0 - y2) / denom, 0.0)
            norm = np.sqrt(np.sum(aa * aa, axis=0) * np.sum(ff * ff, axis=0))
            ok = norm > 0
            shift[c0:c0 + step] = np.where(ok, (lags[k] + delta) / sample_rate, np.nan)
            corr[c0:c0 + step] = np.where(ok, y1 / norm, np.nan)
    if one_d:
        return ShiftEstimate(shift[:1], corr[:1])
    return ShiftEstimate(shift, corr)
