r"""Force laws of the suspension and mount elements, evaluated by numba on flat arrays.

Every force element of the assembly acts along one *row*: a scalar element coordinate
:math:`s = b^T z` (a linear combination of point displacements, e.g. the extension of a strut
along its design axis, see :mod:`coach_rig_ros.vehicle.topology`) and its rate :math:`\dot s`.
The law gives the scalar element force :math:`F(s, \dot s)` with the sign convention

* ``s > 0``: extension (rebound) of the element from its design length [m],
* ``F > 0``: tension (the element pulls its two ends together) [N],

so the generalised force on the assembly is :math:`Q = -b\,F` and the virtual work is
:math:`\delta W = -F\,\delta s`. A conservative law has a potential :math:`U(s)` with
:math:`F = \mathrm{d}U/\mathrm{d}s`.

Laws (``kind`` codes):

``LINEAR`` (0)
    :math:`F = k (s - d) + c (\dot s - \dot d) + F_0`, with an optional prescribed input
    :math:`d(t)` (actuator rods). Links, bushing rows, anti-roll bars, mounts, rods.
``DAMPER`` (1)
    :math:`F = f(\dot s)` from a force–velocity table (rebound ``v > 0`` tension, compression
    ``v < 0`` negative), interpolated by monotone piecewise-cubic Hermite (Fritsch–Carlson /
    PCHIP, so a monotone table gives a monotone, C¹ curve without overshoot), extrapolated
    linearly with the end slopes. Digressive and rebound/compression asymmetric by the table.
``AIRSPRING`` (2)
    Polytropic gas spring on a volume law. Volume and effective area

    .. math:: V(s) = V_0 + A_0 s - \tfrac12 a_1 s^2, \qquad A_e(s) = \mathrm{d}V/\mathrm{d}s
              = A_0 - a_1 s,

    i.e. the effective area grows by :math:`a_1` [m²/m] per metre of compression (rolling lobe
    on a flared piston: progressive), and the absolute pressure follows
    :math:`P = P_0 (V_0/V)^n` with :math:`P_0 = p_0 + p_a` (``n`` ≈ 1.3–1.4 for road-induced
    motion, between isothermal 1 and adiabatic 1.4). Force :math:`F = -(P - p_a) A_e`
    (compressive), tangent stiffness :math:`k = n P A_e^2 / V + (P - p_a) a_1`. Because
    :math:`A_e = \mathrm{d}V/\mathrm{d}s` the law is exactly conservative with potential
    :math:`U = -\int (P - p_a)\,\mathrm{d}V`. The static gauge pressure :math:`p_0` is set by the
    levelling (static equilibrium at design height, :mod:`~coach_rig_ros.vehicle.assembly`).
    Outside ``[s_min, s_max]`` (volume below ``min_volume_ratio`` V0, or near the lobe's
    maximum volume) the force is continued linearly with the end tangent.
``BUMPSTOP`` (3)
    Clearance plus progressive elastomer: penetration :math:`\delta = \max(0, -\sigma s - c)`
    (``σ = +1`` compression stop, ``σ = -1`` rebound stop), :math:`F = -\sigma (k_1 \delta +
    k_3 \delta^3)`. Elastomer hysteresis neglected.

Any row may carry one *attached* bump stop on the same axis in addition to its law (bump stop
inside an air spring, rebound stop inside a damper): its force is added to the row force, so
coaxial elements share one row (``par`` columns 8–11).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from scipy.interpolate import PchipInterpolator

from coach_rig_ros.errors import CoachRigError

KIND_LINEAR = 0
KIND_DAMPER = 1
KIND_AIRSPRING = 2
KIND_BUMPSTOP = 3
N_PAR = 12
P_ATM = 101325.0


class ForceElementError(CoachRigError):
    """Invalid force law parameters (message names the element)."""


@dataclass(frozen=True)
class LinearLaw:
    """Linear spring–damper row: stiffness [N/m or N m/rad], damping [N s/m], preload [N]."""

    stiffness: float
    damping: float = 0.0
    preload: float = 0.0


@dataclass(frozen=True)
class DamperCurve:
    """Force–velocity table: ``velocity`` [m/s] strictly increasing, ``force`` [N] monotone
    non-decreasing, passing through (0, 0); rebound (v > 0) tension positive."""

    velocity: tuple[float, ...]
    force: tuple[float, ...]

    def __post_init__(self) -> None:
        v = np.asarray(self.velocity, dtype=float)
        f = np.asarray(self.force, dtype=float)
        if v.shape != f.shape or v.size < 2:
            raise ForceElementError(
                f"damper curve: velocity and force need the same length >= 2 "
                f"({v.size} vs {f.size})")
        if np.any(np.diff(v) <= 0):
            raise ForceElementError("damper curve: velocity must be strictly increasing")
        if np.any(np.diff(f) < 0):
            raise ForceElementError("damper curve: force must be monotone non-decreasing")
        if not (v[0] < 0.0 < v[-1]) and not np.any(v == 0.0):
            raise ForceElementError("damper curve: table must span v = 0")
        f0 = float(np.interp(0.0, v, f))
        if abs(f0) > 1e-9 * max(1.0, float(np.max(np.abs(f)))):
            raise ForceElementError(f"damper curve: force at v = 0 must be 0, got {f0:g} N")

    def slopes(self) -> np.ndarray:
        """Knot derivatives dF/dv [N s/m] of the PCHIP interpolant (Fritsch–Carlson)."""
        v = np.asarray(self.velocity, dtype=float)
        f = np.asarray(self.force, dtype=float)
        if v.size == 2:
            return np.full(2, (f[1] - f[0]) / (v[1] - v[0]))
        return np.asarray(PchipInterpolator(v, f).derivative()(v), dtype=float)

    def scaled(self, factor: float) -> DamperCurve:
        """The same curve with forces multiplied by ``factor`` (damper characteristic study)."""
        return DamperCurve(self.velocity, tuple(factor * x for x in self.force))


@dataclass(frozen=True)
class AirSpringLaw:
    """Polytropic air spring (module docstring): static gauge pressure ``pressure`` [Pa] (the
    levelling overrides it), gas volume ``volume`` [m³] and effective area ``area`` [m²] at
    design height, ``area_gradient`` a1 [m²/m] (area gain per metre of compression),
    ``polytropic_exponent`` n [-]."""

    pressure: float
    volume: float
    area: float
    area_gradient: float = 0.0
    polytropic_exponent: float = 1.35
    atmospheric_pressure: float = P_ATM
    min_volume_ratio: float = 0.3

    def __post_init__(self) -> None:
        if self.volume <= 0 or self.area <= 0:
            raise ForceElementError("air spring: volume and area must be > 0")
        if not 1.0 <= self.polytropic_exponent <= 1.4:
            raise ForceElementError(
                f"air spring: polytropic exponent must lie in [1, 1.4], got "
                f"{self.polytropic_exponent}")
        if self.area_gradient < 0:
            raise ForceElementError("air spring: area_gradient must be >= 0 (progressive)")
        if not 0.0 < self.min_volume_ratio < 1.0:
            raise ForceElementError("air spring: min_volume_ratio must lie in (0, 1)")

    def stroke_limits(self) -> tuple[float, float]:
        """(s_min, s_max) [m] of the gas law (linear continuation outside)."""
        a0, a1, v0 = self.area, self.area_gradient, self.volume
        dv = v0 * (1.0 - self.min_volume_ratio)
        if a1 > 0:
            s_min = (a0 - math.sqrt(a0 * a0 + 2.0 * a1 * dv)) / a1
            s_max = 0.8 * a0 / a1
        else:
            s_min = -dv / a0
            s_max = 1e3
        return s_min, s_max

    def static_force(self) -> float:
        """Compressive force at design height [N] = p0 A0."""
        return self.pressure * self.area

    def static_stiffness(self) -> float:
        """Tangent stiffness at design height [N/m] = n P0 A0² / V0 + p0 a1."""
        p_abs = self.pressure + self.atmospheric_pressure
        return (self.polytropic_exponent * p_abs * self.area ** 2 / self.volume
                + self.pressure * self.area_gradient)


@dataclass(frozen=True)
class BumpStopLaw:
    """Clearance [m] + progressive elastomer F = k1 δ + k3 δ³ [N/m, N/m³]; ``side`` is
    ``"compression"`` (engages at s < -clearance) or ``"rebound"`` (s > clearance)."""

    clearance: float
    k1: float
    k3: float = 0.0
    side: str = "compression"

    def __post_init__(self) -> None:
        if self.side not in ("compression", "rebound"):
            raise ForceElementError(
                f"bump stop: side must be 'compression' or 'rebound', got {self.side!r}")
        if self.clearance < 0 or self.k1 < 0 or self.k3 < 0:
            raise ForceElementError("bump stop: clearance, k1 and k3 must be >= 0")


Law = LinearLaw | DamperCurve | AirSpringLaw | BumpStopLaw


@dataclass(frozen=True)
class LawPack:
    """Flat arrays of a list of laws, one row each (numba input).

    Attributes:
        kind: (m,) int64 law codes.
        par: (m, N_PAR) parameters (layout per kind in :func:`pack_laws`).
        tab_x, tab_y, tab_m: concatenated damper tables (velocity, force, PCHIP slopes).
    """

    kind: np.ndarray
    par: np.ndarray
    tab_x: np.ndarray
    tab_y: np.ndarray
    tab_m: np.ndarray

    def is_linear(self) -> np.ndarray:
        """(m,) True for LINEAR rows without an attached stop."""
        return (self.kind == KIND_LINEAR) & (self.par[:, 9] == 0.0) & (self.par[:, 10] == 0.0)


def pack_laws(laws: list[Law] | tuple[Law, ...],
              stops: list[BumpStopLaw | None] | tuple[BumpStopLaw | None, ...] | None = None,
              ) -> LawPack:
    """Flatten laws (and optional attached stops, one per row or None) into a :class:`LawPack`.

    ``par`` layout: LINEAR ``[k, c, F0]``; DAMPER ``[offset, length]``; AIRSPRING
    ``[P0_abs, p_atm, V0, A0, a1, n, s_min, s_max]``; BUMPSTOP ``[clearance, k1, k3, σ]``;
    columns 8–11: attached stop ``[clearance, k1, k3, σ]`` (zeros: none).
    """
    m = len(laws)
    if stops is not None and len(stops) != m:
        raise ForceElementError(f"pack_laws: {len(stops)} stops for {m} laws")
    kind = np.zeros(m, dtype=np.int64)
    par = np.zeros((m, N_PAR))
    xs: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    ms: list[np.ndarray] = []
    offset = 0
    for i, law in enumerate(laws):
        if isinstance(law, LinearLaw):
            kind[i] = KIND_LINEAR
            par[i, :3] = (law.stiffness, law.damping, law.preload)
        elif isinstance(law, DamperCurve):
            kind[i] = KIND_DAMPER
            v = np.asarray(law.velocity, dtype=float)
            xs.append(v)
            ys.append(np.asarray(law.force, dtype=float))
            ms.append(law.slopes())
            par[i, :2] = (offset, v.size)
            offset += v.size
        elif isinstance(law, AirSpringLaw):
            kind[i] = KIND_AIRSPRING
            s_min, s_max = law.stroke_limits()
            par[i, :8] = (law.pressure + law.atmospheric_pressure, law.atmospheric_pressure,
                      law.volume, law.area, law.area_gradient, law.polytropic_exponent,
                      s_min, s_max)
        elif isinstance(law, BumpStopLaw):
            kind[i] = KIND_BUMPSTOP
            par[i, :4] = (law.clearance, law.k1, law.k3,
                          1.0 if law.side == "compression" else -1.0)
        else:
            raise ForceElementError(f"unknown law type {type(law).__name__}")
        stop = stops[i] if stops is not None else None
        if stop is not None:
            par[i, 8:12] = (stop.clearance, stop.k1, stop.k3,
                            1.0 if stop.side == "compression" else -1.0)

    def cat(a: list[np.ndarray]) -> np.ndarray:
        return np.concatenate(a) if a else np.zeros(1)

    return LawPack(kind, par, cat(xs), cat(ys), cat(ms))


@numba.njit(cache=True, inline="always")
def _pchip(x: np.ndarray, y: np.ndarray, m: np.ndarray, off: int, n: int,
           v: float) -> tuple[float, float]:
    """Monotone cubic Hermite value and slope at ``v`` (linear extrapolation outside)."""
    if v <= x[off]:
        return y[off] + m[off] * (v - x[off]), m[off]
    last = off + n - 1
    if v >= x[last]:
        return y[last] + m[last] * (v - x[last]), m[last]
    lo = off
    hi = last
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if x[mid] <= v:
            lo = mid
        else:
            hi = mid
    h = x[hi] - x[lo]
    t = (v - x[lo]) / h
    t2 = t * t
    t3 = t2 * t
    h00 = 2.0 * t3 - 3.0 * t2 + 1.0
    h10 = t3 - 2.0 * t2 + t
    h01 = -2.0 * t3 + 3.0 * t2
    h11 = t3 - t2
    f = h00 * y[lo] + h10 * h * m[lo] + h01 * y[hi] + h11 * h * m[hi]
    d00 = (6.0 * t2 - 6.0 * t) / h
    d10 = 3.0 * t2 - 4.0 * t + 1.0
    d01 = (-6.0 * t2 + 6.0 * t) / h
    d11 = 3.0 * t2 - 2.0 * t
    df = d00 * y[lo] + d10 * m[lo] + d01 * y[hi] + d11 * m[hi]
    return f, df


@numba.njit(cache=True, inline="always")
def _air(p: np.ndarray, i: int, s: float) -> tuple[float, float]:
    p0, pa, v0, a0, a1, n = p[i, 0], p[i, 1], p[i, 2], p[i, 3], p[i, 4], p[i, 5]
    vol = v0 + a0 * s - 0.5 * a1 * s * s
    ae = a0 - a1 * s
    pr = p0 * (v0 / vol) ** n
    f = -(pr - pa) * ae
    k = n * pr * ae * ae / vol + (pr - pa) * a1
    return f, k


@numba.njit(cache=True, inline="always")
def _stop(c: float, k1: float, k3: float, sig: float, s: float) -> tuple[float, float]:
    delta = -sig * s - c
    if delta <= 0.0:
        return 0.0, 0.0
    return -sig * (k1 * delta + k3 * delta ** 3), k1 + 3.0 * k3 * delta * delta


@numba.njit(cache=True, inline="always")
def eval_law(kind: int, p: np.ndarray, i: int, tx: np.ndarray, ty: np.ndarray,
             tm: np.ndarray, s: float, sd: float) -> tuple[float, float, float]:
    """Force F [N] and tangents dF/ds [N/m], dF/dṡ [N s/m] of row ``i`` of the parameter
    array ``p`` (module docstring), attached stop included. For LINEAR rows ``s``/``sd`` must
    already have the prescribed input subtracted.
    """
    f, k, c = _primary(kind, p, i, tx, ty, tm, s, sd)
    if p[i, 9] != 0.0 or p[i, 10] != 0.0:
        fs, ks = _stop(p[i, 8], p[i, 9], p[i, 10], p[i, 11], s)
        return f + fs, k + ks, c
    return f, k, c


@numba.njit(cache=True, inline="always")
def _primary(kind: int, p: np.ndarray, i: int, tx: np.ndarray, ty: np.ndarray,
             tm: np.ndarray, s: float, sd: float) -> tuple[float, float, float]:
    if kind == KIND_LINEAR:
        return p[i, 0] * s + p[i, 1] * sd + p[i, 2], p[i, 0], p[i, 1]
    if kind == KIND_DAMPER:
        f, c = _pchip(tx, ty, tm, int(p[i, 0]), int(p[i, 1]), sd)
        return f, 0.0, c
    if kind == KIND_AIRSPRING:
        s_min, s_max = p[i, 6], p[i, 7]
        if s < s_min:
            f, k = _air(p, i, s_min)
            return f + k * (s - s_min), k, 0.0
        if s > s_max:
            f, k = _air(p, i, s_max)
            return f + k * (s - s_max), k, 0.0
        f, k = _air(p, i, s)
        return f, k, 0.0
    # BUMPSTOP
    f, k = _stop(p[i, 0], p[i, 1], p[i, 2], p[i, 3], s)
    return f, k, 0.0


@numba.njit(cache=True)
def eval_laws(kind: np.ndarray, par: np.ndarray, tx: np.ndarray, ty: np.ndarray,
              tm: np.ndarray, s: np.ndarray, sd: np.ndarray, f: np.ndarray, kt: np.ndarray,
              ct: np.ndarray) -> None:
    """Vectorised :func:`eval_law` into ``f``, ``kt``, ``ct`` (all (m,))."""
    for i in range(kind.shape[0]):
        f[i], kt[i], ct[i] = eval_law(kind[i], par, i, tx, ty, tm, s[i], sd[i])


def _air_potential(par: np.ndarray, i: int, s: float) -> float:
    p = par[i]
    p0, pa, v0, a0, a1, n = p[:6]

    def u(x: float) -> float:
        vol = v0 + a0 * x - 0.5 * a1 * x * x
        return -(p0 * v0 ** n * vol ** (1.0 - n) / (1.0 - n) - pa * vol)

    s_min, s_max = p[6], p[7]
    sc = min(max(s, s_min), s_max)
    val = u(sc) - u(0.0)
    if s != sc:
        f, k = _air(par, i, sc)
        val += f * (s - sc) + 0.5 * k * (s - sc) ** 2
    return float(val)


def law_potential(pack: LawPack, s: np.ndarray) -> np.ndarray:
    """Potential energy U_i(s_i) [J] of each row (0 for dampers; LINEAR: ½ k s² + F0 s with
    the prescribed input already subtracted from ``s``), U(0) = 0."""
    out = np.zeros(pack.kind.shape[0])
    for i, (k, p) in enumerate(zip(pack.kind, pack.par, strict=True)):
        si = float(s[i])
        if k == KIND_LINEAR:
            out[i] = 0.5 * p[0] * si * si + p[2] * si
        elif k == KIND_AIRSPRING:
            out[i] = _air_potential(pack.par, i, si)
        elif k == KIND_BUMPSTOP:
            d = max(0.0, -p[3] * si - p[0])
            out[i] = 0.5 * p[1] * d * d + 0.25 * p[2] * d ** 4
        d = max(0.0, -p[11] * si - p[8])
        out[i] += 0.5 * p[9] * d * d + 0.25 * p[10] * d ** 4
    return out
