"""The ``tyre_radial`` family (truth only): every tyre's radial stiffness and damping scaled;
refused on the rig (no tyres)."""

from __future__ import annotations

import pytest

from coach_rig_ros.families import make_effect
from coach_rig_ros.synth.truth import TruthError, apply_effects, truth_tyres
from tests.families.signature import SPEC


def test_radial_stiffness_of_every_tyre() -> None:
    t0, t1 = truth_tyres(()), truth_tyres((make_effect("tyre_radial", scale=1.3),))
    for k in t0.tyres:
        assert t1.get(k).radial_stiffness == pytest.approx(1.3 * t0.get(k).radial_stiffness)
        assert t1.get(k).radial_damping == pytest.approx(1.3 * t0.get(k).radial_damping)
        assert t1.get(k).longitudinal_stiffness == t0.get(k).longitudinal_stiffness
    with pytest.raises(TruthError, match="tyre_radial acts on the tyres"):
        apply_effects(SPEC, ["tyre_radial"], mode="rig")
