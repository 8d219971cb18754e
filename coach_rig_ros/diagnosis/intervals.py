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

**Limits.** First order in the parameters: where the response is strongly curved over the
interval the interval is as wide as the local slope says. The ladder route (an integer mode
count) has no Jacobian and keeps its profile-curvature variance.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_triangular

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


def physical_std(cov_coded: np.ndarray, dxdc: np.ndarray) -> np.ndarray:
    """Physical standard deviations from a coded covariance (the coding's chain rule, first
    order; nan where the covariance is not finite)."""
    cov = np.asarray(cov_coded, dtype=np.float64)
    if not np.all(np.isfinite(cov)):
        return np.full(len(dxdc), np.nan)
    return np.sqrt(np.maximum(np.diag(cov), 0.0)) * np.abs(np.asarray(dxdc, np.float64))


__all__ = ["IntervalError", "physical_std", "sandwich_covariance"]
