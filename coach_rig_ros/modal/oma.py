r"""Operational modal analysis (OMA) of measured responses: modes from output-only data.

:func:`identify` takes a record of responses (accelerations of the body under proving-ground
or any broadband excitation; samples x channels) and returns the physical modes it finds, with
their uncertainties, the poles it rejected as excitation harmonics, and the full stabilisation
diagram for the report. The steps, each configurable in :class:`OMAConfig`:

1. **Conditioning.** Mean removal per channel, then anti-alias resampling (polyphase FIR,
   ``scipy.signal.resample_poly``) to an analysis rate of at least ``2.4 fmax_hz``: the modes
   of interest then span most of the Nyquist band and the subspace needs fewer block rows.
2. **SSI-cov** (:mod:`~coach_rig_ros.modal.ssi`) for the orders ``min_order..max_order`` in
   steps of ``order_step``, all from one SVD, ``block_rows`` block rows. The default block rows
   make the correlation lags span half a period of ``fmin_hz`` (``i >= f_s / (2 f_min)``) and
   the Toeplitz matrix at least ``2 max_order`` rows (room for the noise subspace beside the
   largest model), capped at 2400 rows.
3. **Automatic selection.** Candidate poles are the fully stable ones (frequency, damping and
   MAC against the previous order) with a frequency in ``[fmin_hz, fmax_hz]`` and a damping
   ratio between minus the lower and the upper end of ``damping_range`` (a harmonic's is ~0,
   of either sign). They are clustered hierarchically (average linkage) with the distance
   :math:`d_{ij} = |f_i - f_j| / \max(f_i, f_j) + (1 - \mathrm{MAC}_{ij})`, cut at
   ``cluster_distance``. A cluster is a physical mode when it holds stable poles from at least
   ``min_orders_fraction`` of the orders (a weak mode needs a high order to appear at all and
   may miss the count: the stabilisation diagram shows it, ``include_hz`` keeps it). Its
   frequency and damping are the cluster medians, its shape that of the pole nearest the
   median frequency.
4. **Uncertainty from segment scatter.** The record is cut into ``segments`` contiguous
   segments and the same estimator is repeated on each: at every order of the mode's cluster
   the pole nearest in frequency (within 3 %, MAC >= 0.8 with the mode's shape), medians over
   those orders. The standard deviation of the full-record estimate is the segment estimates'
   sample standard deviation over :math:`\sqrt{n_{seg}}` (the variance of an SSI estimate
   scales as 1/record length). It has ``segments_found - 1`` degrees of freedom: an interval
   uses Student's t (with 6 segments the 95 % factor is 2.57, not 1.96). With fewer than three
   segment estimates it is not estimated (NaN) and the mode says so.
5. **Harmonics.** A pole near a known excitation frequency (``harmonics_hz``, e.g. wheel
   rotation orders at the test speed, or the orders :math:`k v / \lambda` of a track's periodic
   surfaces, :func:`road_harmonics`, at the driven speed :class:`RoadSurfaces` estimates from
   the poles; within ``harmonic_tolerance``); one damped less than the lower end of
   ``damping_range`` (a periodic road section of length ``L`` driven at ``v`` looks like a
   pole of damping :math:`\zeta \approx v / (2\pi f L)`: a few per mille); one of three or
   more poles damped at most 1 % at the orders k f0 of one fundamental
   (:func:`harmonic_series`: road or machine orders found without any test conditions); or
   one whose band-passed
   modal response is not Gaussian is an excitation harmonic, not a structural mode: the
   response of a lightly damped mode to broadband excitation is Gaussian (kurtosis 3), a
   sinusoid's has kurtosis 1.5. The test projects the band-passed record (Butterworth, band
   :math:`f(1 \pm \max(3\zeta, 0.03))`) on the mode shape and flags kurtosis below
   ``kurtosis_max``.
6. **User override.** ``exclude_hz`` drops the modes nearest those frequencies; ``include_hz``
   keeps the cluster nearest each one (within ``harmonic_tolerance``) even when it misses the
   stability count.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any, ClassVar

import numpy as np
import scipy.signal as ss
import scipy.stats
from scipy.cluster.hierarchy import fcluster, linkage
from scipy.spatial.distance import squareform

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.modal.shapes import mac_matrix, mpc
from coach_rig_ros.modal.ssi import (
    Poles,
    StabilityTolerances,
    SubspaceFactor,
    stabilisation,
    subspace_factor,
)

MAX_TOEPLITZ_ROWS = 2400


class OMAError(CoachRigError):
    """Invalid OMA configuration or input."""


@dataclass(frozen=True)
class OMAConfig(ConfigModel):
    """Settings of :func:`identify` (module docstring for what each step does).

    Attributes:
        fmin_hz / fmax_hz: band of the modes sought [Hz].
        analysis_rate_hz: rate the record is resampled to; default the smallest integer
            fraction of the record's rate that is at least ``2.4 fmax_hz``.
        block_rows: SSI block rows ``i``; default from ``fmin_hz`` (module docstring).
        min_order / max_order / order_step: orders of the stabilisation diagram (even).
        tolerances: stability tolerances between consecutive orders.
        damping_range: admissible damping ratios of a physical mode.
        cluster_distance: cut of the pole clustering (frequency fraction + 1 - MAC).
        min_orders_fraction: share of the orders in which a mode must be stable.
        segments: number of segments for the uncertainty (0 or 1: none).
        harmonics_hz: known excitation frequencies [Hz]; harmonic_tolerance: relative match.
        road_speed_tolerance: how far (relative) the driven speed may be from the test's
            nominal one when the road's orders are lined up with the poles.
        series_min / series_damping_max / series_tolerance: a series of at least this many
            poles damped at most this much at integer multiples of one fundamental (within
            this relative tolerance) is taken for excitation orders (:func:`harmonic_series`).
        kurtosis_max: a modal response with kurtosis below this is a harmonic.
        include_hz / exclude_hz: user override of the selection [Hz].
    """

    read_error: ClassVar[type[Exception]] = OMAError
    config_key: ClassVar[str] = "oma"

    fmin_hz: float = 1.0
    fmax_hz: float = 45.0
    analysis_rate_hz: float | None = None
    block_rows: int | None = None
    min_order: int = 4
    max_order: int = 80
    order_step: int = 2
    tolerances: StabilityTolerances = field(default_factory=StabilityTolerances)
    damping_range: tuple[float, float] = (0.003, 0.3)
    cluster_distance: float = 0.04
    min_orders_fraction: float = 0.3
    segments: int = 6
    harmonics_hz: tuple[float, ...] = ()
    harmonic_tolerance: float = 0.03
    road_speed_tolerance: float = 0.08
    series_min: int = 3
    series_damping_max: float = 0.01
    series_tolerance: float = 0.01
    kurtosis_max: float = 2.2
    include_hz: tuple[float, ...] = ()
    exclude_hz: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if not (0 < self.fmin_hz < self.fmax_hz):
            raise OMAError(f"oma: need 0 < fmin_hz < fmax_hz, got {self.fmin_hz}, "
                           f"{self.fmax_hz}")
        if self.min_order < 2 or self.max_order < self.min_order or self.order_step < 1:
            raise OMAError(f"oma: orders {self.min_order}..{self.max_order} step "
                           f"{self.order_step} are not a valid range (min_order >= 2)")
        lo, hi = self.damping_range
        if not (0 <= lo < hi < 1):
            raise OMAError(f"oma.damping_range must satisfy 0 <= lo < hi < 1, got "
                           f"{self.damping_range}")
        if not (0 < self.min_orders_fraction <= 1):
            raise OMAError(f"oma.min_orders_fraction must be in (0, 1], got "
                           f"{self.min_orders_fraction}")
        if self.segments < 0:
            raise OMAError(f"oma.segments must be >= 0, got {self.segments}")

    @property
    def orders(self) -> range:
        return range(self.min_order, self.max_order + 1, self.order_step)


@dataclass(frozen=True, eq=False)
class IdentifiedMode:
    """One mode identified from the data.

    Attributes:
        frequency_hz / damping: estimates (cluster medians) [Hz], [-].
        frequency_std_hz / damping_std: standard deviations of those estimates from the
            segment scatter (NaN when fewer than three segments found the mode).
        shape: (l,) complex shape at the channels (unit norm, largest entry real).
        mpc: modal phase collinearity of the shape. orders: how many orders it is stable in.
        order: the median model order of its cluster. segments_found: segment pairs.
        kurtosis: of its band-passed modal response (3 for a Gaussian response).
        harmonic: why it is taken for an excitation harmonic ("" for a structural mode).
    """

    frequency_hz: float
    damping: float
    frequency_std_hz: float
    damping_std: float
    shape: np.ndarray
    mpc: float
    orders: int
    order: int
    segments_found: int
    kurtosis: float
    harmonic: str = ""

    def to_dict(self, channels: Sequence[str]) -> dict[str, Any]:
        def num(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None
        return {"frequency_hz": self.frequency_hz, "damping": self.damping,
                "frequency_std_hz": num(self.frequency_std_hz),
                "damping_std": num(self.damping_std), "mpc": self.mpc,
                "orders": self.orders, "order": self.order,
                "segments_found": self.segments_found, "kurtosis": num(self.kurtosis),
                "harmonic": self.harmonic,
                "shape": {c: [float(v.real), float(v.imag)]
                          for c, v in zip(channels, self.shape, strict=True)}}


@dataclass(frozen=True, eq=False)
class OMAResult:
    """What :func:`identify` found.

    Attributes:
        modes: structural modes, ascending frequency. harmonics: poles taken for excitation
        harmonics. poles: the whole stabilisation diagram. channels: the shapes' entries.
        analysis_rate_hz / block_rows / duration_s: how the record was analysed.
        excitations: the known excitations the poles were checked against.
        road_speed_mps: the driven speed estimated from the road's orders (None: no road).
    """

    modes: tuple[IdentifiedMode, ...]
    harmonics: tuple[IdentifiedMode, ...]
    poles: Poles
    channels: tuple[str, ...]
    analysis_rate_hz: float
    block_rows: int
    duration_s: float
    config: OMAConfig
    excitations: tuple[Excitation, ...] = ()
    road_speed_mps: float | None = None

    @property
    def frequencies_hz(self) -> np.ndarray:
        return np.array([m.frequency_hz for m in self.modes])

    @property
    def shapes(self) -> np.ndarray:
        """(l, m) shapes of the structural modes."""
        return np.stack([m.shape for m in self.modes], axis=1) if self.modes \
            else np.zeros((len(self.channels), 0), complex)

    def to_dict(self) -> dict[str, Any]:
        return {"channels": list(self.channels), "analysis_rate_hz": self.analysis_rate_hz,
                "block_rows": self.block_rows, "duration_s": self.duration_s,
                "config": self.config.to_dict(),
                "modes": [m.to_dict(self.channels) for m in self.modes],
                "harmonics": [m.to_dict(self.channels) for m in self.harmonics],
                "road_speed_kmh": None if self.road_speed_mps is None
                else 3.6 * self.road_speed_mps,
                "excitations": [asdict(e) for e in self.excitations]}


@dataclass(frozen=True)
class Excitation:
    """A known periodic excitation: a pole within ``harmonic_tolerance`` of ``frequency_hz``
    and damped at most ``damping_max`` is taken for it (``source`` says where it comes from;
    ``order``: its multiple of the fundamental)."""

    frequency_hz: float
    damping_max: float
    source: str
    order: int = 1


def road_harmonics(surfaces: Sequence[tuple[float, float]], speed_mps: float,
                   fmax_hz: float) -> tuple[Excitation, ...]:
    r"""The orders :math:`f_k = k v / \lambda` (k = 1, 2, ...; up to ``fmax_hz``) of periodic
    road surfaces ``(wavelength, length)`` [m] driven at ``speed_mps``.

    A surface of length ``L`` is crossed in :math:`T = L / v`; the response to a sinusoid of
    that duration looks, to the subspace method, like a pole of damping
    :math:`\zeta_h = 1 / (2\pi f_k T)` (a decay over the crossing time). A structural mode
    near :math:`f_k` keeps its own, larger damping, so only poles damped at most
    :math:`3\zeta_h` are taken for the harmonic (``damping_max``).
    """
    if speed_mps <= 0:
        raise OMAError(f"oma: speed must be > 0 m/s for road harmonics, got {speed_mps}")
    out: dict[float, Excitation] = {}
    for lam, length in surfaces:
        if lam <= 0 or length <= 0:
            continue
        t = length / speed_mps
        for k in range(1, int(fmax_hz * lam / speed_mps) + 1):
            f = k * speed_mps / lam
            zmax = 3.0 / (2.0 * math.pi * f * t)
            if f not in out or out[f].damping_max < zmax:
                out[f] = Excitation(f, zmax, f"road surface of wavelength {lam:g} m x {length:g}"
                                    f" m at {3.6 * speed_mps:.1f} km/h, order {k}", k)
    return tuple(out[f] for f in sorted(out))


@dataclass(frozen=True)
class RoadSurfaces:
    """Periodic road surfaces ``(wavelength, length)`` [m] driven at a nominal speed
    ``speed_mps`` that the driver held only to within ``speed_tolerance`` (relative).

    The driven speed is estimated from the data (:meth:`fit_speed`): the speed factor, within
    the tolerance, under which the weakly damped poles best line up with the surfaces' orders,
    each matched pole counting 1/k for the lowest order k it matches (a series 1, 2, 3 of one
    surface outweighs orders 7, 14, 21 of another that happen to fit too); the estimate is the
    weighted mean of the speeds the matched poles imply. A pole matching several excitations
    is attributed to the lowest order.
    """

    surfaces: tuple[tuple[float, float], ...]
    speed_mps: float
    speed_tolerance: float = 0.08

    def harmonics(self, speed_mps: float, fmax_hz: float) -> tuple[Excitation, ...]:
        return road_harmonics(self.surfaces, speed_mps, fmax_hz)

    def fit_speed(self, frequencies: Sequence[float], damping: Sequence[float],
                  fmax_hz: float, match: float = 0.01) -> float:
        """The driven speed [m/s] that best explains the poles ``frequencies`` / ``damping``
        as orders of the surfaces (the nominal speed when none matches)."""
        factors = sorted(np.arange(-self.speed_tolerance, self.speed_tolerance + 1e-12,
                                   0.001), key=abs)
        best_score, best_matches = 0.0, []
        for df in factors:
            speed = self.speed_mps * (1.0 + df)
            ex = self.harmonics(speed, fmax_hz * (1.0 + match))
            score, matches = 0.0, []
            for f, z in zip(frequencies, damping, strict=True):
                hit = [e for e in ex
                       if abs(f - e.frequency_hz) <= match * f and z <= e.damping_max]
                if hit:
                    e = min(hit, key=lambda e: e.order)
                    score += 1.0 / e.order
                    matches.append((speed * f / e.frequency_hz, 1.0 / e.order))
            if score > best_score + 1e-9:
                best_score, best_matches = score, matches
        if not best_matches:
            return self.speed_mps
        # the matched poles' own speeds (f / f_k times the trial speed), weighted like the score
        speeds, weights = np.array(best_matches).T
        return float(np.average(speeds, weights=weights))


def harmonic_series(poles: Sequence[tuple[float, float]],
                    config: OMAConfig) -> tuple[Excitation, ...]:
    """Excitations for series of weakly damped poles at integer multiples of one fundamental.

    With no excitation known (a bag without test conditions), a periodic road surface or a
    rotating part still shows as orders ``k f0``. Every pole ``(frequency, damping)`` damped
    at most ``series_damping_max`` proposes fundamentals ``f / k`` (k = 1..4); a fundamental
    matched (within ``series_tolerance``) by at least ``series_min`` such poles at distinct
    orders is a series, and each member becomes an :class:`Excitation` (so the classification
    reports it as a harmonic of that series). Three weakly damped structural modes falling on
    one harmonic comb by chance is what this rule would misread; ``series_min: 0`` turns it off.
    """
    if config.series_min <= 0:
        return ()
    weak = [(f, z) for f, z in poles if z <= config.series_damping_max]
    tol = config.series_tolerance
    best: list[tuple[float, list[tuple[int, float]]]] = []
    for f, _ in weak:
        for k in range(1, 5):
            f0 = f / k
            members: dict[int, float] = {}
            for g, _z in weak:
                order = round(g / f0)
                if order >= 1 and abs(g - order * f0) <= tol * g:
                    members.setdefault(order, g)
            if len(members) >= config.series_min:
                best.append((f0, sorted(members.items())))
    if not best:
        return ()
    out: dict[float, Excitation] = {}
    for f0, series in sorted(best, key=lambda b: (-len(b[1]), -b[0])):
        for order, g in series:
            if g not in out:
                out[g] = Excitation(g, config.series_damping_max,
                                    f"order {order} of a {len(series)}-member series of "
                                    f"weakly damped poles at {f0:.3f} Hz", order)
    return tuple(out[g] for g in sorted(out))


def analysis_rate(sample_rate: float, config: OMAConfig) -> tuple[float, int]:
    """(analysis rate, integer decimation factor) for a record sampled at ``sample_rate``."""
    target = config.analysis_rate_hz or 2.4 * config.fmax_hz
    if target > sample_rate * (1 + 1e-9):
        raise OMAError(f"oma: analysis rate {target:g} Hz exceeds the record's {sample_rate:g} "
                       f"Hz (fmax_hz {config.fmax_hz:g} needs at least "
                       f"{2.4 * config.fmax_hz:g} Hz)")
    q = max(1, math.floor(sample_rate / target + 1e-9))
    return sample_rate / q, q


def default_block_rows(rate: float, n_channels: int, config: OMAConfig) -> int:
    """Block rows of the Toeplitz matrix (module docstring, step 2)."""
    if config.block_rows is not None:
        return int(config.block_rows)
    i = max(math.ceil(rate / (2.0 * config.fmin_hz)),
            math.ceil(2 * config.max_order / n_channels))
    return int(max(2, min(i, MAX_TOEPLITZ_ROWS // n_channels)))


def condition(data: np.ndarray, sample_rate: float, config: OMAConfig) -> tuple[np.ndarray,
                                                                                 float]:
    """Mean-free record resampled to the analysis rate: (samples, rate)."""
    y = np.asarray(data, dtype=float)
    if y.ndim != 2 or y.shape[1] < 1:
        raise OMAError(f"oma: need (samples x channels), got shape {y.shape}")
    if not np.all(np.isfinite(y)):
        bad = sorted({int(j) for j in np.nonzero(~np.isfinite(y))[1]})
        raise OMAError(f"oma: non-finite samples in channel column(s) {bad}")
    rate, q = analysis_rate(sample_rate, config)
    y = y - y.mean(axis=0)
    if q > 1:
        y = ss.resample_poly(y, 1, q, axis=0)
    return y, rate


def _clusters(cand: Poles, config: OMAConfig) -> list[np.ndarray]:
    """Index arrays (into ``cand``) of the pole clusters, largest first."""
    n = len(cand.frequency_hz)
    if n == 0:
        return []
    if n == 1:
        return [np.array([0])]
    f = cand.frequency_hz
    dist = np.abs(f[:, None] - f[None, :]) / np.maximum(f[:, None], f[None, :])
    dist = dist + (1.0 - mac_matrix(cand.shapes, cand.shapes))
    np.fill_diagonal(dist, 0.0)
    dist = 0.5 * (dist + dist.T)
    labels = fcluster(linkage(squareform(np.clip(dist, 0, None), checks=False), "average"),
                      t=config.cluster_distance, criterion="distance")
    groups = [np.nonzero(labels == k)[0] for k in np.unique(labels)]
    return sorted(groups, key=lambda g: -len(np.unique(cand.order[g])))


def _kurtosis(y: np.ndarray, rate: float, f: float, zeta: float, shape: np.ndarray) -> float:
    """Pearson kurtosis of the band-passed record projected on the shape (step 5)."""
    b = max(3.0 * zeta, 0.03)
    lo, hi = f * (1 - b), min(f * (1 + b), 0.49 * rate)
    if not lo < hi:
        return float("nan")
    sos = ss.butter(4, [lo, hi], btype="bandpass", fs=rate, output="sos")
    yb = ss.sosfiltfilt(sos, y, axis=0)
    eta = yb @ np.real(shape)
    if np.std(eta) == 0:
        return float("nan")
    return float(scipy.stats.kurtosis(eta, fisher=False))


SegmentPoles = dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]]


def _segment_poles(y: np.ndarray, rate: float, rows: int, orders: Sequence[int],
                   segments: int) -> list[SegmentPoles]:
    """Per contiguous, mean-free segment: {order: (frequency, damping, shapes)}."""
    n = y.shape[0] // segments
    out = []
    for s in range(segments):
        seg = y[s * n:(s + 1) * n]
        fac = subspace_factor(seg - seg.mean(axis=0), rate, rows, max(orders))
        out.append({o: fac.poles(o) for o in orders if o <= fac.max_order})
    return out


def _segment_estimate(poles: SegmentPoles, orders: Sequence[int], f: float,
                      shape: np.ndarray) -> tuple[float, float] | None:
    """The full-record estimator repeated on one segment: the medians over ``orders`` of the
    pole nearest ``f`` (within 3 %, MAC >= 0.8 with ``shape``); None when no order has one."""
    fs_, zs_ = [], []
    for o in orders:
        sf, sz, sphi = poles.get(int(o), (np.zeros(0),) * 3)
        if not len(sf):
            continue
        j = int(np.argmin(np.abs(sf - f)))
        if abs(sf[j] - f) <= 0.03 * f and mac_matrix(sphi[:, j], shape)[0, 0] >= 0.8:
            fs_.append(sf[j])
            zs_.append(sz[j])
    if not fs_:
        return None
    return float(np.median(fs_)), float(np.median(zs_))


def identify(data: np.ndarray, sample_rate: float, channels: Sequence[str],
             config: OMAConfig | None = None,
             excitations: Sequence[Excitation] = (),
             road: RoadSurfaces | None = None) -> OMAResult:
    """Operational modal analysis of ``data`` (samples x channels) sampled at ``sample_rate``;
    ``excitations`` are known periodic excitations besides ``config.harmonics_hz``; the orders
    of the ``road`` surfaces join them at the driven speed estimated from the poles."""
    config = config or OMAConfig()
    known = [*excitations, *(Excitation(h, 1.0, "oma.harmonics_hz") for h in
                             config.harmonics_hz)]
    channels = tuple(channels)
    data = np.asarray(data, dtype=float)
    if data.ndim != 2 or data.shape[1] != len(channels):
        raise OMAError(f"oma: data {data.shape} does not match {len(channels)} channel names")
    y, rate = condition(data, sample_rate, config)
    rows = default_block_rows(rate, y.shape[1], config)
    if y.shape[0] < 4 * rows:
        raise OMAError(f"oma: {y.shape[0] / rate:.1f} s at {rate:g} Hz is too short for "
                       f"{rows} block rows (fmin_hz {config.fmin_hz:g}); record at least "
                       f"{4 * rows / rate:.1f} s or raise fmin_hz")
    factor: SubspaceFactor = subspace_factor(y, rate, rows, config.max_order)
    orders = [o for o in config.orders if o <= factor.max_order]
    poles = stabilisation(factor, orders, config.tolerances)
    lo, hi = config.damping_range
    ok = (poles.stable & (poles.frequency_hz >= config.fmin_hz)
          & (poles.frequency_hz <= config.fmax_hz) & (poles.damping > -lo)
          & (poles.damping <= hi))
    cand = poles.subset(ok)
    groups = _clusters(cand, config)
    forced = {int(np.argmin([abs(np.median(cand.frequency_hz[g]) - h) for g in groups]))
              for h in config.include_hz if groups}

    def supported(g: np.ndarray) -> bool:
        return len(np.unique(cand.order[g])) >= config.min_orders_fraction * len(orders)

    kept = [g for k, g in enumerate(groups) if supported(g) or k in forced]
    segs = (_segment_poles(y, rate, rows, orders, config.segments)
            if config.segments >= 2 and kept else [])
    centres = [(float(np.median(cand.frequency_hz[g])), float(np.median(cand.damping[g])))
               for g in kept]
    speed = None
    if road is not None:
        speed = road.fit_speed([c[0] for c in centres], [c[1] for c in centres],
                               config.fmax_hz)
        known += road.harmonics(speed, 1.05 * config.fmax_hz)
    known += harmonic_series(centres, config)
    modes: list[IdentifiedMode] = []
    harmonics: list[IdentifiedMode] = []
    for g, (f, z) in zip(kept, centres, strict=True):
        rep = g[int(np.argmin(np.abs(cand.frequency_hz[g] - f)))]
        shape = cand.shapes[:, rep]
        order = int(np.median(cand.order[g])) // 2 * 2
        est = [e for e in (_segment_estimate(fac, np.unique(cand.order[g]).tolist(), f, shape)
                           for fac in segs) if e is not None]
        fs_ = [e[0] for e in est]
        zs_ = [e[1] for e in est]
        found = len(fs_)
        f_std = float(np.std(fs_, ddof=1) / math.sqrt(found)) if found >= 3 else float("nan")
        z_std = float(np.std(zs_, ddof=1) / math.sqrt(found)) if found >= 3 else float("nan")
        kurt = _kurtosis(y, rate, f, z, shape)
        why = ""
        near = sorted((e for e in known if abs(f - e.frequency_hz) <= config.harmonic_tolerance
                       * e.frequency_hz and z <= e.damping_max), key=lambda e: e.order)
        if near:
            why = f"within {100 * config.harmonic_tolerance:g} % of {near[0].frequency_hz:.3f} " \
                  f"Hz ({near[0].source})"
        elif z < lo:
            why = f"damping {z:.4f} below the floor {lo:g} (a periodic excitation, or a " \
                  f"mode the record is too short to resolve)"
        elif math.isfinite(kurt) and kurt < config.kurtosis_max:
            why = f"modal response kurtosis {kurt:.2f} < {config.kurtosis_max:g} (a sinusoid " \
                  f"has 1.5, a randomly excited mode 3)"
        mode = IdentifiedMode(f, z, f_std, z_std, shape, mpc(shape),
                              len(np.unique(cand.order[g])), order, found, kurt, why)
        (harmonics if why else modes).append(mode)
    for h in config.exclude_hz:
        if modes:
            k = int(np.argmin([abs(m.frequency_hz - h) for m in modes]))
            if abs(modes[k].frequency_hz - h) <= config.harmonic_tolerance * h:
                modes.pop(k)
    modes.sort(key=lambda m: m.frequency_hz)
    harmonics.sort(key=lambda m: m.frequency_hz)
    return OMAResult(tuple(_dedupe(modes)), tuple(harmonics), poles, channels, rate, rows,
                     data.shape[0] / sample_rate, config, tuple(known), speed)


def _dedupe(modes: list[IdentifiedMode]) -> list[IdentifiedMode]:
    """Drop a mode that repeats a better-supported one (frequency within 2 %, MAC > 0.9)."""
    out: list[IdentifiedMode] = []
    for m in sorted(modes, key=lambda m: -m.orders):
        if not any(abs(m.frequency_hz - o.frequency_hz) <= 0.02 * o.frequency_hz
                   and mac_matrix(m.shape, o.shape)[0, 0] > 0.9 for o in out):
            out.append(m)
    return sorted(out, key=lambda m: m.frequency_hz)


__all__ = [
    "Excitation",
    "IdentifiedMode",
    "OMAConfig",
    "OMAError",
    "OMAResult",
    "RoadSurfaces",
    "analysis_rate",
    "condition",
    "default_block_rows",
    "harmonic_series",
    "identify",
    "road_harmonics",
]
