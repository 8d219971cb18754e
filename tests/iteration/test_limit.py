"""The reachable limit (iteration/limit.py) against plants whose limit is known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.iteration.inverse import band_limit
from coach_rig_ros.iteration.limit import LimitError, least_squares_drive, reachable_limit
from coach_rig_ros.iteration.noise import NoiseConfig, noise_drive
from coach_rig_ros.iteration.rpc import RPCIteration, identify
from tests.iteration.conftest import FS, iteration_config, true_drive
from tests.iteration.plants import ModalPlant, ProgressiveSpringPlant


class StaticRankDeficientPlant:
    """``y = D u``: 3 drives, 4 responses; the columns of ``D`` span the orthogonal complement
    of the unit vector ``q``, a response direction no drive reaches (``q^T D = 0``)."""

    def __init__(self, seed: int = 5) -> None:
        rng = np.random.default_rng(seed)
        self.q = np.array([0.5, -0.5, 0.5, 0.5])  # every response has a share of it
        basis, _ = np.linalg.qr(np.column_stack([self.q, rng.normal(size=(4, 3))]))
        self.D = basis[:, 1:] @ (np.diag([2.0, 1.0, 0.5]) @ rng.normal(size=(3, 3)))

    def __call__(self, drive: np.ndarray) -> np.ndarray:
        return drive @ self.D.T


def _band_noise(n_ch: int, seed: int, duration: float = 40.0) -> np.ndarray:
    return noise_drive(NoiseConfig(duration=duration, band=(2.0, 30.0), rms=(1.0,), seed=seed,
                                   fade=1.0), n_ch, FS)


def _static_case(weights: tuple[float, ...] | None = None
                 ) -> tuple[StaticRankDeficientPlant, np.ndarray, np.ndarray, object]:
    plant = StaticRankDeficientPlant()
    s = _band_noise(3, seed=11)
    e = 0.7 * _band_noise(1, seed=12)[:, 0]
    target = s @ plant.D.T + np.outer(e, plant.q)  # reachable part + unreachable direction
    cfg = iteration_config(response_weights=weights)
    return plant, target, e, cfg


def test_unreachable_direction_gives_the_analytic_floor() -> None:
    r"""Unit weights: the least-squares residual is exactly the unreachable component
    :math:`q\,e(t)`, so :math:`G_r = |q_r|\,\lVert e\rVert / \lVert a_r - \bar a_r\rVert`."""
    plant, target, e, cfg = _static_case()
    frf = identify(plant, cfg)
    lim = reachable_limit(target, cfg, frf, plant=plant, nonlinear=False)
    a = band_limit(target, FS, cfg.inverse.band)
    e_b = band_limit(e[:, None], FS, cfg.inverse.band)[:, 0]
    expected = np.abs(plant.q) * np.linalg.norm(e_b) / np.linalg.norm(a - a.mean(axis=0), axis=0)
    assert expected.min() > 0.05  # every channel has a visible floor
    np.testing.assert_allclose(lim.linear, expected, rtol=2e-3)
    np.testing.assert_allclose(lim.plant, expected, rtol=2e-3)  # linear plant: the same
    assert lim.mean_linear == pytest.approx(float(np.mean(expected)), rel=2e-3)
    # the least-squares drive is the reachable part's drive: D^+ a = s
    s = _band_noise(3, seed=11)
    core = slice(256, -256)
    rel = np.linalg.norm(lim.drive[core] - s[core]) / np.linalg.norm(s[core])
    assert rel < 5e-3


def test_weighted_floor_is_the_weighted_projection_residual() -> None:
    r"""With response weights the residual is :math:`(I - D (W^{1/2}D)^+ W^{1/2})\,a`."""
    weights = (4.0, 1.0, 0.25, 2.0)
    plant, target, _e, cfg = _static_case(weights)
    frf = identify(plant, cfg)
    lim = reachable_limit(target, cfg, frf, nonlinear=False)
    a = band_limit(target, FS, cfg.inverse.band)
    sw = np.sqrt(np.asarray(weights))
    u = np.linalg.lstsq(sw[:, None] * plant.D, (a * sw).T, rcond=None)[0]
    resid = a - (plant.D @ u).T
    expected = np.linalg.norm(resid, axis=0) / np.linalg.norm(a - a.mean(axis=0), axis=0)
    np.testing.assert_allclose(lim.linear, expected, rtol=2e-3)
    assert lim.plant is None and lim.nonlinear is None


def test_reachable_target_has_a_zero_floor_and_the_nonlinear_limit_agrees(
        plant: ModalPlant) -> None:
    """A target the modal plant produced itself is reachable: floors ~0. The least-squares
    drive of the interpolated FRF plays at ~0.016 on the plant; Gauss-Newton with the FRF
    updated from its records reaches the 1e-3 level in two steps, then stops after
    ``patience`` (5) runs without an improvement of at least 0.2 % + 5e-4."""
    target = plant(true_drive())
    cfg = iteration_config()
    frf = identify(plant, cfg)
    lim = reachable_limit(target, cfg, frf, plant=plant)
    assert lim.mean_linear < 0.01
    assert lim.mean_nonlinear is not None and lim.mean_nonlinear < 0.01
    assert lim.converged
    assert lim.nonlinear_runs <= 2 + 1 + 5
    assert lim.nonlinear_history[-1] < 0.1 * lim.nonlinear_history[0]


def test_nonlinear_limit_lies_below_the_ls_drive_through_the_plant_and_the_iteration() -> None:
    """Progressive springs: the least-squares drive of the noise-level FRF misses at the target
    level; Gauss-Newton on the plant gets below both it and 5 classic RPC iterations."""
    u_true = true_drive(seed=7)
    x_rms = ModalPlant(FS).linear(u_true).std()
    plant = ProgressiveSpringPlant(FS, x0=3.0 * x_rms)
    target = plant(u_true)
    cfg = iteration_config(max_iterations=5, target_tddi=0.0, frf_update=True)
    res = RPCIteration(plant, target, cfg, drel=None).run()
    lim = reachable_limit(target, cfg, identify(plant, cfg), plant=plant, max_runs=60)
    assert lim.converged
    assert lim.mean_plant is not None and lim.mean_nonlinear is not None
    assert lim.mean_nonlinear < lim.mean_plant
    best = min(r.mean_tddi for r in res.history.records if r.accepted)
    assert lim.mean_nonlinear <= best * 1.0001
    assert lim.mean_nonlinear == pytest.approx(min(lim.nonlinear_history))
    assert lim.mean_nonlinear < 0.5 * lim.nonlinear_history[0]


def test_limit_errors_name_the_problem() -> None:
    plant, target, _e, cfg = _static_case()
    frf = identify(plant, cfg)
    with pytest.raises(LimitError, match="needs a plant"):
        reachable_limit(target, cfg, frf)
    with pytest.raises(LimitError, match="rcond"):
        least_squares_drive(frf, target, cfg, np.ones(4), rcond=-1.0)
    flat = target.copy()
    flat[:, 2] = 0.0
    with pytest.raises(LimitError, match="r2"):
        reachable_limit(flat, iteration_config(evaluate_in_band=False), frf, nonlinear=False)
