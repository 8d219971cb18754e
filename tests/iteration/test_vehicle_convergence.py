"""Regression: the coach iteration converges against targets made by the same coach.

Targets are the 32 recorded accelerations of the coarse coach (1 m mesh, 60 CB modes) driven
by a known road-like displacement drive (4 mm rms vertical, 1 mm longitudinal/lateral). The
plant is ~10 % nonlinear at that level (dampers). Before the inverse was applied on the record's
own frequency grid (:class:`~coach_rig_ros.iteration.inverse.InverseFilter`), the time-aliased
FIR of ``J`` gave a mean TDDI of ~4 for ``u0 = J w`` and every correction diverged.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.channels import load_catalog
from coach_rig_ros.iteration.plants import vehicle_plant
from coach_rig_ros.iteration.rpc import IterationConfig, RPCIteration
from coach_rig_ros.iteration.synthetic import RoadLikeDrive, known_drive_targets, road_like_drive
from coach_rig_ros.rig.layout import load_layout
from coach_rig_ros.simulation import ModelSpec, build_simulator

pytestmark = pytest.mark.slow  # builds the coarse coach and runs an 8-iteration RPC loop
FS = 512.0


@pytest.fixture(scope="module")
def coarse_coach(tmp_path_factory: pytest.TempPathFactory) -> object:
    cache = Path(tmp_path_factory.mktemp("cb"))
    return build_simulator(ModelSpec(element_length=1.0, cb_modes=60, cache_dir=str(cache)))


def test_coach_iteration_converges_on_known_drive(coarse_coach: object) -> None:
    layout = load_layout("10ch")
    drive = road_like_drive(layout, FS, RoadLikeDrive(duration=30.0, seed=1))
    measured = known_drive_targets(coarse_coach, layout, drive, FS)
    target = measured.select(list(load_catalog().resolve("accelerations")))
    assert len(target.names) == 32
    cfg = IterationConfig.from_dict({
        "n_drives": 10, "sample_rate": FS, "max_iterations": 8, "target_tddi": 0.1,
        "welch": {"nperseg": 2048}, "noise": {"duration": 120.0, "rms": [0.002]}})
    plant = vehicle_plant(layout, "displacement", FS, coarse_coach, target.names)
    res = RPCIteration(plant, target.data, cfg, channels=target.names).run()
    recs = res.history.records
    means = np.array([r.mean_tddi for r in recs])
    assert res.status == "converged", means
    assert len(recs) <= 9  # iterations 0..8
    assert means[0] < 0.6  # u0 = J w is already a useful drive (was ~4)
    assert all(r.accepted for r in recs)  # no divergence guard
    assert np.all(np.diff(means) < 0)
    assert means[-1] <= 0.1
    # the zero drive has TDDI 1 on every channel: all channels improved far beyond it
    assert recs[-1].max_tddi < 0.35


def test_eleven_channel_rig_drives_the_left_front_lateral(tmp_path: Path) -> None:
    """The 11-channel layout needs the FL_y rod in the model (``ModelSpec.rig_inputs``); with
    pairwise control its FL_Y force actuator holds the front axle's lateral force against FR_Y.
    """
    from coach_rig_ros.simulation import rig_inputs_for

    assert rig_inputs_for("10ch") is None  # the vehicle config's rods
    inputs = rig_inputs_for("11ch")
    assert inputs is not None and "FL_y" in inputs and len(inputs) == 11
    sim = build_simulator(ModelSpec(element_length=1.0, cb_modes=60, rig_inputs=inputs,
                                    cache_dir=str(tmp_path / "cb")))
    layout = load_layout("11ch")
    units = layout.drive_units("pairwise")
    assert units[layout.index("FL_Y")] == "N" and units[layout.index("RR_Y")] == "m"
    n = int(4 * FS)
    drive = np.zeros((n, 11))
    t = np.arange(n) / FS
    drive[:, layout.index("FL_Y")] = 2000.0 * np.sin(2 * np.pi * 3.0 * t) * np.sin(
        np.pi * t / 4.0) ** 2
    out = vehicle_plant(layout, "pairwise", FS, sim, ("FFAVY", "FFAHY", "FDAVY"))(drive)
    assert np.isfinite(out).all()
    # the commanded lateral force reaches the left front spindle (servo-filtered)
    assert 0.8 < np.std(out[:, 0]) / np.std(drive[:, layout.index("FL_Y")]) < 1.2
    assert np.std(out[:, 2]) < 0.05 * np.std(out[:, 0])  # the rear left stays free laterally
