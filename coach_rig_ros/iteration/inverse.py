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

Applying a frequency-domain matrix :math:`M(f_k)` (``nf x out x in`` on the Welch grid of
``nfft = 2 (nf - 1)`` points) to a time signal (:func:`apply_frequency_matrix`) is done by
**overlap-add FFT convolution with its impulse response**:
:math:`h = \mathrm{IFFT}_{nfft}\{M\}` is circular; it is rotated by ``nfft/2`` so that the
non-causal half (an inverse of a lagging system leads) sits before :math:`t=0`, tapered at its
two ends by a Tukey window (10 %) against wrap-around, convolved with the input by overlap-add
(blocks of ``2 nfft`` samples, one batched matrix product per frequency line per block), and the
``nfft/2`` shift removed again. The output has as many samples as the input and is the linear
(not circular) convolution; frequency interpolation from the Welch grid to the signal happens
implicitly through the finite impulse response, which is the standard practice of rig control
software.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.fft
import scipy.signal

from coach_rig_ros.errors import CoachRigError


class InverseError(CoachRigError, ValueError):
    """Invalid input to the inverse model or to frequency-domain filtering."""


@dataclass(frozen=True)
class InverseConfig:
    """Regularised inverse.

    Attributes:
        method: ``"tikhonov"`` or ``"tsvd"`` (truncated SVD).
        epsilon: regularisation relative to the largest singular value of each line (see the
            module docstring); ``>= 0``.
        band: ``(f_lo, f_hi)`` [Hz] where the inverse is non-zero.
    """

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

    def __post_init__(self) -> None:
        try:
            self.validate()
        except ValueError as exc:
            raise InverseError(str(exc)) from None


def inverse_frf(H: np.ndarray, freq: np.ndarray, config: InverseConfig | None = None,
                weights: np.ndarray | None = None) -> np.ndarray:
    """Regularised weighted inverse ``J`` (``nf x m x n``) of ``H`` (``nf x n x m``).

    Args:
        H: FRF per line, responses x drives.
        freq: ``(nf,)`` [Hz].
        config: method, epsilon and band.
        weights: ``(n,)`` response weights ``>= 0`` (default all 1).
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
    sw = np.sqrt(w)
    u, s, vh = np.linalg.svd(sw[None, :, None] * h, full_matrices=False)  # (nf,n,k),(nf,k),...
    smax = s[:, :1]
    if config.method == "tikhonov":
        lam = config.epsilon * smax**2
        with np.errstate(divide="ignore", invalid="ignore"):
            inv_s = np.where(s > 0, s / (s**2 + lam), 0.0)
    else:
        inv_s = np.where((s > config.epsilon * smax) & (s > 0), 1.0 / np.where(s > 0, s, 1.0),
                         0.0)
    j = np.matmul(vh.conj().transpose(0, 2, 1) * inv_s[:, None, :],
                  u.conj().transpose(0, 2, 1)) * sw[None, None, :]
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
