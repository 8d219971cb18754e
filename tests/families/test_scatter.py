"""The ``scatter`` nuisance: every drawn factor within its tolerance, reproducible per seed,
keyed by quantity, applied where it says."""

from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.families import make_effect
from coach_rig_ros.families.scatter import QUANTITIES, draws, factor
from coach_rig_ros.synth.truth import truth_tyres, truth_vehicle
from tests.families.signature import SPEC


def test_factors_follow_the_truncated_normal_law() -> None:
    f = np.array([factor(s, "front.link_stiffness", 0.10) for s in range(4000)])
    assert np.all(np.abs(f - 1.0) <= 0.10 + 1e-15)
    # 2-sigma = tolerance: std of N(0, 0.05^2) truncated at 2 sigma is 0.05 * 0.880
    assert f.std() == pytest.approx(0.05 * 0.8796, rel=0.05)
    assert abs(f.mean() - 1.0) < 0.003
    assert factor(3, "x", 0.1) == factor(3, "x", 0.1) != factor(4, "x", 0.1)
    assert factor(3, "x", 0.0) == 1.0


def test_scatter_edits_every_listed_quantity_and_the_tyres() -> None:
    e = make_effect("scatter", seed=5.0)
    base = truth_vehicle(SPEC, ())
    v = truth_vehicle(SPEC, (e,))
    f = draws(e, base, ())
    assert {q for q, _ in QUANTITIES} <= set(f)
    assert v.front.link_stiffness == pytest.approx(base.front.link_stiffness
                                                   * f["front.link_stiffness"])
    assert v.rear.axle_mass == pytest.approx(base.rear.axle_mass * f["rear.axle_mass"])
    assert v.front.damper.force == pytest.approx(tuple(x * f["front.damper"]
                                                       for x in base.front.damper.force))
    for m0, m in zip(base.powertrain.mounts, v.powertrain.mounts, strict=True):
        k = f[f"powertrain.{m0.name}.stiffness"]
        assert m.stiffness == pytest.approx(tuple(k * s for s in m0.stiffness))
    t0, t1 = truth_tyres(()), truth_tyres((e,))
    for name in t0.tyres:
        r = t1.get(name).radial_stiffness / t0.get(name).radial_stiffness
        assert 0.92 <= r <= 1.08 and r != 1.0
