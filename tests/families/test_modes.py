"""The ``modes`` family: the channels its effect changes, and those it leaves alone; its
diagnosis extension reduces the body once for every count."""

from __future__ import annotations

from pathlib import Path

import pytest

from coach_rig_ros.families import make_effect
from coach_rig_ros.families.base import ExtensionContext
from coach_rig_ros.families.modes import FAMILY, MODES_RANGE
from coach_rig_ros.simulation import ModelSpec
from coach_rig_ros.synth.truth import truth_body
from tests.families.signature import assert_signature


@pytest.mark.slow
def test_modes_changes_expected_channels_only() -> None:
    assert_signature("modes", {"TCX09_BAK": "+", "ACBOVY": "+", "TCX03_HB": "+"},
                     ("FFAVZ", "FDAVZ", "FFAHX", "FDAHZ"))


def test_the_diagnosis_extension_builds_every_count_from_one_reduction(
        tmp_path: Path, eigen_solutions: list[int]) -> None:
    spec = ModelSpec(element_length=1.0, cb_modes=20, cache_dir=str(tmp_path))
    (ext,) = FAMILY.extensions(ExtensionContext(20, (), ()))
    assert ext.factors[0].high == MODES_RANGE * 20
    calls = eigen_solutions
    bodies = [truth_body(spec, ext.effects({"n_modes": n})) for n in (35, 21, 60)]
    assert calls == [MODES_RANGE * 20]      # the range's top, solved once
    assert [b.n_modes - 6 * b.n_interface for b in bodies] == [35, 21, 60]
    # the truth effect (no reduce_modes) solves its own count
    truth_body(spec, (make_effect("modes", n_modes=25),))
    assert calls == [60]                    # ... here cut from the cached 60-mode reduction
