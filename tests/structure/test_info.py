"""`coach-rig model info` table."""

from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.structure.bodyinwhite import build_body, load_body_config
from coach_rig_ros.structure.craig_bampton import CBOptions, build_flex_body
from coach_rig_ros.structure.info import model_info


def test_model_info_table(tmp_path: object) -> None:
    body = build_body(load_body_config(element_length=1.0))
    flex = build_flex_body(body, CBOptions(n_modes=60), use_cache=False).flex
    info = model_info(body, flex, n_modes=20)
    assert info.n_dof == body.n_dof
    assert info.mass == pytest.approx(10700.0)
    assert info.tuned_mass == pytest.approx(body.config.tuning.target_mass)
    assert info.n_interface == 33
    assert info.n_rigid == 6
    assert 5 <= info.first_torsion_hz <= 9
    assert 8 <= info.first_vertical_bending_hz <= 13
    assert len(info.modes) == 20
    assert [r.label for r in info.modes[:6]] == ["rigid"] * 6
    for r in info.modes[6:12]:
        assert r.cb_frequency_hz == pytest.approx(r.frequency_hz, rel=2e-2)
    text = info.format()
    assert f"dof {body.n_dof}" in text
    assert "torsion 1" in text
    assert "local (" in text
    assert "vertical bending 1" in text
    assert "TCX03_HB" in text
    assert np.isfinite(info.first_torsion_hz)


def test_model_info_text_from_config() -> None:
    from coach_rig_ros.structure.bodyinwhite import DEFAULT_CONFIG_PATH
    from coach_rig_ros.structure.info import model_info_text

    text = model_info_text(DEFAULT_CONFIG_PATH, element_length=1.0, n_modes=12)
    assert "mass    10700.0 kg" in text
    assert "without payload 7900.0 kg" in text
    assert "rigid-body modes 6" in text
