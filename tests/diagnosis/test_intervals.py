"""Parameter intervals with the extended model's own model-form scatter (the sandwich
covariance of :mod:`coach_rig_ros.diagnosis.intervals`), checked by Monte Carlo on a linear
model whose extended form scatters more along its own parameter direction than the nominal
model's budget says -- the truth's manufacturing scatter of the very parameter fitted."""

from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.diagnosis.budget import BudgetError, ModelFormBudget
from coach_rig_ros.diagnosis.intervals import (
    IntervalError,
    interval_variance,
    physical_std,
    sandwich_covariance,
)
from coach_rig_ros.diagnosis.sensitivity import gauss_newton_cov

N, K = 80, 2


def _budget(sigma: np.ndarray) -> ModelFormBudget:
    n = sigma.shape[0]
    labels = tuple((f"ch{i}", "0-3 Hz") for i in range(n))
    return ModelFormBudget(labels, np.diag(sigma).copy(), np.zeros((2, n)), 1.0, 0,
                           np.linalg.cholesky(sigma))


def _parts(seed: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Jacobian in log-ratio units per coded unit ``(N, K)``, the cells' estimation-noise
    variances ``(N,)`` and the nuisance covariance of the nominal model (one road-like common
    factor) ``(N, N)``."""
    rng = np.random.default_rng(seed)
    J = rng.normal(0.0, 0.3, (N, K))
    road = rng.normal(0.0, 0.2, N)
    return J, rng.uniform(0.01, 0.04, N), np.outer(road, road)


SCATTER = np.diag([0.25, 0.1]) ** 2
"""The parameters' own scatter in the extended model (coded std 0.25 and 0.1)."""


def _problem(seed: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Jacobian, the nominal budget's covariance (cell noise + the road factor) and the
    extended model's: the same plus the parameters' own scatter mapped through the
    Jacobian."""
    J, noise_var, road = _parts(seed)
    sigma = np.diag(noise_var) + road
    return J, sigma, sigma + J @ SCATTER @ J.T


def _coverage(cov_of: str, draws: int = 2000) -> float:
    J, sigma, sigma_own = _problem()
    nominal, own = _budget(sigma), _budget(sigma_own)
    Jw = np.linalg.solve(nominal.chol, J)          # the fit's Jacobian, nominal whitening
    truth = np.array([0.3, -0.2])
    rng = np.random.default_rng(11)
    e = rng.multivariate_normal(np.zeros(N), sigma_own, draws)
    hits = 0
    for ej in e:
        rho = J @ truth + ej
        c = np.linalg.lstsq(Jw, np.linalg.solve(nominal.chol, rho), rcond=None)[0]
        r_nom = np.linalg.solve(nominal.chol, rho - J @ c)
        r_own = np.linalg.solve(own.chol, rho - J @ c)
        cov = (sandwich_covariance(Jw, nominal, own, float(r_own @ r_own))
               if cov_of == "sandwich" else gauss_newton_cov(Jw, float(r_nom @ r_nom)))
        hits += int(abs(c[0] - truth[0]) <= 1.96 * np.sqrt(cov[0, 0]))
    return hits / draws


def test_the_sandwich_interval_covers_at_its_level_where_the_first_order_one_does_not() -> None:
    sandwich, first_order = _coverage("sandwich"), _coverage("first-order")
    # 2000 draws: a binomial 95 % has a standard error of 0.005
    assert 0.93 <= sandwich <= 0.975, sandwich
    assert first_order < 0.6, first_order


def test_with_the_nominal_scatter_it_is_the_gauss_newton_covariance() -> None:
    J, sigma, _ = _problem()
    b = _budget(sigma)
    Jw = np.linalg.solve(b.chol, J)
    rss = 1.7 * (N - K)                     # misfit beyond the scatter widens it by s^2
    assert np.allclose(sandwich_covariance(Jw, b, b, rss), gauss_newton_cov(Jw, rss))
    # a misfit below the scatter does not narrow it
    assert np.allclose(sandwich_covariance(Jw, b, b, 0.5 * (N - K)),
                       gauss_newton_cov(Jw, 1.0 * (N - K)))


def test_shapes_are_checked_and_physical_std_follows_the_coding() -> None:
    J, sigma, _ = _problem()
    b = _budget(sigma)
    with pytest.raises(IntervalError, match="do not match 80 cells"):
        sandwich_covariance(J[:-1], b, b, float(N))
    cov = np.array([[0.04, 0.0], [0.0, 0.09]])
    assert np.allclose(physical_std(cov, np.array([2.0, -0.5])), [0.4, 0.15])
    assert np.isnan(physical_std(np.full((2, 2), np.nan), np.ones(2))).all()


def test_a_named_cause_takes_its_interval_from_its_own_budget() -> None:
    """The pipeline's choice (``parameter_intervals``): with a centred model-form budget and a
    Jacobian, the sandwich under the cause's own budget; otherwise the first-order std."""
    from types import SimpleNamespace

    from coach_rig_ros.diagnosis.pipeline import parameter_intervals

    J, sigma, sigma_own = _problem()
    nominal, own = _budget(sigma), _budget(sigma_own)
    nominal = ModelFormBudget(nominal.labels, nominal.noise_var, nominal.deviations, 1.0, 0,
                              nominal.chol, offset=np.zeros(N))
    Jw = np.linalg.solve(nominal.chol, J)
    fit = SimpleNamespace(name="mounts", jacobian=Jw, dxdc=np.array([0.5, 2.0]),
                          uncertainty=np.array([0.01, 0.02]))
    run = SimpleNamespace(budget=nominal, own_budgets={"mounts": own},
                          own_rss={"mounts": 0.9 * (N - K)},
                          config=SimpleNamespace(budget=SimpleNamespace(refinement=(1.0, 1.0))))
    std, how = parameter_intervals(run, fit)  # type: ignore[arg-type]
    assert how == "model-form"
    assert np.allclose(std, physical_std(sandwich_covariance(Jw, nominal, own, 0.0),
                                         fit.dxdc))
    no_budget = SimpleNamespace(**{**vars(run), "budget": None})
    std, how = parameter_intervals(no_budget, fit)  # type: ignore[arg-type]
    assert how == "first-order" and np.array_equal(std, fit.uncertainty)
    ladder = SimpleNamespace(**{**vars(fit), "jacobian": None})
    assert parameter_intervals(run, ladder)[1] == "first-order"  # type: ignore[arg-type]


def test_an_extended_model_s_own_mesh_bias_replaces_the_nominal_one() -> None:
    """``with_bias``: covariance Sigma - b b^T + b' b'^T; a bias along the parameter's
    direction widens its interval by about that bias's parameter shift."""
    J, sigma, _ = _problem()
    rng = np.random.default_rng(5)
    b_nominal = rng.normal(0.0, 0.05, N)
    b = _budget(sigma + np.outer(b_nominal, b_nominal))
    b = ModelFormBudget(b.labels, b.noise_var, b.deviations, 1.0, 0, b.chol, bias=b_nominal)
    b_fit = 0.2 * J[:, 0]                   # the fitted model's mesh error: 0.2 coded units
    moved = b.with_bias(b_fit)
    assert np.allclose(moved.covariance(), sigma + np.outer(b_fit, b_fit))
    assert np.array_equal(moved.bias, b_fit)
    Jw = np.linalg.solve(b.chol, J)
    base = sandwich_covariance(Jw, b, b, 0.0)[0, 0]
    wide = sandwich_covariance(Jw, b, moved, 0.0)[0, 0]
    # exactly: + 0.2^2 from the new bias, - (A L^-1 b_nominal)^2 from the old one
    A = np.linalg.pinv(Jw)
    old = float((A @ np.linalg.solve(b.chol, b_nominal))[0]) ** 2
    assert np.isclose(wide - base, 0.2 ** 2 - old, rtol=1e-8), (base, wide, old)
    with pytest.raises(BudgetError, match="bias estimate has shape"):
        b.with_bias(np.zeros(N - 1))


def _member_coverage(own_knows_the_scatter: bool, draws: int = 1000, members: int = 16,
                     ) -> tuple[float, float, float]:
    """Coverage of the first parameter by the sandwich alone and by ``interval_variance``, and
    how often the members' check fired, when the extended model's budget (its factor model)
    does or does not carry the parameter's own scatter; the members' deviations always do
    (drawn afresh for every bag: K draws of the nuisances)."""
    J, noise_var, road = _parts()
    sigma = np.diag(noise_var) + road
    sigma_own = sigma + J @ SCATTER @ J.T
    nuisance_own = road + J @ SCATTER @ J.T         # what the members' deviations carry
    labels = tuple((f"ch{i}", "0-3 Hz") for i in range(N))
    nominal = ModelFormBudget(labels, noise_var, np.zeros((2, N)), 1.0, 0,
                              np.linalg.cholesky(sigma))
    Jw = np.linalg.solve(nominal.chol, J)
    chol_own = np.linalg.cholesky(sigma_own if own_knows_the_scatter else sigma)
    w, V = np.linalg.eigh(nuisance_own)             # low rank: a square root by eigh
    root = V * np.sqrt(np.clip(w, 0.0, None))
    measured = np.linalg.cholesky(sigma_own)
    truth = np.array([0.3, -0.2])
    rng = np.random.default_rng(17)
    hits_s = hits_m = fired = 0
    for _ in range(draws):
        dev = (root @ rng.normal(size=(N, members))).T
        own = ModelFormBudget(labels, noise_var, dev - dev.mean(axis=0), 1.0, 0, chol_own)
        rho = J @ truth + measured @ rng.normal(size=N)
        c = np.linalg.lstsq(Jw, np.linalg.solve(nominal.chol, rho), rcond=None)[0]
        r_own = np.linalg.solve(chol_own, rho - J @ c)
        rss = float(r_own @ r_own)
        cov = sandwich_covariance(Jw, nominal, own, rss)
        var, by_members = interval_variance(Jw, nominal, own, rss)
        hits_s += int(abs(c[0] - truth[0]) <= 1.96 * np.sqrt(cov[0, 0]))
        hits_m += int(abs(c[0] - truth[0]) <= 1.96 * np.sqrt(var[0]))
        fired += int(by_members[0])
    return hits_s / draws, hits_m / draws, fired / draws


def test_the_members_scatter_rescues_a_budget_that_understates_the_parameter() -> None:
    """The factor model without the parameter's own scatter: the sandwich undercovers; the
    members' raw scatter is checked against it, fires, and brings the coverage back near 95 %
    (first order; 1000 draws, binomial standard error 0.007)."""
    sandwich, with_members, fired = _member_coverage(own_knows_the_scatter=False)
    assert sandwich < 0.6, sandwich                 # measured 0.32
    assert fired > 0.9, fired                       # 1.0
    assert 0.93 <= with_members <= 0.975, with_members  # 0.951


def test_the_members_check_leaves_a_right_budget_alone() -> None:
    """The factor model right: the check fires about as often as its level says and the
    coverage stays at its level."""
    sandwich, with_members, fired = _member_coverage(own_knows_the_scatter=True)
    assert 0.93 <= sandwich <= 0.975, sandwich      # measured 0.960
    assert fired <= 0.08, fired                     # 0.039 (level 0.05)
    assert 0.93 <= with_members <= 0.975, with_members  # 0.963
