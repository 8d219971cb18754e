from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from coach_rig_ros.config import ConfigError, build
from coach_rig_ros.iteration.noise import NoiseConfig, NoiseError, noise_drive

FS = 256.0


def test_rms_band_and_fades() -> None:
    cfg = NoiseConfig(duration=40.0, band=(2.0, 30.0), spectrum="white", rms=(0.01, 0.02, 0.03),
                      seed=1, fade=2.0)
    x = noise_drive(cfg, 3, FS)
    assert x.shape == (round(40 * FS), 3)
    mid = x[round(2 * FS):-round(2 * FS)]
    # RMS is exact for the untapered signal; the middle part is untapered
    np.testing.assert_allclose(np.sqrt(np.mean(mid**2, axis=0)), [0.01, 0.02, 0.03], rtol=0.05)
    full_rms_expected = np.array([0.01, 0.02, 0.03]) * np.sqrt(1 - 5 * 2.0 / (4 * 40.0))
    np.testing.assert_allclose(np.sqrt(np.mean(x**2, axis=0)), full_rms_expected, rtol=1e-2)
    assert np.all(x[0] == 0)
    assert np.max(np.abs(x[:10])) < 1e-3 * np.max(np.abs(x))
    spec = np.abs(np.fft.rfft(x, axis=0)) ** 2
    f = np.fft.rfftfreq(x.shape[0], 1 / FS)
    outside = (f < 1.5) | (f > 31.0)
    assert spec[outside].sum() < 1e-3 * spec.sum()  # only the taper leaks outside the band


def test_pink_slope_and_uncorrelated() -> None:
    cfg = NoiseConfig(duration=200.0, band=(1.0, 60.0), spectrum="pink", rms=(1.0,), seed=3,
                      fade=0.0)
    x = noise_drive(cfg, 4, FS)
    f, p = scipy.signal.welch(x[:, 0], FS, nperseg=1024)
    band = (f > 2) & (f < 50)
    slope = np.polyfit(np.log(f[band]), np.log(p[band]), 1)[0]
    assert slope == pytest.approx(-1.0, abs=0.1)
    c = np.corrcoef(x.T)
    assert np.max(np.abs(c - np.eye(4))) < 0.05
    # mutual coherence between drives is at the level of the estimation noise
    _, coh = scipy.signal.coherence(x[:, 0], x[:, 1], FS, nperseg=1024)
    assert np.mean(coh[band]) < 0.05


def test_seed_reproducible_and_different() -> None:
    cfg = NoiseConfig(duration=10.0, rms=(1.0,), seed=5)
    a, b = noise_drive(cfg, 2, FS), noise_drive(cfg, 2, FS)
    np.testing.assert_array_equal(a, b)
    c = noise_drive(NoiseConfig(duration=10.0, rms=(1.0,), seed=6), 2, FS)
    assert not np.allclose(a, c)


def test_invalid_requests() -> None:
    with pytest.raises(NoiseError, match="band"):
        NoiseConfig(band=(10.0, 5.0))
    with pytest.raises(NoiseError, match="Nyquist"):
        noise_drive(NoiseConfig(band=(1.0, 200.0)), 2, FS)
    with pytest.raises(NoiseError, match="rms values for 3 drives"):
        noise_drive(NoiseConfig(rms=(1.0, 2.0)), 3, FS)
    with pytest.raises(ConfigError, match="unknown key colour"):
        build(NoiseConfig, {"colour": "pink"})
    with pytest.raises(ConfigError, match="spectrum"):
        build(NoiseConfig, {"spectrum": "brown"})
