r"""Ensemble-calibrated evidence: does a hypothesis improve the fit more than nuisances do?

The omnibus test of the verdict (:mod:`.budget`: the nominal model's whitened RSS per
residual against ``budget.consistency``) spreads a real effect over every cell: a payload of
800 kg or a softer set of mounts moves a few dozen cells by a fraction of their budget, and the
sum over a few hundred cells hides it. The evidence of one hypothesis :math:`h` looks in its
own directions only:

.. math:: T_h = \|r_0\|^2 - \min_{d \in D_h} \|r_d\|^2

the drop in whitened RSS from the nominal model (:math:`r_0`) to the best point of the
hypothesis's screening design :math:`D_h` (:mod:`.screening`; design points only -- they are
the same runs for every bag). For a correct model with exactly Gaussian, unit-variance
whitened residuals and an extension linear in its :math:`k_h` parameters,
:math:`T_h \sim \chi^2_{k_h}`. The whitened residuals of a real world are neither: the road's
band energies scatter with heavy tails, and the budget, estimated from :math:`K` draws, is
itself uncertain. So the null distribution is measured on the ensemble instead.

**Null from the members.** Each member :math:`j` in turn plays the measurement (the
leave-one-out budget of :mod:`.budget`: the others' mean and covariance, Cholesky factor
:math:`L_{-j}`). Its residual of any model :math:`x` is :math:`\rho_x - \rho_j`; against the
others' mean prediction, the centred residual of design point :math:`d` is

.. math:: v_{jd} = (\rho_d - \rho_0) + u_j, \qquad u_j = \bar\rho_{-j} - \rho_j

(:math:`\rho` the log band-energy ratios against the real measurement,
:math:`\rho_d - \rho_0 = L (r_d - r_0)` recovered from the whitened residuals; the member's
nominal residual is :math:`u_j`). Its evidence for :math:`h` is
:math:`T_h^{(j)} = \|L_{-j}^{-1} u_j\|^2 - \min_d \|L_{-j}^{-1} v_{jd}\|^2` -- the same
statistic on a world that holds no effect, through the same design. Their mean sets the
scale

.. math:: c_h = \max\Big(1,\; \frac{1}{K k_h} \sum_j T_h^{(j)}\Big)

(the mean, not the median: with heavy tails the median understates the null, measured in
``docs/budget.md``), and :math:`h` is significant when

.. math:: T_h / c_h > \chi^2_{k_h}(1 - \alpha / m)

with Bonferroni over the :math:`m` hypotheses screened (``selection.alpha``). The
:math:`c_h`-scaled :math:`\chi^2` is Satterthwaite's approximation of a weighted sum of
:math:`\chi^2` terms by a scaled one with the same mean. Using design points in both
:math:`T_h` and :math:`T_h^{(j)}` keeps the two comparable (a fitted optimum is lower than the
design's best and would need the fit repeated on every member).

**Limits.** The null spans what the ensemble's nuisances span; an effect outside them
(a clipped channel, a bushing) can be significant for a hypothesis that only partly mimics
it -- which is why the verdict also requires the fit to leave the misfit within the budget
before naming a cause.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import solve_triangular
from scipy.stats import chi2

from coach_rig_ros.diagnosis.budget import ModelFormBudget
from coach_rig_ros.errors import CoachRigError


class CalibrationError(CoachRigError):
    """Evidence that cannot be computed (message says why)."""


@dataclass(frozen=True)
class Evidence:
    """One hypothesis's calibrated evidence (module docstring).

    Attributes:
        name: the hypothesis.
        k: its parameter count :math:`k_h`.
        statistic: :math:`T_h` (whitened RSS units).
        scale: :math:`c_h`.
        null_mean, null_max: mean and largest :math:`T_h^{(j)}` over the members.
        threshold: :math:`c_h \\chi^2_{k_h}(1 - \\alpha/m)`.
        p_value: :math:`P(\\chi^2_{k_h} > T_h / c_h)`.
        significant: ``p_value < alpha / m``.
    """

    name: str
    k: int
    statistic: float
    scale: float
    null_mean: float
    null_max: float
    threshold: float
    p_value: float
    significant: bool

    def to_dict(self) -> dict[str, Any]:
        return dict(vars(self))


def member_statistics(budget: ModelFormBudget, nominal: np.ndarray,
                      design: Sequence[np.ndarray]) -> np.ndarray:
    """:math:`T_h^{(j)}` ``(K,)`` for whitened residuals ``nominal`` :math:`r_0` ``(n,)`` and
    ``design`` :math:`r_d` (each ``(n,)``) of one hypothesis (module docstring)."""
    if budget.loo_offsets is None or not budget.loo_chols:
        raise CalibrationError("evidence: the budget has no leave-one-out members (needs >= 5 "
                               "members and the ensemble-mean prediction)")
    r0 = np.asarray(nominal, dtype=np.float64)
    shifts = budget.chol @ (np.asarray(design, dtype=np.float64) - r0).T   # (n, P)
    out = np.empty(len(budget.loo_chols))
    for j, (lj, uj) in enumerate(zip(budget.loo_chols, budget.loo_offsets, strict=True)):
        w0 = solve_triangular(lj, uj, lower=True)
        wd = solve_triangular(lj, shifts + uj[:, None], lower=True)
        out[j] = float(w0 @ w0) - float((wd * wd).sum(axis=0).min())
    return out


def calibrated_evidence(budget: ModelFormBudget, nominal: np.ndarray,
                        designs: Sequence[tuple[str, int, Sequence[np.ndarray]]],
                        alpha: float) -> tuple[Evidence, ...]:
    """The :class:`Evidence` of each ``(name, k, design residuals)`` against the whitened
    nominal residuals ``nominal``; Bonferroni over ``len(designs)`` at family-wise ``alpha``."""
    if not 0.0 < alpha < 1.0:
        raise CalibrationError(f"evidence: alpha must be in (0, 1), got {alpha}")
    r0 = np.asarray(nominal, dtype=np.float64)
    rss0 = float(r0 @ r0)
    m = max(len(designs), 1)
    out = []
    for name, k, design in designs:
        if k < 1 or not len(design):
            raise CalibrationError(f"evidence: hypothesis {name!r} needs k >= 1 and design "
                                   f"points (got k={k}, {len(design)} points)")
        stat = rss0 - min(float(np.dot(r, r)) for r in design)
        null = np.clip(member_statistics(budget, r0, design), 0.0, None)
        scale = max(1.0, float(null.mean()) / k)
        p = float(chi2.sf(max(stat, 0.0) / scale, k))
        out.append(Evidence(name, k, stat, scale, float(null.mean()), float(null.max()),
                            scale * float(chi2.isf(alpha / m, k)), p,
                            bool(p < alpha / m and math.isfinite(stat))))
    return tuple(out)


__all__ = ["CalibrationError", "Evidence", "calibrated_evidence", "member_statistics"]
