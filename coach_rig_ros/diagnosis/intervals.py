r"""Parameter intervals that include the model-form scatter of the extended model.

A fit (:mod:`.sensitivity`) minimises the whitened RSS of :math:`r(c) = L^{-1}(\rho(c) - o)`,
whitened with the nominal model's budget :math:`\Sigma = L L^T` (:mod:`.budget`; :math:`c`
the coded parameters, :math:`\rho` the log band-energy ratios). Its Gauss-Newton covariance
:math:`s^2 (J^T J)^{-1}` is right when the correct extended model's residual scatters as
:math:`\Sigma` -- the *nominal* model's scatter under the nuisances. It does not where the
extension changes how the coach answers the nuisances: a joint 60 % softer moves a mode into
a band where it scatters with the road; and the parameter itself is subject to the truth's
manufacturing scatter (a region's stiffness +-8 %), which the nominal ensemble shows only
at the nominal model's sensitivity to it, far smaller than the extended model's. On the
realistic suite's rear-overhang case the first-order interval was 0.351 +- 0.002 for a
truth of 0.4.

The interval here is the covariance of the estimator actually used -- least squares in the
nominal whitening -- under the **extended model's own scatter** :math:`\Sigma_\theta = L_\theta
L_\theta^T` (the ensemble's nuisance draws re-run with the fitted extension,
:func:`~.pipeline.fitted_budget`, with the extended model's own discretisation bias
:math:`b_\theta b_\theta^T` in place of the nominal model's -- one run of the extension on the
finer mesh, :func:`~.pipeline.fitted_bias`: a stiffer mount or a softer joint leans on the
body's local stiffness, which the mesh sets, more than the nominal coach does), to first
order in the parameters (a sandwich covariance):

.. math:: \hat c - c \approx A L^{-1} e, \qquad A = (J^T J)^{-1} J^T, \qquad
          e \sim (0, \Sigma_\theta)

.. math:: \operatorname{Cov} \hat c = s_\theta^2\, A\, (L^{-1} L_\theta)(L^{-1} L_\theta)^T
          A^T, \qquad s_\theta^2 = \max\big(1,\ \mathrm{RSS}_\theta / (n - k)\big)

with :math:`J` the fit's Jacobian in the nominal whitening and :math:`\mathrm{RSS}_\theta` the
fit's residual whitened by the extended model's budget (the one the verdict judges it by,
with the nominal model's mesh bias; a misfit beyond the extended model's own scatter widens
the interval, a small one does not narrow it below what the scatter says).
With :math:`\Sigma_\theta = \Sigma` and :math:`s_\theta = 1` it is the Gauss-Newton
covariance. It is the linearised form of refitting over the nuisance draws: each draw's
deviation, propagated through :math:`A`, is one refit's displacement, and their covariance
is the budget's factor-model estimate rather than the raw scatter of :math:`K` refits.

**The members' own scatter as a check.** The factor model is an estimate from :math:`K`
draws with a few common factors and, with ``budget.grouped``, common levels per quantity and
band; a direction it does not carry is understated in :math:`\Sigma_\theta` -- and the
parameter's own direction is the one that matters. A payload of 1200 kg on the realistic world's
30 s bag (its body's trim and equipment masses scattered by 5 %, the weighed total by 2.5 %)
fitted 919 +- 28 kg: the factor model's interval missed by ten of its standard deviations.
So the raw scatter of the members is propagated too: each member's deviation :math:`d_j`
(:math:`\rho_j - \bar\rho` of the extended model over the draws) moves the estimate by
:math:`\Delta_j = A L^{-1} d_j`, and their sample variance per parameter

.. math:: v_i = \frac{1}{K-1} \sum_j \Delta_{ij}^2

is compared with the factor model's :math:`f_i = (A L^{-1} \Sigma_\theta L^{-T} A^T)_{ii}`.
Where the factor model holds, :math:`(K-1) v_i / f_i` is at most a :math:`\chi^2_{K-1}`
variable (:math:`f_i` also holds the estimation noise the members' deviations lack); where it
exceeds its ``1 - MEMBER_CHECK_ALPHA`` quantile the factor model understates that parameter's
scatter, and the variance is the members' instead,
:math:`s_\theta^2\,(v_i (1 + 1/K) + n_i)` (:math:`n_i` the estimation noise's share, the
:math:`1/K` the uncertainty of the members' mean as the prediction). Where the factor model
holds this changes an interval in about one parameter of twenty, by chance. On the payload
bag above it fires and widens the interval to 919 +- 76 kg (95 %), still short of the truth: the
members themselves scatter by only 39 kg along the payload's direction, so the rest of that
miss is something the ensemble does not draw.

**Limits.** First order in the parameters: where the response is strongly curved over the
interval the interval is as wide as the local slope says. The ladder route (an integer mode
count) has no Jacobian and keeps its profile-curvature variance.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_triangular
from scipy.stats import chi2

from coach_rig_ros.diagnosis.budget import ModelFormBudget
from coach_rig_ros.errors import CoachRigError


class IntervalError(CoachRigError):
    """An interval that cannot be computed (message says why)."""


def sandwich_covariance(jacobian: np.ndarray, nominal: ModelFormBudget,
                        own: ModelFormBudget, own_rss: float) -> np.ndarray:
    r""":math:`\operatorname{Cov} \hat c` ``(k, k)`` in coded units (module docstring):
    ``jacobian`` ``(n, k)`` the fit's :math:`J` in the ``nominal`` budget's whitening,
    ``own`` the extended model's budget on the same cells, ``own_rss`` the fit's RSS
    whitened by it."""
    J = np.asarray(jacobian, dtype=np.float64)
    n = len(nominal.labels)
    if J.ndim != 2 or J.shape[0] != n or own.chol.shape != nominal.chol.shape:
        raise IntervalError(f"interval: Jacobian {J.shape} and budgets "
                            f"{nominal.chol.shape} / {own.chol.shape} do not match {n} cells")
    k = J.shape[1]
    if n <= k or not np.all(np.isfinite(J)):
        return np.full((k, k), np.nan)
    P = np.linalg.pinv(J) @ solve_triangular(nominal.chol, own.chol, lower=True)
    return max(1.0, float(own_rss) / (n - k)) * (P @ P.T)


MEMBER_CHECK_ALPHA = 0.05
"""Level of the check of the factor model's parameter variance against the members' raw
scatter (module docstring)."""
MIN_MEMBERS = 5
"""Fewer members than this: no raw-scatter check (their variance is too uncertain)."""


def interval_variance(jacobian: np.ndarray, nominal: ModelFormBudget, own: ModelFormBudget,
                      own_rss: float) -> tuple[np.ndarray, np.ndarray]:
    r"""``(k,)`` coded variances of the fitted parameters and ``(k,)`` where the members' raw
    scatter set them (module docstring): the sandwich covariance's diagonal, or, where the
    factor model understates the members' scatter along a parameter, the members' variance."""
    cov = sandwich_covariance(jacobian, nominal, own, own_rss)
    var = np.diag(cov).copy()
    K, k = own.members, len(var)
    n = len(nominal.labels)
    if K < MIN_MEMBERS or not np.all(np.isfinite(var)):
        return var, np.zeros(k, dtype=bool)
    A = np.linalg.pinv(np.asarray(jacobian, dtype=np.float64))
    s2 = max(1.0, float(own_rss) / (n - k))
    members = A @ solve_triangular(nominal.chol, own.deviations.T, lower=True)   # (k, K)
    v = np.sum(members ** 2, axis=1) / (K - 1)
    noise = A @ solve_triangular(nominal.chol, np.diag(np.sqrt(own.noise_var)), lower=True)
    n_i = np.sum(noise ** 2, axis=1)
    understated = (K - 1) * v > chi2.ppf(1.0 - MEMBER_CHECK_ALPHA, K - 1) * (var / s2)
    var[understated] = (s2 * (v * (1.0 + 1.0 / K) + n_i))[understated]
    return var, understated


def physical_std(cov_coded: np.ndarray, dxdc: np.ndarray) -> np.ndarray:
    """Physical standard deviations from a coded covariance (the coding's chain rule, first
    order; nan where the covariance is not finite)."""
    cov = np.asarray(cov_coded, dtype=np.float64)
    if not np.all(np.isfinite(cov)):
        return np.full(len(dxdc), np.nan)
    return np.sqrt(np.maximum(np.diag(cov), 0.0)) * np.abs(np.asarray(dxdc, np.float64))


__all__ = ["MEMBER_CHECK_ALPHA", "IntervalError", "interval_variance", "physical_std",
           "sandwich_covariance"]
