r"""Levenberg-Marquardt in coded parameters, finite-difference sensitivities, parallel evaluation.

:func:`levenberg_marquardt` minimises :math:`\|r(c)\|^2` in coded parameters
:math:`c \in [-1, 1]^k` with a forward finite-difference Jacobian (:func:`fd_jacobian`, the
sensitivities); it is the ``lsq`` route of :func:`~.fitting.fit`.

Levenberg-Marquardt step (Marquardt's scaling :math:`D = \operatorname{diag} J^T J`):

.. math:: (J^T J + \lambda D)\,\delta = -J^T r, \qquad c \leftarrow \Pi_{[-1,1]}(c + \delta)

accepted when RSS decreases (:math:`\lambda \leftarrow \lambda/3`), otherwise rejected
(:math:`\lambda \leftarrow 4\lambda`); stop on relative RSS change < ``ftol``, step < ``xtol``
or ``max_iter``, or when the linearised decrease :math:`-(2 g^T\delta + \delta^T J^T J \delta)`
of the next step is below ``ftol`` RSS (no run is spent on a step that cannot help).
Coordinates on a bound whose gradient points outward are frozen for the step. The covariance at
the optimum is the Gauss-Newton one, :func:`gauss_newton_cov`.

**Parallel evaluation.** All evaluations of a step -- the :math:`k` Jacobian columns, or the
:math:`N` design runs -- go through ``map_fn(fn, points)`` (default builtin ``map``) in a
fixed order, and results are consumed in that order, so a worker pool
(``ThreadPoolExecutor.map``, a DDS pool of simulator nodes) gives results identical to serial.
The function handed to ``map_fn`` is an in-process closure: a DDS pool plugs in as a map that
calls it concurrently (e.g. one thread per free worker), with an
:data:`~.hypothesis.Evaluator` that sends each parameter set to a worker and blocks for its
residuals. Points already evaluated are memoised (exact coded match) and not sent again.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from coach_rig_ros.diagnosis.sensitivity.config import LSQConfig, SensitivityError
from coach_rig_ros.structure.threads import blas_threads

MapFn = Callable[[Callable[[Any], Any], Iterable[Any]], Iterable[Any]]
"""``map``-like: applies a function to every item, yields results in item order."""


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
