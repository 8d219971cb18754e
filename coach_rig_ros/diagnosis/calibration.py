r"""Ensemble-calibrated evidence: does a hypothesis improve the fit more than nuisances do?

The omnibus test of the verdict (:mod:`.budget`: the nominal model's whitened RSS per
residual against ``budget.consistency``) spreads a real effect over every cell: a payload of
800 kg or a softer set of mounts moves a few dozen cells by a fraction of their budget, and the
sum over a few hundred cells hides it. The evidence of one hypothesis :math:`h` looks in its
own directions only, with two statistics from its screening design :math:`D_h`
(:mod:`.screening`; design points only -- they are the same runs for every bag):

.. math:: T_h = \max\big(\|r_0\|^2 - \min_{d \in D_h} \|r_d\|^2,\;
          \|P_{J_h} r_0\|^2\big)

the drop in whitened RSS from the nominal model (:math:`r_0`) to the best design point --
what finds a large effect -- and the drop to the optimum of the hypothesis linearised at its
nominal point, :math:`r(c) \approx r_0 + J_h (c - c_0)` (the score statistic; :math:`P_J`
the projection on the columns of :math:`J_h`, the gradient at :math:`c_0` by central
differences over the screening's slope points :math:`c_0 \pm h e_i`,
:func:`~.screening.local_slope`) -- what finds an effect smaller than the design's spacing,
which no design point reaches (a 5-level design of the mounts' stiffness over x 0.2 ... 5 has
its nearest points at x 0.45 and x 2.2). The gradient of the quadratic surfaces through the
design points, used before the slope points, is a secant over that spacing: for a response
that is not quadratic over it (the mounts) it can miss the local direction altogether (a
mounts x 0.7 world: statistic 1.2 against a fitted drop of 65). A hypothesis that is not
nested (its nominal point is not the nominal model) has the first statistic only. For a
correct model with exactly Gaussian, unit-variance whitened residuals and an extension linear
in its :math:`k_h` parameters, the score statistic is :math:`\chi^2_{k_h}`. The whitened
residuals of a real world are neither: the road's band energies scatter with heavy tails,
and the budget, estimated from :math:`K` draws, is itself uncertain. So the null
distribution is measured on the ensemble instead.

**Null from the members.** Each member :math:`j` in turn plays the measurement (the
leave-one-out budget of :mod:`.budget`: the others' mean and covariance, Cholesky factor
:math:`L_{-j}`). Its residual of any model :math:`x` is :math:`\rho_x - \rho_j`; against the
others' mean prediction, the centred residual of design point :math:`d` is

.. math:: v_{jd} = (\rho_d - \rho_0) + u_j, \qquad u_j = \bar\rho_{-j} - \rho_j

(:math:`\rho` the log band-energy ratios against the real measurement,
:math:`\rho_d - \rho_0 = L (r_d - r_0)` recovered from the whitened residuals; the member's
nominal residual is :math:`u_j`, its gradient :math:`L_{-j}^{-1} L J_h`). Its evidence
:math:`T_h^{(j)}` is the same statistic on a world that holds no effect, through the same
design. Their mean sets the scale

.. math:: c_h = \max\Big(1,\; \frac{1}{K k_h} \sum_j T_h^{(j)}\Big)

(the mean, not the median: with heavy tails the median understates the null, measured in
``docs/budget.md``), and :math:`h` is significant when

.. math:: T_h / c_h > \chi^2_{k_h}(1 - \alpha / m)

with Bonferroni over the :math:`m` hypotheses screened (``selection.alpha``). The
:math:`c_h`-scaled :math:`\chi^2` is Satterthwaite's approximation of a weighted sum of
:math:`\chi^2` terms by a scaled one with the same mean. Using the design in both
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
from coach_rig_ros.diagnosis.response_surface import fit_response_surface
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
        null_mean, null_max: mean and largest :math:`T_h^{(j)}` over the members (each
            twice, :math:`\\pm` the mesh bias, when the budget has one).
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


@dataclass(frozen=True, eq=False)   # holds arrays
class Design:
    """One hypothesis's screening as the evidence needs it: ``points`` ``(P, k)`` coded design
    points, their whitened ``residuals`` ``(P, n)``, the nominal coded point ``nominal``
    ``(k,)`` (None: not nested -- the grid statistic only) and the local gradient ``slope``
    ``(n, k)`` at it (:func:`~.screening.local_slope`; None: from the quadratic surfaces)."""

    name: str
    points: np.ndarray
    residuals: np.ndarray
    nominal: np.ndarray | None
    slope: np.ndarray | None = None

    @property
    def k(self) -> int:
        return int(self.points.shape[1])

    def gradient(self) -> np.ndarray | None:
        """:math:`J_h` ``(n, k)`` at the nominal point: the central-difference ``slope`` when
        the screening ran slope points, else the quadratic surfaces' gradient (None: not
        nested, or too few points for the surfaces)."""
        k = self.k
        if self.nominal is None:
            return None
        if self.slope is not None:
            return np.asarray(self.slope, dtype=np.float64)
        if len(self.points) < (k + 1) * (k + 2) // 2:
            return None
        surf = fit_response_surface(self.points, self.residuals)
        return np.asarray(surf.gradient(np.asarray(self.nominal, dtype=np.float64)).T)


def _projected(jac: np.ndarray, r: np.ndarray) -> float:
    r""":math:`\|P_J r\|^2` (rank-revealing: directions with no effect -- singular values
    below 1e-6 whitened units per coded unit, or 1e-8 of the largest -- are dropped)."""
    u, sv, _ = np.linalg.svd(jac, full_matrices=False)
    keep = sv > max(1e-6, sv.max(initial=0.0) * 1e-8)
    return float(np.sum((u[:, keep].T @ r) ** 2)) if keep.any() else 0.0


def _statistic(r0: np.ndarray, design: np.ndarray, jac: np.ndarray | None) -> float:
    grid = float(r0 @ r0) - float((design * design).sum(axis=1).min())
    return grid if jac is None else max(grid, _projected(jac, r0))


def member_statistics(budget: ModelFormBudget, nominal: np.ndarray, design: Design
                      ) -> np.ndarray:
    r""":math:`T_h^{(j)}` of ``design`` for the whitened nominal residuals ``nominal``
    :math:`r_0` (module docstring): ``(K,)``, or ``(2K,)`` with a discretisation-bias
    estimate :math:`b` -- each member then plays the measurement twice, as
    :math:`u_j \pm b`, since the budget models the mesh error as a random
    :math:`\pm b` term a measurement carries and the members (all on the model's mesh) do
    not (two antithetic draws: for the projection statistic their mean is the expectation
    over that term exactly)."""
    if budget.loo_offsets is None or not budget.loo_chols:
        raise CalibrationError("evidence: the budget has no leave-one-out members (needs >= 5 "
                               "members and the ensemble-mean prediction)")
    r0 = np.asarray(nominal, dtype=np.float64)
    shifts = budget.chol @ (design.residuals - r0).T   # (n, P): rho_d - rho_0
    jac = design.gradient()
    jac_rho = None if jac is None else budget.chol @ jac
    signs = (0.0,) if budget.bias is None else (1.0, -1.0)
    bias = np.zeros(r0.size) if budget.bias is None else budget.bias
    out = []
    for lj, uj in zip(budget.loo_chols, budget.loo_offsets, strict=True):
        jj = None if jac_rho is None else solve_triangular(lj, jac_rho, lower=True)
        for sign in signs:
            u = uj + sign * bias
            w0 = solve_triangular(lj, u, lower=True)
            wd = solve_triangular(lj, shifts + u[:, None], lower=True)
            out.append(_statistic(w0, wd.T, jj))
    return np.array(out)


def calibrated_evidence(budget: ModelFormBudget, nominal: np.ndarray,
                        designs: Sequence[Design], alpha: float) -> tuple[Evidence, ...]:
    """The :class:`Evidence` of each design against the whitened nominal residuals
    ``nominal``; Bonferroni over ``len(designs)`` at family-wise ``alpha``."""
    if not 0.0 < alpha < 1.0:
        raise CalibrationError(f"evidence: alpha must be in (0, 1), got {alpha}")
    r0 = np.asarray(nominal, dtype=np.float64)
    m = max(len(designs), 1)
    out = []
    for d in designs:
        k = d.k
        if k < 1 or len(d.points) == 0 or d.residuals.shape != (len(d.points), r0.size):
            raise CalibrationError(f"evidence: hypothesis {d.name!r} needs k >= 1 and "
                                   f"residuals of {r0.size} cells at each design point (got "
                                   f"k={k}, residuals {d.residuals.shape})")
        stat = _statistic(r0, d.residuals, d.gradient())
        null = np.clip(member_statistics(budget, r0, d), 0.0, None)
        scale = max(1.0, float(null.mean()) / k)
        p = float(chi2.sf(max(stat, 0.0) / scale, k))
        out.append(Evidence(d.name, k, stat, scale, float(null.mean()), float(null.max()),
                            scale * float(chi2.isf(alpha / m, k)), p,
                            bool(p < alpha / m and math.isfinite(stat))))
    return tuple(out)


__all__ = ["CalibrationError", "Design", "Evidence", "calibrated_evidence", "member_statistics"]
