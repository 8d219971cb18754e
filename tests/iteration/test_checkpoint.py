from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.iteration.checkpoint import (
    CheckpointError,
    load_checkpoint,
    resume,
    save_checkpoint,
)
from coach_rig_ros.iteration.rpc import IterationError, RPCIteration
from tests.iteration.conftest import iteration_config, true_drive
from tests.iteration.plants import ModalPlant


def _save(it: RPCIteration, d: Path) -> None:
    save_checkpoint(d, it.config, it.state)


def _strip_time(records: tuple) -> list:
    return [(r.iteration, r.tddi, r.rms_error, r.drel, r.gain, r.accepted) for r in records]


def test_resume_gives_same_result_as_uninterrupted(plant: ModalPlant, tmp_path: Path) -> None:
    w = plant(true_drive())
    cfg = iteration_config(gain=3.0, max_iterations=6, target_tddi=0.0, frf_update=True)
    full = RPCIteration(plant, w, cfg).run()

    d = tmp_path / "ck"
    it = RPCIteration(plant, w, cfg)
    for _ in range(3):  # identification + iterations 0..2, a checkpoint after each
        it.step()
        _save(it, d)
    del it  # "killed"
    ck = load_checkpoint(d)
    assert ck.state.next_iteration == 3
    assert ck.config == cfg
    resumed = resume(d, plant, w)
    res = resumed.run(after_step=lambda x: _save(x, d))
    np.testing.assert_array_equal(res.drive, full.drive)
    np.testing.assert_array_equal(res.response, full.response)
    assert _strip_time(res.history.records) == _strip_time(full.history.records)
    assert res.status == full.status
    assert not all(r.accepted for r in res.history.records)  # the guard fired and resumed
    assert load_checkpoint(d).state.done
    assert sorted(p.name for p in d.iterdir()) == ["checkpoint.json", "checkpoint_0007.npz"]


def test_corrupt_checkpoints_are_detected(plant: ModalPlant, tmp_path: Path) -> None:
    w = plant(true_drive())
    it = RPCIteration(plant, w, iteration_config(max_iterations=3), drel=None)
    it.step()
    save_checkpoint(tmp_path, it.config, it.state)
    npz = tmp_path / "checkpoint_0001.npz"
    data = bytearray(npz.read_bytes())
    data[len(data) // 2] ^= 0xFF
    npz.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match=r"checkpoint_0001.npz: corrupt .*SHA-256"):
        load_checkpoint(tmp_path)

    save_checkpoint(tmp_path, it.config, it.state)
    man = tmp_path / "checkpoint.json"
    man.write_text(man.read_text()[:-40])
    with pytest.raises(CheckpointError, match=r"checkpoint\.json: corrupt checkpoint manifest"):
        load_checkpoint(tmp_path)

    save_checkpoint(tmp_path, it.config, it.state)
    doc = json.loads(man.read_text())
    doc["config"]["gain"] = -1.0
    man.write_text(json.dumps(doc))
    with pytest.raises(CheckpointError, match="invalid config"):
        load_checkpoint(tmp_path)

    with pytest.raises(CheckpointError, match="no checkpoint manifest"):
        load_checkpoint(tmp_path / "missing")


def test_resume_refuses_other_target(plant: ModalPlant, tmp_path: Path) -> None:
    w = plant(true_drive())
    it = RPCIteration(plant, w, iteration_config(), drel=None)
    it.step()
    save_checkpoint(tmp_path, it.config, it.state)
    with pytest.raises(IterationError, match="digest"):
        resume(tmp_path, plant, 2 * w)


def test_failed_write_keeps_previous_checkpoint(plant: ModalPlant, tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    w = plant(true_drive())
    it = RPCIteration(plant, w, iteration_config(), drel=None)
    it.step()
    save_checkpoint(tmp_path, it.config, it.state)
    it.step()

    def boom(*_a: object, **_k: object) -> str:
        raise OSError("disk full")

    monkeypatch.setattr("coach_rig_ros.iteration.checkpoint.json.dumps", boom)
    with pytest.raises(OSError, match="disk full"):
        save_checkpoint(tmp_path, it.config, it.state)
    monkeypatch.undo()
    ck = load_checkpoint(tmp_path)  # the manifest of iteration 0 and its npz are intact
    assert ck.state.next_iteration == 1


def test_checkpoint_after_identification_skips_noise_run(plant: ModalPlant,
                                                         tmp_path: Path) -> None:
    w = plant(true_drive())
    calls = {"n": 0}

    def counting(drive: np.ndarray) -> np.ndarray:
        calls["n"] += 1
        return plant(drive)

    it = RPCIteration(counting, w, iteration_config(max_iterations=1), drel=None)
    frf = it.identify()
    save_checkpoint(tmp_path, it.config, it.state)
    resumed = resume(tmp_path, counting, w, drel=None)
    np.testing.assert_array_equal(resumed.state.frf.H, frf.H)  # type: ignore[union-attr]
    resumed.run()
    assert calls["n"] == 3  # noise once, then iterations 0 and 1 only
