"""Anderson (multisecant) acceleration of the RPC update (iteration/rpc/loop.py, step 4a)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.config import ConfigError
from coach_rig_ros.iteration.checkpoint import resume, save_checkpoint
from coach_rig_ros.iteration.rpc import RPCIteration
from tests.iteration.conftest import FS, iteration_config, true_drive
from tests.iteration.plants import ModalPlant, ProgressiveSpringPlant


def test_anderson_removes_the_slow_directions_of_a_strongly_regularised_inverse(
        plant: ModalPlant) -> None:
    """Tikhonov epsilon 1e-2 leaves weak directions that the classic update contracts by
    ~0.75 per iteration; the Anderson combination of the stored runs removes them (measured:
    classic 0.0084 after 8 iterations, Anderson 1e-4). Iterations 0 and 1 are identical (no
    stored runs yet)."""
    w = plant(true_drive())
    runs = {}
    for acc in ("none", "anderson"):
        cfg = iteration_config(gain=0.5, max_iterations=8, target_tddi=0.0, acceleration=acc,
                               inverse={"band": [0.5, 40.0], "epsilon": 1e-2})
        runs[acc] = RPCIteration(plant, w, cfg, drel=None).run().history.mean_tddi
    np.testing.assert_allclose(runs["anderson"][:2], runs["none"][:2], rtol=1e-12)
    ratios = runs["none"][3:] / runs["none"][2:-1]
    assert (ratios > 0.6).all()  # the classic update is slow here
    assert runs["anderson"][-1] < 0.05 * runs["none"][-1]


def test_anderson_on_a_nonlinear_plant_beats_the_classic_update() -> None:
    """Progressive springs (x0 = 3 x the linear response RMS), FRF update on: measured after 8
    iterations classic 0.111, Anderson 0.057."""
    u_true = true_drive(seed=7)
    x_rms = ModalPlant(FS).linear(u_true).std()
    plant = ProgressiveSpringPlant(FS, x0=3.0 * x_rms)
    w = plant(u_true)
    best = {}
    for acc in ("none", "anderson"):
        cfg = iteration_config(gain=0.8, max_iterations=8, target_tddi=0.0, frf_update=True,
                               acceleration=acc)
        best[acc] = RPCIteration(plant, w, cfg, drel=None).run().history.mean_tddi.min()
    assert best["anderson"] < 0.7 * best["none"]


def test_anderson_run_resumes_exactly(plant: ModalPlant, tmp_path: Path) -> None:
    """The stored runs are part of the checkpoint: a resumed run equals the uninterrupted."""
    w = plant(true_drive())
    cfg = iteration_config(gain=0.5, max_iterations=6, target_tddi=0.0, acceleration="anderson",
                           anderson_depth=3, inverse={"band": [0.5, 40.0], "epsilon": 1e-2})
    full = RPCIteration(plant, w, cfg, drel=None).run()
    d = tmp_path / "ck"
    it = RPCIteration(plant, w, cfg, drel=None)
    for _ in range(4):
        it.step()
        save_checkpoint(d, it.config, it.state)
    assert it.state.past_drives is not None and len(it.state.past_drives) == 4
    res = resume(d, plant, w, drel=None).run()
    np.testing.assert_array_equal(res.drive, full.drive)
    assert [r.mean_tddi for r in res.history.records] == [
        r.mean_tddi for r in full.history.records]


def test_acceleration_settings_are_checked() -> None:
    with pytest.raises(ConfigError, match="acceleration"):
        iteration_config(acceleration="broyden")
    with pytest.raises(ConfigError, match="anderson_depth"):
        iteration_config(anderson_depth=0)
