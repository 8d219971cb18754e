"""The ``sensor`` family: a rotated triad changes its own three channels and nothing else;
the same rotation applied after the run (the diagnosis's shortcut) is the same reading."""

from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.families import EffectError, make_effect
from coach_rig_ros.families.sensor import rotate_triads
from coach_rig_ros.synth.truth import output_only
from coach_rig_ros.timehistory import TimeHistory
from tests.families.signature import assert_signature, run


@pytest.mark.slow
def test_sensor_changes_its_own_triad_only() -> None:
    assert_signature("sensor", {"ACDOVZ": "-", "ACDOVY": "-"}, ())
    names, _, y0 = run(None)
    _, _, y1 = run("sensor")
    loc = str(make_effect("sensor")["location"])
    others = [i for i, n in enumerate(names) if not n.startswith(loc)]
    np.testing.assert_array_equal(y1[:, others], y0[:, others])
    # rotation about x keeps the x channel
    ix = names.index(loc + "X")
    np.testing.assert_allclose(y1[:, ix], y0[:, ix], rtol=1e-12, atol=1e-15)


@pytest.mark.slow
def test_a_rotated_sensor_applied_after_the_run_is_the_same_reading() -> None:
    """``rotate_triads`` on the nominal history == the rotation inside the run (the shortcut
    the diagnosis takes for output-only effects); a displaced sensor is not output-only."""
    names, _, y0 = run(None)
    _, _, y1 = run("sensor")
    eff = make_effect("sensor")
    assert output_only(eff) and not output_only(make_effect("sensor", dx=0.1))
    h0 = TimeHistory(names, ("g",) * len(names), 100.0, y0)
    after = rotate_triads(h0, [eff])
    np.testing.assert_allclose(after.data, y1, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(h0.data, y0)          # the cached run is not modified
    with pytest.raises(EffectError, match="changes the run"):
        rotate_triads(h0, [make_effect("sensor", dz=0.05)])
    with pytest.raises(EffectError, match=r"ACXXX"):
        rotate_triads(h0, [make_effect("sensor", location="ACXXX")])
