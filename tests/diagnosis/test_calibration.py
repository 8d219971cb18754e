"""The ensemble-calibrated evidence (coach_rig_ros/diagnosis/calibration.py) on synthetic
worlds whose log band energies scatter with heavy tails along a few common directions, as a
road realisation's do: the calibration holds the false-alarm rate where the plain chi-square
threshold does not, and still finds an effect of a few budget standard deviations."""

from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.diagnosis.budget import build_budget
from coach_rig_ros.diagnosis.calibration import (
    CalibrationError,
    Design,
    calibrated_evidence,
    member_statistics,
)

N_CELLS, K, ALPHA = 120, 16, 0.05
THETA = np.linspace(-1.0, 1.0, 5)         # a one-parameter screening design (nominal at 0)


def _world(rng: np.random.Generator, load: np.ndarray) -> np.ndarray:
    """Log band energies of one nuisance draw: heavy-tailed common factors (Student t, 2.5
    degrees of freedom) on ``load`` plus independent cell scatter."""
    return load @ rng.standard_t(2.5, load.shape[1]) * 0.15 + 0.05 * rng.standard_normal(N_CELLS)


def _case(seed: int, effect: float, directions: np.ndarray, load: np.ndarray
          ) -> tuple[list[Design], np.ndarray, object]:
    """A budget from K members, the nominal residual and each hypothesis's design residuals
    (whitened) for a measurement with ``effect`` x the first direction."""
    rng = np.random.default_rng(seed)
    meas = _world(rng, load) - effect * directions[0]
    rho_members = np.array([_world(rng, load) - meas for _ in range(K)])
    rho_nominal = _world(rng, load) - meas
    noise = np.full(N_CELLS, 0.01)
    budget = build_budget([(f"c{i}", "b") for i in range(N_CELLS)], noise, rho_members,
                          nominal=rho_nominal)
    r0 = budget.whiten(rho_nominal)
    designs = [Design(f"h{i}", THETA[:, None],
                      np.array([budget.whiten(rho_nominal + t * a) for t in THETA]),
                      np.zeros(1)) for i, a in enumerate(directions)]
    return designs, r0, budget


def _directions(rng: np.random.Generator, load: np.ndarray) -> np.ndarray:
    """Four hypothesis directions (0.3 log units per unit parameter): two along the common
    factors (where the road's scatter is), two in random cells."""
    d = np.zeros((4, N_CELLS))
    d[0], d[1] = load[:, 0], load[:, 1]
    d[2:, rng.choice(N_CELLS, 20, replace=False)] = 1.0
    d[3:, rng.choice(N_CELLS, 20, replace=False)] = 1.0
    return 0.3 * d / np.abs(d).max(axis=1, keepdims=True)


@pytest.fixture(scope="module")
def geometry() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(11)
    load = np.zeros((N_CELLS, 2))
    load[:40, 0] = 1.0      # a band of one quantity moves together...
    load[40:70, 1] = 1.0    # ...and another
    return load, _directions(rng, load)


def test_calibration_holds_the_false_alarm_rate_the_plain_threshold_exceeds(
        geometry: tuple[np.ndarray, np.ndarray]) -> None:
    load, directions = geometry
    calibrated = plain = 0
    trials = 120
    for seed in range(trials):
        designs, r0, budget = _case(seed, 0.0, directions, load)
        ev = calibrated_evidence(budget, r0, designs, ALPHA)
        calibrated += any(e.significant for e in ev)
        plain += any(e.statistic > e.threshold / e.scale for e in ev)
        assert all(e.scale >= 1.0 and e.null_max >= e.null_mean >= 0.0 for e in ev)
    # family-wise alpha = 0.05 over the four hypotheses; 120 trials: 6 expected, 12 is beyond
    # the binomial 99.9 % quantile
    assert calibrated <= 12, (calibrated, plain)
    assert plain >= 2 * max(calibrated, 1), (calibrated, plain)


def test_an_effect_of_a_few_budget_deviations_is_found_in_its_own_direction(
        geometry: tuple[np.ndarray, np.ndarray]) -> None:
    load, directions = geometry
    # the effect in random cells (direction 2 moved first): 0.3 x 0.3 = 0.09 log units on 20
    # cells, where each cell's own scatter is about 0.07 -- between the design's nominal and
    # next point (0.5): the linearised (score) statistic finds it, no design point does
    order = [2, 0, 1, 3]
    found = named_other = 0
    for seed in range(40):
        designs, r0, budget = _case(1000 + seed, 0.3, directions[order], load)
        ev = calibrated_evidence(budget, r0, designs, ALPHA)
        found += ev[0].significant
        named_other += any(e.significant for e in ev[1:]) and not ev[0].significant
    assert found >= 34, found
    assert named_other <= 2, named_other


def test_a_design_that_does_not_move_the_residuals_has_no_evidence(
        geometry: tuple[np.ndarray, np.ndarray]) -> None:
    load, directions = geometry
    _, r0, budget = _case(5, 0.0, directions, load)
    flat = Design("flat", THETA[:, None], np.tile(r0, (THETA.size, 1)), np.zeros(1))
    null = member_statistics(budget, r0, flat)
    assert np.allclose(null, 0.0, atol=1e-9)
    (ev,) = calibrated_evidence(budget, r0, [flat], ALPHA)
    assert ev.statistic == pytest.approx(0.0, abs=1e-9) and ev.scale == 1.0
    assert not ev.significant


def test_bad_input_is_named(geometry: tuple[np.ndarray, np.ndarray]) -> None:
    load, directions = geometry
    designs, r0, budget = _case(5, 0.0, directions, load)
    with pytest.raises(CalibrationError, match="'h0' needs k >= 1"):
        calibrated_evidence(budget, r0, [Design("h0", THETA[:, None], designs[0].residuals[:2],
                                                None)], ALPHA)
    with pytest.raises(CalibrationError, match="alpha"):
        calibrated_evidence(budget, r0, designs, 1.5)
    few = build_budget([("c", "b"), ("d", "b")], np.ones(2), np.ones((3, 2)),
                       nominal=np.ones(2))
    with pytest.raises(CalibrationError, match="leave-one-out"):
        member_statistics(few, np.zeros(2), Design("h", np.zeros((1, 1)), np.zeros((1, 2)),
                                                   None))


def test_the_mesh_bias_term_enters_the_members_null(
        geometry: tuple[np.ndarray, np.ndarray]) -> None:
    """A measurement carries the discretisation bias the members (all on the model's mesh)
    lack: with a bias estimate b each member plays the measurement as u_j + b and u_j - b, so
    the null of a hypothesis along b grows (by less than one chi-square unit: the budget
    already whitens b's direction), one across it barely moves."""
    load, directions = geometry
    rng = np.random.default_rng(3)
    meas = _world(rng, load)
    members = np.array([_world(rng, load) - meas for _ in range(K)])
    rho0 = _world(rng, load) - meas
    labels, noise = [(f"c{i}", "b") for i in range(N_CELLS)], np.full(N_CELLS, 0.01)
    b = directions[2]

    def null(direction: np.ndarray, bias: np.ndarray | None) -> np.ndarray:
        budget = build_budget(labels, noise, members, nominal=rho0, bias=bias)
        design = Design("h", THETA[:, None],
                        np.array([budget.whiten(rho0 + t * direction) for t in THETA]),
                        np.zeros(1))
        return member_statistics(budget, budget.whiten(rho0), design)

    along, plain = null(b, b), null(b, None)
    assert along.shape == (2 * K,) and plain.shape == (K,)
    assert 0.2 < along.mean() - plain.mean() < 1.0, (along.mean(), plain.mean())
    assert abs(null(directions[3], b).mean() - null(directions[3], None).mean()) < 0.2


def test_the_local_slope_finds_what_the_design_secant_misses(
        geometry: tuple[np.ndarray, np.ndarray]) -> None:
    """A response that is not quadratic over the design (as the mounts' over x 0.2 ... 5):
    near the nominal point it moves 20 cells (direction ``a``, saturating), far out it moves
    20 others (``b``, cubic). The quadratic surfaces' gradient at the nominal point is then
    mostly ``b``; an effect at coded -0.2 (between the nominal point and the design's next,
    -0.5) lies along ``a``. The central-difference slope at the nominal point finds it; the
    secant rarely does."""
    load, directions = geometry
    a = directions[2] / 0.3                         # unit entries on 20 cells
    b = np.zeros(N_CELLS)                           # ... and on 20 others
    b[np.random.default_rng(7).choice(np.flatnonzero(a == 0.0), 20, replace=False)] = 1.0
    step = 0.1

    def response(t: float) -> np.ndarray:
        return 0.3 * np.tanh(3.0 * t) / np.tanh(0.6) * 0.3 * a + 3.0 * t ** 3 * b

    found = {"slope": 0, "secant": 0}
    for seed in range(40):
        rng = np.random.default_rng(2000 + seed)
        meas = _world(rng, load) + response(-0.2)
        members = np.array([_world(rng, load) - meas for _ in range(K)])
        rho0 = _world(rng, load) - meas
        budget = build_budget([(f"c{i}", "b") for i in range(N_CELLS)],
                              np.full(N_CELLS, 0.01), members, nominal=rho0)
        r0 = budget.whiten(rho0)
        design = np.array([budget.whiten(rho0 + response(t)) for t in THETA])
        slope = (budget.whiten(rho0 + response(step))
                 - budget.whiten(rho0 + response(-step)))[:, None] / (2 * step)
        for kind, s in (("slope", slope), ("secant", None)):
            (ev,) = calibrated_evidence(budget, r0, [Design("h", THETA[:, None], design,
                                                            np.zeros(1), s)], ALPHA)
            found[kind] += ev.significant
    assert found["slope"] >= 34, found
    assert found["secant"] <= 5, found         # measured: 40 / 40 against 0 / 40
