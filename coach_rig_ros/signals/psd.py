r"""Power spectral density per channel by Welch's method (thesis 2.10.1).

One-sided density in ``unit^2/Hz`` (``scipy.signal.welch``, ``scaling="density"``): for a
real signal :math:`\int_0^{f_s/2} P(f)\,df \approx \operatorname{var}(x)` (Parseval), the
interior bins carry the doubled negative-frequency half. A sine of amplitude ``A`` contributes
the power :math:`A^2/2`, spread over the window's main lobe (Hann: 4 bins).

Segments of ``segment_s`` seconds (frequency resolution :math:`\Delta f = 1/T_{seg}`) overlap by
``overlap`` (fraction), each is detrended (``detrend``) and windowed (``window``, any name
``scipy.signal.get_window`` accepts), and the periodograms are averaged. A record shorter than
one segment is analysed as one segment of its own length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
import scipy.signal as ss

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError


class PSDError(CoachRigError):
    """Invalid PSD configuration or input."""


@dataclass(frozen=True)
class PSDConfig(ConfigModel):
    """Welch parameters.

    Attributes:
        segment_s: segment length [s]; resolution 1/segment_s [Hz]. Default 8 s (0.125 Hz).
        overlap: segment overlap as a fraction in [0, 1). Default 0.5.
        window: window name for ``scipy.signal.get_window``. Default ``"hann"``.
        detrend: per-segment detrending, ``"constant"``, ``"linear"`` or ``"none"``.
    """

    read_error: ClassVar[type[Exception]] = PSDError
    config_key: ClassVar[str] = "psd"

    segment_s: float = 8.0
    overlap: float = 0.5
    window: str = "hann"
    detrend: Literal["constant", "linear", "none"] = "constant"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.segment_s) and self.segment_s > 0):
            raise PSDError(f"psd.segment_s must be > 0, got {self.segment_s}")
        if not (0.0 <= self.overlap < 1.0):
            raise PSDError(f"psd.overlap must be in [0, 1), got {self.overlap}")
        if self.detrend not in ("constant", "linear", "none"):
            raise PSDError(f"psd.detrend must be 'constant', 'linear' or 'none', "
                           f"got {self.detrend!r}")
        try:
            ss.get_window(self.window, 16)
        except (ValueError, TypeError) as exc:
            raise PSDError(f"psd.window {self.window!r} is not a scipy window: {exc}") from None


@dataclass(frozen=True, eq=False)  # holds arrays: no elementwise ==
class PSD:
    """One-sided PSD of several channels.

    Attributes:
        frequencies: bin centre frequencies [Hz], 0 .. fs/2, spacing ``df``.
        values: density [unit^2/Hz], shape (frequencies x channels).
        sample_rate: of the analysed signal [Hz].
    """

    frequencies: np.ndarray
    values: np.ndarray
    sample_rate: float

    @property
    def df(self) -> float:
        """Bin spacing [Hz]."""
        return float(self.frequencies[1] - self.frequencies[0])


def _segmenting(x: np.ndarray, sample_rate: float, config: PSDConfig, where: str
                ) -> tuple[np.ndarray, int, int, str | bool]:
    """``x`` as (samples x channels) float64, and the segment length, overlap and detrend
    scipy takes (:class:`PSDError` naming ``where`` on bad input)."""
    x = np.asarray(x, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] < 2:
        raise PSDError(f"{where}: need (samples x channels) with >= 2 samples, got {x.shape}")
    nperseg = min(round(config.segment_s * sample_rate), x.shape[0])
    if nperseg < 2:
        raise PSDError(f"{where}: psd.segment_s = {config.segment_s} s is less than two "
                       f"samples at {sample_rate} Hz")
    noverlap = min(round(config.overlap * nperseg), nperseg - 1)
    detrend: str | bool = False if config.detrend == "none" else config.detrend
    return x, nperseg, noverlap, detrend


def welch_psd(data: np.ndarray, sample_rate: float, config: PSDConfig | None = None) -> PSD:
    """Welch PSD of ``data`` (samples x channels, or 1-D as one channel)."""
    config = config or PSDConfig()
    x, nperseg, noverlap, detrend = _segmenting(data, sample_rate, config, "welch_psd")
    f, p = ss.welch(x, fs=sample_rate, window=config.window, nperseg=nperseg,
                    noverlap=noverlap, detrend=detrend, return_onesided=True,
                    scaling="density", axis=0)
    return PSD(np.asarray(f), np.asarray(p), float(sample_rate))


def segment_psds(data: np.ndarray, sample_rate: float, config: PSDConfig | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The periodograms of Welch's segments, kept apart instead of averaged: frequencies
    ``(F,)`` [Hz] and densities ``(S, F, channels)`` [unit^2/Hz], one per segment of
    ``segment_s`` seconds at ``overlap`` (same window, detrend and scaling as
    :func:`welch_psd`, whose result is their mean over the ``S`` segments)."""
    config = config or PSDConfig()
    x, nperseg, noverlap, detrend = _segmenting(data, sample_rate, config, "segment_psds")
    f, _, p = ss.spectrogram(x, fs=sample_rate, window=config.window, nperseg=nperseg,
                             noverlap=noverlap, detrend=detrend, return_onesided=True,
                             scaling="density", mode="psd", axis=0)
    # scipy puts the segments last: (F, channels, S) for samples on axis 0
    return np.asarray(f), np.ascontiguousarray(np.moveaxis(np.asarray(p), -1, 0))
