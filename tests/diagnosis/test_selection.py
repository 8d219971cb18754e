"""Model selection: criteria, tests, the true family is named, noise gives "none"."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.stats

from coach_rig_ros.diagnosis.selection import (
    NONE,
    Candidate,
    SelectionConfig,
    SelectionError,
    aicc,
    akaike_weights,
    bic,
    f_test,
    gaussian_loglik,
    lr_test,
    select,
    select_combination,
)
from coach_rig_ros.diagnosis.sensitivity import fit
from tests.diagnosis.synthetic import FAMILIES, T, family_hypothesis, pair_hypothesis

SIGMA = 0.1
TRUTH = {"step": (0.15,), "bump": (0.2, 0.35), "wave": (0.1, -0.08), "decay": (0.3, 0.15)}


def _observed(family: str | None, seed: int, scale: float = 1.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    obs = SIGMA * rng.standard_normal(T.size)
    if family is not None:
        obs = obs + FAMILIES[family][2](scale * np.array(TRUTH[family]))
    return obs


def _nominal(obs: np.ndarray) -> Candidate:
    return Candidate(NONE, 0, obs.size, float(obs @ obs))


def _singles(obs: np.ndarray) -> list[Candidate]:
    return [fit(family_hypothesis(name, obs)).candidate() for name in FAMILIES]


def test_gaussian_loglik_is_the_normal_density_at_the_ml_variance() -> None:
    """ln L of any residual vector with its RSS is the sum of N(0, RSS/n) log-densities."""
    r = np.random.default_rng(7).normal(0.0, 0.3, 50)
    rss = float(r @ r)
    ll = gaussian_loglik(rss, r.size)
    assert ll == pytest.approx(float(np.sum(scipy.stats.norm.logpdf(r, 0.0,
                                                                    math.sqrt(rss / r.size)))))


def test_criteria_by_hand() -> None:
    """A worked example of the published definitions (K = k + 1 counts sigma^2; Burnham &
    Anderson 2002; Schwarz 1978 for BIC), n = 50, RSS = 2, k = 3, computed by hand:
    ln L = -25 (ln(2 pi 0.04) + 1) = -25 (-1.3809988 + 1) = 9.5249690,
    AICc = -19.0499379 + 2 x 4 + 2 x 4 x 5 / 45 = -19.0499379 + 8 + 0.8888889 = -10.1610490,
    BIC = -19.0499379 + 4 ln 50 = -19.0499379 + 15.6480920 = -3.4018459."""
    ll = gaussian_loglik(2.0, 50)
    assert ll == pytest.approx(9.5249690, abs=1e-7)
    assert aicc(ll, 3, 50) == pytest.approx(-10.1610490, abs=1e-7)
    assert bic(ll, 3, 50) == pytest.approx(-3.4018459, abs=1e-7)


@pytest.mark.parametrize(("n", "k"), [(12, 1), (20, 3), (50, 3), (200, 10)])
def test_aicc_penalty_is_the_expected_optimism_of_a_gaussian_linear_model(n: int, k: int) -> None:
    r"""AICc's defining property (Hurvich & Tsai 1989, Biometrika 76(2), 297-307; Burnham &
    Anderson 2002): for :math:`y = A\beta + e`, :math:`e \sim N(0, \sigma^2 I)`, k regressors,
    ML fit, the penalty AICc + 2 ln L is exactly the optimism of :math:`-2\ln L` as an estimate
    of the expected deviance on new data :math:`y^*`. With
    :math:`Q = n\hat\sigma^2/\sigma^2 \sim \chi^2_{n-k}` independent of :math:`\hat\beta` and
    :math:`E\|y^* - A\hat\beta\|^2 = (n + k)\sigma^2`:

    .. math:: E[-2\ln L(\hat\theta; y^*)] - E[-2\ln L(\hat\theta; y)]
              = (n + k)\, n\, E[1/Q] - n

    :math:`E[1/Q]` is integrated numerically over scipy's chi-squared density (not the closed
    form 1/(n-k-2) the AICc formula rests on). The limits: the correction vanishes as n grows
    (AICc -> AIC, penalty 2K), and AICc is infinite once n <= K + 1."""
    ll = -3.7
    inv_chi2 = scipy.stats.chi2.expect(lambda x: 1.0 / x, args=(n - k,))
    assert aicc(ll, k, n) + 2.0 * ll == pytest.approx((n + k) * n * inv_chi2 - n, rel=1e-7)
    assert aicc(ll, k, 10**9) + 2.0 * ll == pytest.approx(2.0 * (k + 1), rel=1e-7)
    assert aicc(ll, k, k + 2) == math.inf
    assert math.isfinite(aicc(ll, k, k + 3))


def test_akaike_weights() -> None:
    w = akaike_weights([10.0, 12.0, math.inf])
    assert w.sum() == pytest.approx(1.0) and w[2] == 0.0
    assert w[0] / w[1] == pytest.approx(math.e)


def test_f_test_equals_scipy_regression_and_anova() -> None:
    """Two independent textbook forms of the nested F-test: one added parameter is the slope
    t-test of a straight-line regression (F(1, n-2) = t^2, scipy.stats.linregress); two added
    parameters are the one-way ANOVA of three groups (grand mean k0 = 1 vs group means
    k1 = 3, scipy.stats.f_oneway). Only the RSS of each fit is computed here."""
    rng = np.random.default_rng(3)
    x = np.linspace(0.0, 1.0, 40)
    y = 0.3 * x + rng.normal(0.0, 0.2, x.size)
    rss0 = float(np.sum((y - y.mean()) ** 2))
    rss1 = float(np.sum((y - np.polyval(np.polyfit(x, y, 1), x)) ** 2))
    assert f_test(rss0, 1, rss1, 2, x.size) == pytest.approx(
        scipy.stats.linregress(x, y).pvalue, rel=1e-9)
    groups = [rng.normal(mu, 1.0, 12) for mu in (0.0, 0.4, 0.9)]
    allv = np.concatenate(groups)
    sst = float(np.sum((allv - allv.mean()) ** 2))
    ssw = float(sum(np.sum((g - g.mean()) ** 2) for g in groups))
    assert f_test(sst, 1, ssw, 3, allv.size) == pytest.approx(
        scipy.stats.f_oneway(*groups).pvalue, rel=1e-9)
    assert f_test(10.0, 0, 10.0, 1, 40) == pytest.approx(1.0)  # no improvement at all
    with pytest.raises(SelectionError, match="k1 > k0"):
        f_test(1.0, 2, 1.0, 2, 10)


def test_lr_test_closed_forms() -> None:
    """chi^2 survival functions in closed form: 1 dof, P(|Z| > sqrt(x)) = erfc(sqrt(x/2));
    2 dof, exp(-x/2). Here 2 (ln L1 - ln L0) = 6."""
    assert lr_test(-10.0, 0, -7.0, 1) == pytest.approx(math.erfc(math.sqrt(3.0)))
    assert lr_test(-10.0, 0, -7.0, 2) == pytest.approx(math.exp(-3.0))
    assert lr_test(-7.0, 0, -10.0, 1) == pytest.approx(1.0)  # a worse fit: no evidence


def test_loglik_candidates_use_lr_test() -> None:
    nom = Candidate(NONE, 0, 100, loglik=-120.0)
    alt = Candidate("damping", 1, 100, loglik=-100.0)
    res = select(nom, [alt])
    assert res.cause == "damping"
    assert res.score_of("damping").p_value == pytest.approx(scipy.stats.chi2.sf(40.0, 1))


@pytest.mark.parametrize("family", sorted(FAMILIES))
@pytest.mark.parametrize("seed", [1, 2])
def test_true_family_is_named(family: str, seed: int) -> None:
    obs = _observed(family, seed)
    res = select(_nominal(obs), _singles(obs))
    assert res.cause == family, res.reason
    assert res.score_of(family).weight > 0.9
    assert res.score_of(family).significant


def test_pure_noise_gives_none_in_at_least_95_percent_of_seeds() -> None:
    """200 seeds of pure noise, 4 candidate families each (Bonferroni alpha 0.05/4 and a
    Delta-AICc margin of 6): the false-positive rate must stay below 5 %."""
    n_seeds = 200
    false_pos = sum(select(_nominal(o), _singles(o)).cause != NONE
                    for o in (_observed(None, 1000 + s) for s in range(n_seeds)))
    assert false_pos / n_seeds < 0.05, false_pos


def test_margin_controls_verdict() -> None:
    """A weak effect: named with no margin, "none" with a large one; reason says why."""
    obs = _observed("step", 5, scale=0.25)
    c = _singles(obs)
    loose = select(_nominal(obs), c, SelectionConfig(delta_min=0.0, alpha=0.5))
    strict = select(_nominal(obs), c, SelectionConfig(delta_min=50.0))
    assert loose.cause == "step"
    assert strict.cause == NONE and "margin 50" in strict.reason
    assert strict.best == "step"


def test_bic_is_more_conservative() -> None:
    obs = _observed("bump", 3)
    c = _singles(obs)
    a, b = select(_nominal(obs), c), select(_nominal(obs), c, SelectionConfig(criterion="bic"))
    assert a.cause == b.cause == "bump"
    assert b.score_of("bump").delta_vs_null < a.score_of("bump").delta_vs_null


def _pairs(obs: np.ndarray) -> list[Candidate]:
    names = sorted(FAMILIES)
    return [fit(pair_hypothesis(a, b, obs)).candidate()
            for i, a in enumerate(names) for b in names[i + 1:]]


def test_two_family_extension_named_only_when_it_wins_clearly() -> None:
    rng = np.random.default_rng(11)
    both = (FAMILIES["step"][2](np.array([0.15])) + FAMILIES["decay"][2](np.array([0.3, 0.15]))
            + SIGMA * rng.standard_normal(T.size))
    res = select_combination(_nominal(both), _singles(both), _pairs(both))
    assert res.cause == "decay+step", res.reason
    assert set(res.families) == {"decay", "step"}
    one = _observed("bump", 4)
    res1 = select_combination(_nominal(one), _singles(one), _pairs(one))
    assert res1.cause == "bump", res1.reason
    assert "two families not accepted" in res1.reason


def test_pairs_on_pure_noise_stay_none() -> None:
    """60 seeds of noise with 4 singles and 6 pairs: fewer than 5 % name anything."""
    causes = []
    for s in range(60):
        o = _observed(None, 2000 + s)
        causes.append(select_combination(_nominal(o), _singles(o), _pairs(o)).cause)
    assert sum(c != NONE for c in causes) / len(causes) < 0.05, causes


def test_bad_candidates() -> None:
    with pytest.raises(SelectionError, match="'x': give rss or loglik"):
        Candidate("x", 1, 10)
    with pytest.raises(SelectionError, match=r"\['b'\] have n different"):
        select(Candidate(NONE, 0, 10, 1.0), [Candidate("b", 1, 11, 0.5)])
    with pytest.raises(SelectionError, match="duplicate candidate names"):
        select(Candidate(NONE, 0, 10, 1.0), [Candidate("a", 1, 10, 0.5),
                                             Candidate("a", 2, 10, 0.4)])
    with pytest.raises(SelectionError, match=r"selection\.alpha"):
        SelectionConfig(alpha=1.5)
    d = select(Candidate(NONE, 0, 10, 1.0), []).to_dict()
    assert d["cause"] == NONE and d["candidates"][0]["p_value"] is None
