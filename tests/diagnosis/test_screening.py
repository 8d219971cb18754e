"""The screening's slope points and the local gradient they give the calibrated evidence
(coach_rig_ros/diagnosis/screening.py): central differences at the nominal point, one-sided
at a bound, none for a count; exact on a response linear in the coded parameters."""

from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.config import ConfigError
from coach_rig_ros.diagnosis.doe import Factor, to_coded
from coach_rig_ros.diagnosis.screening import (
    ScreenConfig,
    local_slope,
    screen,
    slope_points,
)
from coach_rig_ros.diagnosis.sensitivity import EvaluatedHypothesis

N = 7
A = np.linspace(0.5, -0.4, N)
B = np.cos(np.arange(N))


def _linear(name: str, factors: tuple[Factor, ...], nominal: tuple[float, ...] | None
            ) -> EvaluatedHypothesis:
    """Residuals linear in the coded parameters: r = 1 + A c_1 + B c_2."""
    def evaluate(theta: dict[str, float]) -> np.ndarray:
        c = to_coded(factors, np.array([theta[f.name] for f in factors]))
        out = np.ones(N) + A * c[0]
        return out + B * c[1] if len(c) > 1 else out
    return EvaluatedHypothesis(name, factors, evaluate, nominal=nominal)


def test_slope_points_are_central_inside_the_box_and_one_sided_at_a_bound() -> None:
    inside = _linear("log", (Factor("scale", 0.2, 5.0, "log"),), (1.0,))
    assert np.allclose(slope_points(inside, 0.1)[:, 0], [0.1, -0.1])
    at_bound = _linear("edge", (Factor("mass_kg", 0.0, 3000.0), Factor("x", -1.0, 1.0)),
                       (0.0, 0.0))
    pts = slope_points(at_bound, 0.1)
    assert np.allclose(pts, [[-0.9, 0.0], [-1.0, 0.1], [-1.0, -0.1]])   # no mass -0.1 side
    assert slope_points(inside, 0.0).shape == (0, 1)
    count = _linear("modes", (Factor("n_modes", 40.0, 180.0, integer=True),), (90.0,))
    assert slope_points(count, 0.1).shape == (0, 1)
    not_nested = _linear("free", (Factor("scale", 0.2, 5.0, "log"),), None)
    assert slope_points(not_nested, 0.1).shape == (0, 1)


def test_the_local_slope_is_exact_on_a_linear_response() -> None:
    h = _linear("edge", (Factor("mass_kg", 0.0, 3000.0), Factor("x", -1.0, 1.0)), (0.0, 0.0))
    nom = np.array([-1.0, 0.0])
    pts = slope_points(h, 0.1)
    slope = local_slope(nom, _at(h, nom), pts, [_at(h, p) for p in pts])
    assert slope is not None
    assert np.allclose(slope, np.stack([A, B], axis=1), atol=1e-12)


def _at(h: EvaluatedHypothesis, coded: np.ndarray) -> np.ndarray:
    theta = np.array([f.to_physical(c) for f, c in zip(h.factors, coded, strict=True)],
                     dtype=np.float64)
    return np.asarray(h.residuals(theta))


def test_screen_runs_the_slope_points_and_keeps_the_surfaces_on_the_design() -> None:
    h = _linear("log", (Factor("scale", 0.2, 5.0, "log"),), (1.0,))
    pair = _linear("edge", (Factor("mass_kg", 0.0, 3000.0), Factor("x", -1.0, 1.0)),
                   (0.0, 0.0))
    with_slope, pair_screened = screen([h, pair], ScreenConfig(levels=5, slope_step=0.1))
    without = screen([h], ScreenConfig(levels=5, slope_step=0.0))[0]
    # each hypothesis's own runs (the batch holds both): its own exact gradient
    assert pair_screened.slope is not None
    assert np.allclose(pair_screened.slope, np.stack([A, B], axis=1), atol=1e-12)
    assert without.slope is None
    assert with_slope.slope is not None
    assert np.allclose(with_slope.slope[:, 0], A, atol=1e-12)
    # 5 design points (nominal among them), 2 slope points, 1 confirming run
    assert len(with_slope.points) == 8 and len(without.points) == 6
    # the confirming run (surface optimum through the design points) is the same
    assert np.allclose(with_slope.points[-1], without.points[-1])


def test_a_step_outside_its_range_is_refused() -> None:
    with pytest.raises(ConfigError, match="slope_step"):
        ScreenConfig(slope_step=0.6)
