"""Other basins of the named cause's fit (``diagnosis/basins.py``, stage 5c
``search_basins``)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.stats import chi2

from coach_rig_ros.config import ConfigError
from coach_rig_ros.diagnosis.basins import (
    Z_95,
    BasinConfig,
    restart_points,
    widened_std,
    within_margin,
)
from coach_rig_ros.diagnosis.doe import Factor
from coach_rig_ros.diagnosis.result import Outcome
from coach_rig_ros.diagnosis.sensitivity import EvaluatedHypothesis, LSQConfig
from coach_rig_ros.diagnosis.sensitivity import fit as fit_hypothesis


def test_restarts_are_the_best_design_points_away_from_the_fit_and_each_other() -> None:
    points = np.array([[0.0], [0.1], [0.5], [0.55], [-0.8], [1.0]])
    rss = np.array([1.0, 2.0, 3.0, 2.5, 9.0, 4.0])
    got = restart_points(points, rss, fitted=np.array([0.05]), starts=2, separation=0.25)
    assert [float(p[0]) for p in got] == [0.55, 1.0]     # 0.0/0.1 in the basin, 0.5 near 0.55
    assert len(restart_points(points, rss, np.array([0.05]), 5, 0.25)) == 3
    assert restart_points(points, rss, np.array([0.05]), 0, 0.25) == []


def test_the_margin_is_the_joint_confidence_region_scaled_by_the_misfit() -> None:
    q = chi2.ppf(0.95, 2)
    assert list(within_margin(50.0, [50.0, 50.0 + q - 1e-9, 50.0 + q + 1e-6], 100, 2,
                              0.95)) == [True, True, False]
    # a misfit beyond the budget (RSS/dof 2) widens the margin by that factor
    assert list(within_margin(196.0, [196.0 + 1.9 * q, 196.0 + 2.1 * q], 100, 2, 0.95)) == \
        [True, False]


def test_the_widened_interval_holds_every_basin_with_its_own_interval() -> None:
    std = np.array([1.0, 2.0])
    value = np.array([0.0, 10.0])
    others = [np.array([3.0, 9.0]), np.array([-5.0, 10.5])]
    w = widened_std(std, value, others)
    for o in others:
        assert np.all(value - Z_95 * w <= o - Z_95 * std + 1e-12)
        assert np.all(value + Z_95 * w >= o + Z_95 * std - 1e-12)
    assert np.array_equal(widened_std(std, value, []), std)


@pytest.mark.parametrize("bad", [{"starts": -1}, {"separation": 0.0}, {"level": 1.0}])
def test_bad_settings_name_the_key(bad: dict[str, float]) -> None:
    with pytest.raises(ConfigError, match=f"basins.{next(iter(bad))}"):
        BasinConfig(**bad)  # type: ignore[arg-type]


# --- the stage: a triad-like hypothesis with two minima, a tilt and a turn

FACTORS = (Factor("ry", -30.0, 30.0), Factor("rz", -30.0, 30.0))
N = 40
DIR = np.random.default_rng(3).normal(0.0, 1.0, (N, 2))


def _residuals(p: dict[str, float]) -> np.ndarray:
    """Minima where the tilt or the turn alone makes the energy ``a`` right and the product
    ``b`` vanishes: (ry, rz) = (+-11, 0) and (0, +-15.6); band energies see sin^2 of either."""
    sy, sz = np.sin(np.radians(p["ry"])), np.sin(np.radians(p["rz"]))
    a = sy ** 2 + 0.5 * sz ** 2 - np.sin(np.radians(11.0)) ** 2
    return 400.0 * a * DIR[:, 0] + 40.0 * sy * sz * DIR[:, 1] + 0.01


def _stage(starts: int = 4) -> tuple[SimpleNamespace, object, object]:
    from coach_rig_ros.diagnosis.explain import Explanation
    from coach_rig_ros.diagnosis.screening import Screened

    hyp = EvaluatedHypothesis("sensor:ACFNH", FACTORS, _residuals, nominal=(0.0, 0.0))
    lsq = LSQConfig(step=0.03, max_iter=20, ftol=1e-6)

    def fit(ext: object, route: str, start: list[float] | None = None) -> object:
        return fit_hypothesis(hyp, "lsq", map, lsq, start=start)

    grid = np.array([[a, b] for a in (-1.0, 0.0, 1.0) for b in (-1.0, 0.0, 1.0)])
    rss = np.array([float(r @ r) for r in (
        _residuals({"ry": 30 * a, "rz": 30 * b}) for a, b in grid)])
    screened = Screened("sensor:ACFNH", grid, rss, tuple(np.zeros(N) for _ in grid))
    first = fit(None, "lsq", [0.0, 20.0])                 # the turn's basin
    run = SimpleNamespace(config=SimpleNamespace(basins=BasinConfig(starts=starts)),
                          screened={"sensor:ACFNH": screened},
                          by_name={"sensor:ACFNH": SimpleNamespace(factors=FACTORS)},
                          fit=fit, basins={})
    explanation = Explanation(SimpleNamespace(), (first,),  # type: ignore[arg-type]
                              SimpleNamespace(cause="sensor:ACFNH"))  # type: ignore[arg-type]
    return run, explanation, first


def test_the_stage_finds_the_other_basin_and_keeps_both_when_the_data_cannot_tell() -> None:
    from coach_rig_ros.diagnosis.pipeline import search_basins

    run, explanation, _ = _stage()    # 4 restarts: the centre, both turns, a tilt
    cause = Outcome("cause", "test", candidates=("sensor:ACFNH",))
    out = search_basins(run, explanation, cause)  # type: ignore[arg-type]
    best = out.fit_of("sensor:ACFNH")
    others = run.basins["sensor:ACFNH"]
    assert len(others) >= 1
    values = [best.theta, *(o.theta for o in others)]
    assert any(abs(v[1]) < 2.0 and abs(abs(v[0]) - 11.0) < 1.0 for v in values), values  # tilt
    assert any(abs(v[0]) < 2.0 and abs(abs(v[1]) - 15.6) < 1.0 for v in values), values  # turn
    assert best.rss <= min(o.rss for o in others)
    # no cause, no restarts: nothing changes
    assert search_basins(run, explanation, Outcome("none", "x")) is explanation  # type: ignore[arg-type]
    off, e0, _ = _stage(starts=0)
    assert search_basins(off, e0, cause) is e0 and not off.basins  # type: ignore[arg-type]
