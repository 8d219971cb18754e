r"""Pseudo-damage from rainflow cycles: Basquin S-N line, optional Haibach knee, Miner sum.

Thesis 2.10.3 (Bladh 2012):

* Basquin's law, eq. (58): :math:`N_f(s) = C\,s^{-\beta}` cycles to failure at load ``s``.
* Palmgren-Miner, eq. (59): :math:`D = \sum_i n_i / N_{f,i}`.
* Combined, eq. (60): :math:`D = C^{-1} \sum_i n_i s_i^{\beta}`; the *pseudo*-damage drops the
  material constant, :math:`D = \sum_i n_i S_i^{\beta}`.
* Relative pseudo-damage, eq. (61): :math:`D_{rel} = D_s / D_m` (s simulated, m measured); ``C``
  cancels, so only the slope :math:`\beta` matters. The thesis uses :math:`\beta = 6`, no knee.

Here ``S`` is the rainflow **range** (peak to valley, in the channel's unit). The thesis writes
amplitude; amplitude = range / 2 scales every term by :math:`2^{-\beta}`, which cancels in
:math:`D_{rel}`, so the choice only changes the absolute pseudo-damage, never the correlation.

Optional knee (Figure 11 of the thesis): below the endurance range :math:`S_e` the S-N line
continues with the Haibach slope :math:`2\beta - 1` (continuous at the knee)::

    w(S) = S^beta                                   for S >= S_e (or no knee)
    w(S) = S_e^beta * (S / S_e)^(2 beta - 1)        for S <  S_e

and :math:`D = \sum_i n_i\,w(S_i)`.

Target band (thesis 2.10.3): a +-10 % scatter of the equivalent constant-amplitude load gives,
through the power law, :math:`0.9^6 \approx 0.53` to :math:`1.1^6 \approx 1.77 \approx 1.8`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numba
import numpy as np

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError

DREL_BAND_DEFAULT: tuple[float, float] = (0.53, 1.8)
"""Thesis 2.10.3 target band for D_rel (+-10 % amplitude scatter with beta = 6)."""


class DamageError(CoachRigError):
    """Invalid S-N curve or pseudo-damage input."""


@dataclass(frozen=True)
class SNCurve(ConfigModel):
    """Synthetic S-N curve for pseudo-damage (thesis eq. 58, Figure 11).

    Attributes:
        beta: Basquin slope :math:`\\beta` (> 0); thesis: 6.
        knee_range: endurance (knee) range :math:`S_e` in the channel's unit, or ``None`` for no
            knee (the thesis's choice). Below it the Haibach slope ``2 beta - 1`` applies.
    """

    read_error: ClassVar[type[Exception]] = DamageError
    config_key: ClassVar[str] = "sn_curve"

    beta: float = 6.0
    knee_range: float | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.beta) and self.beta > 0):
            raise DamageError(f"SNCurve: beta must be finite and > 0, got {self.beta}")
        if self.knee_range is not None and not (
                math.isfinite(self.knee_range) and self.knee_range > 0):
            raise DamageError(f"SNCurve: knee_range must be > 0 or None, got {self.knee_range}")
        object.__setattr__(self, "beta", float(self.beta))
        if self.knee_range is not None:
            object.__setattr__(self, "knee_range", float(self.knee_range))

    @property
    def haibach_slope(self) -> float:
        """Slope below the knee, ``2 beta - 1`` (Haibach)."""
        return 2.0 * self.beta - 1.0

    @property
    def knee_value(self) -> float:
        """``knee_range`` as the kernel's float convention (0.0 = no knee)."""
        return 0.0 if self.knee_range is None else self.knee_range


@numba.njit(cache=True, nogil=True, inline="always")
def _pow(s: float, e: float) -> float:
    """``s**e`` for s >= 0; exact repeated squaring for small integer ``e`` (much faster)."""
    n = int(e)
    if n == e and 0 <= n <= 64:
        r = 1.0
        b = s
        while n > 0:
            if n & 1:
                r *= b
            b *= b
            n >>= 1
        return r
    return s ** e


@numba.njit(cache=True, nogil=True, inline="always")
def sn_weight(s: float, beta: float, knee: float) -> float:
    """Pseudo-damage of one full cycle of range ``s``: ``w(S)`` of the module docstring.

    ``knee <= 0`` means no knee. Compiled with numba so the fused rainflow kernel can call it.
    """
    if knee > 0.0 and s < knee:
        return _pow(knee, beta) * _pow(s / knee, 2.0 * beta - 1.0)
    return _pow(s, beta)


@numba.njit(cache=True, nogil=True)
def _miner_sum(ranges: np.ndarray, counts: np.ndarray, beta: float, knee: float) -> float:
    """Neumaier-compensated :math:`\\sum n_i w(S_i)`."""
    total = 0.0
    comp = 0.0
    for i in range(ranges.size):
        term = counts[i] * sn_weight(ranges[i], beta, knee)
        t = total + term
        if abs(total) >= abs(term):
            comp += (total - t) + term
        else:
            comp += (term - t) + total
        total = t
    return total + comp


def miner_sum(ranges: np.ndarray, counts: np.ndarray, curve: SNCurve | None = None) -> float:
    """Pseudo-damage :math:`D = \\sum_i n_i\\,w(S_i)` (thesis eq. 60 without ``C``).

    Args:
        ranges: cycle ranges ``S_i`` (>= 0) in the channel's unit.
        counts: cycle counts ``n_i`` (1.0 full, 0.5 half cycles).
        curve: S-N curve; default Basquin beta = 6, no knee.
    """
    curve = curve or SNCurve()
    r = np.ascontiguousarray(ranges, dtype=np.float64)
    n = np.ascontiguousarray(counts, dtype=np.float64)
    if r.shape != n.shape or r.ndim != 1:
        raise DamageError(f"miner_sum: ranges {r.shape} and counts {n.shape} must be equal 1-D")
    if r.size and (not np.isfinite(r).all() or r.min() < 0):
        raise DamageError("miner_sum: ranges must be finite and >= 0")
    return float(_miner_sum(r, n, curve.beta, curve.knee_value))


def relative_pseudo_damage(d_sim: np.ndarray | float, d_meas: np.ndarray | float) -> np.ndarray:
    """:math:`D_{rel} = D_s / D_m` (thesis eq. 61), elementwise.

    ``D_m = 0`` gives ``inf``, and ``nan`` when ``D_s = 0`` too: a flat measured channel cannot
    be correlated, and the caller sees that instead of an invented 1.0.
    """
    ds = np.asarray(d_sim, dtype=np.float64)
    dm = np.asarray(d_meas, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(ds / dm)


def in_band(drel: np.ndarray | float,
            band: tuple[float, float] = DREL_BAND_DEFAULT) -> np.ndarray:
    """True where ``band[0] <= drel <= band[1]`` (thesis 2.10.3 target); nan gives False."""
    lo, hi = band
    if not (0 < lo < hi):
        raise DamageError(f"in_band: band must satisfy 0 < lo < hi, got {band}")
    d = np.asarray(drel, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        return np.asarray((d >= lo) & (d <= hi))
