r"""Band energies per channel from the Welch PSD, and simulated/measured ratios.

Band energy (the signal's variance in the band) [unit^2]:

.. math:: E_b = \int_{f_{lo}}^{f_{hi}} P(f)\,df

evaluated on the Welch bins with this **edge rule**: bin ``k`` (centre :math:`f_k`, spacing
:math:`\Delta f`) carries the energy :math:`P_k \Delta f`, spread uniformly over its cell
:math:`[f_k - \Delta f/2,\ f_k + \Delta f/2]` clipped to :math:`[0, f_s/2]` (the DC and Nyquist
cells are half-width and keep their whole energy); a band :math:`[f_{lo}, f_{hi}]` receives the
fraction of every cell it overlaps. So adjacent bands partition the energy exactly (no bin counted
twice or lost), an edge on a bin centre splits that bin in half, and the sum over bands that tile
:math:`[0, f_s/2]` equals :math:`\sum_k P_k \Delta f \approx \operatorname{var}(x)`.

Default bands [Hz]: 0-3 (rigid body), 3-8, 8-12 (powertrain, first global body modes),
12-20, 20-45 (evaluation cut-off) -- the thesis's discussion bands (chapter 4).
Ratio per band: :math:`E_{b,sim} / E_{b,meas}` (1 = same energy; nan/inf where the measured band
is empty).
"""

from __future__ import annotations

import math

import numpy as np

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.signals.psd import PSD

Band = tuple[float, float]
DEFAULT_BANDS: tuple[Band, ...] = ((0.0, 3.0), (3.0, 8.0), (8.0, 12.0), (12.0, 20.0),
                                   (20.0, 45.0))


class BandError(CoachRigError):
    """Invalid band definition."""


def validate_bands(bands: tuple[Band, ...] | list[list[float]], where: str = "bands"
                   ) -> tuple[Band, ...]:
    """Bands as a tuple of ``(lo, hi)`` floats with ``0 <= lo < hi``, sorted, not overlapping."""
    out: list[Band] = []
    for i, b in enumerate(bands):
        if len(b) != 2:
            raise BandError(f"{where}[{i}]: a band is [lo, hi], got {b!r}")
        lo, hi = float(b[0]), float(b[1])
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo < hi):
            raise BandError(f"{where}[{i}]: need 0 <= lo < hi, got [{lo}, {hi}]")
        if out and lo < out[-1][1]:
            raise BandError(f"{where}[{i}]: [{lo}, {hi}] overlaps or precedes "
                            f"[{out[-1][0]}, {out[-1][1]}]")
        out.append((lo, hi))
    if not out:
        raise BandError(f"{where}: at least one band is needed")
    return tuple(out)


def band_label(band: Band) -> str:
    """``"8-12 Hz"`` style label."""
    return f"{band[0]:g}-{band[1]:g} Hz"


def band_weights(frequencies: np.ndarray, sample_rate: float,
                 bands: tuple[Band, ...]) -> np.ndarray:
    """Fraction of each bin's cell inside each band (the edge rule), shape (bands x bins)."""
    f = np.asarray(frequencies, dtype=np.float64)
    df = f[1] - f[0]
    c_lo = np.maximum(f - 0.5 * df, 0.0)
    c_hi = np.minimum(f + 0.5 * df, 0.5 * sample_rate)
    width = c_hi - c_lo
    lo = np.array([b[0] for b in bands])[:, None]
    hi = np.array([b[1] for b in bands])[:, None]
    overlap = np.clip(np.minimum(hi, c_hi) - np.maximum(lo, c_lo), 0.0, None)
    return overlap / width


def band_energies(psd: PSD, bands: tuple[Band, ...] = DEFAULT_BANDS) -> np.ndarray:
    """Energy [unit^2] per band and channel, shape (bands x channels); see the edge rule."""
    bands = validate_bands(bands)
    w = band_weights(psd.frequencies, psd.sample_rate, bands)
    return np.asarray(w @ (psd.values * psd.df))


def segment_band_energies(frequencies: np.ndarray, values: np.ndarray, sample_rate: float,
                          bands: tuple[Band, ...] = DEFAULT_BANDS) -> np.ndarray:
    """Energy [unit^2] per segment, band and channel, shape (segments x bands x channels), of
    the segment periodograms ``values`` (segments x bins x channels,
    :func:`~coach_rig_ros.signals.psd.segment_psds`), by the same edge rule."""
    bands = validate_bands(bands)
    f = np.asarray(frequencies, dtype=np.float64)
    w = band_weights(f, sample_rate, bands) * (f[1] - f[0])
    return np.asarray(np.einsum("bk,skc->sbc", w, np.asarray(values, dtype=np.float64)))


def band_ratios(e_sim: np.ndarray, e_meas: np.ndarray) -> np.ndarray:
    """``E_sim / E_meas`` elementwise (inf/nan where the measured band is empty)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(np.asarray(e_sim, dtype=np.float64) / np.asarray(e_meas, np.float64))
