r"""Welch-averaged MIMO cross spectra and the H1 frequency response estimator (thesis 2.9.1).

For drives :math:`u(t)\in\mathbb R^m` and responses :math:`y(t)\in\mathbb R^n` (samples x
channels), the record is cut into ``K`` segments of ``nperseg`` samples (overlap ``noverlap``),
each segment is detrended (mean removed, optional), multiplied by the window :math:`w`, and
transformed with **one real FFT per channel per segment**; then, per frequency line
:math:`f_k`, the spectral matrices are batched products over segments (one ``matmul`` over all
lines, never a per-pair loop):

.. math::

    S_{uu}(f_k) = \frac{c_k}{K\,f_s \sum w^2}\sum_{s=1}^K U_s(f_k)\,U_s(f_k)^H
    \quad (m\times m),\qquad
    S_{yu}(f_k) = \frac{c_k}{K\,f_s \sum w^2}\sum_s Y_s(f_k)\,U_s(f_k)^H \quad (n\times m),

    S_{yy,r}(f_k) = \frac{c_k}{K\,f_s \sum w^2}\sum_s |Y_{s,r}(f_k)|^2
    \quad (n \text{ autospectra}),

with the one-sided factor :math:`c_k = 2` except at DC and Nyquist (``c = 1``). This is the
one-sided density scaling of ``scipy.signal.csd`` (units: drive unit² / Hz etc.), so
``S_yu[k, r, d] == csd(u[:, d], y[:, r])[1][k]`` (thesis eq. 50 up to the ``T/2π`` vs. density
normalisation, which cancels in H1).

H1 estimator (thesis eq. 49/51), per line:

.. math::

    H(f_k) = S_{yu}(f_k)\,S_{uu}(f_k)^{-1}\quad (n\times m),

with a Hermitian pseudo-inverse so lines without drive power (outside the excited band) give
``H = 0`` instead of garbage. Multiple coherence of response ``r`` (the fraction of its power
linearly explained by all drives together):

.. math::

    \gamma^2_r(f_k) = \frac{S_{yu,r} S_{uu}^{-1} S_{yu,r}^H}{S_{yy,r}}
                    = \frac{\mathrm{Re}\sum_d H_{rd}\,\overline{S_{yu,rd}}}{S_{yy,r}}
                    \in [0, 1].

Spectra of several records (noise identification plus iteration records, for the FRF update
of :mod:`coach_rig_ros.iteration.rpc`) are combined by segment-count weighted averaging
(:meth:`CrossSpectra.combine`), which equals Welch averaging over all their segments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
import scipy.fft
import scipy.signal

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError


class FRFError(CoachRigError, ValueError):
    """Invalid input to the spectral / FRF estimation."""


@dataclass(frozen=True)
class WelchConfig(ConfigModel):
    """Welch averaging parameters.

    Attributes:
        nperseg: segment length [samples]; even. Frequency resolution ``fs / nperseg``.
        overlap: segment overlap as a fraction of ``nperseg`` in ``[0, 1)``.
        window: window name understood by ``scipy.signal.get_window``.
        detrend: ``"constant"`` (remove each segment's mean, as ``scipy.signal.csd``) or
            ``"none"``.
    """

    invalid: ClassVar[type[Exception]] = FRFError

    nperseg: int = 1024
    overlap: float = 0.5
    window: str = "hann"
    detrend: Literal["constant", "none"] = "constant"

    def validate(self) -> None:
        """Cross-field checks (raise ``ValueError``)."""
        if self.nperseg < 4 or self.nperseg % 2:
            raise ValueError(f"welch nperseg must be an even integer >= 4, got {self.nperseg}")
        if not (0.0 <= self.overlap < 1.0):
            raise ValueError(f"welch overlap must be in [0, 1), got {self.overlap}")
        if self.detrend not in ("constant", "none"):
            raise ValueError(f"welch detrend must be 'constant' or 'none', got {self.detrend!r}")
        scipy.signal.get_window(self.window, self.nperseg)  # an unknown window: ValueError

    @property
    def noverlap(self) -> int:
        """Overlap [samples]."""
        return round(self.overlap * self.nperseg)


@dataclass(frozen=True)
class CrossSpectra:
    """Welch-averaged spectral matrices (module docstring for definitions).

    Attributes:
        freq: ``(nf,)`` frequency lines [Hz].
        Suu: ``(nf, m, m)`` complex drive spectral matrix [drive unit²/Hz].
        Syu: ``(nf, n, m)`` complex response-drive cross spectra.
        Syy: ``(nf, n)`` real response autospectra [response unit²/Hz].
        n_segments: effective number of averaged segments (weights for combining).
    """

    freq: np.ndarray
    Suu: np.ndarray
    Syu: np.ndarray
    Syy: np.ndarray
    n_segments: float

    def combine(self, other: CrossSpectra, forgetting: float = 1.0) -> CrossSpectra:
        """Average with ``other``; this record's segments are down-weighted by ``forgetting``.

        :math:`S = (\\lambda K_1 S_1 + K_2 S_2) / (\\lambda K_1 + K_2)` for every matrix, with
        ``K`` the segment counts and :math:`\\lambda` = ``forgetting`` in ``(0, 1]``.
        """
        if not (0.0 < forgetting <= 1.0):
            raise FRFError(f"combine: forgetting must be in (0, 1], got {forgetting}")
        if (self.freq.shape != other.freq.shape or not np.allclose(self.freq, other.freq)
                or self.Syu.shape != other.Syu.shape):
            raise FRFError(f"combine: spectra on different grids/shapes {self.Syu.shape} vs "
                           f"{other.Syu.shape}")
        k1 = forgetting * self.n_segments
        k2 = other.n_segments
        a, b = k1 / (k1 + k2), k2 / (k1 + k2)
        return CrossSpectra(self.freq, a * self.Suu + b * other.Suu, a * self.Syu + b * other.Syu,
                            a * self.Syy + b * other.Syy, k1 + k2)


@dataclass(frozen=True)
class FRFResult:
    """H1 estimate with the spectra it came from.

    Attributes:
        freq: ``(nf,)`` frequency lines [Hz] (``fs / nperseg`` spacing).
        H: ``(nf, n, m)`` complex FRF, response unit per drive unit.
        coherence: ``(nf, n)`` multiple coherence per response, in [0, 1].
        Suu: ``(nf, m, m)`` drive spectral matrix.
        Syu: ``(nf, n, m)`` response-drive cross spectra.
        Syy: ``(nf, n)`` response autospectra.
        n_segments: effective number of averaged segments.
    """

    freq: np.ndarray
    H: np.ndarray
    coherence: np.ndarray
    Suu: np.ndarray
    Syu: np.ndarray
    Syy: np.ndarray
    n_segments: float

    @property
    def n_responses(self) -> int:
        """Number of responses ``n``."""
        return int(self.H.shape[1])

    @property
    def n_drives(self) -> int:
        """Number of drives ``m``."""
        return int(self.H.shape[2])

    @property
    def spectra(self) -> CrossSpectra:
        """The spectra as a :class:`CrossSpectra` (to combine with further records)."""
        return CrossSpectra(self.freq, self.Suu, self.Syu, self.Syy, self.n_segments)


def _as_2d(x: np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        raise FRFError(f"{name}: expected samples x channels, got shape {a.shape}")
    if not np.isfinite(a).all():
        bad = np.flatnonzero(~np.isfinite(a).all(axis=0))
        raise FRFError(f"{name}: non-finite samples in channel(s) {bad.tolist()}")
    return a


def cross_spectra(u: np.ndarray, y: np.ndarray, sample_rate: float,
                  welch: WelchConfig | None = None) -> CrossSpectra:
    """Welch-averaged ``Suu``, ``Syu`` and ``Syy`` of drives ``u`` and responses ``y``.

    Args:
        u: drives, samples x m.
        y: responses, samples x n (same number of samples).
        sample_rate: [Hz].
        welch: segmenting/window parameters (default :class:`WelchConfig`).
    """
    welch = welch or WelchConfig()
    u2, y2 = _as_2d(u, "drive"), _as_2d(y, "response")
    if u2.shape[0] != y2.shape[0]:
        raise FRFError(f"cross_spectra: drive has {u2.shape[0]} samples, response "
                       f"{y2.shape[0]}")
    nper, nover = welch.nperseg, welch.noverlap
    if u2.shape[0] < nper:
        raise FRFError(f"cross_spectra: {u2.shape[0]} samples < nperseg {nper}")
    if not (sample_rate > 0):
        raise FRFError(f"cross_spectra: sample_rate must be > 0, got {sample_rate}")
    step = nper - nover
    n_seg = (u2.shape[0] - nper) // step + 1
    win = scipy.signal.get_window(welch.window, nper)
    zu = _segment_fft(u2, win, step, n_seg, welch.detrend == "constant")  # (nf, K, m)
    zy = _segment_fft(y2, win, step, n_seg, welch.detrend == "constant")  # (nf, K, n)
    scale = np.full(zu.shape[0], 2.0 / (sample_rate * np.sum(win**2) * n_seg))
    scale[0] /= 2.0
    scale[-1] /= 2.0  # nperseg is even: the last line is Nyquist
    zu_c = zu.conj()
    # batched over lines: S[f] = Z[f]^T conj(Z[f]) sums the K segment outer products (BLAS)
    suu = np.matmul(zu.transpose(0, 2, 1), zu_c) * scale[:, None, None]
    syu = np.matmul(zy.transpose(0, 2, 1), zu_c) * scale[:, None, None]
    zv = zy.view(np.float64)  # (nf, K, 2n): re/im interleaved, |Y|^2 = re^2 + im^2
    sq = np.einsum("fkc,fkc->fc", zv, zv)
    syy = (sq[:, 0::2] + sq[:, 1::2]) * scale[:, None]
    freq = np.fft.rfftfreq(nper, 1.0 / sample_rate)
    return CrossSpectra(freq, suu, syu, syy, float(n_seg))


def _segment_fft(x: np.ndarray, win: np.ndarray, step: int, n_seg: int,
                 detrend: bool) -> np.ndarray:
    """Windowed segment spectra ``(nf, K, channels)``: one real FFT per channel per segment.

    The segments are a strided view ``(nperseg, K, c)`` of the contiguous samples x channels
    array (no copy until the window multiply), transformed along axis 0 so that the frequency
    axis comes first and the per-line products need no transpose copy. Mean removal uses FFT
    linearity, :math:`\\mathrm{FFT}((x - \bar x) w) = \\mathrm{FFT}(x w) - \bar x\\,W`, with
    segment means from one cumulative sum.
    """
    nper = win.size
    xc = np.ascontiguousarray(x)
    seg = np.lib.stride_tricks.as_strided(
        xc, shape=(nper, n_seg, xc.shape[1]),
        strides=(xc.strides[0], step * xc.strides[0], xc.strides[1]), writeable=False)
    z = scipy.fft.rfft(seg * win[:, None, None], axis=0)
    if detrend:
        # segment sums from block sums of g = gcd(step, nperseg) samples: cheap and exact
        g = math.gcd(step, nper)
        n_blk = (step * (n_seg - 1) + nper) // g
        blk = xc[:n_blk * g].reshape(n_blk, g, xc.shape[1]).sum(axis=1)
        csum = np.zeros((n_blk + 1, xc.shape[1]))
        np.cumsum(blk, axis=0, out=csum[1:])
        first = np.arange(n_seg) * (step // g)
        mean = (csum[first + nper // g] - csum[first]) / nper  # (K, c)
        w_hat = scipy.fft.rfft(win)
        lines = np.flatnonzero(np.abs(w_hat) > 1e-13 * np.abs(w_hat).max())  # Hann: 2 lines
        z[lines] -= w_hat[lines, None, None] * mean[None, :, :]
    return z


def h1(spectra: CrossSpectra, rcond: float = 1e-10) -> FRFResult:
    """H1 estimate :math:`H = S_{yu} S_{uu}^{-1}` and multiple coherence (module docstring).

    Args:
        spectra: Welch spectra.
        rcond: lines whose drive power ``trace(Suu)`` is below ``rcond`` times the largest
            over all lines are unexcited and get ``H = 0``. The others are solved by LU; if a
            line's ``Suu`` is singular (e.g. two identical drives), all lines fall back to the
            Hermitian pseudo-inverse with eigenvalues below ``rcond`` x the largest set to 0.
    """
    suu, syu, syy = spectra.Suu, spectra.Syu, spectra.Syy
    trace = np.einsum("fii->f", suu).real
    live = trace > rcond * max(float(trace.max()), np.finfo(float).tiny)
    h = np.zeros_like(syu)
    try:  # H^T = Suu^-T Syu^T on the excited lines (LU per line, batched)
        h[live] = np.linalg.solve(suu[live].transpose(0, 2, 1),
                                  syu[live].transpose(0, 2, 1)).transpose(0, 2, 1)
        ok = bool(np.isfinite(h).all())
    except np.linalg.LinAlgError:
        ok = False
    if not ok:  # rank-deficient drive matrix on some line: Hermitian pseudo-inverse
        evals, evecs = np.linalg.eigh(suu)
        cutoff = rcond * max(float(np.max(evals)), np.finfo(float).tiny)
        with np.errstate(divide="ignore"):
            inv_e = np.where(evals > cutoff, 1.0 / evals, 0.0)
        h = np.matmul(syu, np.matmul(evecs * inv_e[:, None, :], evecs.conj().transpose(0, 2, 1)))
    explained = np.einsum("frd,frd->fr", h, syu.conj()).real
    with np.errstate(divide="ignore", invalid="ignore"):
        coh = np.where(syy > 0, explained / syy, 0.0)
    coh = np.clip(np.nan_to_num(coh), 0.0, 1.0)
    return FRFResult(spectra.freq, h, coh, suu, syu, syy, spectra.n_segments)


def estimate_frf(u: np.ndarray, y: np.ndarray, sample_rate: float,
                 welch: WelchConfig | None = None) -> FRFResult:
    """H1 FRF of responses ``y`` to drives ``u`` (samples x channels): ``h1(cross_spectra())``."""
    return h1(cross_spectra(u, y, sample_rate, welch))
