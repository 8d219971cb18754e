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


def test_vehicle_part_on_the_rig_and_on_its_tyres() -> None:
    """The coach on its tyres: the tyres in series with the suspension put its bounce and pitch
    below the rig's (spindles held by rods of 1e8 N/m); the parts' own modes are reported; the
    axle loads are the configured targets."""
    from coach_rig_ros.simulation import ModelSpec, build_simulator
    from coach_rig_ros.studies.vehicle_info import free_modes, vehicle_info_text
    from coach_rig_ros.vehicle.assembly import system_modes

    spec = ModelSpec(element_length=1.0, cb_modes=60)
    free = {m.name: m for m in free_modes(spec, 40.0)}
    rig = system_modes(build_simulator(spec, "rig").static)
    for group, name in (("body_z", "body bounce"), ("body_pitch", "body pitch")):
        on_rig = rig.frequencies_hz[rig.dominant(group)]
        assert 0.5 < free[name].frequency_hz < on_rig, (name, free[name], on_rig)
        assert free[name].share > 0.3
    assert {"front_carrier_L", "front_carrier_R", "rear_axle", "powertrain"} <= set(free)
    text = vehicle_info_text(spec, 40.0)
    assert "vehicle on the rig" in text and "free on its tyres at 40 km/h" in text
    assert "(targets 5600.0 / 8900.0 kg: +0.00 / -0.00 %)" in text


def test_model_info_cli_prints_the_vehicle_unless_asked_not_to(tmp_path: object) -> None:
    import subprocess
    import sys
    from pathlib import Path

    exe = str(Path(sys.executable).with_name("coach-rig"))
    small = ["--element-length", "1.0", "--cb-modes", "60", "--modes", "8"]
    full = subprocess.run([exe, "model", "info", *small], capture_output=True, text=True,
                          timeout=300)
    assert full.returncode == 0, full.stderr
    assert "rigid-body modes 6" in full.stdout and "body bounce" in full.stdout
    body = subprocess.run([exe, "model", "info", *small, "--no-vehicle"], capture_output=True,
                          text=True, timeout=300)
    assert body.returncode == 0 and "vehicle" not in body.stdout
    assert full.stdout.startswith(body.stdout)
    bad = subprocess.run([exe, "model", "info", "--modes", "0"], capture_output=True, text=True)
    assert bad.returncode == 2 and "--modes: must be >= 1, got 0" in bad.stderr
