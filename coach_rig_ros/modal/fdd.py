r"""Frequency-domain decomposition (FDD) and its enhanced form (EFDD): the second OMA method.

**FDD.** The output cross-spectral density matrix :math:`G_{yy}(f)` (l x l, Welch estimate,
``scipy.signal.csd``) of a lightly damped structure under broadband excitation is, near a
mode, dominated by that mode: :math:`G_{yy}(f) \approx \phi\, s(f)\, \phi^H`. Its singular
value decomposition per frequency line, :math:`G_{yy}(f) = U(f) S(f) U(f)^H`, therefore shows
the modes as peaks of the first singular value :math:`s_1(f)`, the first singular vector at the
peak being the shape (close modes show in :math:`s_2`).

**EFDD.** Around a peak, the lines whose first singular vector has a MAC of at least
``mac_min`` with the peak's vector form the *SDOF bell*: the spectral density of that mode
alone. Its inverse Fourier transform is the mode's free-decay correlation function
:math:`r(\tau) \propto e^{-\zeta\omega\tau}\cos(\omega_d\tau)`. The damped frequency follows
from a straight-line fit to the zero crossings' times (half a period apart), the damping from
the decay of its envelope, the largest :math:`|r|` in every half period, between 0.9 and 0.1
(the bell also ends ``depth_db`` below the peak, where other modes and noise take over):
:math:`\ln|r(t_k)| = c - \sigma t_k` with :math:`\sigma = \zeta\omega_n`, so
:math:`\zeta = \sigma / \sqrt{\omega_d^2 + \sigma^2}` and :math:`f_n = f_d/\sqrt{1-\zeta^2}`.
The spectral resolution biases EFDD damping upward for modes whose half-power bandwidth
:math:`2\zeta f` spans few lines: choose ``segment_s`` so that :math:`2\zeta f\,T_{seg} \gg 1`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import pairwise

import numpy as np
import scipy.signal as ss

from coach_rig_ros.modal.shapes import mac_matrix, normalised


@dataclass(frozen=True, eq=False)
class FDDSpectrum:
    """Singular values (n_f, l) and first singular vectors (n_f, l) of the CSD matrix."""

    frequencies: np.ndarray
    singular_values: np.ndarray
    first_vectors: np.ndarray


@dataclass(frozen=True)
class EFDDMode:
    """A mode from the SDOF bell: frequency [Hz], damping [-], shape (l,), bell width [lines]."""

    frequency_hz: float
    damping: float
    shape: np.ndarray
    bell_lines: int


def fdd_spectrum(y: np.ndarray, sample_rate: float, segment_s: float = 16.0,
                 overlap: float = 0.5) -> FDDSpectrum:
    """FDD of ``y`` (N, l): Welch CSD matrix (Hann, ``segment_s`` s segments), SVD per line."""
    y = np.asarray(y, dtype=float)
    nper = min(round(segment_s * sample_rate), y.shape[0])
    f, g = ss.csd(y[:, :, None], y[:, None, :], fs=sample_rate, nperseg=nper,
                  noverlap=round(overlap * nper), axis=0)
    # g[k, a, b] = cross spectrum of channel a with b
    u, s, _ = np.linalg.svd(g)
    return FDDSpectrum(np.asarray(f), s, normalised(u[:, :, 0].T).T)


def peak_frequencies(spec: FDDSpectrum, fmin_hz: float, fmax_hz: float,
                     prominence_db: float = 6.0) -> np.ndarray:
    """Frequencies of the first singular value's peaks in the band (prominence in dB)."""
    band = (spec.frequencies >= fmin_hz) & (spec.frequencies <= fmax_hz)
    s1 = 10.0 * np.log10(np.maximum(spec.singular_values[band, 0], 1e-300))
    k, _ = ss.find_peaks(s1, prominence=prominence_db)
    return spec.frequencies[band][k]


def efdd_mode(spec: FDDSpectrum, frequency_hz: float, mac_min: float = 0.8,
              search: float = 0.03, depth_db: float = 20.0) -> EFDDMode | None:
    """EFDD estimate of the mode near ``frequency_hz`` (peak searched within ``search``
    relative; the bell ends where the MAC drops below ``mac_min`` or the first singular value
    ``depth_db`` below the peak); None when the bell is too narrow or does not decay."""
    f = spec.frequencies
    s1 = spec.singular_values[:, 0]
    win = np.nonzero(np.abs(f - frequency_hz) <= search * frequency_hz)[0]
    if len(win) == 0:
        return None
    p = int(win[np.argmax(s1[win])])
    ref = spec.first_vectors[p]
    macs = mac_matrix(spec.first_vectors.T, ref[:, None])[:, 0]
    macs[s1 < s1[p] * 10.0 ** (-depth_db / 10.0)] = 0.0
    lo = p
    while lo > 0 and macs[lo - 1] >= mac_min:
        lo -= 1
    hi = p
    while hi < len(f) - 1 and macs[hi + 1] >= mac_min:
        hi += 1
    if hi - lo < 2:
        return None
    bell = np.zeros_like(s1)
    bell[lo:hi + 1] = s1[lo:hi + 1]
    r = np.fft.irfft(bell)
    df = f[1] - f[0]
    dt = 1.0 / (df * len(r))
    r = r[: len(r) // 2] / r[0]
    cross = np.nonzero(np.diff(np.signbit(r)))[0]
    if len(cross) < 4:
        return None
    t_cross = (cross + r[cross] / (r[cross] - r[cross + 1])) * dt
    # one extremum per half period: the largest |r| between consecutive zero crossings
    peaks = np.array([np.max(np.abs(r[c0 + 1:c1 + 1])) for c0, c1 in pairwise(cross)])
    t_peak = 0.5 * (t_cross[:-1] + t_cross[1:])
    below = np.nonzero(peaks < 0.1)[0]
    end = int(below[0]) if len(below) else len(peaks)
    use = np.nonzero(peaks[:end] <= 0.9)[0]
    if len(use) < 3:
        return None
    half_period = np.polyfit(np.arange(end + 1), t_cross[:end + 1], 1)[0]
    fd = 1.0 / (2.0 * half_period)
    decay = -np.polyfit(t_peak[use], np.log(peaks[use]), 1)[0]  # zeta * omega_n [1/s]
    if not decay > 0:
        return None
    zeta = decay / math.hypot(2.0 * math.pi * fd, decay)
    return EFDDMode(float(fd / math.sqrt(1.0 - zeta ** 2)), float(zeta), ref, hi - lo + 1)


__all__ = ["EFDDMode", "FDDSpectrum", "efdd_mode", "fdd_spectrum", "peak_frequencies"]
