from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.iteration.inverse import (
    InverseConfig,
    InverseError,
    apply_frequency_matrix,
    band_limit,
    inverse_frf,
)
from tests.iteration.conftest import FS, true_drive
from tests.iteration.plants import ModalPlant


def test_tikhonov_and_tsvd_are_left_inverses_in_band(plant: ModalPlant) -> None:
    freq = np.fft.rfftfreq(512, 1 / FS)
    h = plant.frf(freq)
    band = (freq >= 0.5) & (freq <= 40.0)
    for method, eps in [("tikhonov", 1e-8), ("tsvd", 1e-6)]:
        j = inverse_frf(h, freq, InverseConfig(method=method, epsilon=eps, band=(0.5, 40.0)))
        jh = np.matmul(j, h)
        np.testing.assert_allclose(jh[band], np.broadcast_to(np.eye(3), jh[band].shape),
                                   atol=1e-5)
        assert np.all(j[~band] == 0)


def test_tikhonov_equals_normal_equations_with_weights(plant: ModalPlant) -> None:
    freq = np.fft.rfftfreq(64, 1 / FS)[1:20]
    h = plant.frf(freq)
    w = np.array([1.0, 2.0, 0.5, 0.0, 1.0, 3.0])
    eps = 1e-2
    j = inverse_frf(h, freq, InverseConfig(epsilon=eps, band=(0.0, 64.0)), w)
    for k in range(freq.size):
        hk = h[k]
        smax = np.linalg.svd(np.sqrt(w)[:, None] * hk, compute_uv=False)[0]
        ref = np.linalg.solve(hk.conj().T @ np.diag(w) @ hk + eps * smax**2 * np.eye(3),
                              hk.conj().T @ np.diag(w))
        np.testing.assert_allclose(j[k], ref, rtol=1e-9, atol=1e-12)
    assert np.all(j[:, :, 3] == 0)  # zero weight: the response does not enter the drive


def test_tsvd_truncates_weak_direction() -> None:
    freq = np.array([1.0, 2.0])
    h = np.zeros((2, 3, 2), dtype=complex)
    h[:, 0, 0] = 1.0
    h[:, 1, 1] = 1e-4
    j = inverse_frf(h, freq, InverseConfig(method="tsvd", epsilon=1e-3, band=(0.0, 5.0)))
    assert j[0, 0, 0] == pytest.approx(1.0)
    assert np.all(j[:, 1, :] == 0)


def test_apply_frequency_matrix_reproduces_plant(plant: ModalPlant) -> None:
    """Filtering with the exact FRF on a 512-line grid equals the time-domain plant."""
    u = true_drive(duration=30.0)
    freq = np.fft.rfftfreq(1024, 1 / FS)
    y_freq = apply_frequency_matrix(plant.frf(freq), u)
    y = plant(u)
    core = slice(256, -256)  # away from the record ends (start-up transient, tail)
    rel = np.linalg.norm(y_freq[core] - y[core]) / np.linalg.norm(y[core])
    assert y_freq.shape == y.shape
    assert rel < 2e-3


def test_band_limit_removes_out_of_band_content() -> None:
    t = np.arange(4096) / FS
    x = np.column_stack([np.sin(2 * np.pi * 5 * t) + np.sin(2 * np.pi * 50 * t)])
    y = band_limit(x, FS, (0.5, 45.0))
    np.testing.assert_allclose(y[:, 0], np.sin(2 * np.pi * 5 * t), atol=1e-9)


def test_inverse_input_errors(plant: ModalPlant) -> None:
    freq = np.fft.rfftfreq(64, 1 / FS)
    h = plant.frf(freq)
    with pytest.raises(InverseError, match="response weights"):
        inverse_frf(h, freq, weights=np.zeros(6))
    with pytest.raises(InverseError, match="nf"):
        inverse_frf(h[1:], freq)
    with pytest.raises(InverseError, match="does not fit"):
        apply_frequency_matrix(np.zeros((33, 3, 6)), np.zeros((100, 3)))
    with pytest.raises(InverseError, match="method"):
        InverseConfig(method="lsqr")  # type: ignore[arg-type]


def test_inverse_filter_recovers_drive_on_record_grid(plant: ModalPlant) -> None:
    """Exact H on a coarse Welch grid, inverse on the record grid: J (H u) = u in the band."""
    from coach_rig_ros.iteration.inverse import InverseFilter

    u = true_drive(duration=30.0)
    freq = np.fft.rfftfreq(512, 1 / FS)
    inv = InverseFilter(plant.frf(freq), freq, u.shape[0], FS,
                        InverseConfig(epsilon=0.0, band=(0.5, 40.0)))
    assert inv.n_fft % 512 == 0 and inv.n_fft >= u.shape[0] + 1024
    u_rec = inv(plant(u))
    core = slice(256, -256)
    ref = band_limit(u, FS, (0.5, 40.0))
    rel = np.linalg.norm(u_rec[core] - ref[core]) / np.linalg.norm(ref[core])
    assert rel < 0.02
    with pytest.raises(InverseError, match="built for"):
        inv(plant(u)[:100])


def test_drive_scale_makes_the_inverse_unit_invariant(plant: ModalPlant) -> None:
    """A drive expressed in a 1e7 times smaller unit (N vs m) gets the same physical inverse
    when its scale is given; without it, Tikhonov treats it as a weak direction."""
    freq = np.fft.rfftfreq(256, 1 / FS)
    h = plant.frf(freq)
    cfg = InverseConfig(epsilon=1e-2, band=(0.5, 40.0))
    j = inverse_frf(h, freq, cfg)
    c = np.array([1.0, 1e7, 1.0])  # drive 1 in a unit whose numbers are 1e7 times larger
    h_c = h / c[None, None, :]
    j_c = inverse_frf(h_c, freq, cfg, drive_scale=c)
    np.testing.assert_allclose(j_c / c[None, :, None], j, atol=1e-9 * np.abs(j).max())
    j_bad = inverse_frf(h_c, freq, cfg)
    assert np.abs(j_bad[:, 1] / c[1] - j[:, 1]).max() > 0.1 * np.abs(j[:, 1]).max()
    with pytest.raises(InverseError, match="drive scales"):
        inverse_frf(h, freq, cfg, drive_scale=np.array([1.0, 0.0, 1.0]))
