"""The ``clipping`` family (truth only): one channel clipped at a multiple of its rms, after the
run; the others untouched."""

from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.families import EffectError, make_effect
from coach_rig_ros.synth.truth import TruthModel, output_only
from coach_rig_ros.timehistory import TimeHistory
from tests.families.signature import SPEC


def test_one_channel_clipped_at_its_rms_multiple() -> None:
    rng = np.random.default_rng(0)
    data = rng.standard_normal((4096, 2))
    h = TimeHistory(("ACFNHZ", "DFAVZ"), ("g", "mm"), 512.0, data)
    eff = make_effect("clipping", channel="ACFNHZ", level=1.5)
    assert output_only(eff)
    out = TruthModel(SPEC, (eff,)).record(h)
    c = 1.5 * np.sqrt(np.mean(data[:, 0] ** 2))
    assert np.max(np.abs(out.data[:, 0])) == pytest.approx(c)
    # a Gaussian signal exceeds 1.5 rms 13 % of the time: those samples are at the clip
    assert np.mean(np.abs(out.data[:, 0]) == c) == pytest.approx(0.134, abs=0.02)
    np.testing.assert_array_equal(out.data[:, 1], data[:, 1])
    np.testing.assert_array_equal(h.data, data)                  # a copy
    with pytest.raises(EffectError, match="no channel 'XX'"):
        TruthModel(SPEC, (make_effect("clipping", channel="XX"),)).record(h)
