r"""Full quadratic response surfaces: least-squares fit, statistics, prediction, optimisation.

Model of each response :math:`y_j` (several fitted at once, same design) in coded factors
:math:`c \in [-1, 1]^k` (thesis 3.4: quadratic surfaces fitted to the TDDI of every response
channel over a CCF design, then optimised):

.. math::

    \hat y_j(c) = \beta_{0j} + \sum_i \beta_{ij} c_i + \sum_{i<l} \beta_{il,j} c_i c_l
                  + \sum_i \beta_{ii,j} c_i^2 = \varphi(c)^T \beta_j

with :math:`p = (k+1)(k+2)/2` terms in the order intercept, linear, two-factor interactions
(i < l, lexicographic), pure quadratics (:func:`quadratic_terms`).

**Fit** (:func:`fit_response_surface`): :math:`\hat\beta = \arg\min \|X\beta - y\|^2` by
``numpy.linalg.lstsq`` (:math:`X_{ri} = \varphi_i(c_r)`, :math:`n` runs; single-threaded BLAS:
the matrices are tiny and a multi-threaded pool on a loaded machine is ~10x slower); the design
must estimate all terms (rank :math:`p`). Per response:

* residual variance :math:`s^2 = \mathrm{RSS}/(n - p)`, residual std :math:`s`;
* :math:`R^2 = 1 - \mathrm{RSS}/\mathrm{SST}`, :math:`R^2_{adj} = 1 - \frac{\mathrm{RSS}/(n-p)}
  {\mathrm{SST}/(n-1)}`;
* predicted :math:`R^2_{pred} = 1 - \mathrm{PRESS}/\mathrm{SST}` with
  :math:`\mathrm{PRESS} = \sum_r \left(e_r / (1 - h_{rr})\right)^2`, :math:`h_{rr}` the diagonal
  of the hat matrix :math:`H = X (X^T X)^{-1} X^T` (exact leave-one-out residuals; undefined,
  ``nan``, when a run has :math:`h_{rr} = 1`, e.g. a saturated design);
* parameter covariance :math:`\operatorname{Cov}\hat\beta_j = s_j^2 (X^T X)^{-1}`.

**Prediction** :math:`\hat y_j(c)` with standard error of the fitted mean
:math:`s_j \sqrt{\varphi(c)^T (X^T X)^{-1} \varphi(c)}`.

**Optimisation** (:func:`optimize_surface`): minimise a scalar objective of the predicted
responses :math:`F(c) = g(\hat y(c))` -- by default the weighted sum of squared residual
responses :math:`g = \sum_j w_j (\hat y_j - t_j)^2` (:class:`WeightedSumOfSquares`), or the
weighted sum :math:`\sum_j w_j \hat y_j` (:class:`WeightedSum`, the thesis's "minimise every
TDDI, equally weighted"), or any callable -- inside the box :math:`[-1, 1]^k` with
``scipy.optimize.minimize`` (L-BFGS-B) started from every distinct design point, then a Newton
polish on the free coordinates. The optimum's uncertainty propagates the coefficient covariance
by the implicit-function theorem (:math:`\nabla_c F(c^*, \beta) = 0`):

.. math::

    \frac{\partial c^*}{\partial \beta_j} = -H^{-1} M_j, \quad
    H = \nabla_c^2 F, \quad M_j = \frac{\partial \nabla_c F}{\partial \beta_j}, \quad
    \operatorname{Cov} c^* = \sum_j \frac{\partial c^*}{\partial \beta_j}
    \operatorname{Cov}\hat\beta_j \frac{\partial c^*}{\partial \beta_j}^T

(responses' coefficient errors taken as independent; coordinates on an active bound are held
fixed and get zero uncertainty, flagged ``at_bound``). Physical standard deviations follow by
:meth:`Factor.dphysical_dcoded <coach_rig_ros.diagnosis.doe.Factor.dphysical_dcoded>`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.optimize
import scipy.stats

from coach_rig_ros.diagnosis.doe import Design, Factor, to_coded, to_physical
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.structure.threads import blas_threads

BOUND_TOL = 1e-7
"""A coded coordinate within this distance of ±1 counts as on the bound."""


class ResponseSurfaceError(CoachRigError):
    """Design that cannot estimate the surface, inconsistent shapes, failed optimisation."""


def quadratic_terms(names: Sequence[str]) -> tuple[str, ...]:
    """Term labels in model order: ``1``, ``a``, ..., ``a*b``, ..., ``a^2``, ..."""
    k = len(names)
    inter = [f"{names[i]}*{names[j]}" for i in range(k) for j in range(i + 1, k)]
    return ("1", *names, *inter, *(f"{n}^2" for n in names))


def n_terms(k: int) -> int:
    """:math:`p = (k+1)(k+2)/2`."""
    return (k + 1) * (k + 2) // 2


def model_matrix(coded: np.ndarray) -> np.ndarray:
    """:math:`X` of shape ``(n, p)``: rows :math:`\\varphi(c_r)` (term order of
    :func:`quadratic_terms`)."""
    c = np.atleast_2d(np.asarray(coded, dtype=np.float64))
    k = c.shape[1]
    inter = [c[:, i] * c[:, j] for i in range(k) for j in range(i + 1, k)]
    return np.column_stack([np.ones(len(c)), c, *inter, c * c]) if k else np.ones((len(c), 1))


def model_jacobian(c: np.ndarray) -> np.ndarray:
    """:math:`\\partial \\varphi / \\partial c` at one point, shape ``(p, k)``."""
    c = np.asarray(c, dtype=np.float64).ravel()
    k = c.size
    J = np.zeros((n_terms(k), k))
    J[1:k + 1] = np.eye(k)
    row = k + 1
    for i in range(k):
        for j in range(i + 1, k):
            J[row, i] = c[j]
            J[row, j] = c[i]
            row += 1
    J[row:row + k] = np.diag(2.0 * c)
    return J


def _term_hessians(k: int) -> np.ndarray:
    """:math:`\\partial^2 \\varphi_i / \\partial c^2`, shape ``(p, k, k)`` (constant)."""
    Hs = np.zeros((n_terms(k), k, k))
    row = k + 1
    for i in range(k):
        for j in range(i + 1, k):
            Hs[row, i, j] = Hs[row, j, i] = 1.0
            row += 1
    for i in range(k):
        Hs[row + i, i, i] = 2.0
    return Hs


@dataclass(frozen=True)
class SurfacePrediction:
    """Predicted responses ``mean`` and standard errors ``se``, shape ``(n_points, m)``."""

    mean: np.ndarray
    se: np.ndarray


@dataclass(frozen=True, eq=False)  # holds arrays: no elementwise ==
class ResponseSurface:
    """Quadratic surfaces of ``m`` responses over ``k`` coded factors (module docstring).

    Attributes:
        factors: the factors (coding to physical units).
        terms: term labels, length ``p``.
        coef: ``(p, m)`` coefficients :math:`\\hat\\beta`.
        xtx_inv: ``(p, p)`` :math:`(X^T X)^{-1}` of the design.
        sigma: ``(m,)`` residual std :math:`s` (``nan`` when ``dof = 0``).
        r2, r2_adj, r2_pred: ``(m,)`` coefficient of determination, adjusted, predicted.
        press: ``(m,)`` PRESS.
        rss: ``(m,)`` residual sum of squares.
        n: number of runs; dof: ``n - p``.
        response_names: one per response.
        design_coded: ``(n, k)`` coded points the surface was fitted on.
    """

    factors: tuple[Factor, ...]
    terms: tuple[str, ...]
    coef: np.ndarray
    xtx_inv: np.ndarray
    sigma: np.ndarray
    r2: np.ndarray
    r2_adj: np.ndarray
    r2_pred: np.ndarray
    press: np.ndarray
    rss: np.ndarray
    n: int
    dof: int
    response_names: tuple[str, ...]
    design_coded: np.ndarray

    @property
    def k(self) -> int:
        return len(self.factors)

    @property
    def m(self) -> int:
        return int(self.coef.shape[1])

    @property
    def cov(self) -> np.ndarray:
        """``(m, p, p)`` parameter covariance :math:`s_j^2 (X^T X)^{-1}`."""
        return self.sigma[:, None, None] ** 2 * self.xtx_inv[None, :, :]

    def coef_se(self) -> np.ndarray:
        """``(p, m)`` standard errors of the coefficients."""
        return np.sqrt(np.diag(self.xtx_inv))[:, None] * self.sigma[None, :]

    def coef_interval(self, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
        """Two-sided t-intervals ``(lower, upper)``, each ``(p, m)``, at confidence ``level``."""
        if self.dof < 1:
            raise ResponseSurfaceError("coefficient intervals need n > p runs "
                                       f"(n = {self.n}, p = {len(self.terms)})")
        t = scipy.stats.t.ppf(0.5 + 0.5 * level, self.dof)
        half = t * self.coef_se()
        return self.coef - half, self.coef + half

    def predict(self, coded: np.ndarray) -> SurfacePrediction:
        """Prediction at coded points ``(n_points, k)`` (or one point ``(k,)``)."""
        X = model_matrix(np.atleast_2d(coded))
        lev = np.einsum("ri,ij,rj->r", X, self.xtx_inv, X)
        return SurfacePrediction(X @ self.coef, np.sqrt(np.maximum(lev, 0.0))[:, None]
                                 * self.sigma[None, :])

    def predict_physical(self, physical: np.ndarray) -> SurfacePrediction:
        """Prediction at physical points (coded with :attr:`factors`)."""
        return self.predict(to_coded(self.factors, np.atleast_2d(physical)))

    def value(self, c: np.ndarray) -> np.ndarray:
        """``(m,)`` predicted responses at one coded point."""
        return (model_matrix(c[None, :]) @ self.coef)[0]

    def gradient(self, c: np.ndarray) -> np.ndarray:
        """``(k, m)`` :math:`\\partial \\hat y_j / \\partial c` at one coded point."""
        return model_jacobian(c).T @ self.coef

    def hessians(self) -> np.ndarray:
        """``(m, k, k)`` constant Hessians :math:`\\partial^2 \\hat y_j / \\partial c^2`."""
        return np.einsum("pab,pm->mab", _term_hessians(self.k), self.coef)

    def table(self) -> dict[str, Any]:
        """Per-response statistics and coefficients (JSON-ready)."""
        return {name: {"r2": _f(self.r2[j]), "r2_adj": _f(self.r2_adj[j]),
                       "r2_pred": _f(self.r2_pred[j]), "resid_std": _f(self.sigma[j]),
                       "coef": dict(zip(self.terms, map(_f, self.coef[:, j]), strict=True))}
                for j, name in enumerate(self.response_names)}


def _f(v: float) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


@blas_threads()
def fit_response_surface(design: Design | np.ndarray, responses: np.ndarray,
                         response_names: Sequence[str] | None = None,
                         factors: Sequence[Factor] | None = None) -> ResponseSurface:
    """Least-squares quadratic surfaces of every response column (module docstring).

    Args:
        design: a :class:`Design` or the ``(n, k)`` coded points.
        responses: ``(n,)`` or ``(n, m)`` response values, runs in design order.
        response_names: default ``y1..ym``.
        factors: with a bare array design; default unit factors ``x1..xk``.
    """
    if isinstance(design, Design):
        coded, fs = design.coded, design.factors
    else:
        coded = np.atleast_2d(np.asarray(design, dtype=np.float64))
        fs = tuple(factors) if factors is not None else tuple(
            Factor(f"x{i + 1}", -1.0, 1.0) for i in range(coded.shape[1]))
    Y = np.asarray(responses, dtype=np.float64)
    if Y.ndim == 1:
        Y = Y[:, None]
    n, k = coded.shape
    if len(fs) != k:
        raise ResponseSurfaceError(f"response surface: {len(fs)} factors for {k} design columns")
    if Y.shape[0] != n:
        raise ResponseSurfaceError(f"response surface: {Y.shape[0]} response rows for {n} runs")
    if not np.all(np.isfinite(Y)):
        bad = sorted({int(j) for j in np.nonzero(~np.isfinite(Y))[1]})
        raise ResponseSurfaceError(f"response surface: non-finite responses in columns {bad}")
    m = Y.shape[1]
    names = tuple(response_names) if response_names is not None else tuple(
        f"y{j + 1}" for j in range(m))
    if len(names) != m:
        raise ResponseSurfaceError(f"response surface: {len(names)} names for {m} responses")
    X = model_matrix(coded)
    p = X.shape[1]
    coef, _, rank, _ = np.linalg.lstsq(X, Y, rcond=None)
    if rank < p:
        raise ResponseSurfaceError(f"response surface: the design ({n} runs) estimates only "
                                   f"{rank} of the {p} quadratic terms of {k} factors")
    xtx_inv = np.linalg.inv(X.T @ X)
    E = Y - X @ coef
    rss = np.sum(E * E, axis=0)
    sst = np.sum((Y - Y.mean(axis=0)) ** 2, axis=0)
    dof = n - p
    h = np.einsum("ri,ij,rj->r", X, xtx_inv, X)
    with np.errstate(divide="ignore", invalid="ignore"):
        sigma = np.sqrt(rss / dof) if dof > 0 else np.full(m, np.nan)
        r2 = 1.0 - rss / sst
        r2_adj = 1.0 - (rss / dof) / (sst / (n - 1)) if dof > 0 else np.full(m, np.nan)
        if np.all(h < 1.0 - 1e-10):
            press = np.sum((E / (1.0 - h)[:, None]) ** 2, axis=0)
        else:
            press = np.full(m, np.nan)
        r2_pred = 1.0 - press / sst
    return ResponseSurface(tuple(fs), quadratic_terms([f.name for f in fs]), coef, xtx_inv,
                           sigma, r2, r2_adj, r2_pred, press, rss, n, dof, names,
                           coded.copy())


# --- objectives -----------------------------------------------------------------------------

Objective = Callable[[np.ndarray], float]
"""Scalar objective :math:`g(\\hat y)` of the ``(m,)`` predicted responses. Objects may add
``gradient(y) -> (m,)`` and ``hessian(y) -> (m, m)``; otherwise both are taken by central
differences."""


def _weights(w: Sequence[float] | np.ndarray | None, m: int, what: str) -> np.ndarray:
    out = np.ones(m) if w is None else np.asarray(w, dtype=np.float64).ravel()
    if out.shape != (m,) or not np.all(np.isfinite(out)) or np.any(out < 0):
        raise ResponseSurfaceError(f"{what}: need {m} finite weights >= 0, got {w}")
    return out


@dataclass(frozen=True, eq=False)
class WeightedSumOfSquares:
    """:math:`g(y) = \\sum_j w_j (y_j - t_j)^2` (targets default 0)."""

    weights: np.ndarray
    targets: np.ndarray

    @classmethod
    def of(cls, m: int, weights: Sequence[float] | np.ndarray | None = None,
           targets: Sequence[float] | np.ndarray | None = None) -> WeightedSumOfSquares:
        t = np.zeros(m) if targets is None else np.asarray(targets, dtype=np.float64).ravel()
        if t.shape != (m,):
            raise ResponseSurfaceError(f"weighted sum of squares: need {m} targets")
        return cls(_weights(weights, m, "weighted sum of squares"), t)

    def __call__(self, y: np.ndarray) -> float:
        d = y - self.targets
        return float(np.sum(self.weights * d * d))

    def gradient(self, y: np.ndarray) -> np.ndarray:
        """:math:`2 w_j (y_j - t_j)`."""
        return 2.0 * self.weights * (y - self.targets)

    def hessian(self, y: np.ndarray) -> np.ndarray:
        """:math:`2\\operatorname{diag}(w)`."""
        return np.diag(2.0 * self.weights)


@dataclass(frozen=True, eq=False)
class WeightedSum:
    """:math:`g(y) = \\sum_j w_j y_j` (e.g. the TDDIs of the non-iterated channels, thesis
    3.4: each response variable weighed equally)."""

    weights: np.ndarray

    @classmethod
    def of(cls, m: int, weights: Sequence[float] | np.ndarray | None = None) -> WeightedSum:
        return cls(_weights(weights, m, "weighted sum"))

    def __call__(self, y: np.ndarray) -> float:
        return float(np.dot(self.weights, y))

    def gradient(self, y: np.ndarray) -> np.ndarray:
        """:math:`w`."""
        return self.weights.copy()

    def hessian(self, y: np.ndarray) -> np.ndarray:
        """Zero."""
        return np.zeros((y.size, y.size))


def _obj_gradient(g: Objective, y: np.ndarray) -> np.ndarray:
    grad = getattr(g, "gradient", None)
    if callable(grad):
        return np.asarray(grad(y), dtype=np.float64)
    out = np.empty(y.size)
    for j in range(y.size):
        h = 1e-6 * max(1.0, abs(y[j]))
        yp, ym = y.copy(), y.copy()
        yp[j] += h
        ym[j] -= h
        out[j] = (g(yp) - g(ym)) / (2 * h)
    return out


def _obj_hessian(g: Objective, y: np.ndarray) -> np.ndarray:
    hess = getattr(g, "hessian", None)
    if callable(hess):
        return np.asarray(hess(y), dtype=np.float64)
    m = y.size
    hs = 1e-4 * np.maximum(1.0, np.abs(y))
    out = np.empty((m, m))
    for a in range(m):
        for b in range(a, m):
            def at(sa: float, sb: float, a: int = a, b: int = b) -> float:
                z = y.copy()
                z[a] += sa * hs[a]
                z[b] += sb * hs[b]
                return g(z)
            v = (at(1, 1) - at(1, -1) - at(-1, 1) + at(-1, -1)) / (4 * hs[a] * hs[b])
            out[a, b] = out[b, a] = v
    return out


@dataclass(frozen=True, eq=False)  # holds arrays: no elementwise ==
class SurfaceOptimum:
    """Optimum of an objective over a :class:`ResponseSurface` inside the coded box.

    Attributes:
        coded: ``(k,)`` optimum in coded units; physical: in physical units.
        value: objective at the optimum.
        cov_coded: ``(k, k)`` covariance of the optimum from the coefficient covariance
            (delta method, module docstring); ``nan`` when the surface has no residual dof.
        std_coded, std_physical: ``(k,)`` standard deviations (physical: first order).
        at_bound: ``(k,)`` coordinate on an active bound (held fixed, zero uncertainty).
        predicted, predicted_se: ``(m,)`` surface prediction at the optimum and its std error.
        n_starts: number of optimiser starts; names: factor names.
    """

    coded: np.ndarray
    physical: np.ndarray
    value: float
    cov_coded: np.ndarray
    std_coded: np.ndarray
    std_physical: np.ndarray
    at_bound: tuple[bool, ...]
    predicted: np.ndarray
    predicted_se: np.ndarray
    n_starts: int
    names: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        return {"parameters": {n: {"value": float(self.physical[i]),
                                   "std": _f(self.std_physical[i]),
                                   "coded": float(self.coded[i]),
                                   "at_bound": self.at_bound[i]}
                               for i, n in enumerate(self.names)},
                "objective": float(self.value), "n_starts": self.n_starts}


def _unique_rows(c: np.ndarray) -> np.ndarray:
    seen: list[tuple[float, ...]] = []
    for row in np.round(c, 12):
        t = tuple(row.tolist())
        if t not in seen:
            seen.append(t)
    return np.array(seen, dtype=np.float64)


@blas_threads()
def optimize_surface(surface: ResponseSurface, objective: Objective | None = None,
                     starts: np.ndarray | None = None) -> SurfaceOptimum:
    """Minimise :math:`g(\\hat y(c))` over :math:`c \\in [-1, 1]^k` (module docstring).

    Args:
        surface: the fitted surfaces.
        objective: default :class:`WeightedSumOfSquares` with unit weights and zero targets.
        starts: ``(n_starts, k)`` coded start points; default every distinct design point
            (in design order; the first best start wins ties, so the result is deterministic).
    """
    k, m = surface.k, surface.m
    g: Objective = objective if objective is not None else WeightedSumOfSquares.of(m)
    x0s = _unique_rows(surface.design_coded if starts is None else np.atleast_2d(starts))
    x0s = np.clip(x0s, -1.0, 1.0)

    def fun(c: np.ndarray) -> tuple[float, np.ndarray]:
        y = surface.value(c)
        return g(y), surface.gradient(c) @ _obj_gradient(g, y)

    best: tuple[float, np.ndarray] | None = None
    for x0 in x0s:
        res = scipy.optimize.minimize(fun, x0, jac=True, method="L-BFGS-B",
                                      bounds=[(-1.0, 1.0)] * k,
                                      options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 500})
        val = float(res.fun)
        if not math.isfinite(val):
            continue
        if best is None or val < best[0] - 1e-14 * max(1.0, abs(best[0])):
            best = (val, np.asarray(res.x, dtype=np.float64))
    if best is None:
        raise ResponseSurfaceError("optimize_surface: the objective is not finite at any start")
    c = _polish(surface, g, best[1])
    y = surface.value(c)
    gy, G2 = _obj_gradient(g, y), _obj_hessian(g, y)
    Jy = surface.gradient(c)                                    # (k, m)
    H = np.einsum("j,jab->ab", gy, surface.hessians()) + Jy @ G2 @ Jy.T
    at_bound = np.abs(c) > 1.0 - BOUND_TOL
    free = ~at_bound
    cov = np.zeros((k, k))
    if free.any():
        phi = model_matrix(c[None, :])[0]                       # (p,)
        Jphi = model_jacobian(c)                                # (p, k)
        Hff_inv = np.linalg.pinv(H[np.ix_(free, free)])
        cov_b = surface.cov
        for j in range(m):
            Mj = gy[j] * Jphi.T + np.outer(Jy @ G2[:, j], phi)  # (k, p)
            Dj = -Hff_inv @ Mj[free]
            cov[np.ix_(free, free)] += Dj @ cov_b[j] @ Dj.T
    std = np.sqrt(np.maximum(np.diag(cov), 0.0)) if np.all(np.isfinite(cov)) \
        else np.full(k, np.nan)
    dxdc = np.array([f.dphysical_dcoded(c[i]) for i, f in enumerate(surface.factors)])
    pred = surface.predict(c)
    return SurfaceOptimum(c, to_physical(surface.factors, c), float(g(y)), cov, std,
                          std * np.abs(dxdc), tuple(bool(b) for b in at_bound),
                          pred.mean[0], pred.se[0], len(x0s),
                          tuple(f.name for f in surface.factors))


def _polish(surface: ResponseSurface, g: Objective, c: np.ndarray, steps: int = 5) -> np.ndarray:
    """Newton steps on the free coordinates (exact for a quadratic objective), kept only while
    they stay inside the box and do not increase the objective."""
    c = np.clip(c, -1.0, 1.0)
    Hy = surface.hessians()
    f0 = g(surface.value(c))
    for _ in range(steps):
        free = np.abs(c) <= 1.0 - BOUND_TOL
        if not free.any():
            break
        y = surface.value(c)
        gy, G2 = _obj_gradient(g, y), _obj_hessian(g, y)
        Jy = surface.gradient(c)
        grad = Jy @ gy
        H = np.einsum("j,jab->ab", gy, Hy) + Jy @ G2 @ Jy.T
        Hf = H[np.ix_(free, free)]
        try:
            step = np.linalg.solve(Hf, grad[free])
        except np.linalg.LinAlgError:
            break
        trial = c.copy()
        trial[free] -= step
        if np.any(np.abs(trial) > 1.0):
            break
        f1 = g(surface.value(trial))
        if not f1 <= f0:
            break
        moved = float(np.max(np.abs(trial - c)))
        c, f0 = trial, f1
        if moved < 1e-14:
            break
    return c
