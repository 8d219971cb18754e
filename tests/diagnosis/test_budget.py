"""The model-form budget: shrinkage towards the diagonal, whitening that makes a correct
model's residuals unit-variance, errors that say why."""

from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.diagnosis.budget import (
    BudgetError,
    build_budget,
    factor_covariance,
    grouped_covariance,
)


def _factor_draws(rng: np.random.Generator, k: int, n: int, load: float) -> np.ndarray:
    """``k`` draws of n cells: one common factor (a rougher or smoother road lifts every
    cell together) with loading ``load``, plus independent unit noise."""
    return load * rng.standard_normal((k, 1)) + rng.standard_normal((k, n))


def test_common_factors_are_found_above_the_random_matrix_edge() -> None:
    rng = np.random.default_rng(1)
    indep = rng.standard_normal((8, 60))
    strong = _factor_draws(rng, 8, 60, 4.0)
    s0, r0 = factor_covariance(indep - indep.mean(0))
    s1, r1 = factor_covariance(strong - strong.mean(0))
    assert r0 == 0 and r1 == 1
    # no factor: the diagonal of the sample variances; a factor: its correlations kept
    np.testing.assert_allclose(s0, np.diag(np.diag(s0)))
    np.testing.assert_allclose(np.diag(s0), 7 / 5 * indep.var(0, ddof=1))   # (K-1)/(K-3)
    corr = s1 / np.sqrt(np.outer(np.diag(s1), np.diag(s1)))
    assert np.median(corr[np.triu_indices(60, 1)]) > 0.8


def test_whitened_residuals_of_a_correct_model_are_unit_variance() -> None:
    """Ensemble of 8 draws of a factor model; fresh residuals (model draw minus measurement
    draw, both from the same law, plus estimation noise) whitened by the budget: mean square
    about 1, where the noise-only weighting overstates it by the factor's variance."""
    rng = np.random.default_rng(2)
    n, k, load, noise = 80, 8, 0.3, 0.05
    labels = tuple((f"c{i}", "b") for i in range(n))
    nv = np.full(n, noise ** 2)
    ens = 0.1 * _factor_draws(rng, k, n, load / 0.1 * 1.0)
    b = build_budget(labels, nv, ens, inflation=2.0)
    ms_budget, ms_noise = [], []
    for _ in range(400):
        a, m = (0.1 * _factor_draws(rng, 1, n, load / 0.1)[0] for _ in range(2))
        rho = a - m + noise * rng.standard_normal(n)
        ms_budget.append(np.mean(b.whiten(rho) ** 2))
        ms_noise.append(np.mean(rho ** 2 / nv))
    assert 0.8 < np.median(ms_budget) < 1.3
    assert np.median(ms_noise) > 5.0
    assert b.members == 8 and b.factors == 1
    np.testing.assert_allclose(b.covariance(), b.covariance().T, atol=1e-12)


def _group_draws(rng: np.random.Generator, k: int, groups: np.ndarray) -> np.ndarray:
    """``k`` draws with a unit common level per group (a road rougher in one band lifts every
    channel of a quantity there) plus independent unit noise per cell: within a group the
    correlation is 0.5."""
    return rng.standard_normal((k, groups.max() + 1))[:, groups] + rng.standard_normal(
        (k, groups.size))


def test_a_group_wide_shift_costs_one_degree_of_freedom_with_groups() -> None:
    """Six groups of 20 cells, 16 draws: the cells' factor model keeps only some of the six
    group levels as factors (two here), so a held-out draw lifted by 3 sigma of one group's
    level costs every cell of the group (about 160 here), and even draws of the ensemble's
    own law come out at about 1.5 per cell; with the groups the shift costs about one degree
    of freedom (9; 10.6 here) and the draws about 1 per cell (1.06)."""
    rng = np.random.default_rng(6)
    groups = np.repeat(np.arange(6), 20)
    n, labels = groups.size, tuple((f"c{i}", "b") for i in range(groups.size))
    ens = _group_draws(rng, 16, groups)
    nv = np.full(n, 1e-4)
    plain = build_budget(labels, nv, ens, inflation=1 + 1 / 16)
    grouped = build_budget(labels, nv, ens, inflation=1 + 1 / 16,
                           groups=[f"g{g}" for g in groups])
    assert grouped.groups == 6 and plain.groups is None
    shift = np.where(groups == 2, 3.0, 0.0)
    cost = {"plain": [], "grouped": []}
    base = {"plain": [], "grouped": []}
    for _ in range(200):
        x = _group_draws(rng, 1, groups)[0] - ens.mean(0)
        for name, b in (("plain", plain), ("grouped", grouped)):
            w0, w1 = b.whiten(x), b.whiten(x + shift)
            base[name].append(w0 @ w0 / n)
            cost[name].append(w1 @ w1 - w0 @ w0)
    assert 0.8 < np.median(base["grouped"]) < 1.3, np.median(base["grouped"])
    assert 4.0 < np.median(cost["grouped"]) < 20.0, np.median(cost["grouped"])
    assert np.median(cost["plain"]) > 40.0, np.median(cost["plain"])
    # the grouped estimate keeps the within-group correlation
    s, _ = grouped_covariance(ens - ens.mean(0), groups)
    corr = s / np.sqrt(np.outer(np.diag(s), np.diag(s)))
    within = corr[np.ix_(groups == 0, groups == 0)][np.triu_indices(20, 1)]
    assert 0.3 < np.median(within) < 0.75
    with pytest.raises(BudgetError, match="group labels for 120 cells"):
        grouped_covariance(ens, groups[:-1])


def test_bad_ensembles_are_refused() -> None:
    labels = (("a", "b"), ("c", "d"))
    with pytest.raises(BudgetError, match="at least 2"):
        build_budget(labels, np.ones(2), np.zeros((1, 2)))
    with pytest.raises(BudgetError, match="do not match"):
        build_budget(labels, np.ones(3), np.zeros((3, 2)))
    with pytest.raises(BudgetError, match=r"not finite at cells \[\('c', 'd'\)\]"):
        build_budget(labels, np.ones(2), np.array([[0.0, np.nan], [0.0, 1.0]]))


def test_the_discretisation_bias_is_a_rank_one_term() -> None:
    """A residual along the bias direction, the size of the bias, costs about one unit of
    chi-square; the same residual without the bias term costs its full weighted energy."""
    rng = np.random.default_rng(3)
    n = 40
    labels = tuple((f"c{i}", "b") for i in range(n))
    ens = 0.01 * rng.standard_normal((8, n))
    bias = 0.3 * np.sign(rng.standard_normal(n))
    nv = np.full(n, 0.01)
    with_b = build_budget(labels, nv, ens, bias=bias)
    without = build_budget(labels, nv, ens)
    assert float(np.sum(with_b.whiten(bias) ** 2)) < 1.0
    assert float(np.sum(without.whiten(bias) ** 2)) > 100.0
    assert with_b.to_dict()["bias_rms"] == pytest.approx(0.3)
    with pytest.raises(BudgetError, match="bias estimate"):
        build_budget(labels, nv, ens, bias=np.ones(3))


def test_the_ensemble_mean_prediction_halves_the_variance_and_keeps_a_correct_model_at_one(
) -> None:
    """Centred on the ensemble mean (the nominal run's own draw taken out), a correct model's
    whitened residuals stay unit-variance with kappa = 1 + 1/K, and an effect the size of the
    scatter costs more chi-square than against the nominal draw alone (per cell
    ``1/(noise + kappa S)``: about 1.7x here)."""
    rng = np.random.default_rng(4)
    n, k, load = 80, 8, 0.3
    labels = tuple((f"c{i}", "b") for i in range(n))
    nv = np.full(n, 0.05 ** 2)
    effect = 0.1 * np.sign(rng.standard_normal(n))
    ms, rss_centred, rss_nominal = [], [], []
    for _ in range(200):
        x = 0.1 * _factor_draws(rng, k + 2, n, load / 0.1)  # ensemble, nominal, measured
        meas = x[-1] + 0.05 * rng.standard_normal(n)
        rho_ens, rho_nom = x[:k] - meas, x[k] - meas
        centred = build_budget(labels, nv, rho_ens, nominal=rho_nom)
        plain = build_budget(labels, nv, rho_ens)
        ms.append(np.mean(centred.whiten(rho_nom) ** 2))
        for b, out in ((centred, rss_centred), (plain, rss_nominal)):
            out.append(np.sum(b.whiten(rho_nom + effect) ** 2) - np.sum(b.whiten(rho_nom) ** 2))
    assert centred.inflation == pytest.approx(1 + 1 / k) and plain.inflation == 2.0
    assert centred.to_dict()["centred"] is True and plain.to_dict()["centred"] is False
    assert 0.8 < np.median(ms) < 1.3
    assert np.median(rss_centred) > 1.4 * np.median(rss_nominal)
    np.testing.assert_allclose(centred.centred(rho_nom), rho_ens.mean(axis=0))


def test_leave_one_out_self_check_is_about_one_for_a_factor_model_and_flags_a_bad_estimate(
) -> None:
    """Each member whitened against the others' budget: RSS/n near 1 when the ensemble is
    homogeneous; one member far outside the others (a draw the rest do not span) shows as the
    largest value. Only with the ensemble-mean prediction and >= 5 members."""
    rng = np.random.default_rng(5)
    n, k = 80, 8
    labels = tuple((f"c{i}", "b") for i in range(n))
    nv = np.full(n, 0.05 ** 2)
    ens = 0.1 * _factor_draws(rng, k, n, 3.0)
    b = build_budget(labels, nv, ens, nominal=ens[0] + 0.01)
    med, top = b.to_dict()["loo_rss_per_cell"]
    assert 0.7 < med < 1.4 and top >= med
    odd = ens.copy()
    odd[3] += 0.5 * np.sign(rng.standard_normal(n))     # one draw the others do not span
    b_odd = build_budget(labels, nv, odd, nominal=odd[0])
    assert b_odd.loo is not None and int(np.argmax(b_odd.loo)) == 3 and b_odd.loo[3] > 5.0
    assert build_budget(labels, nv, ens).loo is None            # nominal-run prediction
    assert build_budget(labels, nv, ens[:4], nominal=ens[0]).loo is None   # too few
