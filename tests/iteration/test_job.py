"""Job level: drive units decide the identification noise of force drives; resuming with new
stopping criteria."""

from __future__ import annotations

from pathlib import Path

import pytest

from coach_rig_ros.config import ConfigError
from coach_rig_ros.iteration.job import load_iteration_config, run_job, with_drive_units
from coach_rig_ros.timehistory import TimeHistory
from tests.iteration.conftest import FS, iteration_config, true_drive
from tests.iteration.plants import ModalPlant


def test_force_drives_get_force_rms() -> None:
    cfg = load_iteration_config(None, {"n_drives": 3, "noise": {"rms": [0.001],
                                                                "force_rms": 3000.0}})
    out = with_drive_units(cfg, ("m", "N", "m"))
    assert out.noise.rms == (0.001, 3000.0, 0.001)
    assert with_drive_units(cfg, ("m", "m", "m")) is cfg  # displacement: unchanged
    per = load_iteration_config(None, {"n_drives": 3, "noise": {"rms": [1e-3, 2e3, 1e-3]}})
    assert with_drive_units(per, ("m", "N", "m")) is per  # explicit per-drive values win


def test_resume_takes_new_stopping_criteria_and_refuses_other_changes(tmp_path: Path) -> None:
    """A finished job asked for more iterations continues from its checkpoint (no completed
    iteration redone); a changed gain is refused, naming the key."""
    plant = ModalPlant(FS)
    w = plant(true_drive(duration=30.0))
    target = TimeHistory(tuple(f"r{i}" for i in range(6)), ("m",) * 6, FS, w)
    names, units = ("d0", "d1", "d2"), ("m",) * 3
    first = run_job(plant, target, iteration_config(max_iterations=1, target_tddi=0.0),
                    tmp_path, names, units)
    assert first.result.status == "max_iterations" and len(first.result.history.records) == 2
    more = run_job(plant, target, iteration_config(max_iterations=3, target_tddi=0.0),
                   tmp_path, names, units)
    assert more.resumed_from == 2
    recs = more.result.history.records
    assert [r.iteration for r in recs] == [0, 1, 2, 3]
    assert _first_two(recs) == _first_two(first.result.history.records)
    assert more.result.status == "max_iterations"
    with pytest.raises(ConfigError, match=r"cannot resume.*gain: 0\.5 -> 0\.9"):
        run_job(plant, target, iteration_config(max_iterations=5, gain=0.9, target_tddi=0.0),
                tmp_path, names, units)


def _first_two(records: tuple) -> list:
    return [(r.iteration, r.tddi, r.gain, r.accepted) for r in records[:2]]


def test_target_fade_tapers_both_ends_and_rejects_too_long_fades() -> None:
    from coach_rig_ros.iteration.rpc import IterationError, RPCIteration

    plant = ModalPlant(FS)
    w = plant(true_drive(duration=30.0))
    it = RPCIteration(plant, w, iteration_config(target_fade=2.0))
    n = round(2.0 * FS)
    assert it.target[0] == pytest.approx(0.0, abs=1e-15) and abs(it.target[-1]).max() < \
        1e-3 * abs(w).max()
    assert (it.target[n:-n] == w[n:-n]).all()              # the middle is untouched
    assert (abs(it.target[:n]) <= abs(w[:n]) + 1e-15).all()
    with pytest.raises(IterationError, match="target_fade 20 s"):
        RPCIteration(plant, w, iteration_config(target_fade=20.0))
