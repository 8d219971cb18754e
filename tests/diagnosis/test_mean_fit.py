"""The named cause refined on the extended model's ensemble mean (``diagnosis/mean_fit.py``,
stage 5c ``refit_to_mean``)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from coach_rig_ros.config import ConfigError
from coach_rig_ros.diagnosis.budget import build_budget
from coach_rig_ros.diagnosis.doe import Factor, to_coded
from coach_rig_ros.diagnosis.mean_fit import MeanFitConfig, mean_fit
from coach_rig_ros.diagnosis.result import Outcome

N = 60
RNG = np.random.default_rng(11)
SLOPE = RNG.normal(0.0, 1.0, (N, 2))


def _linear(c_star: np.ndarray):  # type: ignore[no-untyped-def]
    def evaluate(c: np.ndarray) -> tuple[np.ndarray, str]:
        return SLOPE[:, : c_star.size] @ (np.asarray(c) - c_star), f"at {np.round(c, 6)}"
    return evaluate


def test_a_linear_mean_residual_is_solved_in_one_step_and_its_jacobian_is_exact() -> None:
    c_star = np.array([0.3, -0.2])
    res = mean_fit(_linear(c_star), np.zeros(2), MeanFitConfig(steps=2, step=0.1, trust=1.0))
    assert np.allclose(res.coded, c_star, atol=1e-10)
    assert res.rss < 1e-18 and res.start_rss > 1.0
    assert np.allclose(res.jacobian, SLOPE, atol=1e-9)     # Broyden keeps a linear J exact
    assert res.kept == f"at {np.round(res.coded, 6)}"      # the extra of the kept point
    # the start, 2 FD columns, the step, 2 FD columns, the (tiny) second step
    assert res.steps >= 1 and res.evaluations <= 7


def test_the_step_is_limited_to_the_trust_region_and_kept_in_the_box() -> None:
    far = mean_fit(_linear(np.array([0.9])), np.array([-0.5]),
                   MeanFitConfig(steps=1, step=0.1, trust=0.25))
    assert np.isclose(far.coded[0], -0.25) and far.steps == 1
    out = mean_fit(_linear(np.array([1.7])), np.array([0.6]),
                   MeanFitConfig(steps=2, step=0.1, trust=1.0))
    assert out.coded[0] == 1.0                              # the box's edge, not beyond
    assert out.path[0] == ((0.6,), pytest.approx(out.start_rss))


def test_a_step_that_does_not_lower_the_rss_is_not_kept() -> None:
    def bowl(c: np.ndarray) -> tuple[np.ndarray, None]:
        # the forward difference says "go left", the minimum is at the start (a kink)
        x = float(c[0])
        return np.array([0.3 + 2.0 * abs(x) + x, 1.0]), None
    res = mean_fit(bowl, np.zeros(1), MeanFitConfig(steps=2, step=0.1, trust=0.5))
    assert res.coded[0] == 0.0 and res.steps == 0 and "no decrease" in res.message
    assert res.rss == res.start_rss
    flat = mean_fit(lambda c: (np.array([0.0, 1.0]), None), np.zeros(1))
    assert flat.steps == 0 and "zero" in flat.message


def test_a_nonlinear_mean_is_approached_within_the_steps() -> None:
    def curved(c: np.ndarray) -> tuple[np.ndarray, None]:
        x = float(c[0])
        return np.array([np.exp(x) - np.exp(0.4), 0.3 * (np.exp(x) - np.exp(0.4))]), None
    res = mean_fit(curved, np.array([-0.4]), MeanFitConfig(steps=3, step=0.1, trust=0.5))
    assert abs(res.coded[0] - 0.4) < 0.01, res.path


@pytest.mark.parametrize("bad", [{"steps": -1}, {"step": 0.0}, {"step": 0.6}, {"trust": 0.0},
                                 {"xtol": -1.0}])
def test_bad_settings_name_the_key(bad: dict[str, float]) -> None:
    with pytest.raises(ConfigError, match=f"mean_fit.{next(iter(bad))}"):
        MeanFitConfig(**bad)  # type: ignore[arg-type]


# --- the pipeline stage on a synthetic coach: K draws whose mean is smooth, a rugged nominal

K = 16
FACTOR = Factor("scale", 0.2, 5.0, "log")
TRUTH = 0.5
DIRECTION = RNG.normal(0.0, 0.3, N)
NUISANCE = RNG.normal(0.0, 0.1, (K, N))
DRAW_SHIFT = RNG.normal(0.0, 1.0, (K, N))   # how each draw's response to the scale differs


def _draw(j: int | None, scale: float) -> np.ndarray:
    """Log ratios of draw ``j`` (None: the nominal draw) at ``scale``: the mean response
    ``DIRECTION ln(scale / truth)``, a per-draw difference in it, and for the nominal draw a
    rugged part (a wheel that hops at some scales only)."""
    x = np.log(scale / TRUTH)
    if j is None:
        return DIRECTION * x + 0.08 * np.sin(40.0 * x) * DIRECTION
    return DIRECTION * x + NUISANCE[j] + 0.05 * x * DRAW_SHIFT[j]


class _Runs:
    def __init__(self, j: int | None) -> None:
        self.j = j

    def correlation(self, effects: tuple[object, ...]) -> SimpleNamespace:
        scale = effects[0] if effects else 1.0
        return SimpleNamespace(rho=_draw(self.j, float(scale)))  # type: ignore[arg-type]


def _stage_run(steps: int = 2) -> tuple[SimpleNamespace, SimpleNamespace, SimpleNamespace]:
    from coach_rig_ros.diagnosis.explain import Explanation
    from coach_rig_ros.diagnosis.sensitivity import FitResult

    labels = tuple(("CH", f"b{i}") for i in range(N))
    nominal_draws = np.array([_draw(j, 1.0) for j in range(K)])
    budget = build_budget(labels, np.full(N, 0.01), nominal_draws, nominal=_draw(None, 1.0))
    ext = SimpleNamespace(factors=(FACTOR,), effects=lambda p: (p["scale"],))
    ref = SimpleNamespace(residual_vector=lambda r: SimpleNamespace(log_ratio=r.rho,
                                                                    labels=labels))
    run = SimpleNamespace(
        budget=budget, ensemble=tuple(_Runs(j) for j in range(K)), runs=_Runs(None),
        by_name={"mounts": ext}, map_fn=map, log_ratios=lambda: ref,
        catalog=SimpleNamespace(channels=()),
        own_budgets={}, own_rss={},
        config=SimpleNamespace(mean_fit=MeanFitConfig(steps=steps),
                               budget=SimpleNamespace(grouped=False)))
    single = 0.62                     # where the rugged single draw's fit stopped
    c = to_coded((FACTOR,), np.array([single]))
    fit = FitResult("mounts", "lsq", ("scale",), np.array([single]), c, np.array([0.01]),
                    np.eye(1) * 1e-4, (False,), 12.3, N, 1, np.zeros(N), 20, True, True,
                    np.ones(1), {}, np.ones((N, 1)))
    selection = SimpleNamespace(cause="mounts")
    explanation = Explanation(SimpleNamespace(), (fit,), selection)  # type: ignore[arg-type]
    return run, explanation, fit


def test_the_stage_refines_the_cause_on_the_draws_mean_and_keeps_its_own_budget() -> None:
    from coach_rig_ros.diagnosis.pipeline import refit_to_mean

    run, explanation, single = _stage_run()
    out = refit_to_mean(run, explanation, Outcome("cause", "test", candidates=("mounts",)))  # type: ignore[arg-type]
    fit = out.fit_of("mounts")
    mean_at = [np.mean([_draw(j, s) for j in range(K)], axis=0) for s in (0.62, TRUTH)]
    # the draws' mean is lowest near the truth (its per-draw part averages to ~0.05 x / K^0.5)
    assert abs(fit.theta[0] - TRUTH) < 0.02, fit.details
    assert abs(single.theta[0] - TRUTH) > 0.1
    white = [np.linalg.solve(run.budget.chol, m) for m in mean_at]
    assert fit.details["mean_fit"]["start_rss"] == pytest.approx(float(white[0] @ white[0]))
    assert fit.rss < fit.details["mean_fit"]["start_rss"]
    assert fit.details["mean_fit"]["single_draw"] == {"theta": [0.62], "rss": 12.3}
    assert fit.jacobian is not None and fit.jacobian.shape == (N, 1)
    # its own budget: the draws at the refined point, predicting with their mean
    own = run.own_budgets["mounts"]
    draws = np.array([_draw(j, float(fit.theta[0])) for j in range(K)])
    assert np.allclose(own.deviations, draws - draws.mean(axis=0))
    assert np.allclose(own.offset, _draw(None, float(fit.theta[0])) - draws.mean(axis=0))


def test_the_stage_leaves_anything_but_a_cause_with_a_jacobian_alone() -> None:
    import dataclasses

    from coach_rig_ros.diagnosis.pipeline import refit_to_mean

    run, explanation, _ = _stage_run()
    assert refit_to_mean(run, explanation, Outcome("none", "test")) is explanation  # type: ignore[arg-type]
    cause = Outcome("cause", "test", candidates=("mounts",))
    off, _, _ = _stage_run(steps=0)
    assert refit_to_mean(off, explanation, cause) is explanation  # type: ignore[arg-type]
    ladder = dataclasses.replace(explanation, fits=(dataclasses.replace(
        explanation.fits[0], jacobian=None),))
    assert refit_to_mean(run, ladder, cause) is ladder  # type: ignore[arg-type]
    assert not run.own_budgets
