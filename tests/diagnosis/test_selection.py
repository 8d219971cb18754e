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


def test_criteria_formulas() -> None:
    n, rss = 50, 2.0
    ll = gaussian_loglik(rss, n)
    # direct Gaussian log-density with the ML variance
    r = np.full(n, math.sqrt(rss / n))
    assert ll == pytest.approx(float(np.sum(scipy.stats.norm.logpdf(r, 0, math.sqrt(rss / n)))))
    K = 3 + 1
    assert aicc(ll, 3, n) == pytest.approx(-2 * ll + 2 * K + 2 * K * (K + 1) / (n - K - 1))
    assert bic(ll, 3, n) == pytest.approx(-2 * ll + K * math.log(n))
    assert aicc(ll, 48, n) == math.inf
    w = akaike_weights([10.0, 12.0, math.inf])
    assert w.sum() == pytest.approx(1.0) and w[2] == 0.0
    assert w[0] / w[1] == pytest.approx(math.e)


def test_f_and_lr_tests() -> None:
    p = f_test(10.0, 0, 8.0, 2, 40)
    F = (2.0 / 2) / (8.0 / 38)
    assert p == pytest.approx(scipy.stats.f.sf(F, 2, 38))
    assert f_test(10.0, 0, 10.0, 1, 40) == pytest.approx(1.0)
    assert lr_test(-10.0, 0, -7.0, 1) == pytest.approx(scipy.stats.chi2.sf(6.0, 1))
    with pytest.raises(SelectionError, match="k1 > k0"):
        f_test(1.0, 2, 1.0, 2, 10)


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
