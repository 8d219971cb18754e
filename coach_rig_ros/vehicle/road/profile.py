r"""Random road profile: ISO 8608 PSD, left/right coherence, the FFT-shaped random field.

**Random profile (ISO 8608:2016).** One-sided displacement PSD in spatial frequency n [cycles/m]

.. math::  G_d(n) = G_d(n_0)\,(n/n_0)^{-w},\qquad n_0 = 0.1\ \mathrm{cycles/m},\ w = 2

with the class geometric-mean values :data:`ISO8608_GD_N0` (A = 16e-6 m³ ... H = 262144e-6 m³,
each class a factor 4 above the previous). A section of class ``c`` has this PSD in its generation
band ``[n_min, n_max]`` (default 0.011-10 cycles/m: the ISO band 0.011-2.83 extended to the short
wavelengths the tyre still feels; the tyre's enveloping filter removes what it does not).
Generation is FFT shaping: for every FFT bin ``k`` of the one-sided spectrum
(:math:`n_k = k/(N\Delta s)`, :math:`\Delta n = 1/(N \Delta s)`) the vector of complex amplitudes of
all lanes is

.. math::  X_k = N \sqrt{G_d(n_k)\,\Delta n / 2}\; L(n_k)\, \xi_k,\qquad L L^T = \Gamma(n_k)

with :math:`\xi_k` iid complex standard normal (:math:`E|\xi|^2 = 1`) and ``z = irfft(X)``, so each
lane is a stationary Gaussian process with :math:`E[\hat G(n)] = G_d(n)` and the cross-spectral
density between lanes ``i`` and ``j`` is :math:`\Gamma_{ij}(n) G_d(n)`; :math:`\Gamma_{ij} =
\gamma(n, |y_i - y_j|)` is the (real) **coherency** of :class:`Coherence`, and the measured
magnitude-squared coherence is :math:`\gamma^2`. ``L`` comes from the eigendecomposition of
:math:`\Gamma` (clipped at 0, so the rank-1 limit :math:`\gamma \to 1` works), evaluated at 48
log-spaced nodes per decade and shared by the bins nearest each node (frequency error < 2.5 %).
The field is generated once per track with :math:`G_d(n_0) = 1` m³ and scaled per section by
:math:`\sqrt{G_d(n_0)}` of its class, cross-faded linearly over ``blend`` metres at section
boundaries (no steps).

**Coherence models** (:class:`Coherence`), ``b`` = lateral separation [m]:

* ``isotropic`` — a homogeneous isotropic surface whose every parallel line has the 1-D PSD
  :math:`C n^{-w}`: its 2-D spectrum is :math:`\propto \kappa^{-(w+1)}` and integrating it along the
  wavenumber across gives (the isotropic road of Dodds & Robson 1973, J. Sound Vib. 31(2))

  .. math:: \gamma(n, b) = \frac{2^{1-\nu}}{\Gamma(\nu)}\,x^{\nu} K_{\nu}(x),\quad
            x = 2\pi n b,\ \nu = w/2

  i.e. :math:`x K_1(x)` for w = 2 (``K`` the modified Bessel function of the 2nd kind). At a track
  of 2.05 m the wheel paths are coherent below ≈0.03 cycles/m and independent above ≈0.5.
* ``exponential`` — :math:`\gamma = \exp(-\alpha\, n\, b)` (``alpha`` dimensionless; a valid
  positive-definite model across any lane set, one parameter to tune roll excitation).
* ``full`` — :math:`\gamma = 1` (left = right: pure bounce/pitch); ``independent`` —
  :math:`\gamma = 0` for b > 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import special

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.vehicle.road.grid import RoadError

N0: float = 0.1
"""ISO 8608 reference spatial frequency n0 [cycles/m]."""

ISO_BAND: tuple[float, float] = (0.011, 2.83)
"""ISO 8608 standard spatial-frequency band [cycles/m] (wavelengths 90 m ... 0.35 m)."""

ISO8608_GD_N0: dict[str, float] = {
    c: 16e-6 * 4.0**k for k, c in enumerate("ABCDEFGH")
}
"""Geometric-mean Gd(n0) [m³] of the ISO 8608 classes: A 16e-6, B 64e-6, C 256e-6, ..., H."""

IsoClass = Literal["A", "B", "C", "D", "E", "F", "G", "H"]


def iso8608_psd(n: np.ndarray | float, gd_n0: float, waviness: float = 2.0) -> np.ndarray:
    """ISO 8608 displacement PSD :math:`G_d(n) = G_d(n_0)(n/n_0)^{-w}` [m³] at n [cycles/m]."""
    n = np.asarray(n, dtype=float)
    with np.errstate(divide="ignore"):
        return gd_n0 * (n / N0) ** (-waviness)


@dataclass(frozen=True)
class Coherence(ConfigModel):
    """Left/right coherency model :math:`\\gamma(n, b)` (see module docstring).

    Attributes:
        model: ``isotropic`` | ``exponential`` | ``full`` | ``independent``.
        alpha: decay constant of the ``exponential`` model [-] (ignored otherwise).
    """

    model: Literal["isotropic", "exponential", "full", "independent"] = "isotropic"
    alpha: float = 4.0

    def validate(self) -> None:
        if not self.alpha > 0:
            raise ValueError(f"alpha must be > 0, got {self.alpha}")

    def gamma(self, n: np.ndarray | float, b: np.ndarray | float, waviness: float = 2.0
              ) -> np.ndarray:
        """Coherency γ(n, b) [-] at spatial frequency n [cycles/m] and separation b [m]."""
        n_arr, b_arr = np.broadcast_arrays(np.asarray(n, float), np.abs(np.asarray(b, float)))
        if self.model == "full":
            return np.ones(n_arr.shape)
        if self.model == "independent":
            return (b_arr == 0).astype(float)
        x = 2.0 * math.pi * n_arr * b_arr
        if self.model == "exponential":
            return np.exp(-self.alpha * n_arr * b_arr)
        nu = waviness / 2.0
        out = np.ones(x.shape)
        pos = x > 0
        xp = x[pos]
        out[pos] = 2.0 ** (1.0 - nu) / special.gamma(nu) * xp**nu * special.kv(nu, xp)
        return np.nan_to_num(out, nan=0.0)


_NODES_PER_DECADE = 48


def random_field(n_s: int, ds: float, y: np.ndarray, band: tuple[float, float],
                 coherence: Coherence, rng: np.random.Generator, waviness: float = 2.0,
                 gd_n0: float = 1.0, periodic: bool = False) -> np.ndarray:
    """(n_s, n_y) Gaussian ISO 8608-shaped field with Gd(n0) = ``gd_n0`` and the coherence model.

    See the module docstring for the construction. ``y`` are the lane positions [m].
    ``periodic``: period ``(n_s - 1) ds`` (the last row equals the first), else an FFT length of
    the next power of two is used and truncated.
    """
    n_fft = n_s - 1 if periodic else int(2 ** math.ceil(math.log2(max(n_s, 16))))
    freqs = np.fft.rfftfreq(n_fft, d=ds)
    dn = 1.0 / (n_fft * ds)
    lo, hi = band
    kk = np.nonzero((freqs >= lo) & (freqs <= hi))[0]
    ny = y.shape[0]
    spec = np.zeros((freqs.shape[0], ny), dtype=np.complex128)
    if kk.size == 0:
        raise RoadError(f"band {band} contains no FFT bin (track too short for n_min)")
    amp = n_fft * np.sqrt(iso8608_psd(freqs[kk], gd_n0, waviness) * dn / 2.0)
    xi = (rng.standard_normal((kk.size, ny)) + 1j * rng.standard_normal((kk.size, ny))) / math.sqrt(
        2.0)
    # coherence factor at log-spaced nodes; each bin uses its nearest node (log distance)
    n_nodes = max(2, math.ceil(_NODES_PER_DECADE * math.log10(hi / lo)) + 1)
    nodes = np.geomspace(lo, hi, n_nodes)
    idx = np.clip(np.rint((np.log(freqs[kk]) - math.log(lo)) / math.log(hi / lo) * (n_nodes - 1)),
                  0, n_nodes - 1).astype(int)
    sep = np.abs(y[:, None] - y[None, :])
    for m in np.unique(idx):
        gam = coherence.gamma(nodes[m], sep, waviness)
        lam, vec = np.linalg.eigh(gam)
        fac = vec * np.sqrt(np.clip(lam, 0.0, None))[None, :]
        sel = idx == m
        spec[kk[sel]] = amp[sel, None] * (xi[sel] @ fac.T)
    z = np.fft.irfft(spec, n=n_fft, axis=0)
    if periodic:
        return np.concatenate([z, z[:1]], axis=0)
    return z[:n_s]


