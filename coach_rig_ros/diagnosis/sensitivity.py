r"""Fitting a model extension to a residual vector: sensitivities (LM) or CCF + response surface.

A **hypothesis** (:class:`Hypothesis`) is a parameterised model extension -- a hidden-effect
family such as ``damping`` -- with named parameters, their physical ranges and coding scales
(:class:`~coach_rig_ros.diagnosis.doe.Factor`), optionally the parameter values that reproduce
the nominal model (then the nominal model is nested in the extension), and
``residuals(theta) -> r`` for physical parameters ``theta``. The residual vector is weighted
so its entries are comparable (:mod:`.discrepancy` builds log band-energy ratios); in the
project it is evaluated by an :data:`Evaluator`: a simulator (+ rig) run with the extension,
correlated against the measured data.

:func:`fit` minimises :math:`\mathrm{RSS}(\theta) = \|r(\theta)\|^2` by one of two routes:

* ``method="lsq"`` -- :func:`levenberg_marquardt` in coded parameters :math:`c \in [-1, 1]^k`
  with a forward finite-difference Jacobian (:func:`fd_jacobian`, the sensitivities);
* ``method="ccf"`` -- the thesis's route (3.4): a CCF design (:func:`~.doe.ccf`), one evaluation
  per run, a quadratic response surface of every residual component
  (:func:`~.response_surface.fit_response_surface`), minimisation of the weighted sum of squared
  predicted residuals (:func:`~.response_surface.optimize_surface`), and one confirming
  evaluation at the optimum (the reported RSS is the true one, not the surface's). Optionally
  (``CCFConfig.refinements``) sequential stages re-centre a smaller CCF on the optimum -- one
  CCF over a wide box is only as good as a quadratic is over that box.
* ``method="ladder"`` -- one **integer** parameter (a count, e.g. the kept Craig-Bampton
  modes: the response is piecewise constant in it, so there is no derivative and no surface):
  the distinct integers at ``LadderConfig.levels`` equally spaced coded points, then stages of
  ``points`` integers equally spaced strictly inside the bracket of the best value's evaluated
  neighbours, until every integer of that bracket is evaluated -- the best value is then a
  discrete local minimum (its neighbours n-1, n+1 both evaluated and not lower).

Levenberg-Marquardt step (Marquardt's scaling :math:`D = \operatorname{diag} J^T J`):

.. math:: (J^T J + \lambda D)\,\delta = -J^T r, \qquad c \leftarrow \Pi_{[-1,1]}(c + \delta)

accepted when RSS decreases (:math:`\lambda \leftarrow \lambda/3`), otherwise rejected
(:math:`\lambda \leftarrow 4\lambda`); stop on relative RSS change < ``ftol``, step < ``xtol``
or ``max_iter``, or when the linearised decrease :math:`-(2 g^T\delta + \delta^T J^T J \delta)`
of the next step is below ``ftol`` RSS (no run is spent on a step that cannot help).
Coordinates on a bound whose gradient points outward are frozen for the step.

**Uncertainty** (every route): Gauss-Newton covariance at the optimum

.. math:: \operatorname{Cov}\hat c = s^2 (J^T J)^{-1}, \qquad s^2 = \mathrm{RSS}/(n - k)

(the CCF route takes :math:`J` from the surfaces), mapped to physical standard deviations to
first order. The ladder route takes the curvature :math:`C` of the least-squares parabola
:math:`\mathrm{RSS}(n) \approx a + b (n - n^*) + C (n - n^*)^2` (the one-parameter
:math:`J^T J`) through every evaluated count between the best value's coarse neighbours, so
:math:`\sigma_n^2 = s^2 / C`, floored at the rounding variance 1/12 of an integer estimate.
Parameters on a bound are reported with ``at_bound`` (their covariance rows are those of the
free problem; the bound value is not a least-squares estimate).

**Parallel evaluation.** All evaluations of a step -- the :math:`k` Jacobian columns, or the
:math:`N` design runs -- go through ``map_fn(fn, points)`` (default builtin ``map``) in a
fixed order, and results are consumed in that order, so a worker pool
(``ThreadPoolExecutor.map``, a DDS pool of simulator nodes) gives results identical to serial.
The function handed to ``map_fn`` is an in-process closure: a DDS pool plugs in as a map that
calls it concurrently (e.g. one thread per free worker), with an :data:`Evaluator` that sends
each parameter set to a worker and blocks for its residuals. Points already evaluated are
memoised (exact coded match) and not sent again.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol, runtime_checkable

import numpy as np

from coach_rig_ros.diagnosis.doe import Factor, ccf, to_coded, to_physical
from coach_rig_ros.diagnosis.intervals import physical_std
from coach_rig_ros.diagnosis.response_surface import (
    WeightedSumOfSquares,
    fit_response_surface,
    optimize_surface,
)
from coach_rig_ros.diagnosis.selection import Candidate
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.structure.threads import blas_threads

MapFn = Callable[[Callable[[Any], Any], Iterable[Any]], Iterable[Any]]
"""``map``-like: applies a function to every item, yields results in item order."""

Evaluator = Callable[[Mapping[str, float]], np.ndarray]
"""Physical parameters ``{name: value}`` -> weighted residual vector (simulate, correlate)."""

Method = Literal["ccf", "lsq", "ladder"]
FitMethod = Literal["ccf", "lsq", "ladder", "screen"]
"""Routes of a :class:`FitResult`: ``screen`` = kept from screening, not fitted
(:mod:`.screening`)."""


class SensitivityError(CoachRigError, ValueError):
    """Bad hypothesis definition, non-finite residuals, failed fit."""


@dataclass(frozen=True)
class LSQConfig:
    """Settings of the least-squares route (``lsq`` section of ``config/diagnosis.yaml``).

    Attributes:
        step: finite-difference step in coded units (relative to the half-range).
        max_iter: maximum LM iterations.
        ftol: stop when the relative RSS decrease of an accepted step is below this.
        xtol: stop when the coded step norm is below this.
        lambda0: initial damping :math:`\\lambda`.
        n_starts: LM starts: the nominal point (or the centre) and, if > 1, the
            ``n_starts - 1`` CCF design points with the lowest RSS (their evaluations run
            through ``map_fn`` as one batch); the lowest final RSS wins. Guards against local
            minima of multimodal families (a frequency, a location).
    """

    step: float = 1e-3
    max_iter: int = 50
    ftol: float = 1e-6
    xtol: float = 1e-8
    lambda0: float = 1e-3
    n_starts: int = 1

    def validate(self) -> None:
        if not 0.0 < self.step < 0.5:
            raise ValueError(f"lsq.step must be in (0, 0.5), got {self.step}")
        if self.max_iter < 1:
            raise ValueError(f"lsq.max_iter must be >= 1, got {self.max_iter}")
        if self.n_starts < 1:
            raise ValueError(f"lsq.n_starts must be >= 1, got {self.n_starts}")
        for key in ("ftol", "xtol", "lambda0"):
            if not getattr(self, key) > 0.0:
                raise ValueError(f"lsq.{key} must be > 0, got {getattr(self, key)}")

    def __post_init__(self) -> None:
        try:
            self.validate()
        except ValueError as exc:
            raise SensitivityError(str(exc)) from exc


@dataclass(frozen=True)
class CCFConfig:
    """Settings of the CCF route (``ccf`` section of ``config/diagnosis.yaml``).

    Attributes:
        n_center: centre runs per design (1 for a deterministic simulator).
        fraction: ``full`` corners, or ``resv`` (resolution-V fraction, used for k >= 5).
        refinements: sequential stages after the first: each centres a new CCF on the previous
            optimum with its half-width multiplied by ``shrink`` (kept inside the box). 0 = the
            thesis's single design.
        shrink: half-width factor per refinement, in (0, 1).
    """

    n_center: int = 1
    fraction: Literal["full", "resv"] = "full"
    refinements: int = 0
    shrink: float = 0.5

    def validate(self) -> None:
        if self.n_center < 1:
            raise ValueError(f"ccf.n_center must be >= 1, got {self.n_center}")
        if self.fraction not in ("full", "resv"):
            raise ValueError(f"ccf.fraction must be 'full' or 'resv', got {self.fraction!r}")
        if self.refinements < 0:
            raise ValueError(f"ccf.refinements must be >= 0, got {self.refinements}")
        if not 0.0 < self.shrink < 1.0:
            raise ValueError(f"ccf.shrink must be in (0, 1), got {self.shrink}")

    def __post_init__(self) -> None:
        try:
            self.validate()
        except ValueError as exc:
            raise SensitivityError(str(exc)) from exc


@dataclass(frozen=True)
class LadderConfig:
    """Settings of the ladder route for one integer parameter (``ladder`` section of
    ``config/diagnosis.yaml``; :func:`fit`, module docstring).

    Attributes:
        levels: coarse design: the distinct integers at ``levels`` equally spaced coded points
            over the range (log-spaced counts for a log factor); 5 = the screening's levels
            (:mod:`.screening`), so the coarse stage reuses those runs.
        points: new integers per refinement stage, equally spaced inside the bracket of the
            best value so far (one ``map_fn`` batch per stage).
    """

    levels: int = 5
    points: int = 4

    def validate(self) -> None:
        if self.levels < 3:
            raise ValueError(f"ladder.levels must be >= 3, got {self.levels}")
        if self.points < 1:
            raise ValueError(f"ladder.points must be >= 1, got {self.points}")

    def __post_init__(self) -> None:
        try:
            self.validate()
        except ValueError as exc:
            raise SensitivityError(str(exc)) from exc


@runtime_checkable
class Hypothesis(Protocol):
    """A parameterised model extension (module docstring)."""

    @property
    def name(self) -> str:
        """Family name, e.g. ``"damping"`` or ``"joint:door_portals"``."""
        ...

    @property
    def factors(self) -> tuple[Factor, ...]:
        """Parameters: names, physical ranges, coding scales."""
        ...

    @property
    def nominal(self) -> tuple[float, ...] | None:
        """Physical parameters reproducing the nominal model (nested), or None."""
        ...

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        """Weighted residual vector at physical parameters ``theta`` (``(k,)``)."""
        ...


@dataclass(frozen=True)
class EvaluatedHypothesis:
    """A :class:`Hypothesis` whose residuals come from an :data:`Evaluator`.

    Attributes:
        name: family name, e.g. ``"damping"`` or ``"joint:door_portals"``.
        factors: parameters with physical ranges and scales.
        evaluator: ``{name: value} -> residual vector``.
        nominal: physical parameters of the nominal model (None: not nested).
    """

    name: str
    factors: tuple[Factor, ...]
    evaluator: Evaluator = field(compare=False)
    nominal: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if not self.factors:
            raise SensitivityError(f"hypothesis {self.name!r}: needs at least one parameter")
        if self.nominal is not None:
            nom = tuple(float(v) for v in self.nominal)
            if len(nom) != len(self.factors):
                raise SensitivityError(f"hypothesis {self.name!r}: {len(nom)} nominal values "
                                       f"for {len(self.factors)} parameters")
            object.__setattr__(self, "nominal", nom)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.factors)

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        """The evaluator's residual vector at physical parameters ``theta``."""
        t = np.asarray(theta, dtype=np.float64).ravel()
        return np.asarray(self.evaluator(dict(zip(self.parameter_names, map(float, t),
                                                  strict=True))), dtype=np.float64)


@dataclass(frozen=True, eq=False)  # holds arrays: no elementwise ==
class LSQResult:
    """Result of :func:`levenberg_marquardt` (coded units).

    Attributes:
        coded: ``(k,)`` optimum; residuals: ``(n,)`` at the optimum; rss: their sum of squares.
        jacobian: ``(n, k)`` at the optimum; cov_coded: :math:`s^2 (J^T J)^{-1}`.
        n_iter: iterations; n_eval: residual evaluations; converged: a tolerance was met;
        message: why it stopped.
    """

    coded: np.ndarray
    residuals: np.ndarray
    rss: float
    jacobian: np.ndarray
    cov_coded: np.ndarray
    n_iter: int
    n_eval: int
    converged: bool
    message: str


class _Counter:
    """Wraps a residual function of coded parameters, checks shape/finiteness, counts calls."""

    def __init__(self, fn: Callable[[np.ndarray], np.ndarray], what: str) -> None:
        self.fn, self.what, self.count, self.n = fn, what, 0, -1
        self._lock = threading.Lock()  # map_fn may call from worker threads

    def __call__(self, c: np.ndarray) -> np.ndarray:
        r = np.asarray(self.fn(np.asarray(c, dtype=np.float64)), dtype=np.float64).ravel()
        with self._lock:
            self.count += 1
            if self.n < 0:
                self.n = r.size
            n = self.n
        if not np.all(np.isfinite(r)):
            raise SensitivityError(f"{self.what}: non-finite residuals at coded {c.tolist()}")
        if r.size != n:
            raise SensitivityError(f"{self.what}: residual length changed from {n} to "
                                   f"{r.size} at coded {c.tolist()}")
        return r


def _run(map_fn: MapFn, fn: Callable[[np.ndarray], np.ndarray],
         points: Sequence[np.ndarray]) -> list[np.ndarray]:
    out = list(map_fn(fn, list(points)))
    if len(out) != len(points):
        raise SensitivityError(f"map_fn returned {len(out)} results for {len(points)} points")
    return out


class _Cached:
    """Memoises a residual function on exact coded points (a simulator run is not repeated);
    :meth:`batch` sends the points not yet known through ``map_fn`` in order."""

    def __init__(self, inner: _Counter) -> None:
        self.inner = inner
        self._memo: dict[bytes, np.ndarray] = {}
        self._lock = threading.Lock()

    @staticmethod
    def _key(c: np.ndarray) -> bytes:
        return np.ascontiguousarray(c, dtype=np.float64).tobytes()

    def __call__(self, c: np.ndarray) -> np.ndarray:
        key = self._key(c)
        with self._lock:
            hit = self._memo.get(key)
        if hit is not None:
            return hit
        r = self.inner(c)
        with self._lock:
            self._memo[key] = r
        return r

    def batch(self, points: Sequence[np.ndarray], map_fn: MapFn) -> list[np.ndarray]:
        todo, seen = [], set()
        for p in points:
            key = self._key(p)
            if key not in self._memo and key not in seen:
                todo.append(p)
                seen.add(key)
        for p, r in zip(todo, _run(map_fn, self.inner, todo), strict=True):
            self._memo[self._key(p)] = r
        return [self._memo[self._key(p)] for p in points]


def fd_jacobian(fn: Callable[[np.ndarray], np.ndarray], c: np.ndarray, r0: np.ndarray,
                step: float = 1e-3, map_fn: MapFn = map) -> np.ndarray:
    """Forward-difference Jacobian :math:`J_{:,i} = (r(c + h e_i) - r(c))/h` in coded units,
    stepping inward (:math:`-h`) where :math:`c_i + h > 1`. Columns are evaluated through
    ``map_fn`` in parameter order."""
    c = np.asarray(c, dtype=np.float64)
    hs = np.where(c + step > 1.0, -step, step)
    pts = []
    for i in range(c.size):
        p = c.copy()
        p[i] += hs[i]
        pts.append(p)
    cols = _run(map_fn, fn, pts)
    return np.column_stack([(ri - r0) / hs[i] for i, ri in enumerate(cols)])


def gauss_newton_cov(J: np.ndarray, rss: float) -> np.ndarray:
    """:math:`s^2 (J^T J)^{-1}` with :math:`s^2 = RSS/(n-k)` (pseudo-inverse if singular;
    ``nan`` when ``n <= k``)."""
    n, k = J.shape
    if n <= k:
        return np.full((k, k), np.nan)
    return rss / (n - k) * np.linalg.pinv(J.T @ J)


@blas_threads()
def levenberg_marquardt(fn: Callable[[np.ndarray], np.ndarray], c0: np.ndarray,
                        config: LSQConfig | None = None, map_fn: MapFn = map,
                        what: str = "lsq") -> LSQResult:
    """Minimise :math:`\\|r(c)\\|^2` over :math:`c \\in [-1, 1]^k` (module docstring).

    Args:
        fn: residual function of coded parameters.
        c0: ``(k,)`` coded start (clipped into the box).
        map_fn: used for the Jacobian columns.
        what: name for error messages.
    """
    cfg = config or LSQConfig()
    f = _Counter(fn, what)
    c = np.clip(np.asarray(c0, dtype=np.float64).ravel(), -1.0, 1.0)
    r = f(c)
    rss = float(r @ r)
    lam = cfg.lambda0
    J = fd_jacobian(f, c, r, cfg.step, map_fn)
    converged, message, it = False, "max_iter reached", 0
    for it in range(1, cfg.max_iter + 1):  # noqa: B007 (it is reported)
        g = J.T @ r
        A = J.T @ J
        free = ~(((c >= 1.0) & (g < 0)) | ((c <= -1.0) & (g > 0)))
        if not free.any():
            converged, message = True, "all parameters on bounds"
            break
        if float(np.max(np.abs(g[free]))) <= 1e-15 * max(rss, 1e-300):
            converged, message = True, "gradient zero"
            break
        accepted = False
        while lam < 1e12:
            Af = A[np.ix_(free, free)]
            D = np.diag(np.maximum(np.diag(Af), 1e-12 * max(1.0, float(np.max(np.diag(A))))))
            try:
                step = np.linalg.solve(Af + lam * D, -g[free])
            except np.linalg.LinAlgError:
                lam *= 4.0
                continue
            # linearised decrease 2 g.d + d.A.d < 0; negligible -> converged, no run spent
            pred = -(2.0 * float(g[free] @ step) + float(step @ Af @ step))
            if pred <= cfg.ftol * rss:
                break
            trial = c.copy()
            trial[free] += step
            trial = np.clip(trial, -1.0, 1.0)
            r_t = f(trial)
            rss_t = float(r_t @ r_t)
            if rss_t < rss:
                dx = float(np.linalg.norm(trial - c))
                drel = (rss - rss_t) / max(rss, 1e-300)
                c, r, rss = trial, r_t, rss_t
                lam = max(lam / 3.0, 1e-12)
                accepted = True
                break
            lam *= 4.0
        if not accepted:
            converged, message = True, "no further decrease predicted or found"
            break
        J = fd_jacobian(f, c, r, cfg.step, map_fn)
        if drel < cfg.ftol:
            converged, message = True, f"relative RSS change < ftol={cfg.ftol:g}"
            break
        if dx < cfg.xtol:
            converged, message = True, f"step < xtol={cfg.xtol:g}"
            break
    return LSQResult(c, r, rss, J, gauss_newton_cov(J, rss), it, f.count, converged, message)


@dataclass(frozen=True, eq=False)  # holds arrays: no elementwise ==
class FitResult:
    """A fitted hypothesis (:func:`fit`).

    Attributes:
        name: hypothesis name; method: ``"ccf"`` or ``"lsq"``.
        parameter_names: one per parameter.
        theta: ``(k,)`` fitted physical parameters; coded: the same in coded units.
        uncertainty: ``(k,)`` physical standard deviations (first order, module docstring).
        cov_coded: ``(k, k)`` covariance in coded units.
        at_bound: parameter on a bound of its range.
        rss: residual sum of squares at ``theta`` (a real evaluation); n: residual count;
        k: number of fitted parameters.
        residuals: ``(n,)`` at ``theta``.
        evaluations: residual evaluations spent.
        converged: LM tolerance met (always True for ``ccf``); nested: nominal model is nested.
        dxdc: ``(k,)`` derivative of physical w.r.t. coded parameters at the optimum.
        details: route-specific numbers (surface R² statistics, LM message, ...).
        jacobian: ``(n, k)`` :math:`\\partial r / \\partial c` at the optimum, the one the
            covariance was made from (None: the ladder route and screened points have none).
    """

    name: str
    method: FitMethod
    parameter_names: tuple[str, ...]
    theta: np.ndarray
    coded: np.ndarray
    uncertainty: np.ndarray
    cov_coded: np.ndarray
    at_bound: tuple[bool, ...]
    rss: float
    n: int
    k: int
    residuals: np.ndarray
    evaluations: int
    converged: bool
    nested: bool
    dxdc: np.ndarray
    details: dict[str, Any] = field(default_factory=dict)
    jacobian: np.ndarray | None = None

    @property
    def cov_physical(self) -> np.ndarray:
        """``(k, k)`` first-order covariance in physical units, :math:`D\\,C\\,D` with
        :math:`D = \\operatorname{diag}(dx/dc)` at the optimum."""
        return self.dxdc[:, None] * self.cov_coded * self.dxdc[None, :]

    def candidate(self, n_eff: int | None = None) -> Candidate:
        """The :class:`~.selection.Candidate` of this fit (``n_eff``: effective n)."""
        return Candidate(self.name, self.k, self.n if n_eff is None else n_eff, self.rss,
                         nested=self.nested)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "method": self.method,
                "parameters": {n: {"value": float(self.theta[i]),
                                   "std": _f(self.uncertainty[i]),
                                   "coded": float(self.coded[i]),
                                   "at_bound": self.at_bound[i]}
                               for i, n in enumerate(self.parameter_names)},
                "rss": self.rss, "n": self.n, "k": self.k, "evaluations": self.evaluations,
                "converged": self.converged, "nested": self.nested, "details": self.details}


def _f(v: float) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


def _finite_stat(stat: Callable[[np.ndarray], Any], v: np.ndarray) -> float | None:
    """``stat`` over the finite values of ``v`` (None if there are none)."""
    fin = v[np.isfinite(v)]
    return float(stat(fin)) if fin.size else None


def _coded_fn(h: Hypothesis) -> Callable[[np.ndarray], np.ndarray]:
    fs = h.factors

    def fn(c: np.ndarray) -> np.ndarray:
        return np.asarray(h.residuals(to_physical(fs, np.asarray(c))), dtype=np.float64)
    return fn


def physical_derivative(factors: Sequence[Factor], c: np.ndarray) -> np.ndarray:
    """``(k,)`` :math:`d\\theta_i / dc_i` at coded ``c`` (the coding's chain rule)."""
    return np.array([float(f.dphysical_dcoded(c[i])) for i, f in enumerate(factors)])


def _design_coded(k: int, cc: CCFConfig) -> np.ndarray:
    return ccf(k, cc.n_center, cc.fraction if k >= 5 else "full").coded


def _fit_lsq(fs: tuple[Factor, ...], fn: _Cached, c0: np.ndarray, cfg: LSQConfig,
             cc: CCFConfig, map_fn: MapFn, what: str) -> tuple[LSQResult, dict[str, Any]]:
    starts = [np.clip(c0, -1.0, 1.0)]
    if cfg.n_starts > 1:
        pts = [p for p in _design_coded(len(fs), cc) if not np.array_equal(p, starts[0])]
        R = fn.batch(pts, map_fn)
        order = np.argsort([float(r @ r) for r in R], kind="stable")
        starts += [pts[i] for i in order[:cfg.n_starts - 1]]
    best: LSQResult | None = None
    for c in starts:
        res = levenberg_marquardt(fn, c, cfg, map_fn, what=what)
        if best is None or res.rss < best.rss:
            best = res
    assert best is not None
    return best, {"iterations": best.n_iter, "message": best.message, "starts": len(starts)}


def _fit_ccf(fs: tuple[Factor, ...], fn: _Cached, cc: CCFConfig, map_fn: MapFn
             ) -> tuple[np.ndarray, np.ndarray, float, np.ndarray, dict[str, Any], np.ndarray]:
    k = len(fs)
    u_design = _design_coded(k, cc)
    centre, half = np.zeros(k), 1.0
    stages = []
    c = centre
    for _stage in range(cc.refinements + 1):
        centre = np.clip(centre, -1.0 + half, 1.0 - half)   # keep the local box inside
        pts = [centre + half * u for u in u_design]
        R = np.vstack(fn.batch(pts, map_fn))
        surf = fit_response_surface(u_design, R)
        opt = optimize_surface(surf, WeightedSumOfSquares.of(surf.m))
        c = np.clip(centre + half * opt.coded, -1.0, 1.0)
        J = surf.gradient(opt.coded).T / half                # d r / d c (global coding)
        stages.append({"half_width": half, "surface_rss_predicted": float(opt.value),
                       "surface_r2_min": _finite_stat(np.min, surf.r2),
                       "surface_r2_pred_median": _finite_stat(np.median, surf.r2_pred)})
        centre, half = c, half * cc.shrink
    r = fn(c)
    rss = float(r @ r)
    details = {"design_runs": len(u_design), "stages": stages,
               "design_kind": "ccf-resv" if cc.fraction == "resv" and k >= 5 else "ccf"}
    return c, r, rss, gauss_newton_cov(J, rss), details, J


def _fit_ladder(f: Factor, fn: _Cached, cfg: LadderConfig, map_fn: MapFn
                ) -> tuple[np.ndarray, np.ndarray, float, np.ndarray, dict[str, Any]]:
    """Discrete search over the integers of ``f`` (module docstring, ladder route)."""
    def coded(n: int) -> np.ndarray:
        return np.array([float(f.to_coded(float(n)))])

    rss: dict[int, float] = {}
    res: dict[int, np.ndarray] = {}

    def evaluate(ns: Sequence[int]) -> None:
        for n, r in zip(ns, fn.batch([coded(n) for n in ns], map_fn), strict=True):
            rss[n], res[n] = float(r @ r), r

    coarse = sorted({int(v) for v in f.to_physical(np.linspace(-1.0, 1.0, cfg.levels))})
    evaluate(coarse)
    stages = 0
    while True:
        known = sorted(rss)
        best = min(known, key=lambda n: (rss[n], n))
        i = known.index(best)
        left, right = known[max(i - 1, 0)], known[min(i + 1, len(known) - 1)]
        todo = [n for n in range(left + 1, right) if n != best]
        if not todo:
            break
        if len(todo) > cfg.points:
            pick = np.rint(np.linspace(left, right, cfg.points + 2)[1:-1]).astype(int)
            todo = sorted({int(n) for n in pick} - {best})
        evaluate(todo)
        stages += 1
    # curvature of the RSS profile: least-squares parabola RSS ~ a + b (n - n*) + C (n - n*)^2
    # through every evaluated count between the best's coarse neighbours (neighbours 1 apart
    # alone would measure the count-to-count ruggedness, not the trend)
    lo = max([n for n in coarse if n < best], default=best)
    hi = min([n for n in coarse if n > best], default=best)
    window = [n for n in sorted(rss) if lo <= n <= hi]
    x = np.array(window, dtype=np.float64) - best
    A = np.column_stack([np.ones_like(x), x, x * x])
    c2 = float(np.linalg.lstsq(A, np.array([rss[n] for n in window]), rcond=None)[0][2]) \
        if len(window) >= 3 else math.nan
    r = res[best]
    s2 = rss[best] / (r.size - 1) if r.size > 1 else math.nan
    var_n = max(s2 / c2, 1.0 / 12.0) if c2 > 0 and math.isfinite(s2) else math.nan
    c = coded(best)
    dndc = float(f.dphysical_dcoded(c[0]))
    cov = np.array([[var_n / dndc**2]])
    details = {"levels": sorted(rss), "rss": [rss[n] for n in sorted(rss)],
               "stages": stages, "curvature": c2, "curvature_window": [lo, hi]}
    return c, r, rss[best], cov, details


def fit(hypothesis: Hypothesis, method: Method = "lsq", map_fn: MapFn = map,
        lsq: LSQConfig | None = None, ccf_config: CCFConfig | None = None,
        start: Sequence[float] | np.ndarray | None = None,
        ladder: LadderConfig | None = None) -> FitResult:
    """Fit ``hypothesis`` to its residuals by the ``lsq``, ``ccf`` or ``ladder`` route (module
    docstring).

    Args:
        hypothesis: the model extension.
        method: ``"lsq"`` (Levenberg-Marquardt), ``"ccf"`` (design + response surface,
            optionally refined sequentially, :class:`CCFConfig`) or ``"ladder"`` (one integer
            parameter: discrete search, :class:`LadderConfig`; the only route for integer
            factors).
        map_fn: ``map``-like evaluator of independent runs (thread pool, DDS worker pool).
        lsq, ccf_config, ladder: route settings (defaults: :class:`LSQConfig`,
            :class:`CCFConfig`, :class:`LadderConfig`).
        start: physical start for ``lsq``; default the nominal parameters, else the centre.

    Points already evaluated are not evaluated again (exact coded match), so the evaluation
    count is what a simulator pool would run.
    """
    fs = tuple(hypothesis.factors)
    names = tuple(f.name for f in fs)
    if not fs:
        raise SensitivityError(f"hypothesis {hypothesis.name!r}: needs at least one parameter")
    what = f"hypothesis {hypothesis.name!r}"
    nested = hypothesis.nominal is not None
    integer = [f.name for f in fs if f.integer]
    if method == "ladder" and (len(fs) != 1 or not integer):
        raise SensitivityError(f"{what}: the ladder route fits one integer parameter, got "
                               f"{list(names)} (integer: {integer})")
    if method != "ladder" and integer:
        raise SensitivityError(f"{what}: integer parameters {integer} have no derivative; "
                               "fit them by the 'ladder' route (diagnosis.yaml methods)")
    fn = _Cached(_Counter(_coded_fn(hypothesis), what))
    cc = ccf_config or CCFConfig()
    jacobian = None
    if method == "ladder":
        c, r, rss, cov, details = _fit_ladder(fs[0], fn, ladder or LadderConfig(), map_fn)
        converged = True
    elif method == "lsq":
        if start is not None:
            c0 = to_coded(fs, np.asarray(start, dtype=np.float64))
        elif hypothesis.nominal is not None:
            c0 = to_coded(fs, np.asarray(hypothesis.nominal, dtype=np.float64))
        else:
            c0 = np.zeros(len(fs))
        res, details = _fit_lsq(fs, fn, c0, lsq or LSQConfig(), cc, map_fn, what)
        c, r, rss, cov, converged = res.coded, res.residuals, res.rss, res.cov_coded, \
            res.converged
        jacobian = res.jacobian
    elif method == "ccf":
        c, r, rss, cov, details, jacobian = _fit_ccf(fs, fn, cc, map_fn)
        converged = True
    else:
        raise SensitivityError(f"fit: method must be 'ccf', 'lsq' or 'ladder', got "
                               f"{method!r}")
    at_bound = tuple(bool(abs(v) > 1.0 - 1e-7) for v in c)
    dxdc = physical_derivative(fs, c)
    return FitResult(hypothesis.name, method, names, to_physical(fs, c), c,
                     physical_std(cov, dxdc), cov, at_bound, rss, int(r.size), len(fs), r,
                     fn.inner.count, converged, nested, dxdc, details, jacobian)


def nominal_candidate(hypothesis: Hypothesis, name: str = "none") -> Candidate:
    """The nominal model as a :class:`~.selection.Candidate` (k = 0), evaluated at the
    hypothesis's nominal parameters."""
    if hypothesis.nominal is None:
        raise SensitivityError(f"hypothesis {hypothesis.name!r} has no nominal parameters")
    r = np.asarray(hypothesis.residuals(np.asarray(hypothesis.nominal)), dtype=np.float64)
    return Candidate(name, 0, int(r.size), float(r @ r), nested=True)

