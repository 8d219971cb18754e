"""Thesis 3.4 analogue on an analytic modal model: banded damping ratios from a CCF DOE.

Thesis table 2 ranges: DAMP_RATIO_1 1-11 %, DAMP_RATIO_2 4-18 %; truth 4 % and 8 %.
"""

from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.diagnosis.doe import Factor, ccf
from coach_rig_ros.diagnosis.response_surface import (
    WeightedSum,
    fit_response_surface,
    optimize_surface,
)
from coach_rig_ros.diagnosis.sensitivity import CCFConfig, EvaluatedHypothesis, fit
from tests.diagnosis.synthetic import modal_band_energies, modal_frf, modal_tddi

TRUE = np.array([0.04, 0.08])
FACTORS = (Factor("DAMP_RATIO_1", 0.01, 0.11), Factor("DAMP_RATIO_2", 0.04, 0.18))
H_MEAS = modal_frf(*TRUE)


def _hypothesis() -> EvaluatedHypothesis:
    e_meas = modal_band_energies(H_MEAS)

    def ev(p: dict[str, float]) -> np.ndarray:
        e = modal_band_energies(modal_frf(p["DAMP_RATIO_1"], p["DAMP_RATIO_2"]))
        return np.log(e / e_meas).ravel()
    return EvaluatedHypothesis("damping", FACTORS, ev, nominal=(0.01, 0.04))


def test_residual_surfaces_find_damping_and_refinement_converges() -> None:
    h = _hypothesis()
    one = fit(h, "ccf")
    assert one.evaluations == 10
    assert np.all(np.abs(one.theta / TRUE - 1) < 0.15)
    refined = fit(h, "ccf", ccf_config=CCFConfig(refinements=3))
    assert np.allclose(refined.theta, TRUE, rtol=1e-3)
    assert refined.evaluations <= 4 * 9 + 1
    assert np.allclose(fit(h, "lsq").theta, TRUE, rtol=1e-6)


def test_thesis_tddi_route_is_reproduced_and_its_bias_shown() -> None:
    """The thesis optimised equally weighted TDDI surfaces. The surfaces fit well (R^2 > 0.99),
    but TDDI is V-shaped at its minimum, so the quadratic optimum is biased -- the reason
    :func:`fit` fits surfaces to the residual vector and minimises their sum of squares."""
    d = ccf(FACTORS)
    Y = np.array([modal_tddi(H_MEAS, modal_frf(*p)) for p in d.physical])
    s = fit_response_surface(d, Y, [f"ch{j}" for j in range(Y.shape[1])])
    assert np.all(s.r2 > 0.99)
    opt = optimize_surface(s, WeightedSum.of(s.m))
    assert not any(opt.at_bound)
    err_tddi = np.max(np.abs(opt.physical / TRUE - 1))
    err_resid = np.max(np.abs(fit(_hypothesis(), "ccf").theta / TRUE - 1))
    assert err_resid < err_tddi
    assert opt.value == pytest.approx(float(np.sum(opt.predicted)))
