"""The ``body_scatter`` nuisance: region stiffness and item masses drawn within tolerance; the
rebuilt body's modes move by about the square root of the stiffness scatter."""

from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.families import make_effect
from coach_rig_ros.families.body_scatter import draws
from coach_rig_ros.structure.bodyinwhite import PRIMARY_REGIONS, load_body_config
from coach_rig_ros.synth.truth import truth_body
from tests.families.signature import SPEC


def test_draws_cover_every_region_and_item_within_tolerance() -> None:
    cfg = load_body_config(SPEC.body_config, element_length=1.0)
    f = draws(make_effect("body_scatter", seed=2.0, stiffness=0.08, mass=0.05), cfg)
    assert {f"region.{r}" for r in PRIMARY_REGIONS} <= set(f)
    assert {f"mass.{k}" for k in (*cfg.nonstructural, *cfg.lumped)} <= set(f)
    reg = np.array([v for k, v in f.items() if k.startswith("region.")])
    assert np.all(np.abs(reg - 1) <= 0.08) and np.any(reg != 1.0)
    assert abs(f["mass.total"] - 1) <= 0.025


@pytest.mark.slow
def test_the_scattered_body_has_nearby_modes() -> None:
    """Stiffness within +-8 %: elastic frequencies within +-4 % (sqrt) plus the mass change,
    and not all equal to the nominal ones."""
    nom = truth_body(SPEC, ())
    sc = truth_body(SPEC, (make_effect("body_scatter", seed=2.0),))
    f0 = np.asarray(nom.frequencies_hz)[nom.n_rigid:nom.n_rigid + 10]
    f1 = np.asarray(sc.frequencies_hz)[sc.n_rigid:sc.n_rigid + 10]
    ratio = f1 / f0
    assert np.all(np.abs(ratio - 1) < 0.07) and np.max(np.abs(ratio - 1)) > 1e-3
