"""TDDI (thesis eq. 55-57) and pseudo-damage / D_rel (eq. 58-61)."""

from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.signals.damage import (
    DREL_BAND_DEFAULT,
    DamageError,
    SNCurve,
    in_band,
    miner_sum,
    relative_pseudo_damage,
)
from coach_rig_ros.signals.rainflow import pseudo_damage
from coach_rig_ros.signals.tddi import TDDIError, mean_tddi, tddi

FS = 512.0
T = np.arange(4096) / FS


def test_tddi_identical_is_zero_and_antiphase_sine_is_two() -> None:
    a = np.sin(2 * np.pi * 4.0 * T)
    assert tddi(a, a) == 0.0
    assert tddi(a, -a) == pytest.approx(2.0, abs=1e-12)
    assert tddi(a, np.zeros_like(a)) == pytest.approx(1.0, abs=1e-12)
    # normalised by the *measured* variance: a = measured
    assert tddi(a, 2 * a) == pytest.approx(1.0, abs=1e-12)
    assert tddi(2 * a, a) == pytest.approx(0.5, abs=1e-12)


def test_tddi_per_channel_and_mean_eq57() -> None:
    a = np.stack([np.sin(2 * np.pi * 3 * T), np.cos(2 * np.pi * 7 * T)], axis=1)
    f = np.stack([a[:, 0], -a[:, 1]], axis=1)
    g = tddi(a, f)
    np.testing.assert_allclose(g, [0.0, 2.0], atol=1e-12)
    assert mean_tddi(g) == pytest.approx(1.0)
    with pytest.raises(TDDIError, match="shape"):
        tddi(a, f[:, :1])
    with pytest.raises(TDDIError, match="no channels"):
        mean_tddi(np.empty(0))
    assert np.isinf(tddi(np.ones(10), np.zeros(10)))


def test_drel_identical_is_one_and_scaled_is_power_beta() -> None:
    rng = np.random.default_rng(1)
    x = np.cumsum(rng.standard_normal(20_000))
    d = pseudo_damage(x)
    assert relative_pseudo_damage(pseudo_damage(x.copy()), d) == 1.0
    assert relative_pseudo_damage(pseudo_damage(1.1 * x), d) == pytest.approx(1.1 ** 6,
                                                                              rel=1e-9)
    c = SNCurve(beta=4.5)
    assert pseudo_damage(1.1 * x, c) / pseudo_damage(x, c) == pytest.approx(1.1 ** 4.5,
                                                                           rel=1e-9)
    # +-10 % amplitude scatter is the thesis's 0.53-1.8 band (2.10.3)
    lo, hi = DREL_BAND_DEFAULT
    assert lo == pytest.approx(0.9 ** 6, abs=0.002)
    assert hi == pytest.approx(1.1 ** 6, abs=0.03)


def test_knee_haibach_slope_below_and_basquin_above() -> None:
    curve = SNCurve(beta=6.0, knee_range=2.0)
    assert curve.haibach_slope == 11.0
    r = np.array([1.0, 2.0, 4.0])
    n = np.ones(3)
    # w(S) = S^6 above the knee, 2^6 (S/2)^11 below: continuous at S_e = 2
    assert miner_sum(r, n, curve) == pytest.approx(2.0 ** 6 * 0.5 ** 11 + 2.0 ** 6 + 4.0 ** 6)
    assert miner_sum(r, 0.5 * n) == pytest.approx(0.5 * (1 + 2.0 ** 6 + 4.0 ** 6))
    # a knee only lowers damage, and matters less for large ranges
    rng = np.random.default_rng(2)
    x = np.cumsum(rng.standard_normal(5000))
    assert pseudo_damage(x, SNCurve(6.0, 5.0)) < pseudo_damage(x)


def test_damage_errors_and_band() -> None:
    with pytest.raises(DamageError, match="beta"):
        SNCurve(beta=0.0)
    with pytest.raises(DamageError, match="knee_range"):
        SNCurve(knee_range=-1.0)
    with pytest.raises(DamageError, match=r"unknown key sn_curve\.slope"):
        SNCurve.from_dict({"slope": 5})
    with pytest.raises(DamageError, match="ranges"):
        miner_sum(np.array([-1.0]), np.array([1.0]))
    np.testing.assert_array_equal(in_band(np.array([0.52, 0.53, 1.0, 1.8, 1.81, np.nan])),
                                  [False, True, True, True, False, False])
    assert np.isnan(relative_pseudo_damage(0.0, 0.0))
    assert np.isinf(relative_pseudo_damage(1.0, 0.0))
