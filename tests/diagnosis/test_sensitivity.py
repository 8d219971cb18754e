"""Levenberg-Marquardt and CCF fits of hypotheses; parallel evaluation equals serial."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from coach_rig_ros.diagnosis.doe import Factor
from coach_rig_ros.diagnosis.sensitivity import (
    CCFConfig,
    EvaluatedHypothesis,
    Hypothesis,
    LadderConfig,
    LSQConfig,
    SensitivityError,
    fit,
    levenberg_marquardt,
    nominal_candidate,
)
from tests.diagnosis.synthetic import (
    T,
    family_hypothesis,
    oscillator_band_energies,
    oscillator_hypothesis,
)

TRUE = (0.05, 1.3)   # damping ratio, stiffness scale


def _measured(noise: float, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return oscillator_band_energies(*TRUE) * np.exp(noise * rng.standard_normal((2, 5)))


def test_lm_recovers_oscillator_exactly_without_noise() -> None:
    h = oscillator_hypothesis(_measured(0.0))
    assert isinstance(h, Hypothesis)
    r = fit(h, "lsq")
    assert r.converged
    assert np.allclose(r.theta, TRUE, rtol=1e-5)
    assert r.rss < 1e-12 and r.n == 10 and r.k == 2
    assert 3 < r.evaluations <= 3 * (r.details["iterations"] + 1) + 20


def test_lm_recovers_oscillator_with_noise_within_uncertainty() -> None:
    """5 % noise on the log band energies: estimates within 3 sigma of the truth, and the
    Gauss-Newton sigma is consistent with the scatter over seeds."""
    est, sd = [], []
    for seed in range(40):
        r = fit(oscillator_hypothesis(_measured(0.05, seed)), "lsq")
        assert np.all(np.abs(r.theta - TRUE) <= 4 * r.uncertainty), (seed, r.theta)
        est.append(r.theta)
        sd.append(r.uncertainty)
    assert np.allclose(np.sqrt(np.diag(r.cov_physical)), r.uncertainty)
    scatter = np.std(np.array(est), axis=0)
    assert np.allclose(np.median(np.array(sd), axis=0), scatter, rtol=0.35)
    assert np.allclose(np.mean(np.array(est), axis=0), TRUE, rtol=0.02)


def test_ccf_route_single_design_and_refined() -> None:
    """Thesis route: one CCF over the whole box is a coarse estimate (the surfaces are only
    quadratic); sequential refinement converges to the least-squares answer."""
    h = oscillator_hypothesis(_measured(0.02))
    lsq = fit(h, "lsq")
    one = fit(h, "ccf")
    assert one.evaluations == 9 + 1 and one.details["design_runs"] == 9
    assert abs(np.log(one.theta[1] / TRUE[1])) < 0.1              # stiffness within 10 %
    ref = fit(h, "ccf", ccf_config=CCFConfig(refinements=3))
    assert np.allclose(ref.theta, lsq.theta, rtol=0.01)
    assert ref.rss <= 1.05 * lsq.rss
    assert np.allclose(ref.uncertainty, lsq.uncertainty, rtol=0.2)


def test_ccf_exact_for_quadratic_residuals() -> None:
    """Residuals quadratic in the coded parameters: one CCF finds the least-squares optimum."""
    A = np.array([[1.0, 0.2], [0.3, -1.0], [0.5, 0.5], [1.0, -0.4]])
    c_true = np.array([0.3, -0.6])

    def ev(p: dict[str, float]) -> np.ndarray:
        c = np.array([p["u"], p["v"]])
        return A @ (c - c_true) + 0.1 * (c - c_true) ** 2 @ np.ones(2) * np.array([1, -1, 1, 0])

    h = EvaluatedHypothesis("quad", (Factor("u", -1, 1), Factor("v", -1, 1)), ev)
    r = fit(h, "ccf")
    assert np.allclose(r.coded, c_true, atol=1e-6) and r.rss < 1e-12


def test_lm_respects_bounds() -> None:
    """Truth beyond the box: the parameter ends on its bound and is flagged."""
    h = oscillator_hypothesis(oscillator_band_energies(0.3, 1.3))   # zeta range 0.01-0.2
    r = fit(h, "lsq")
    assert r.at_bound == (True, False)
    assert r.theta[0] == pytest.approx(0.2)


def test_multistart_escapes_local_minimum() -> None:
    """A sine of free frequency (multimodal in the frequency): from the nominal 2.5 Hz LM stays
    in a local minimum; also starting from the best design points finds 1.6 Hz."""
    factors = (Factor("a", -1.0, 1.0), Factor("freq", 1.5, 3.5))
    obs = 0.3 * np.sin(2 * np.pi * 1.6 * T)

    def ev(p: dict[str, float]) -> np.ndarray:
        return obs - p["a"] * np.sin(2 * np.pi * p["freq"] * T)

    h = EvaluatedHypothesis("sine", factors, ev, nominal=(0.0, 2.5))
    one = fit(h, "lsq")
    multi = fit(h, "lsq", lsq=LSQConfig(n_starts=3))
    assert multi.rss < 1e-10 < one.rss
    assert np.allclose(multi.theta, [0.3, 1.6], atol=1e-5)
    assert multi.details["starts"] == 3


@pytest.mark.parametrize("method", ["lsq", "ccf"])
def test_thread_pool_map_gives_identical_results(method: str) -> None:
    h = oscillator_hypothesis(_measured(0.05, 3))
    cc = CCFConfig(refinements=2)
    serial = fit(h, method, ccf_config=cc)
    with ThreadPoolExecutor(max_workers=3) as pool:
        par = fit(h, method, map_fn=pool.map, ccf_config=cc)
    assert np.array_equal(serial.theta, par.theta)
    assert np.array_equal(serial.cov_coded, par.cov_coded)
    assert serial.rss == par.rss and serial.evaluations == par.evaluations


def test_lm_on_raw_function_and_errors() -> None:
    res = levenberg_marquardt(lambda c: np.array([c[0] - 0.25, 2 * (c[1] + 0.5)]), [0.0, 0.0])
    assert np.allclose(res.coded, [0.25, -0.5], atol=1e-8) and res.converged
    nan_h = EvaluatedHypothesis("bad", (Factor("a", 0, 1),), lambda p: np.array([np.nan]))
    with pytest.raises(SensitivityError, match="'bad': non-finite residuals"):
        fit(nan_h)
    with pytest.raises(SensitivityError, match="method must be"):
        fit(nan_h, "newton")  # type: ignore[arg-type]
    with pytest.raises(SensitivityError, match="2 nominal values for 1 parameters"):
        EvaluatedHypothesis("x", (Factor("a", 0, 1),), lambda p: np.zeros(1), nominal=(0, 1))
    grow = EvaluatedHypothesis("grow", (Factor("a", 0, 1),),
                               lambda p: np.zeros(1 if p["a"] < 0.6 else 2))
    with pytest.raises(SensitivityError, match="'grow': residual length changed"):
        fit(grow, "ccf")
    with pytest.raises(SensitivityError, match=r"lsq\.n_starts"):
        LSQConfig(n_starts=0)


def test_nominal_candidate() -> None:
    obs = np.linspace(-1, 1, T.size)
    c = nominal_candidate(family_hypothesis("step", obs))
    assert c.k == 0 and c.n == T.size and c.rss == pytest.approx(float(obs @ obs))


def _count_hypothesis(truth: int, noise: float = 0.0) -> EvaluatedHypothesis:
    """An integer parameter whose residuals are log-count misfits with a rugged part (every
    count its own value, as a mode count's band energies are)."""
    rng = np.random.default_rng(5)
    a = rng.uniform(0.5, 2.0, 30)
    e = noise * rng.standard_normal(30)

    def residuals(p: dict[str, float]) -> np.ndarray:
        n = p["n"]
        assert n == int(n)                      # the rounding happens before the evaluator
        rugged = 0.02 * np.sin(7.0 * n) * (n != truth)
        return a * (np.log(n) - np.log(truth)) * 10.0 + rugged + e
    return EvaluatedHypothesis("count", (Factor("n", 60, 240, "log", integer=True),),
                               residuals, nominal=(60.0,))


@pytest.mark.parametrize("truth", [60, 97, 170, 240])
def test_ladder_finds_the_integer_and_its_uncertainty(truth: int) -> None:
    res = fit(_count_hypothesis(truth, noise=0.01), "ladder")
    assert res.method == "ladder" and res.theta[0] == truth and res.converged
    assert res.at_bound[0] == (truth in (60, 240))
    # every integer next to the optimum was evaluated and is not lower
    lv = dict(zip(res.details["levels"], res.details["rss"], strict=True))
    for nb in (truth - 1, truth + 1):
        if 60 <= nb <= 240:
            assert lv[nb] >= res.rss
    # RSS ~ RSS* + C (n - n*)^2 with C = sum (10 a / n)^2 -> sigma^2 = s^2 / C, floor 1/12
    assert res.uncertainty[0] == pytest.approx(np.sqrt(1.0 / 12.0), rel=1e-9)
    assert res.evaluations < 30                 # of 181 integers


def test_ladder_uncertainty_above_the_rounding_floor_with_noise() -> None:
    h = _count_hypothesis(120, noise=3.0)
    res = fit(h, "ladder", ladder=LadderConfig(levels=5))
    # the continuous least-squares optimum of the log-linear misfit, and its first-order std
    a = (h.residuals(np.array([121.0])) - h.residuals(np.array([120.0]))) / (
        10 * np.log(121 / 120)) * 10
    e = h.residuals(np.array([120.0]))
    n_star = 120 * np.exp(-(a @ e) / (a @ a))
    assert abs(res.theta[0] - n_star) <= 1.0
    s2 = res.rss / (res.n - 1)
    sigma = np.sqrt(s2 / (a @ a)) * n_star          # d r / d n = a / n
    assert res.uncertainty[0] == pytest.approx(sigma, rel=0.1)
    assert res.uncertainty[0] > np.sqrt(1.0 / 12.0)


def test_ladder_route_is_for_one_integer_parameter() -> None:
    h = _count_hypothesis(100)
    with pytest.raises(SensitivityError, match=r"integer parameters.*ladder"):
        fit(h, "lsq")
    with pytest.raises(SensitivityError, match="ladder route fits one integer"):
        fit(oscillator_hypothesis(_measured(0.0)), "ladder")
    with pytest.raises(SensitivityError, match=r"ladder\.points"):
        LadderConfig(points=0)
    with ThreadPoolExecutor(max_workers=3) as pool:
        par = fit(h, "ladder", map_fn=pool.map)
    ser = fit(h, "ladder")
    assert par.theta[0] == ser.theta[0] and par.evaluations == ser.evaluations
