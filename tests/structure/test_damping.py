"""Modal damping laws (thesis section 3.4) including Adams IF/STEP semantics."""

from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.config import ConfigError
from coach_rig_ros.structure.damping import (
    PRESETS,
    DampingError,
    DampingLaw,
    adams_step,
    damping_law,
    modal_damping_ratios,
)


def test_adams_default_cratio_including_if_edges() -> None:
    f = np.array([0.0, 0.0, 5.0, 99.9, 100.0, 500.0, 999.0, 1000.0, 5000.0])
    z = modal_damping_ratios(f, "adams_default", n_rigid=2)
    np.testing.assert_array_equal(z, [0, 0, 0.01, 0.01, 0.1, 0.1, 0.1, 1.0, 1.0])


def test_step_law_is_adams_cubic_step() -> None:
    law = PRESETS["thesis_step"]  # STEP(FXFREQ, 0, 0.116, 128, 1)
    f = np.array([0.0, 32.0, 64.0, 96.0, 128.0, 300.0])
    z = modal_damping_ratios(f, law, n_rigid=0)
    d = f[:5] / 128.0
    np.testing.assert_allclose(z[:5], 0.116 + (1 - 0.116) * d**2 * (3 - 2 * d))
    assert z[2] == pytest.approx(0.5 * (0.116 + 1.0))  # midpoint of the cubic
    assert z[5] == 1.0
    assert np.all(np.diff(z) >= 0)
    # smooth at both ends: zero slope
    eps = 1e-4
    assert (adams_step(eps, 0, 0.1, 1, 1) - 0.1) / eps < 1e-3
    assert (1 - adams_step(1 - eps, 0, 0.1, 1, 1)) / eps < 1e-3


def test_banded_nested_if_of_the_thesis() -> None:
    law = PRESETS["thesis_nested_if"]
    f = np.array([5.0, 10.0, 10.01, 20.0, 30.0, 40.0, 41.0, 200.0, 200.1])
    z = modal_damping_ratios(f, law, n_rigid=0)
    np.testing.assert_allclose(z, [0.034, 0.034, 0.092, 0.092, 0.27, 0.27, 0.211, 0.211, 1.0])


def test_rigid_modes_get_zero_and_overrides_apply_by_mode_number() -> None:
    law = damping_law({"kind": "constant", "ratio": 0.05, "overrides": {7: 0.2, 1: 0.3}})
    f = np.r_[np.zeros(6), 7.0, 11.0, 14.0]
    z = modal_damping_ratios(f, law)
    np.testing.assert_allclose(z, [0, 0, 0, 0, 0, 0, 0.2, 0.05, 0.05])
    with pytest.raises(DampingError, match="mode 12"):
        modal_damping_ratios(f, DampingLaw(kind="constant", overrides={12: 0.1}))


def test_law_config_is_validated() -> None:
    with pytest.raises(ConfigError, match="unknown key damp_ratio"):
        damping_law({"kind": "step", "damp_ratio": 0.1})
    with pytest.raises(ConfigError, match="not allowed"):
        damping_law({"kind": "rayleigh"})
    with pytest.raises(ConfigError, match="one ratio per band edge"):
        damping_law({"kind": "banded", "band_edges_hz": [10, 20], "band_ratios": [0.1]})
    with pytest.raises(ConfigError, match="must exceed"):
        damping_law({"kind": "step", "step_range_hz": 0.0})
    with pytest.raises(DampingError, match="unknown damping preset"):
        damping_law("thesis_best")
    assert damping_law("adams_default") is PRESETS["adams_default"]
