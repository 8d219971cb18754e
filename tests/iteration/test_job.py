"""Job-level config: drive units decide the identification noise of force drives."""

from __future__ import annotations

from coach_rig_ros.iteration.job import load_iteration_config, with_drive_units


def test_force_drives_get_force_rms() -> None:
    cfg = load_iteration_config(None, {"n_drives": 3, "noise": {"rms": [0.001],
                                                                "force_rms": 3000.0}})
    out = with_drive_units(cfg, ("m", "N", "m"))
    assert out.noise.rms == (0.001, 3000.0, 0.001)
    assert with_drive_units(cfg, ("m", "m", "m")) is cfg  # displacement: unchanged
    per = load_iteration_config(None, {"n_drives": 3, "noise": {"rms": [1e-3, 2e3, 1e-3]}})
    assert with_drive_units(per, ("m", "N", "m")) is per  # explicit per-drive values win
