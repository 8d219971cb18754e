"""Default-config body at its default mesh, reduced with ~170 fixed-interface modes (slow)."""

from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.structure.bodyinwhite import build_body, load_body_config
from coach_rig_ros.structure.craig_bampton import CBOptions, build_flex_body
from coach_rig_ros.structure.info import model_info
from coach_rig_ros.structure.modeshapes import free_modes


@pytest.mark.slow
def test_default_body_reduced_with_170_modes() -> None:
    body = build_body(load_body_config())
    fb = build_flex_body(body, CBOptions(n_modes=170), use_cache=False)
    cutoff = fb.fixed_interface_hz.max()
    full = free_modes(body.K, body.M, 60).frequencies_hz
    sel = (full > 0.1) & (full < 0.67 * cutoff)
    rel = (fb.flex.frequencies_hz[:full.size][sel] - full[sel]) / full[sel]
    assert np.abs(rel).max() < 0.01
    info = model_info(body, fb.flex, n_modes=26)
    assert 5.0 <= info.first_torsion_hz <= 9.0
    assert 8.0 <= info.first_vertical_bending_hz <= 13.0
    assert info.n_rigid == 6
