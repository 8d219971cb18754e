r"""The model-form error budget: how far the model's own band energies scatter under nuisances.

A measurement is not the model's output plus a cause: its road is another realisation of the
road's spectra, its speed differs a little, every part of the coach is within a production
tolerance of its drawing, its sensors sit a little off. Weighing residuals by the transducer
noise alone calls any of these a significant model error. This module estimates how much the
nominal model's log band energies :math:`\ln E_{cb}` move under the nuisances the user cannot
control, and turns it into the residual covariance the fits, the selection, the significance
guard and the lack-of-fit test use.

**Ensemble.** The nominal model is simulated over :math:`K` nuisance draws
(:func:`coach_rig_ros.synth.world.draw_world` with the diagnosis's own tolerances,
``budget.world`` of ``config/diagnosis.yaml``: road realisations consistent with the track
description, obstacle tolerances, speed, manufacturing scatter, sensor installation; never the
synthesizer's truth file) and correlated against the measured bag. Their residuals on the
nominal run's cells differ from each other only through the simulated side, so the
deviations :math:`d_k = \rho_k - \bar\rho` are draws of the model's nuisance scatter
(:math:`\bar\rho` the ensemble mean). The draws do not depend on the measured bag (only the
mask does), so they are shared and cached across diagnoses of the same test.

**Prediction and covariance.** The nominal run is one draw (the VPG road as modelled), the
measurement another. Predicting with the nominal run alone, a correct model's residual
:math:`\rho = \ln E_{sim} - \ln E_{meas}` carries the scatter twice. With ``centre`` (the
default) the prediction is the **ensemble mean** instead: every residual -- the nominal
model's and every extension's -- is taken relative to :math:`\bar\rho`, i.e. shifted by the
nominal draw's own deviation :math:`o = \rho_{nominal} - \bar\rho` (a control variate: an
extension changes the log band energies by nearly the same amount on every road draw, so the
nominal run's draw-specific part cancels to first order). The mean of :math:`K` draws scatters
by :math:`S/K`, so

.. math:: \Sigma = \operatorname{diag}(1/w) + \kappa\,\hat S, \qquad
          \kappa = 1 + 1/K \;(\text{centred}), \quad \kappa = 2 \;(\text{nominal draw})

with :math:`1/w = 2/(B T)` the estimation variance of a log band-energy ratio (the noise-only
weights of :mod:`.discrepancy`) and :math:`\hat S` the ensemble's covariance as an approximate
factor model (:func:`factor_covariance`): with :math:`K \ll n` cells the sample covariance is
singular and its off-diagonal terms noisy, but a road realisation moves whole bands together (a
few strong common factors, which the estimate keeps) on top of each cell's own scatter (kept as
a diagonal). The centring also removes what every nuisance draw shares and the nominal run
lacks (the DAQ's anti-alias filter, the mean effect of the sensors' misalignment).

**Group structure.** A road realisation or a speed change alters the excitation in a band, so
every channel of a quantity responds in that band together: the deviations have a common
level per group :math:`g` (quantity x band) that a factor model of :math:`K \ll n` draws finds
only when it is strong enough to clear the random-matrix edge. With ``grouped`` (the default)
the deviations are split into the group means :math:`m_{kg}` and the within-group remainders
:math:`e_{kc} = d_{kc} - m_{k,g(c)}`, and each part gets its own factor model,

.. math:: \hat S = U \hat S_m U^T + \hat S_e

(:func:`grouped_covariance`; :math:`U` the cell-to-group indicator; the cross-covariance of
the two parts is neglected). A measurement whose road is rougher in one band than every draw
then costs about one degree of freedom per group, not one per cell. The band energies of a
few hundred metres of road scatter with heavy tails (on the small coach's 30 s records, one
road realisation in twenty put the 3-8 Hz acceleration energies 0.92 log units below the
nominal road's, the other nineteen -0.55 to +0.13), so the ensemble has 16 members: the
figures that chose the estimator and the size are in ``docs/budget.md``.

Residuals are whitened, :math:`r = L^{-1}(\rho - o)` with :math:`\Sigma = L L^T`, so a
correct model's whitened residuals are roughly unit-variance and independent -- the premise
of the AICc selection, the F-test and the lack-of-fit threshold (:mod:`.selection`), now with
the model-form scatter in it. This is the discrepancy term of a Bayesian calibration
(Kennedy and O'Hagan 2001) estimated from the model's own response to the nuisances, not
fitted.

**Discretisation bias.** The model's mesh and mode truncation are a fixed error, not a draw, so
the ensemble (which simulates the model) does not contain it. One run of the nominal model on a
finer mesh (element length x ``refinement[0]``, kept modes x ``refinement[1]``) estimates it:
:math:`b = \rho_{fine} - \rho_{nominal}`, added to the covariance as the rank-one term
:math:`b b^T` -- the direction the mesh error points in, at the size one refinement step
shows, extrapolated to the converged mesh by Richardson's rule for a second-order
discretisation: the step from :math:`h` to :math:`r h` removes :math:`1 - r^2` of the error, so
the estimate is :math:`b = (\rho_{fine} - \rho_{nominal}) / (1 - r^2)` with :math:`r` the
element-length factor (the order of beam/shell frequencies in the mesh size; mode truncation is
not extrapolated).

**Self-check.** Whether the estimate makes a correct model's whitened RSS per cell about 1
is checked on the ensemble itself, by leave-one-out: each member in turn plays the measurement
and the budget of the other :math:`K - 1` (same estimator, :math:`\kappa = 1 + 1/(K-1)`)
whitens its residual against their mean, :math:`\bar\rho_{-j} - \rho_j`. The median and the
largest of these :math:`K` values of RSS/n are reported (``loo_rss_per_cell``): they are the
null distribution of the verdict's consistency statistic for what the ensemble spans (slightly
pessimistic, from one member fewer), so a ``consistency`` threshold below their largest value
would call the model's own draws inconsistent.

**What it does not hold**: effects the world's nuisances do not name -- which is what the
verdict's ``unexplained`` is for.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import solve_triangular

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.synth.world import WorldConfig


class BudgetError(CoachRigError):
    """An ensemble that cannot make a budget (message says why)."""


@dataclass(frozen=True)
class BudgetConfig(ConfigModel):
    r"""``budget`` of ``config/diagnosis.yaml``: ensemble ``members`` (0: noise-only weights,
    the closed world); ``centre``: predict with the ensemble mean (:math:`\kappa = 1 + 1/K`)
    rather than the nominal run alone (:math:`\kappa = 2`); the nuisance tolerances
    ``world`` the ensemble draws from (:class:`~coach_rig_ros.synth.world.WorldConfig`; its
    ``body`` factors are not used: the ensemble simulates the model's own mesh);
    ``consistency``: the whitened RSS per degree of freedom up to which a model is within the
    budget (a correct model's is about 1; the eight no-effect bags of the realistic suite
    on 30 s records of the small coach gave 0.65-1.44 with 16 grouped members);
    ``ambiguity_delta``: criterion difference below which two
    hypotheses that both explain the data within the budget are called equally good
    (Burnham and Anderson's 2 AICc units); ``refinement``: element-length and mode-count
    factors of the one finer-mesh run that estimates the discretisation bias ((1, 1): none);
    ``grouped``: the covariance with a common level per quantity and band (module docstring)
    rather than the factor model of the cells alone."""

    members: int = 16
    centre: bool = True
    consistency: float = 1.5
    ambiguity_delta: float = 2.0
    refinement: tuple[float, float] = (0.75, 1.4)
    grouped: bool = True
    world: WorldConfig = field(default_factory=WorldConfig)

    def validate(self) -> None:
        if self.members < 0 or self.members == 1:
            raise ValueError(f"budget.members must be 0 (off) or >= 2, got {self.members}")
        if not self.consistency >= 1.0:
            raise ValueError(f"budget.consistency must be >= 1, got {self.consistency}")
        el, md = self.refinement
        if not (0 < el <= 1 and md >= 1):
            raise ValueError(f"budget.refinement must be (element factor in (0, 1], mode "
                             f"factor >= 1), got {self.refinement}")
        if not self.ambiguity_delta >= 0.0:
            raise ValueError(f"budget.ambiguity_delta must be >= 0, got "
                             f"{self.ambiguity_delta}")
        if self.world.fidelity != "realistic":
            raise ValueError("budget.world.fidelity must be 'realistic' (members: 0 for none)")


def factor_covariance(deviations: np.ndarray) -> tuple[np.ndarray, int]:
    r"""The approximate-factor-model estimate of the covariance of ``deviations`` ``(K, n)``
    (rows: centred draws) and its number of factors :math:`r`.

    The sample correlation matrix :math:`R` of :math:`K \ll n` draws has rank :math:`K - 1`;
    its eigenvalues above the Marchenko-Pastur edge :math:`(1 + \sqrt{n/(K-1)})^2` (what pure
    noise of :math:`n` independent cells reaches with :math:`K - 1` degrees of freedom) are
    common factors -- a rougher road realisation, another speed lift whole bands together --
    and are kept; the rest is idiosyncratic and kept only as the diagonal:

    .. math:: \hat S = D^{1/2} \big(V_r \Lambda_r V_r^T + \operatorname{diag}(1 - \sum_{l \le r}
              \lambda_l v_{il}^2)\big) D^{1/2}

    (:math:`D` the sample variances; POET after Fan, Liao and Mincheva 2013, with the factor
    count from the random-matrix edge). The idiosyncratic variances are estimated from
    :math:`K - 1` degrees of freedom, and whitening divides by them: since
    :math:`E[1/\hat\sigma^2] = \frac{K-1}{K-3}\,\sigma^{-2}` for a
    :math:`\chi^2_{K-1}` estimate, they are scaled by :math:`(K-1)/(K-3)` so that a correct
    model's whitened squares stay unbiased. Unlike shrinking the whole sample covariance towards
    its diagonal, the common factors keep their full variance and the directions the ensemble
    did not span keep the idiosyncratic variance of each cell."""
    k, n = deviations.shape
    var = (deviations ** 2).sum(axis=0) / max(k - 1, 1)
    sd = np.sqrt(var)
    ok = sd > 0
    x = np.zeros_like(deviations)
    x[:, ok] = deviations[:, ok] / sd[ok]
    corr = x.T @ x / max(k - 1, 1)
    lam, vec = np.linalg.eigh(corr)
    edge = (1.0 + math.sqrt(n / max(k - 1, 1))) ** 2
    keep = lam > edge
    r = int(keep.sum())
    low = (vec[:, keep] * lam[keep]) @ vec[:, keep].T
    idio = np.clip(1.0 - np.diag(low), 0.0, None) * ok
    if k > 3:   # 1/variance from K - 1 degrees of freedom is biased by (K - 1)/(K - 3)
        idio *= (k - 1) / (k - 3)
    s = sd[:, None] * (low + np.diag(idio)) * sd[None, :]
    return s, r


def grouped_covariance(deviations: np.ndarray, groups: np.ndarray) -> tuple[np.ndarray, int]:
    r"""The covariance of ``deviations`` ``(K, n)`` with a common level per group (``groups``
    ``(n,)``: each cell's group label): :math:`U \hat S_m U^T + \hat S_e`, with
    :math:`\hat S_m` the :func:`factor_covariance` of the group means ``(K, G)`` and
    :math:`\hat S_e` that of the within-group remainders (module docstring). Returns it and
    the number of factors found in both parts."""
    if np.shape(groups) != (deviations.shape[1],):
        raise BudgetError(f"budget: {np.shape(groups)} group labels for "
                          f"{deviations.shape[1]} cells")
    _, idx = np.unique(np.asarray(groups), return_inverse=True)
    u = np.zeros((deviations.shape[1], int(idx.max()) + 1))
    u[np.arange(idx.size), idx] = 1.0
    means = deviations @ u / u.sum(axis=0)
    s_m, r_m = factor_covariance(means)
    s_e, r_e = factor_covariance(deviations - means @ u.T)
    return u @ s_m @ u.T + s_e, r_m + r_e


@dataclass(frozen=True, eq=False)
class ModelFormBudget:
    """The budget of one measured bag's residual cells (module docstring).

    Attributes:
        labels: ``(channel, band label)`` of each cell, in residual order.
        noise_var: ``(n,)`` estimation variance :math:`1/w` per cell.
        deviations: ``(K, n)`` ensemble deviations :math:`\\rho_k - \\bar\\rho`.
        bias: ``(n,)`` the discretisation-bias estimate :math:`b` (None: not estimated).
        offset: ``(n,)`` the nominal draw's deviation :math:`o` from the ensemble mean
            (None: the nominal run is the prediction).
        loo: ``(K,)`` the leave-one-out self-check, whitened RSS/n of each member against the
            budget of the others (module docstring; None: fewer than 5 members, or the
            nominal run is the prediction).
        inflation: :math:`\\kappa`.
        factors: common factors :math:`r` of :func:`factor_covariance` (of both parts with
            groups, :func:`grouped_covariance`).
        groups: the number of cell groups with a common level (None: not grouped).
        chol: the lower Cholesky factor :math:`L` of :math:`\\Sigma`.
        loo_chols: per member :math:`j` the Cholesky factor :math:`L_{-j}` of the others'
            budget (empty without ``loo``).
        loo_offsets: ``(K, n)`` per member the others' mean minus its own residual,
            :math:`\\bar\\rho_{-j} - \\rho_j` (its nominal residual when it plays the
            measurement; :mod:`.calibration`).
    """

    labels: tuple[tuple[str, str], ...]
    noise_var: np.ndarray
    deviations: np.ndarray
    inflation: float
    factors: int
    chol: np.ndarray
    bias: np.ndarray | None = None

    offset: np.ndarray | None = None
    loo: np.ndarray | None = None
    groups: int | None = None
    loo_chols: tuple[np.ndarray, ...] = ()
    loo_offsets: np.ndarray | None = None

    @property
    def members(self) -> int:
        return int(self.deviations.shape[0])

    def centred(self, log_ratio: np.ndarray) -> np.ndarray:
        """:math:`\\rho - o`: the residual against the ensemble-mean prediction (``rho``
        itself without centring)."""
        rho = np.asarray(log_ratio, float)
        return rho if self.offset is None else rho - self.offset

    @property
    def model_std(self) -> np.ndarray:
        """Per cell the model-form standard deviation :math:`\\sqrt{\\kappa S_{ii}}` of
        :math:`\\rho` (log units)."""
        k = max(self.members - 1, 1)
        return np.sqrt(self.inflation * (self.deviations ** 2).sum(axis=0) / k)

    def covariance(self) -> np.ndarray:
        return self.chol @ self.chol.T

    def with_bias(self, bias: np.ndarray) -> ModelFormBudget:
        r"""The same budget with another discretisation-bias estimate :math:`b'`: covariance
        :math:`\Sigma - b b^T + b' b'^T` (e.g. the mesh error of an extended model at its
        fitted parameters instead of the nominal model's; :mod:`.intervals`)."""
        b = np.asarray(bias, dtype=np.float64)
        if b.shape != self.noise_var.shape or not np.all(np.isfinite(b)):
            raise BudgetError(f"budget: the bias estimate has shape {b.shape} for "
                              f"{len(self.labels)} cells or is not finite")
        sigma = self.covariance() + np.outer(b, b)
        if self.bias is not None:
            sigma -= np.outer(self.bias, self.bias)
        chol = _cholesky(np.zeros(len(b)), sigma, None)
        return dataclasses.replace(self, chol=chol, bias=b, loo_chols=(), loo_offsets=None,
                                   loo=None)

    def whiten(self, log_ratio: np.ndarray) -> np.ndarray:
        """:math:`L^{-1}(\\rho - o)` (forward substitution)."""
        return solve_triangular(self.chol, self.centred(log_ratio), lower=True)

    def to_dict(self) -> dict[str, object]:
        std = self.model_std
        return {"members": self.members, "inflation": self.inflation,
                "centred": self.offset is not None,
                "loo_rss_per_cell": (None if self.loo is None else
                                     [float(np.median(self.loo)), float(self.loo.max())]),
                "factors": self.factors, "groups": self.groups,
                "bias_rms": (None if self.bias is None
                             else float(np.sqrt(np.mean(self.bias ** 2)))),
                "median_model_std": float(np.median(std)),
                "median_noise_std": float(np.median(np.sqrt(self.noise_var)))}


def build_budget(labels: Sequence[tuple[str, str]], noise_var: np.ndarray,
                 ensemble_log_ratios: np.ndarray, inflation: float | None = None,
                 bias: np.ndarray | None = None, nominal: np.ndarray | None = None,
                 groups: Sequence[object] | None = None) -> ModelFormBudget:
    """The budget from the ensemble's log ratios ``(K, n)`` on the cells ``labels``, the
    optional discretisation-bias estimate ``bias`` ``(n,)`` and, to predict with the
    ensemble mean, the nominal run's log ratios ``nominal`` ``(n,)`` (module docstring).
    ``inflation``: :math:`\\kappa` (default ``1 + 1/K`` with ``nominal``, else 2);
    ``groups``: each cell's group label for :func:`grouped_covariance` (None: the factor
    model of the cells alone)."""
    rho = np.asarray(ensemble_log_ratios, dtype=np.float64)
    nv = np.asarray(noise_var, dtype=np.float64)
    if rho.ndim != 2 or rho.shape[1] != len(labels) or nv.shape != (len(labels),):
        raise BudgetError(f"budget: ensemble {rho.shape} and noise {nv.shape} do not match "
                          f"{len(labels)} cells")
    if rho.shape[0] < 2:
        raise BudgetError(f"budget: {rho.shape[0]} ensemble member(s); at least 2 are needed")
    if not np.all(np.isfinite(rho)):
        bad = [labels[j] for j in np.where(~np.all(np.isfinite(rho), axis=0))[0][:5]]
        raise BudgetError(f"budget: ensemble residuals not finite at cells {bad}")
    k = rho.shape[0]
    if inflation is None:
        inflation = 1.0 + 1.0 / k if nominal is not None else 2.0
    if not (math.isfinite(inflation) and inflation >= 0):
        raise BudgetError(f"budget: inflation must be >= 0, got {inflation}")
    offset = None
    if nominal is not None:
        offset = np.asarray(nominal, dtype=np.float64) - rho.mean(axis=0)
        if offset.shape != nv.shape or not np.all(np.isfinite(offset)):
            raise BudgetError(f"budget: the nominal residuals have shape {offset.shape} for "
                              f"{len(labels)} cells or are not finite")

    def covariance(deviations: np.ndarray) -> tuple[np.ndarray, int]:
        return (factor_covariance(deviations) if groups is None
                else grouped_covariance(deviations, np.asarray(groups)))

    dev = rho - rho.mean(axis=0)
    s, r = covariance(dev)
    b = None
    if bias is not None:
        b = np.asarray(bias, dtype=np.float64)
        if b.shape != nv.shape or not np.all(np.isfinite(b)):
            raise BudgetError(f"budget: the bias estimate has shape {b.shape} for "
                              f"{len(labels)} cells or is not finite")
    chol = _cholesky(nv, inflation * s, b)
    loo = loo_offsets = None
    loo_chols: list[np.ndarray] = []
    if k >= 5 and nominal is not None:   # each member against the others' budget (docstring)
        kappa = 1.0 + 1.0 / (k - 1)
        loo = np.empty(k)
        loo_offsets = np.empty_like(rho)
        for j in range(k):
            rest = np.delete(rho, j, axis=0)
            mean = rest.mean(axis=0)
            loo_chols.append(_cholesky(nv, kappa * covariance(rest - mean)[0], b))
            loo_offsets[j] = mean - rho[j]
            w = solve_triangular(loo_chols[j], loo_offsets[j], lower=True)
            loo[j] = float(w @ w) / len(nv)
    return ModelFormBudget(tuple(labels), nv, dev, float(inflation), r, chol, b, offset, loo,
                           None if groups is None else len(set(groups)), tuple(loo_chols),
                           loo_offsets)


def _cholesky(noise_var: np.ndarray, model: np.ndarray, bias: np.ndarray | None
              ) -> np.ndarray:
    r"""Lower Cholesky factor of :math:`\operatorname{diag}(1/w) + \kappa \hat S + b b^T`
    (``model`` = :math:`\kappa \hat S`)."""
    sigma = np.diag(noise_var) + model
    if bias is not None:
        sigma += np.outer(bias, bias)
    try:
        return np.linalg.cholesky(sigma)
    except np.linalg.LinAlgError:   # numerically semi-definite: lift by a tiny ridge
        n = len(noise_var)
        return np.linalg.cholesky(sigma + 1e-12 * np.trace(sigma) / n * np.eye(n))


__all__ = ["BudgetConfig", "BudgetError", "ModelFormBudget", "build_budget",
           "factor_covariance", "grouped_covariance"]
