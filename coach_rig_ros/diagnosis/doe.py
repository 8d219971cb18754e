r"""Design of experiments in coded units: central-composite face-centred, full factorial, LHS.

The thesis (3.4) derived the structural damping ratios with a two- and a four-factor
**central-composite face-centred (CCF)** design and quadratic response surfaces (Adams/Insight);
this module reproduces the design part, :mod:`.response_surface` the fit and optimisation.

**Coded units.** Every factor :math:`x_i` of physical range :math:`[l_i, h_i]` is mapped to
:math:`c_i \in [-1, 1]`:

.. math::

    \text{linear:}\quad c = \frac{x - (h + l)/2}{(h - l)/2}, \qquad
    \text{log:}\quad c = \frac{\log_{10} x - (\log_{10} h + \log_{10} l)/2}
                             {(\log_{10} h - \log_{10} l)/2}

(log scale for positive factors spanning a ratio, e.g. a damping ratio 0.5 %-8 % or a stiffness
scale 0.25-4: its centre is the geometric mean).

**CCF design** for :math:`k` factors (:func:`ccf`), in this deterministic order:

1. the :math:`2^k` factorial corners :math:`c \in \{-1, +1\}^k` in standard (Yates) order,
   factor 1 alternating fastest -- or, with ``fraction="resv"`` for :math:`k \ge 5`, a
   regular two-level fraction of resolution V or higher (:data:`RESV_GENERATORS`): main effects
   and two-factor interactions are aliased with nothing of order lower than three, so a full
   quadratic surface stays estimable with fewer runs (k=5: 16 instead of 32 corners);
2. the :math:`2k` axial ("star") points on the face centres, :math:`c = \pm e_i` (for each
   factor -1 then +1);
3. :math:`n_c` centre points :math:`c = 0` (repeated centres only make sense for a noisy
   response; a deterministic simulator needs one).

Run count :math:`N = 2^{k-p} + 2k + n_c`. Face-centred (:math:`\alpha = 1`) keeps every run
inside the physical box, at the price of a less precise pure-quadratic estimate than a rotatable
CCD -- the reason the thesis (and Adams/Insight) chose it for bounded damping ratios.

Also :func:`full_factorial` (any number of levels per factor) and :func:`latin_hypercube`
(seeded, stratified: one point per stratum and factor).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from coach_rig_ros.errors import CoachRigError

Scale = Literal["linear", "log"]
PointType = Literal["factorial", "axial", "centre", "level", "lhs"]


def _repeat(point_type: PointType, n: int) -> tuple[PointType, ...]:
    """``n`` design points of one type (their ``point_types`` entries)."""
    return (point_type,) * n


# Generators of regular 2^(k-p) fractions of resolution >= V: each extra factor is the product
# of the listed base factors (0-based indices). k=5: E=ABCD (res V); 6: F=ABCDE (VI);
# 7: G=ABCDEF (VII); 8: G=ABCD, H=ABEF (V); 9: H=ACDFG, J=BCEFG (VI);
# 10: H=ABCG, J=BCDE, K=ACDF (V) (Montgomery, Design and Analysis of Experiments, table 8-14).
RESV_GENERATORS: dict[int, tuple[tuple[int, ...], ...]] = {
    5: ((0, 1, 2, 3),),
    6: ((0, 1, 2, 3, 4),),
    7: ((0, 1, 2, 3, 4, 5),),
    8: ((0, 1, 2, 3), (0, 1, 4, 5)),
    9: ((0, 2, 3, 5, 6), (1, 2, 4, 5, 6)),
    10: ((0, 1, 2, 6), (1, 2, 3, 4), (0, 2, 3, 5)),
}


class DOEError(CoachRigError):
    """Invalid factor definition or design request."""


@dataclass(frozen=True)
class Factor:
    """One design factor: name, physical range ``[low, high]`` and the coding scale.

    ``scale="log"`` codes :math:`\\log_{10} x` linearly (needs ``0 < low``). ``integer``: the
    parameter is a count (e.g. kept modes); :meth:`to_physical` rounds to the nearest integer
    (so every coded point runs a realisable model, and coded points that round alike are the
    same run), the coding itself stays continuous. Integer bounds must be integers.
    """

    name: str
    low: float
    high: float
    scale: Scale = "linear"
    integer: bool = False

    def __post_init__(self) -> None:
        lo, hi = float(self.low), float(self.high)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise DOEError(f"factor {self.name!r}: need finite low < high, got [{lo}, {hi}]")
        if self.scale not in ("linear", "log"):
            raise DOEError(f"factor {self.name!r}: scale must be 'linear' or 'log', "
                           f"got {self.scale!r}")
        if self.scale == "log" and lo <= 0.0:
            raise DOEError(f"factor {self.name!r}: log scale needs low > 0, got {lo}")
        if self.integer and not (lo.is_integer() and hi.is_integer()):
            raise DOEError(f"factor {self.name!r}: an integer factor needs integer bounds, "
                           f"got [{lo}, {hi}]")
        object.__setattr__(self, "low", lo)
        object.__setattr__(self, "high", hi)

    def _ends(self) -> tuple[float, float]:
        if self.scale == "log":
            return math.log10(self.low), math.log10(self.high)
        return self.low, self.high

    @property
    def centre(self) -> float:
        """Physical value at coded 0 (arithmetic or geometric mean)."""
        return float(self.to_physical(0.0))

    def to_coded(self, x: float | np.ndarray) -> np.ndarray:
        """Physical -> coded (see the module docstring); values outside the box map beyond ±1."""
        a, b = self._ends()
        xv = np.asarray(x, dtype=np.float64)
        if self.scale == "log":
            if np.any(xv <= 0):
                raise DOEError(f"factor {self.name!r}: log-scale value must be > 0, got {x}")
            xv = np.log10(xv)
        return (xv - 0.5 * (a + b)) / (0.5 * (b - a))

    def to_physical(self, c: float | np.ndarray) -> np.ndarray:
        """Coded -> physical (rounded to the nearest integer for an ``integer`` factor)."""
        x = self._continuous(c)
        return np.rint(x) if self.integer else x

    def _continuous(self, c: float | np.ndarray) -> np.ndarray:
        a, b = self._ends()
        u = 0.5 * (a + b) + np.asarray(c, dtype=np.float64) * 0.5 * (b - a)
        return np.power(10.0, u) if self.scale == "log" else u

    def dphysical_dcoded(self, c: float | np.ndarray) -> np.ndarray:
        """Derivative :math:`dx/dc` at coded ``c``: half-range (linear) or
        :math:`x \\ln 10 \\cdot` half-log-range (log); maps coded standard deviations to physical
        ones to first order."""
        a, b = self._ends()
        if self.scale == "log":
            return self._continuous(c) * math.log(10.0) * 0.5 * (b - a)
        return np.full_like(np.asarray(c, dtype=np.float64), 0.5 * (b - a))

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"name": self.name, "low": self.low, "high": self.high,
                             "scale": self.scale}
        if self.integer:
            d["integer"] = True
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Factor:
        unknown = sorted(set(d) - {"name", "low", "high", "scale", "integer"})
        if unknown:
            raise DOEError(f"factor {d.get('name', '?')!r}: unknown key(s) {unknown}")
        try:
            return cls(str(d["name"]), float(d["low"]), float(d["high"]),
                       d.get("scale", "linear"), bool(d.get("integer", False)))
        except KeyError as exc:
            raise DOEError(f"factor {d.get('name', '?')!r}: missing key {exc.args[0]!r}") from None


@dataclass(frozen=True, eq=False)  # holds arrays: no elementwise ==
class Design:
    """An experiment design: runs (rows) x factors (columns) in coded units.

    Attributes:
        factors: the factors, one per column.
        coded: ``(n_runs, k)`` coded levels.
        point_types: one per run: factorial | axial | centre (CCF), level (full factorial),
            lhs (Latin hypercube).
        kind: ``"ccf"``, ``"ccf-resv"``, ``"full-factorial"`` or ``"lhs"``.
    """

    factors: tuple[Factor, ...]
    coded: np.ndarray
    point_types: tuple[PointType, ...]
    kind: str

    def __post_init__(self) -> None:
        c = np.asarray(self.coded, dtype=np.float64)
        if c.ndim != 2 or c.shape[1] != len(self.factors) or c.shape[0] != len(self.point_types):
            raise DOEError(f"design: coded shape {c.shape} does not fit {len(self.factors)} "
                           f"factors and {len(self.point_types)} point types")
        c.setflags(write=False)
        object.__setattr__(self, "coded", c)

    @property
    def k(self) -> int:
        return len(self.factors)

    @property
    def n_runs(self) -> int:
        return int(self.coded.shape[0])

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.factors)

    @property
    def physical(self) -> np.ndarray:
        """``(n_runs, k)`` physical factor values."""
        return to_physical(self.factors, self.coded)

    def count(self, point_type: PointType) -> int:
        return sum(1 for p in self.point_types if p == point_type)

    def runs(self) -> list[dict[str, float]]:
        """Physical factor values of each run as ``{factor name: value}``, in design order."""
        phys = self.physical
        return [{f.name: float(phys[i, j]) for j, f in enumerate(self.factors)}
                for i in range(self.n_runs)]

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "factors": [f.to_dict() for f in self.factors],
                "coded": self.coded.tolist(), "physical": self.physical.tolist(),
                "point_types": list(self.point_types)}


def _as_factors(factors: Sequence[Factor] | int) -> tuple[Factor, ...]:
    if isinstance(factors, int):
        if factors < 1:
            raise DOEError(f"design: need at least one factor, got k={factors}")
        return tuple(Factor(f"x{i + 1}", -1.0, 1.0) for i in range(factors))
    out = tuple(factors)
    if not out:
        raise DOEError("design: need at least one factor")
    names = [f.name for f in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise DOEError(f"design: duplicate factor names {dup}")
    return out


def to_coded(factors: Sequence[Factor], physical: np.ndarray) -> np.ndarray:
    """Physical ``(..., k)`` -> coded, factor by factor."""
    x = np.asarray(physical, dtype=np.float64)
    if x.shape[-1] != len(factors):
        raise DOEError(f"to_coded: last axis {x.shape[-1]} != {len(factors)} factors")
    return np.stack([f.to_coded(x[..., j]) for j, f in enumerate(factors)], axis=-1)


def to_physical(factors: Sequence[Factor], coded: np.ndarray) -> np.ndarray:
    """Coded ``(..., k)`` -> physical, factor by factor."""
    c = np.asarray(coded, dtype=np.float64)
    if c.shape[-1] != len(factors):
        raise DOEError(f"to_physical: last axis {c.shape[-1]} != {len(factors)} factors")
    return np.stack([f.to_physical(c[..., j]) for j, f in enumerate(factors)], axis=-1)


def two_level_corners(k: int) -> np.ndarray:
    """All :math:`2^k` corners in standard (Yates) order: factor 1 alternates fastest."""
    idx = np.arange(2 ** k)[:, None]
    return np.where((idx >> np.arange(k)[None, :]) & 1, 1.0, -1.0)


def resv_fraction(k: int) -> np.ndarray:
    """Corners of the regular resolution-V (or higher) fraction for ``k`` in 5..10.

    Base factors form a full :math:`2^{k-p}` factorial (Yates order); each added factor is the
    product of its generator's base columns (:data:`RESV_GENERATORS`).
    """
    if k not in RESV_GENERATORS:
        raise DOEError(f"resolution-V fraction defined for k in {sorted(RESV_GENERATORS)}, "
                       f"got k={k}")
    gens = RESV_GENERATORS[k]
    base = two_level_corners(k - len(gens))
    extra = [np.prod(base[:, list(g)], axis=1) for g in gens]
    return np.column_stack([base, *extra])


def ccf(factors: Sequence[Factor] | int, n_center: int = 1,
        fraction: Literal["full", "resv"] = "full") -> Design:
    """Central-composite face-centred design (module docstring): corners, faces, centres.

    Args:
        factors: the factors, or ``k`` for unnamed unit factors ``x1..xk`` on [-1, 1].
        n_center: number of centre runs (>= 1).
        fraction: ``"full"`` (all :math:`2^k` corners) or ``"resv"`` (resolution-V fraction,
            only for k >= 5).
    """
    fs = _as_factors(factors)
    k = len(fs)
    if n_center < 1:
        raise DOEError(f"ccf: n_center must be >= 1, got {n_center}")
    if fraction == "full":
        corners, kind = two_level_corners(k), "ccf"
    elif fraction == "resv":
        if k < 5:
            raise DOEError(f"ccf: fraction 'resv' needs k >= 5 (a 2^(k-1) fraction of k={k} "
                           "factors aliases two-factor interactions); use 'full'")
        corners, kind = resv_fraction(k), "ccf-resv"
    else:
        raise DOEError(f"ccf: fraction must be 'full' or 'resv', got {fraction!r}")
    axial = np.zeros((2 * k, k))
    for i in range(k):
        axial[2 * i, i] = -1.0
        axial[2 * i + 1, i] = 1.0
    if k == 1:  # the single "corner" pair coincides with the axial points
        corners = np.zeros((0, 1))
    centre = np.zeros((n_center, k))
    coded = np.vstack([corners, axial, centre])
    types = (_repeat("factorial", len(corners)) + _repeat("axial", 2 * k)
             + _repeat("centre", n_center))
    return Design(fs, coded, types, kind)


def ccf_run_count(k: int, n_center: int = 1, fraction: Literal["full", "resv"] = "full") -> int:
    """:math:`2^{k-p} + 2k + n_c` (k = 1: the corners are the axial points, so 2 + n_c)."""
    if k == 1:
        return 2 + n_center
    if fraction == "resv" and k not in RESV_GENERATORS:
        raise DOEError(f"resolution-V fraction defined for k in {sorted(RESV_GENERATORS)}, "
                       f"got k={k}")
    corners = 2 ** (k - len(RESV_GENERATORS[k])) if fraction == "resv" else 2 ** k
    return corners + 2 * k + n_center


def full_factorial(factors: Sequence[Factor] | int, levels: int | Sequence[int] = 3) -> Design:
    """Full factorial on equally spaced coded levels in [-1, 1] (2 levels: ±1; 3: -1, 0, 1).

    Order: factor 1 varies fastest.
    """
    fs = _as_factors(factors)
    lv = [levels] * len(fs) if isinstance(levels, int) else list(levels)
    if len(lv) != len(fs) or any(n < 2 for n in lv):
        raise DOEError(f"full_factorial: need >= 2 levels for each of {len(fs)} factors, "
                       f"got {levels}")
    grids = [np.linspace(-1.0, 1.0, n) for n in lv]
    rows = [tuple(reversed(p)) for p in itertools.product(*reversed(grids))]
    coded = np.array(rows, dtype=np.float64)
    return Design(fs, coded, _repeat("level", len(rows)), "full-factorial")


def latin_hypercube(factors: Sequence[Factor] | int, n: int, seed: int = 0,
                    centred: bool = False) -> Design:
    """Latin-hypercube sample of ``n`` runs: each factor's range cut into ``n`` equal coded
    strata, one point per stratum, strata paired across factors by independent permutations.

    Args:
        seed: ``numpy.random.default_rng`` seed (same seed -> same design).
        centred: points at stratum centres instead of uniformly inside the stratum.
    """
    fs = _as_factors(factors)
    if n < 1:
        raise DOEError(f"latin_hypercube: n must be >= 1, got {n}")
    rng = np.random.default_rng(seed)
    u = np.empty((n, len(fs)))
    for j in range(len(fs)):
        off = np.full(n, 0.5) if centred else rng.random(n)
        u[:, j] = (rng.permutation(n) + off) / n
    return Design(fs, 2.0 * u - 1.0, _repeat("lhs", n), "lhs")
