from __future__ import annotations

import json

import numpy as np
import pytest

from coach_rig_ros.config import ConfigError
from coach_rig_ros.iteration.inverse import InverseConfig
from coach_rig_ros.iteration.rpc import (
    IterationConfig,
    IterationConfigError,
    IterationError,
    IterationHistory,
    RPCIteration,
    identify,
)
from tests.iteration.conftest import FS, iteration_config, true_drive
from tests.iteration.plants import ModalPlant, ProgressiveSpringPlant


def test_linear_plant_converges_geometrically(plant: ModalPlant) -> None:
    """Exact-ish FRF, gain 0.5: the error contracts by (1 - alpha) = 0.5 per iteration."""
    w = plant(true_drive())
    cfg = iteration_config(gain=0.5, max_iterations=5, target_tddi=1e-6)
    it = RPCIteration(plant, w, cfg, drel=None)
    res = it.run()
    g = res.history.mean_tddi
    assert res.status == "max_iterations"
    assert len(g) == 6
    assert g[0] < 0.05  # u0 = J w is already close on a linear plant
    ratios = g[1:] / g[:-1]
    np.testing.assert_allclose(ratios[:4], 0.5, atol=0.06)
    rms = np.array([np.mean(r.rms_error) for r in res.history.records])
    np.testing.assert_allclose(rms[1:5] / rms[:4], 0.5, atol=0.06)
    assert all(r.accepted for r in res.history.records)
    # the best drive reproduces the target responses
    assert res.history.records[-1].max_tddi < 0.01


def test_finds_the_known_drive_back(plant: ModalPlant) -> None:
    u_true = true_drive()
    w = plant(u_true)
    res = RPCIteration(plant, w, iteration_config(gain=0.9, target_tddi=2e-3), drel=None).run()
    assert res.status == "converged"
    core = slice(512, -512)
    rel = np.linalg.norm(res.drive[core] - u_true[core]) / np.linalg.norm(u_true[core])
    assert rel < 0.01


def test_frf_update_converges_faster_on_progressive_spring() -> None:
    """Hardening springs: the low-level noise FRF underestimates the gain at the target level.

    Without the update the first correction overshoots (the guard has to revert); with the
    FRF re-estimated from the iteration records the linearisation is local and it converges
    in fewer iterations.
    """
    u_true = true_drive(seed=7)
    x_lin_rms = ModalPlant(FS).linear(u_true).std()
    plant = ProgressiveSpringPlant(FS, x0=4.0 * x_lin_rms)
    w = plant(u_true)
    counts = {}
    for update in (False, True):
        cfg = iteration_config(gain=0.8, target_tddi=0.02, max_iterations=20, frf_update=update)
        res = RPCIteration(plant, w, cfg, drel=None).run()
        assert res.status == "converged", (update, res.history.mean_tddi)
        counts[update] = res.history.records[-1].iteration
        assert all(r.frf_updated == (update and r.accepted) for r in res.history.records)
    assert counts[True] <= 6
    assert counts[False] >= 8
    assert counts[True] < counts[False]


def test_divergence_guard_reverts_and_recovers(plant: ModalPlant) -> None:
    w = plant(true_drive())
    events = []
    cfg = iteration_config(gain=3.0, max_iterations=8, target_tddi=1e-3, divergence_factor=1.2,
                           gain_reduction=0.5)
    it = RPCIteration(plant, w, cfg, drel=None,
                      callback=lambda phase, i, m: events.append((phase, i, dict(m))))
    res = it.run()
    recs = res.history.records
    assert not recs[1].accepted  # |1 - 3| = 2: the error doubles, the guard fires
    assert recs[1].mean_tddi > 1.2 * recs[0].mean_tddi
    assert recs[2].gain == pytest.approx(1.5)  # halved, from the best (iteration 0) drive
    assert all(r.accepted for r in recs[2:])
    assert res.status == "converged"
    assert recs[-1].mean_tddi < 0.1 * recs[0].mean_tddi
    assert min(r.mean_tddi for r in recs if r.accepted) == pytest.approx(
        it.state.best_mean_tddi)
    phases = [e[0] for e in events]
    assert phases[0] == "identification"
    assert phases[-1] == "done"
    assert any(e[0] == "iteration" and e[2]["accepted"] == 0.0 for e in events)


def test_stalls_when_gain_exhausted(plant: ModalPlant) -> None:
    """A plant that flips sign after identification can never be matched: the guard stalls."""
    w = plant(true_drive())
    calls = {"n": 0}

    def flipping(drive: np.ndarray) -> np.ndarray:
        calls["n"] += 1
        y = plant(drive)
        return y if calls["n"] == 1 else -y

    cfg = iteration_config(gain=0.8, min_gain=0.1, max_iterations=20)
    it = RPCIteration(flipping, w, cfg, drel=None)
    res = it.run()
    assert res.status == "stalled"
    assert it.state.gain < 0.1
    assert res.history.records[-1].gain == pytest.approx(0.1)


def test_history_json_roundtrip_with_drel(plant: ModalPlant) -> None:
    w = plant(true_drive())
    it = RPCIteration(plant, w, iteration_config(max_iterations=1),
                      channels=tuple(f"A{i}" for i in range(6)))
    res = it.run()
    rec = res.history.records[-1]
    assert rec.drel is not None
    assert len(rec.drel) == 6
    assert np.allclose(rec.drel, 1.0, atol=0.05)  # matched responses: same pseudo-damage
    text = res.history.to_json()
    back = IterationHistory.from_json(text)
    assert back == res.history
    assert json.loads(text)["channels"][0] == "A0"
    assert 0.9 < (res.history.mean_coherence or 0) <= 1.0


def test_response_weights_and_drive_gains(plant: ModalPlant) -> None:
    w = plant(true_drive())
    weights = (1.0, 1.0, 1.0, 1.0, 1.0, 0.0)
    cfg = iteration_config(response_weights=list(weights), drive_gains=[1.0, 0.5, 1.0],
                           max_iterations=2, target_tddi=0.0)
    res = RPCIteration(plant, w, cfg, drel=None).run()
    r = res.history.records[-1]
    assert r.mean_tddi == pytest.approx(np.mean(r.tddi[:5]))  # the unweighted one is excluded


def test_target_rms_scaling_makes_the_iteration_unit_free(plant: ModalPlant) -> None:
    """With ``response_scaling: target_rms`` a response measured in other units (here one
    channel x 1e4, as newtons beside m/s^2) gives the same drive as before; with ``unit``
    weights that channel takes over the least-squares fit and the others are left worse."""
    u_true = true_drive()
    scale = np.array([1.0, 1.0, 1.0, 1.0, 1.0, 1e4])
    w = plant(u_true)

    def scaled(d: np.ndarray) -> np.ndarray:
        return plant(d) * scale

    # a plant that the 3 drives cannot reproduce exactly: the weighting decides the compromise
    cfg = iteration_config(max_iterations=2, target_tddi=0.0, inverse={
        "band": [0.5, 40.0], "epsilon": 1e-4})
    w_off = w + 0.3 * np.roll(w, 97, axis=0)[:, ::-1]  # not in the plant's output space
    rel = RPCIteration(plant, w_off, iteration_config(
        max_iterations=2, target_tddi=0.0, response_scaling="target_rms"), drel=None).run()
    rel_scaled = RPCIteration(scaled, w_off * scale, iteration_config(
        max_iterations=2, target_tddi=0.0, response_scaling="target_rms"), drel=None).run()
    np.testing.assert_allclose(rel_scaled.drive, rel.drive, rtol=1e-6,
                               atol=1e-9 * np.abs(rel.drive).max())
    unit = RPCIteration(scaled, w_off * scale, cfg, drel=None).run()
    g_rel = np.asarray(rel_scaled.history.records[-1].tddi)
    g_unit = np.asarray(unit.history.records[-1].tddi)
    assert g_unit[5] < g_rel[5]  # unscaled, the big channel is fitted best ...
    assert g_unit[:5].mean() > g_rel[:5].mean()  # ... at the others' expense
    with pytest.raises(IterationError, match="no content in the band"):
        RPCIteration(plant, np.column_stack([w[:, :5], np.zeros(len(w))]), iteration_config(
            response_scaling="target_rms"), drel=None)
    with pytest.raises(ConfigError, match="response_scaling"):
        iteration_config(response_scaling="peak")


def test_config_errors_name_the_key() -> None:
    with pytest.raises(ConfigError, match=r"unknown key welch\.segment"):
        iteration_config(welch={"segment": 512})
    with pytest.raises(ConfigError, match="divergence_factor"):
        iteration_config(divergence_factor=0.9)
    with pytest.raises(IterationConfigError, match=r"inside noise\.band"):
        IterationConfig(n_drives=3, sample_rate=FS, inverse=InverseConfig(band=(0.1, 45.0)))
    cfg = iteration_config()
    assert IterationConfig.from_dict(cfg.to_dict()) == cfg


def test_plant_and_target_errors(plant: ModalPlant) -> None:
    w = plant(true_drive())
    cfg = iteration_config()
    with pytest.raises(IterationError, match="under-determined"):
        RPCIteration(plant, w[:, :2], cfg)
    with pytest.raises(IterationError, match="shape"):
        identify(lambda d: d[:-1], cfg)
    bad = w.copy()
    bad[10, 4] = np.inf
    with pytest.raises(IterationError, match=r"channel\(s\) \[4\]"):
        RPCIteration(plant, bad, cfg)
    it = RPCIteration(plant, w, iteration_config(max_iterations=0), drel=None)
    it.step()
    assert it.done
    with pytest.raises(IterationError, match="already finished"):
        it.step()


def test_bundled_iteration_yaml_loads() -> None:
    cfg = IterationConfig.from_yaml()
    assert cfg.n_drives == 10
    assert cfg.sample_rate == 512.0
    assert cfg.inverse.band == (0.5, 45.0)
    assert IterationConfig.from_yaml(n_drives=11).n_drives == 11
    with pytest.raises(ConfigError, match=r"iteration\.gain"):
        IterationConfig.from_yaml(gain="fast")


def test_non_finite_response_is_reverted(plant: ModalPlant) -> None:
    w = plant(true_drive())
    calls = {"n": 0}

    def glitchy(drive: np.ndarray) -> np.ndarray:
        calls["n"] += 1
        y = plant(drive)
        if calls["n"] == 3:  # identification, iteration 0, then a NaN burst in iteration 1
            y[100:110, 2] = np.nan
        return y

    res = RPCIteration(glitchy, w, iteration_config(max_iterations=3, target_tddi=0.0),
                       drel=None).run()
    recs = res.history.records
    assert not recs[1].accepted
    assert recs[1].mean_tddi == np.inf
    assert recs[2].accepted
    assert recs[2].gain == pytest.approx(0.25)
    assert np.isfinite(res.response).all()
