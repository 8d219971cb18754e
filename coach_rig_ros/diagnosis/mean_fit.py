r"""The named cause's parameters fitted to the extended model's ensemble-mean prediction.

With the model-form budget the prediction of a model is the **mean over the nuisance draws**
(:mod:`.budget`): a correct model's residual :math:`\bar\rho(c) = \frac1K \sum_j \rho_j(c)`
(:math:`\rho_j` the log band-energy ratios of draw :math:`j` run with the extension at coded
parameters :math:`c`) scatters as :math:`\Sigma = L L^T`. The screening and the fits cannot
afford :math:`K` runs per evaluation, so they use the control variate of :mod:`.budget`: the
nominal draw alone, shifted by the *nominal* model's offset, :math:`\rho_0(c) - o`, which is
:math:`\bar\rho(c)` only if the extension moves every draw's log band energies by the same
amount. It does not: a worn damper lets a wheel hop on one draw's washboard and not on
another's, and the draws' mean shift differs from the nominal draw's. On the realistic suite's
30 s worn-damper bag (rebound 0.5, compression 0.7) the single-draw fit stopped at rebound 0.63
(whitened RSS 225); the ensemble mean there leaves 146 and at the truth 133 -- the fit was
biased by the control variate, by 2.5 of its interval's standard deviations. The stiff-tyre
bag (2.5) fitted 1.98; the ensemble mean is lowest near 2.3.

So the named cause's parameters are refined on :math:`\bar\rho` itself (:func:`mean_fit`):
Gauss-Newton steps

.. math:: \bar J \delta = -L^{-1} \bar\rho(c), \qquad \bar J = \partial L^{-1}\bar\rho /
          \partial c, \qquad c \leftarrow \Pi_{[-1,1]}(c + \delta)

from the single-draw fit, with :math:`|\delta|_\infty` at most ``trust`` and a step kept only
when it lowers the RSS. :math:`\bar J` is a forward difference of ``step`` coded units: every
evaluation runs the *same* :math:`K` draws (common random numbers), so :math:`\bar\rho(c)` is
smooth in :math:`c` where a single draw's events make :math:`\rho_0` rugged; after the last
kept step it is carried to the new point by Broyden's rank-one update,
:math:`\bar J \leftarrow \bar J + (\Delta r - \bar J s) s^T / s^T s`. The interval of
:mod:`.intervals` is then taken with :math:`\bar J` and the draws at the refined point (the
extended model's own budget, which the refinement has already run).

Cost: :math:`K (k + 1)` runs per step for :math:`k` parameters (the draws at the start are the
own budget's, which the intervals need anyway).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.diagnosis.sensitivity import fd_jacobian


@dataclass(frozen=True)
class MeanFitConfig(ConfigModel):
    """``mean_fit`` of ``config/diagnosis.yaml``: Gauss-Newton ``steps`` on the ensemble
    mean (0: the single-draw fit is reported), forward-difference ``step`` and ``trust``
    (largest step, infinity norm) in coded units; stop when a kept step is below ``xtol``."""

    steps: int = 2
    step: float = 0.1
    trust: float = 0.5
    xtol: float = 0.02

    def validate(self) -> None:
        if self.steps < 0:
            raise ValueError(f"mean_fit.steps must be >= 0, got {self.steps}")
        if not 0.0 < self.step < 0.5:
            raise ValueError(f"mean_fit.step must be in (0, 0.5), got {self.step}")
        if not self.trust > 0.0:
            raise ValueError(f"mean_fit.trust must be > 0, got {self.trust}")
        if not self.xtol >= 0.0:
            raise ValueError(f"mean_fit.xtol must be >= 0, got {self.xtol}")


MeanEvaluation = tuple[np.ndarray, Any]
"""One evaluation: the whitened mean residual :math:`L^{-1}\\bar\\rho(c)` ``(n,)`` and what
the caller wants kept of it (e.g. the draws' residuals)."""


@dataclass(frozen=True, eq=False)
class MeanFitResult:
    """Result of :func:`mean_fit` (coded units).

    Attributes:
        coded: ``(k,)`` refined parameters; residuals: ``(n,)`` whitened mean residual there;
        rss: its sum of squares; jacobian: ``(n, k)`` :math:`\\bar J` there; kept: the
        evaluation's extra at ``coded``; start_rss: the mean residual's RSS at the start;
        steps: Gauss-Newton steps kept; evaluations: points evaluated (each one ensemble);
        message: why it stopped; path: ``(coded, rss)`` of every kept point.
    """

    coded: np.ndarray
    residuals: np.ndarray
    rss: float
    jacobian: np.ndarray
    kept: Any
    start_rss: float
    steps: int
    evaluations: int
    message: str
    path: tuple[tuple[tuple[float, ...], float], ...] = field(default=())


def mean_fit(evaluate: Callable[[np.ndarray], MeanEvaluation], c0: np.ndarray,
             config: MeanFitConfig | None = None,
             start: MeanEvaluation | None = None) -> MeanFitResult:
    """Gauss-Newton on the ensemble-mean residual from ``c0`` (module docstring).

    Args:
        evaluate: coded parameters -> (whitened mean residual, extra).
        c0: ``(k,)`` coded start (clipped into the box).
        start: ``evaluate(c0)`` when the caller already has it.
    """
    cfg = config or MeanFitConfig()
    c = np.clip(np.asarray(c0, dtype=np.float64).ravel(), -1.0, 1.0)
    count = 0

    def ev(p: np.ndarray) -> MeanEvaluation:
        nonlocal count
        count += 1
        r, extra = evaluate(p)
        return np.asarray(r, dtype=np.float64), extra

    r, kept = (np.asarray(start[0], np.float64), start[1]) if start is not None else ev(c)
    rss0 = rss = float(r @ r)
    path = [(tuple(map(float, c)), rss)]

    def residual(p: np.ndarray) -> np.ndarray:
        return ev(p)[0]

    J = fd_jacobian(residual, c, r, cfg.step)
    message, kept_steps = "no step asked (steps 0)", 0
    for _ in range(cfg.steps):
        delta = np.linalg.lstsq(J, -r, rcond=None)[0]
        size = float(np.max(np.abs(delta))) if delta.size else 0.0
        if size > cfg.trust:
            delta *= cfg.trust / size
        trial = np.clip(c + delta, -1.0, 1.0)
        s = trial - c
        if not np.any(s):
            message = "zero step (at the box's edge or the mean's minimum)"
            break
        r_t, extra_t = ev(trial)
        rss_t = float(r_t @ r_t)
        if not rss_t < rss:
            message = f"no decrease ({rss_t:.4g} >= {rss:.4g})"
            break
        J = J + np.outer(r_t - r - J @ s, s) / float(s @ s)
        c, r, kept, rss = trial, r_t, extra_t, rss_t
        kept_steps += 1
        path.append((tuple(map(float, c)), rss))
        if float(np.max(np.abs(s))) < cfg.xtol:
            message = f"step < xtol={cfg.xtol:g}"
            break
        if kept_steps < cfg.steps:
            J = fd_jacobian(residual, c, r, cfg.step)
        message = f"{kept_steps} step(s) kept"
    return MeanFitResult(c, r, rss, J, kept, rss0, kept_steps, count, message, tuple(path))


__all__ = ["MeanEvaluation", "MeanFitConfig", "MeanFitResult", "mean_fit"]
