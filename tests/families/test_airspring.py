"""The ``airspring`` family (truth only): a smaller gas volume stiffens the air springs by the
polytropic law, moves the sprung-mass modes up, and the diagnosis has no extension for it."""

from __future__ import annotations

import math

import pytest

from coach_rig_ros.diagnosis.hypotheses import EXTENSION_FAMILIES
from coach_rig_ros.families import family, make_effect
from coach_rig_ros.synth.truth import truth_vehicle
from tests.families.signature import SPEC, assert_signature


def _gas_stiffness(law: object) -> float:
    """k_gas = n (p + p_atm) A^2 / V [N/m] at design height, from the law's own fields."""
    n, p, pa = law.polytropic_exponent, law.pressure, law.atmospheric_pressure  # type: ignore[attr-defined]
    return n * (p + pa) * law.area ** 2 / law.volume  # type: ignore[attr-defined]


def test_volume_scale_edits_the_chosen_axles_only() -> None:
    base = truth_vehicle(SPEC, ())
    v = truth_vehicle(SPEC, (make_effect("airspring", volume_scale=0.5, axle="rear"),))
    assert v.front.airspring == base.front.airspring
    assert v.rear.airspring.volume == pytest.approx(0.5 * base.rear.airspring.volume)
    assert math.isclose(_gas_stiffness(v.rear.airspring),
                        2.0 * _gas_stiffness(base.rear.airspring), rel_tol=1e-12)
    both = truth_vehicle(SPEC, (make_effect("airspring", volume_scale=0.8),))
    assert both.front.airspring.volume == pytest.approx(0.8 * base.front.airspring.volume)


def test_it_is_outside_every_model_extension() -> None:
    assert not family("airspring").diagnosable
    assert "airspring" not in EXTENSION_FAMILIES


@pytest.mark.slow
def test_airspring_changes_the_sprung_mass_response() -> None:
    """Default volume x0.6: the gas stiffness x1.67 -- stiffer springs transmit more of the
    road into the sprung mass at 0-3 Hz (body accelerations, strokes, vertical spindle forces,
    strains 2-3x the energy), while the vertical spindle forces above the sprung-mass modes
    stay."""
    assert_signature("airspring", {"ACDNVZ": "+", "FDAVZ": "+", "DDAVBZ": "+", "TCX04_VB": "+"},
                     ("FFAVZ@3-8", "FFAVZ@12-20", "FDAVZ@20-45", "FFAHZ@3-8"))
