"""Quadratic response surfaces: exact recovery, statistics, interval coverage, optimisation."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize

from coach_rig_ros.diagnosis.doe import Factor, ccf, latin_hypercube
from coach_rig_ros.diagnosis.response_surface import (
    ResponseSurfaceError,
    WeightedSum,
    WeightedSumOfSquares,
    fit_response_surface,
    model_matrix,
    optimize_surface,
    quadratic_terms,
)

# y = 1 + 0.3 a - 0.2 b + 0.1 ab + 0.5 a^2 + 0.7 b^2 (coded), minimum inside the box
BETA = np.array([1.0, 0.3, -0.2, 0.1, 0.5, 0.7])
C_OPT = np.linalg.solve([[1.0, 0.1], [0.1, 1.4]], [-0.3, 0.2])


def test_terms_order() -> None:
    assert quadratic_terms(["a", "b", "c"]) == (
        "1", "a", "b", "c", "a*b", "a*c", "b*c", "a^2", "b^2", "c^2")


def test_exact_quadratic_recovered_and_optimum_found() -> None:
    fs = (Factor("zeta", 0.01, 0.2, "log"), Factor("k", 0.5, 2.0))
    d = ccf(fs)
    y = model_matrix(d.coded) @ BETA
    s = fit_response_surface(d, y, ["tddi"])
    assert np.allclose(s.coef[:, 0], BETA, atol=1e-12)
    assert s.r2[0] == pytest.approx(1.0, abs=1e-12)
    assert s.r2_adj[0] == pytest.approx(1.0, abs=1e-12)
    assert s.r2_pred[0] == pytest.approx(1.0, abs=1e-10)
    assert s.sigma[0] < 1e-12
    opt = optimize_surface(s, WeightedSum.of(1))
    assert np.max(np.abs(opt.coded - C_OPT)) < 1e-6
    assert np.allclose(opt.physical, [f.to_physical(c) for f, c in zip(fs, C_OPT, strict=True)],
                       rtol=1e-6)
    assert opt.value == pytest.approx(float((model_matrix(C_OPT[None]) @ BETA)[0]), abs=1e-12)
    assert not any(opt.at_bound)
    assert np.all(opt.std_coded < 1e-9)                       # exact surface: no uncertainty


def test_several_responses_and_weighted_squares() -> None:
    """Two linear responses vanishing at different points: the weighted least-squares optimum
    is their weighted compromise."""
    d = ccf(1)
    c = d.coded[:, 0]
    Y = np.column_stack([c - 0.5, c + 0.1])
    s = fit_response_surface(d, Y)
    opt = optimize_surface(s, WeightedSumOfSquares.of(2, weights=[3.0, 1.0]))
    assert opt.coded[0] == pytest.approx((3 * 0.5 - 0.1) / 4, abs=1e-9)
    assert np.allclose(opt.predicted, [opt.coded[0] - 0.5, opt.coded[0] + 0.1])


def test_optimum_on_bound_is_flagged() -> None:
    d = ccf(2)
    y = model_matrix(d.coded) @ np.array([0.0, 2.0, 0.0, 0.0, 0.2, 0.5])  # min at a = -1
    opt = optimize_surface(fit_response_surface(d, y), WeightedSum.of(1))
    assert opt.at_bound == (True, False)
    assert opt.coded[0] == -1.0 and opt.std_coded[0] == 0.0


def test_press_equals_leave_one_out() -> None:
    rng = np.random.default_rng(0)
    d = latin_hypercube(2, 15, seed=1)
    y = model_matrix(d.coded) @ BETA + 0.05 * rng.standard_normal(15)
    s = fit_response_surface(d, y)
    press = 0.0
    for i in range(15):
        keep = np.arange(15) != i
        b = np.linalg.lstsq(model_matrix(d.coded[keep]), y[keep], rcond=None)[0]
        press += float((y[i] - model_matrix(d.coded[i:i + 1]) @ b)[0]) ** 2
    assert s.press[0] == pytest.approx(press, rel=1e-9)
    assert s.r2_pred[0] < s.r2[0]
    # prediction standard error equals sigma * sqrt(leverage)
    pr = s.predict(d.coded[:1])
    X = model_matrix(d.coded[:1])
    assert pr.se[0, 0] == pytest.approx(s.sigma[0] * np.sqrt(X @ s.xtx_inv @ X.T)[0, 0])


def test_noisy_quadratic_intervals_cover_truth_at_nominal_rate() -> None:
    """95 % t-intervals of all 6 coefficients over 400 seeded repeats: coverage ~ 0.95
    (binomial sd over 2400 intervals ~ 0.0045)."""
    rng = np.random.default_rng(12345)
    d = ccf(2, n_center=5)                     # 13 runs, 7 residual dof
    X = model_matrix(d.coded)
    hits = total = 0
    opt_hits = 0
    for i in range(400):
        y = X @ BETA + 0.05 * rng.standard_normal(d.n_runs)
        s = fit_response_surface(d, y)
        lo, hi = s.coef_interval(0.95)
        hits += int(np.sum((lo[:, 0] <= BETA) & (hi[:, 0] >= BETA)))
        total += BETA.size
        if i < 50:    # optimum uncertainty: ~95 % of 2-sigma boxes per coordinate
            opt = optimize_surface(s, WeightedSum.of(1))
            opt_hits += int(np.all(np.abs(opt.coded - C_OPT) <= 2.0 * opt.std_coded))
    assert 0.93 <= hits / total <= 0.97
    assert opt_hits >= 40                      # 0.95^2 ~ 0.90 nominal for both coordinates


def test_optimum_uncertainty_matches_monte_carlo() -> None:
    rng = np.random.default_rng(7)
    d = ccf(2, n_center=3)
    X = model_matrix(d.coded)
    sd_pred, opts = [], []
    for _ in range(200):
        s = fit_response_surface(d, X @ BETA + 0.02 * rng.standard_normal(d.n_runs))
        o = optimize_surface(s, WeightedSum.of(1))
        opts.append(o.coded)
        sd_pred.append(o.std_coded)
    sd_mc = np.std(np.array(opts), axis=0)
    assert np.allclose(np.median(np.array(sd_pred), axis=0), sd_mc, rtol=0.3)


def test_generic_callable_objective() -> None:
    d = ccf(2)
    s = fit_response_surface(d, model_matrix(d.coded) @ BETA)
    opt = optimize_surface(s, lambda y: float(np.exp(y[0])))   # monotone: same optimum
    assert np.max(np.abs(opt.coded - C_OPT)) < 1e-6
    ref = scipy.optimize.minimize(lambda c: float((model_matrix(c[None]) @ BETA)[0]), [0.0, 0.0])
    assert np.allclose(opt.coded, ref.x, atol=1e-5)


def test_errors() -> None:
    d = ccf(2)
    with pytest.raises(ResponseSurfaceError, match="estimates only"):
        fit_response_surface(d.coded[:5], np.zeros(5))
    with pytest.raises(ResponseSurfaceError, match="non-finite responses in columns \\[1\\]"):
        fit_response_surface(d, np.column_stack([np.zeros(9), np.full(9, np.nan)]))
    with pytest.raises(ResponseSurfaceError, match="8 response rows for 9 runs"):
        fit_response_surface(d, np.zeros(8))
    s = fit_response_surface(ccf(1), [1.0, 2.0, 0.0])          # saturated: no dof
    with pytest.raises(ResponseSurfaceError, match="n > p"):
        s.coef_interval()
    assert np.isnan(s.r2_pred[0])
