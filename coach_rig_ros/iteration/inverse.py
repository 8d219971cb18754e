r"""Regularised inverse FRF and frequency-domain filtering of multichannel signals.

Inverse model (thesis eq. 52-54, generalised with response weights and regularisation), per
frequency line :math:`f_k` inside the band :math:`[f_{lo}, f_{hi}]`:

.. math::

    J(f_k) = \left(H^H W H + \lambda_k I\right)^{-1} H^H W \qquad (m \times n),

with :math:`W = \mathrm{diag}(w_1..w_n)` the response weights (``w_r >= 0``; 0 drops a response).
It is computed from the SVD :math:`W^{1/2} H = U \Sigma V^H` of the weighted FRF as

.. math::

    J = V\,\mathrm{diag}\!\left(\phi_i / \sigma_i\right) U^H W^{1/2},

with filter factors

* ``tikhonov``: :math:`\phi_i = \sigma_i^2 / (\sigma_i^2 + \lambda_k)`,
  :math:`\lambda_k = \varepsilon\,\sigma_{max}(f_k)^2` (``epsilon`` relative to the largest
  singular value of that line, so the regularisation is scale-free: a direction whose singular
  value is :math:`\sqrt\varepsilon\,\sigma_{max}` is inverted at half gain);
* ``tsvd``: :math:`\phi_i = 1` if :math:`\sigma_i > \varepsilon\,\sigma_{max}(f_k)`, else 0.

With ``epsilon = 0``, ``n = m`` and ``W = I`` this is :math:`H^{-1}` (eq. 52); with ``n > m`` the
least-squares pseudo-inverse (eq. 54, written there with a transpose for real matrices).
Outside the band, :math:`J = 0`: the drive gets no content there.

Two ways of applying a frequency-domain matrix :math:`M(f_k)` given on the Welch grid
(``nf x out x in`` on ``rfftfreq(nfft, 1/fs)``, ``nfft = 2 (nf - 1)``) to a time signal:

* :func:`apply_frequency_matrix` — **FIR on the Welch grid**, for a *forward* FRF such as
  ``H``: :math:`h = \mathrm{IFFT}_{nfft}\{M\}` is rotated by ``nfft/2`` so the non-causal half
  sits before :math:`t=0`, tapered at its two ends (Tukey, 10 %), and convolved by overlap-add.
  Exact when the impulse response of ``M`` fits into ``nfft/2`` samples either side of 0.
* :class:`InverseFilter` — **the inverse on the record's own grid**, for ``J``. The impulse
  response of an inverse is *not* short: the zeros and weak singular directions of ``H``
  become lightly damped poles of ``J`` (Tikhonov only bounds their gain), so
  ``IFFT_{nfft}{J}`` is time-aliased and the rotated/tapered FIR above is a poor,
  phase-wrong approximation of ``J`` (measured on the coarse coach, 10 drives x 32
  accelerations, ``nperseg`` 2048: the FIR ``u0 = J w`` differs from the exact one by a TDDI of
  0.5-0.9 per drive, its response is 2-4x worse than a zero drive, and every correction
  ``J (w - y)`` diverges). Instead ``H`` is interpolated linearly (real and imaginary parts)
  from the Welch grid onto the fine grid ``rfftfreq(N, 1/fs)`` of the zero-padded record
  (:func:`filter_length`: ``N >= n + pad``), ``J`` is computed line by line there by
  :func:`inverse_frf`, and applied by one FFT per channel, a batched matrix product per line
  and one inverse FFT, cropped to the record. The padding takes up the non-causal lead of the
  drive before :math:`t = 0` and the tail after the end, so there is no wrap-around.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
import scipy.fft
import scipy.signal

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError


class InverseError(CoachRigError, ValueError):
    """Invalid input to the inverse model or to frequency-domain filtering."""


@dataclass(frozen=True)
class InverseConfig(ConfigModel):
    """Regularised inverse.

    Attributes:
        method: ``"tikhonov"`` or ``"tsvd"`` (truncated SVD).
        epsilon: regularisation relative to the largest singular value of each line (see the
            module docstring); ``>= 0``.
        band: ``(f_lo, f_hi)`` [Hz] where the inverse is non-zero.
    """

    invalid: ClassVar[type[Exception]] = InverseError

    method: Literal["tikhonov", "tsvd"] = "tikhonov"
    epsilon: float = 1e-3
    band: tuple[float, float] = (0.5, 45.0)

    def validate(self) -> None:
        """Cross-field checks (raise ``ValueError``)."""
        if self.method not in ("tikhonov", "tsvd"):
            raise ValueError(f"inverse method must be 'tikhonov' or 'tsvd', got {self.method!r}")
        if not (self.epsilon >= 0):
            raise ValueError(f"inverse epsilon must be >= 0, got {self.epsilon}")
        if not (0 <= self.band[0] < self.band[1]):
            raise ValueError(f"inverse band must satisfy 0 <= f_lo < f_hi, got {self.band}")


def inverse_frf(H: np.ndarray, freq: np.ndarray, config: InverseConfig | None = None,
                weights: np.ndarray | None = None,
                drive_scale: np.ndarray | None = None) -> np.ndarray:
    r"""Regularised weighted inverse ``J`` (``nf x m x n``) of ``H`` (``nf x n x m``).

    Drive scaling: with :math:`S = \mathrm{diag}(s_1..s_m)` (``drive_scale``, a typical
    amplitude of each drive in its own unit, e.g. the identification noise RMS) the inverse is
    :math:`J = S\,(W^{1/2} H S)^{+}_{reg} W^{1/2}`: the regularisation acts on dimensionless
    drives, so drives in different units (m and N in pairwise control, where the columns of
    ``H`` differ by ~1e7) are regularised alike instead of the small-unit columns being
    suppressed as "weak directions". A common factor on all ``s`` changes nothing.

    Args:
        H: FRF per line, responses x drives.
        freq: ``(nf,)`` [Hz].
        config: method, epsilon and band.
        weights: ``(n,)`` response weights ``>= 0`` (default all 1).
        drive_scale: ``(m,)`` drive scales ``> 0`` (default all 1).
    """
    config = config or InverseConfig()
    h = np.asarray(H)
    if h.ndim != 3 or h.shape[0] != np.shape(freq)[0]:
        raise InverseError(f"inverse_frf: H must be (nf, n, m) with nf = len(freq) = "
                           f"{np.shape(freq)[0]}, got {h.shape}")
    n = h.shape[1]
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=np.float64)
    if w.shape != (n,) or not np.isfinite(w).all() or (w < 0).any() or not (w > 0).any():
        raise InverseError(f"inverse_frf: need {n} finite response weights >= 0, not all 0; "
                           f"got {w.tolist()}")
    m_d = h.shape[2]
    sc = np.ones(m_d) if drive_scale is None else np.asarray(drive_scale, dtype=np.float64)
    if sc.shape != (m_d,) or not np.isfinite(sc).all() or not (sc > 0).all():
        raise InverseError(f"inverse_frf: need {m_d} finite drive scales > 0, got "
                           f"{np.ravel(sc).tolist()}")
    sw = np.sqrt(w)
    u, s, vh = np.linalg.svd(sw[None, :, None] * h * sc[None, None, :],
                             full_matrices=False)  # (nf,n,k),(nf,k),(nf,k,m)
    smax = s[:, :1]
    if config.method == "tikhonov":
        lam = config.epsilon * smax**2
        with np.errstate(divide="ignore", invalid="ignore"):
            inv_s = np.where(s > 0, s / (s**2 + lam), 0.0)
    else:
        inv_s = np.where((s > config.epsilon * smax) & (s > 0), 1.0 / np.where(s > 0, s, 1.0),
                         0.0)
    j = np.matmul(vh.conj().transpose(0, 2, 1) * inv_s[:, None, :],
                  u.conj().transpose(0, 2, 1)) * sw[None, None, :] * sc[None, :, None]
    f = np.asarray(freq)
    j[(f < config.band[0]) | (f > config.band[1])] = 0.0
    return j


def apply_frequency_matrix(M: np.ndarray, x: np.ndarray, taper: float = 0.1) -> np.ndarray:
    """Filter ``x`` (samples x in) with ``M`` (``nf x out x in``); samples x out.

    Overlap-add convolution with the centred, tapered impulse response of ``M`` (module
    docstring). ``M`` lives on the grid ``rfftfreq(2 (nf - 1), 1 / fs)`` of the signal's
    sample rate ``fs``.

    Args:
        M: frequency-domain matrix, e.g. ``J`` (drives per response) or ``H``.
        x: input signal, samples x in.
        taper: Tukey fraction applied to the impulse response (0 = none).
    """
    m = np.asarray(M)
    xa = np.asarray(x, dtype=np.float64)
    if m.ndim != 3 or xa.ndim != 2 or m.shape[2] != xa.shape[1]:
        raise InverseError(f"apply_frequency_matrix: M {m.shape} (nf, out, in) does not fit "
                           f"signal {xa.shape} (samples, in)")
    nfft = 2 * (m.shape[0] - 1)
    n_samp, n_out = xa.shape[0], m.shape[1]
    half = nfft // 2
    h = np.roll(scipy.fft.irfft(m, n=nfft, axis=0), half, axis=0)  # lags -nfft/2..nfft/2-1
    if taper > 0:
        h *= scipy.signal.windows.tukey(nfft, taper, sym=True)[:, None, None]
    block = 2 * nfft
    nfft_ola = scipy.fft.next_fast_len(block + nfft - 1, real=True)
    hf = scipy.fft.rfft(h, n=nfft_ola, axis=0)  # (nl, out, in)
    n_blk = -(-(n_samp + half) // block)
    xp = np.zeros((n_blk * block, xa.shape[1]))
    xp[:n_samp] = xa
    xb = scipy.fft.rfft(xp.reshape(n_blk, block, -1), n=nfft_ola, axis=1)  # (B, nl, in)
    yb = np.matmul(hf, xb.transpose(1, 2, 0))  # one product per line for all blocks: (nl,out,B)
    yt = scipy.fft.irfft(yb, n=nfft_ola, axis=0)  # (nfft_ola, out, B)
    y = np.zeros((n_blk * block + nfft_ola, n_out))
    for b in range(n_blk):  # overlap-add of the B blocks (short loop, vectorised inside)
        y[b * block:b * block + nfft_ola] += yt[:, :, b]
    return y[half:half + n_samp]


def band_limit(x: np.ndarray, sample_rate: float, band: tuple[float, float]) -> np.ndarray:
    """Zero-phase ideal band limitation by whole-signal FFT: content outside ``band`` removed.

    Used for the correlation of targets and responses in the iteration band (the thesis
    low-pass filters before correlating). Samples x channels in and out.
    """
    xa = np.asarray(x, dtype=np.float64)
    n = xa.shape[0]
    spec = scipy.fft.rfft(xa, axis=0)
    f = np.fft.rfftfreq(n, 1.0 / sample_rate)
    spec[(f < band[0]) | (f > band[1])] = 0.0
    return scipy.fft.irfft(spec, n=n, axis=0)


def filter_length(n_samples: int, nperseg: int) -> int:
    """FFT length ``N`` of whole-record filtering: ``n_samples`` plus ``2 nperseg`` of zero
    padding (lead and tail of the filter's impulse response), rounded up to a multiple of
    ``nperseg`` so that every Welch line is also a line of the fine grid (the interpolated
    ``H`` passes through the estimate)."""
    if n_samples < 1 or nperseg < 2:
        raise InverseError(f"filter_length: need n_samples >= 1 and nperseg >= 2, got "
                           f"{n_samples}, {nperseg}")
    return int(nperseg * -(-(n_samples + 2 * nperseg) // nperseg))


def interpolate_lines(M: np.ndarray, freq: np.ndarray, freq_out: np.ndarray) -> np.ndarray:
    """Linear interpolation of a frequency matrix (``nf x out x in``) from ``freq`` onto
    ``freq_out`` [Hz], real and imaginary parts separately (held constant beyond the ends).

    Linear interpolation is local: a line only depends on its two neighbours on the Welch grid,
    so a resonance sharper than the resolution is smoothed but never turned into ringing over
    the whole band (as trigonometric interpolation of a time-aliased impulse response would).
    """
    m = np.asarray(M)
    f = np.asarray(freq, dtype=np.float64)
    fo = np.asarray(freq_out, dtype=np.float64)
    if m.ndim != 3 or f.shape != (m.shape[0],) or f.size < 2 or np.any(np.diff(f) <= 0):
        raise InverseError(f"interpolate_lines: M {m.shape} needs (nf, out, in) with an "
                           f"increasing freq of nf >= 2 lines, got freq {f.shape}")
    x = np.clip(fo, f[0], f[-1])
    k = np.clip(np.searchsorted(f, x, side="right") - 1, 0, f.size - 2)
    t = ((x - f[k]) / (f[k + 1] - f[k]))[:, None, None]
    return (1.0 - t) * m[k] + t * m[k + 1]


def apply_on_grid(M: np.ndarray, x: np.ndarray, n_fft: int) -> np.ndarray:
    """``y = IFFT{M(f) FFT{x}}`` on the zero-padded grid ``rfftfreq(n_fft)``, cropped to
    ``x``'s length. ``M``: ``n_fft // 2 + 1`` lines x out x in; ``x``: samples x in."""
    m = np.asarray(M)
    xa = np.asarray(x, dtype=np.float64)
    if (m.ndim != 3 or xa.ndim != 2 or m.shape[2] != xa.shape[1]
            or m.shape[0] != n_fft // 2 + 1 or xa.shape[0] > n_fft):
        raise InverseError(f"apply_on_grid: M {m.shape} (n_fft//2+1, out, in) does not fit "
                           f"signal {xa.shape} (samples, in) with n_fft {n_fft}")
    spec = scipy.fft.rfft(xa, n=n_fft, axis=0)
    out = np.matmul(m, spec[:, :, None])[:, :, 0]
    return scipy.fft.irfft(out, n=n_fft, axis=0)[:xa.shape[0]]


class InverseFilter:
    """The regularised inverse ``J`` of an FRF on the fine grid of one record length, as a
    filter ``x (samples x n responses) -> J x (samples x m drives)`` (module docstring).

    Args:
        H: FRF on the Welch grid, ``nf x n x m``.
        freq: ``(nf,)`` [Hz], ``rfftfreq(2 (nf - 1), 1 / sample_rate)``.
        n_samples: record length the filter is applied to.
        sample_rate: [Hz].
        config: method, epsilon and band of :func:`inverse_frf`.
        weights: response weights (default all 1).
        drive_scale: drive scales of :func:`inverse_frf` (default all 1).
    """

    def __init__(self, H: np.ndarray, freq: np.ndarray, n_samples: int, sample_rate: float,
                 config: InverseConfig | None = None, weights: np.ndarray | None = None,
                 drive_scale: np.ndarray | None = None) -> None:
        h = np.asarray(H)
        if h.ndim != 3:
            raise InverseError(f"InverseFilter: H must be (nf, n, m), got {h.shape}")
        self.n_samples = int(n_samples)
        self.n_fft = filter_length(self.n_samples, 2 * (h.shape[0] - 1))
        self.freq = np.fft.rfftfreq(self.n_fft, 1.0 / sample_rate)
        self.J = inverse_frf(interpolate_lines(h, freq, self.freq), self.freq, config, weights,
                             drive_scale)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """``J x`` for a record of ``n_samples`` (samples x n in, samples x m out)."""
        xa = np.asarray(x, dtype=np.float64)
        if xa.ndim != 2 or xa.shape[0] != self.n_samples:
            raise InverseError(f"InverseFilter: built for {self.n_samples} samples, got a "
                               f"signal of shape {xa.shape}")
        return apply_on_grid(self.J, xa, self.n_fft)
