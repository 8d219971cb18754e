from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from coach_rig_ros.iteration.frf import (
    FRFError,
    WelchConfig,
    cross_spectra,
    estimate_frf,
    h1,
)
from coach_rig_ros.iteration.noise import NoiseConfig, noise_drive
from tests.iteration.conftest import FS
from tests.iteration.plants import ModalPlant


def test_h1_recovers_known_mimo_system_within_1_percent(plant: ModalPlant) -> None:
    """Noise-free 3 x 6 modal system: H1 within 1 % (row norm) wherever coherence > 0.95.

    Long record (1200 s, 74 averages of 32 s segments) so that the remaining estimator error
    (leakage of the Hann-windowed segments around the damped resonances) is below 1 %.
    """
    u = noise_drive(NoiseConfig(duration=1200.0, band=(0.25, 50.0), spectrum="white",
                                rms=(1.0,), seed=11), 3, FS)
    y = plant(u)
    r = estimate_frf(u, y, FS, WelchConfig(nperseg=4096))
    band = (r.freq >= 0.5) & (r.freq <= 40.0)
    h_true = plant.frf(r.freq)
    err = np.linalg.norm(r.H - h_true, axis=2) / np.linalg.norm(h_true, axis=2)
    good = (r.coherence > 0.95) & band[:, None]
    assert good.mean() > 0.9 * band.mean()  # nearly every line in the band qualifies
    assert err[good].max() < 0.01
    assert r.H.shape == (4096 // 2 + 1, 6, 3)
    assert r.coherence.shape == r.Syy.shape == (2049, 6)
    assert r.Suu.shape == (2049, 3, 3)
    # unexcited lines (above 50 Hz) get H = 0 rather than noise
    assert np.all(r.H[r.freq > 55.0] == 0)


def test_spectra_match_scipy_csd_and_coherence_drops_with_noise(plant: ModalPlant) -> None:
    rng = np.random.default_rng(0)
    u = noise_drive(NoiseConfig(duration=200.0, band=(0.25, 50.0), rms=(1.0,), seed=2), 3, FS)
    y = plant(u)
    y_noisy = y + 0.5 * rng.standard_normal(y.shape) * y.std(axis=0)
    w = WelchConfig(nperseg=512, overlap=0.5)
    s = cross_spectra(u, y_noisy, FS, w)
    for d, rr in [(0, 0), (2, 5), (1, 3)]:
        _, p = scipy.signal.csd(u[:, d], y_noisy[:, rr], FS, nperseg=512, noverlap=256)
        np.testing.assert_allclose(s.Syu[:, rr, d], p, rtol=1e-9, atol=1e-12 * np.abs(p).max())
    _, p = scipy.signal.csd(u[:, 1], u[:, 0], FS, nperseg=512, noverlap=256)
    np.testing.assert_allclose(s.Suu[:, 0, 1], p, rtol=1e-9, atol=1e-12 * np.abs(p).max())
    _, pyy = scipy.signal.welch(y_noisy[:, 4], FS, nperseg=512, noverlap=256)
    np.testing.assert_allclose(s.Syy[:, 4], pyy, rtol=1e-9, atol=1e-12 * pyy.max())
    clean = h1(cross_spectra(u, y, FS, w)).coherence
    noisy = h1(s).coherence
    band = (s.freq > 1) & (s.freq < 40)
    assert clean[band].mean() > 0.98
    # 50 % noise RMS on every response: coherence ~ S / (S + N), clearly below the clean one
    assert 0.4 < noisy[band].mean() < 0.95


def test_combine_equals_welch_over_all_segments(plant: ModalPlant) -> None:
    u = noise_drive(NoiseConfig(duration=64.0, band=(0.25, 50.0), rms=(1.0,), seed=4), 3, FS)
    y = plant(u)
    w = WelchConfig(nperseg=512, overlap=0.0)
    half = u.shape[0] // 2
    a = cross_spectra(u[:half], y[:half], FS, w)
    b = cross_spectra(u[half:], y[half:], FS, w)
    whole = cross_spectra(u, y, FS, w)
    c = a.combine(b)
    np.testing.assert_allclose(c.Syu, whole.Syu, rtol=1e-10, atol=1e-14)
    assert c.n_segments == whole.n_segments


def test_input_errors() -> None:
    with pytest.raises(FRFError, match="even"):
        WelchConfig(nperseg=511)
    with pytest.raises(FRFError, match="samples"):
        cross_spectra(np.zeros((100, 2)), np.zeros((99, 2)), 100.0)
    bad = np.zeros((2048, 2))
    bad[5, 1] = np.nan
    with pytest.raises(FRFError, match=r"channel\(s\) \[1\]"):
        cross_spectra(bad, np.zeros((2048, 3)), 100.0)
