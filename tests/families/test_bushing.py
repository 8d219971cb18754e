"""The ``bushing`` family (truth only): link stiffness and damping of the chosen axle scaled."""

from __future__ import annotations

import pytest

from coach_rig_ros.families import family, make_effect
from coach_rig_ros.synth.truth import truth_vehicle
from tests.families.signature import SPEC


def test_link_stiffness_of_the_chosen_axle_only() -> None:
    base = truth_vehicle(SPEC, ())
    v = truth_vehicle(SPEC, (make_effect("bushing", scale=0.4, axle="rear"),))
    assert v.front == base.front
    assert v.rear.link_stiffness == pytest.approx(0.4 * base.rear.link_stiffness)
    assert v.rear.link_damping == pytest.approx(0.4 * base.rear.link_damping)
    assert not family("bushing").diagnosable
