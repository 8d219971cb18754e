r"""Fitting a hypothesis: the ``lsq``, ``ccf`` and ``ladder`` routes, :class:`FitResult`.

:func:`fit` minimises :math:`\mathrm{RSS}(\theta) = \|r(\theta)\|^2` by one of two routes:

* ``method="lsq"`` -- :func:`~.lsq.levenberg_marquardt` in coded parameters
  :math:`c \in [-1, 1]^k` with a forward finite-difference Jacobian (:func:`~.lsq.fd_jacobian`,
  the sensitivities);
* ``method="ccf"`` -- the thesis's route (3.4): a CCF design
  (:func:`~coach_rig_ros.diagnosis.doe.ccf`), one evaluation per run, a quadratic response
  surface of every residual component
  (:func:`~coach_rig_ros.diagnosis.response_surface.fit_response_surface`), minimisation of the
  weighted sum of squared predicted residuals
  (:func:`~coach_rig_ros.diagnosis.response_surface.optimize_surface`), and one confirming
  evaluation at the optimum (the reported RSS is the true one, not the surface's). Optionally
  (``CCFConfig.refinements``) sequential stages re-centre a smaller CCF on the optimum -- one
  CCF over a wide box is only as good as a quadratic is over that box.
* ``method="ladder"`` -- one **integer** parameter (a count, e.g. the kept Craig-Bampton
  modes: the response is piecewise constant in it, so there is no derivative and no surface):
  the distinct integers at ``LadderConfig.levels`` equally spaced coded points, then stages of
  ``points`` integers equally spaced strictly inside the bracket of the best value's evaluated
  neighbours, until every integer of that bracket is evaluated -- the best value is then a
  discrete local minimum (its neighbours n-1, n+1 both evaluated and not lower).

**Uncertainty** (every route): Gauss-Newton covariance at the optimum

.. math:: \operatorname{Cov}\hat c = s^2 (J^T J)^{-1}, \qquad s^2 = \mathrm{RSS}/(n - k)

(the CCF route takes :math:`J` from the surfaces), mapped to physical standard deviations to
first order. The ladder route takes the curvature :math:`C` of the least-squares parabola
:math:`\mathrm{RSS}(n) \approx a + b (n - n^*) + C (n - n^*)^2` (the one-parameter
:math:`J^T J`) through every evaluated count between the best value's coarse neighbours, so
:math:`\sigma_n^2 = s^2 / C`, floored at the rounding variance 1/12 of an integer estimate.
Parameters on a bound are reported with ``at_bound`` (their covariance rows are those of the
free problem; the bound value is not a least-squares estimate).

Evaluations go through ``map_fn`` and are memoised (:mod:`.lsq`, parallel evaluation).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from coach_rig_ros.diagnosis.doe import Factor, ccf, to_coded, to_physical
from coach_rig_ros.diagnosis.intervals import physical_std
from coach_rig_ros.diagnosis.response_surface import (
    WeightedSumOfSquares,
    fit_response_surface,
    optimize_surface,
)
from coach_rig_ros.diagnosis.selection import Candidate
from coach_rig_ros.diagnosis.sensitivity.config import (
    CCFConfig,
    FitMethod,
    LadderConfig,
    LSQConfig,
    Method,
    SensitivityError,
)
from coach_rig_ros.diagnosis.sensitivity.hypothesis import Hypothesis
from coach_rig_ros.diagnosis.sensitivity.lsq import (
    LSQResult,
    MapFn,
    _Cached,
    _Counter,
    gauss_newton_cov,
    levenberg_marquardt,
)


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


def at_bounds(coded: np.ndarray) -> tuple[bool, ...]:
    """Which coded parameters sit on a bound of the box (within 1e-7)."""
    return tuple(bool(abs(v) > 1.0 - 1e-7) for v in np.asarray(coded, dtype=np.float64))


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
    at_bound = at_bounds(c)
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
