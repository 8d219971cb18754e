"""Conditioning, Welch PSD and band energies."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal as ss

from coach_rig_ros.signals.bands import (
    DEFAULT_BANDS,
    BandError,
    band_energies,
    band_ratios,
    segment_band_energies,
    validate_bands,
)
from coach_rig_ros.signals.conditioning import (
    ConditioningConfig,
    ConditioningError,
    check_alignment,
    condition,
    estimate_shifts,
)
from coach_rig_ros.signals.psd import PSDConfig, PSDError, segment_psds, welch_psd
from coach_rig_ros.timehistory import TimeHistory

FS = 512.0


def _band_noise(n: int, lo: float, hi: float, seed: int, nch: int = 1) -> np.ndarray:
    """Stationary band-limited noise: causal filter, 30 s start-up transient discarded."""
    rng = np.random.default_rng(seed)
    sos = ss.butter(8, [lo, hi], btype="bandpass", fs=FS, output="sos")
    warm = int(30 * FS)
    return ss.sosfilt(sos, rng.standard_normal((n + warm, nch)), axis=0)[warm:]


def test_psd_recovers_sine_power_within_2_percent() -> None:
    t = np.arange(int(300 * FS)) / FS
    amp, f0 = 0.7, 10.0
    rng = np.random.default_rng(3)
    x = amp * np.sin(2 * np.pi * f0 * t + 0.3) + 0.2 * rng.standard_normal(t.size)
    p = welch_psd(x, FS, PSDConfig(segment_s=8.0))
    df = p.df
    near = np.abs(p.frequencies - f0) <= 4 * df
    floor = np.median(p.values[(p.frequencies > 15) & (p.frequencies < 40), 0])
    power = np.sum(p.values[near, 0] - floor) * df
    assert power == pytest.approx(amp ** 2 / 2, rel=0.02)
    # whole spectrum integrates to the variance (Parseval)
    assert np.sum(p.values) * df == pytest.approx(np.var(x), rel=0.01)


def test_band_energies_sum_to_variance_band_limited() -> None:
    # band-limited well inside 0-45 Hz (order-8 skirts must not reach past 45 Hz)
    x = _band_noise(int(200 * FS), 1.0, 30.0, seed=4, nch=3)
    p = welch_psd(x, FS)
    e = band_energies(p, DEFAULT_BANDS)
    assert e.shape == (5, 3)
    np.testing.assert_allclose(e.sum(axis=0), np.var(x, axis=0), rtol=0.01)
    # the edge rule partitions exactly: splitting a band does not change the total
    split = ((0.0, 3.0), (3.0, 5.5), (5.5, 8.0), (8.0, 12.0), (12.0, 20.0), (20.0, 45.0))
    np.testing.assert_allclose(band_energies(p, split).sum(axis=0), e.sum(axis=0), rtol=1e-12)
    # a band covering one bin cell exactly receives that bin's energy; one on its centre half
    k = 40
    fk, df = p.frequencies[k], p.df
    one = band_energies(p, ((fk - df / 2, fk + df / 2),))[0]
    np.testing.assert_allclose(one, p.values[k] * df, rtol=1e-12)
    half = band_energies(p, ((fk, fk + df / 2),))[0]
    np.testing.assert_allclose(half, 0.5 * p.values[k] * df, rtol=1e-12)
    # energy sits where the signal is
    y = _band_noise(int(200 * FS), 9.0, 11.0, seed=5)
    ey = band_energies(welch_psd(y, FS))[:, 0]
    assert ey[2] / ey.sum() > 0.99
    np.testing.assert_allclose(band_ratios(2 * e, e), 2.0)


def test_band_and_psd_config_errors() -> None:
    with pytest.raises(BandError, match=r"bands\[1\]: .* overlaps"):
        validate_bands(((0, 5), (4, 8)))
    with pytest.raises(BandError, match="0 <= lo < hi"):
        validate_bands(((3, 3),))
    with pytest.raises(PSDError, match=r"psd\.overlap"):
        PSDConfig(overlap=1.0)
    with pytest.raises(PSDError, match="not a scipy window"):
        PSDConfig(window="nope")
    with pytest.raises(PSDError, match=r"unknown key psd\.nperseg; allowed keys: detrend"):
        PSDConfig.from_dict({"nperseg": 1024})
    # short record: one segment of its own length
    p = welch_psd(np.random.default_rng(0).standard_normal(300), FS, PSDConfig(segment_s=8))
    assert p.frequencies.size == 151


def test_lowpass_is_zero_phase_and_cuts() -> None:
    t = np.arange(int(20 * FS)) / FS
    lo = np.sin(2 * np.pi * 5.0 * t)
    hi = np.sin(2 * np.pi * 100.0 * t)
    y = condition((lo + hi + 3.0)[:, None], FS, ConditioningConfig())
    core = slice(1000, -1000)
    np.testing.assert_allclose(y[core, 0], lo[core], atol=2e-3)  # no phase lag, no offset
    z = condition((lo + 3.0)[:, None], FS, ConditioningConfig(remove_mean=False,
                                                              lowpass_hz=None))
    np.testing.assert_allclose(z[:, 0], lo + 3.0)
    # -6 dB at the cut-off (|H|^2 of the forward-backward pass)
    fc = np.sin(2 * np.pi * 45.0 * t)
    g = np.std(condition(fc[:, None], FS, ConditioningConfig())[core]) / np.std(fc[core])
    assert 20 * np.log10(g) == pytest.approx(-6.02, abs=0.1)


def test_conditioning_errors() -> None:
    with pytest.raises(ConditioningError, match="Nyquist"):
        condition(np.zeros((1000, 1)), 80.0, ConditioningConfig())
    with pytest.raises(ConditioningError, match="too few"):
        condition(np.zeros((10, 1)), FS, ConditioningConfig())
    x = np.zeros((100, 2))
    x[5, 1] = np.nan
    with pytest.raises(ConditioningError, match="index 5, column 1"):
        condition(x, FS, ConditioningConfig())
    with pytest.raises(ConditioningError, match="filter_order"):
        ConditioningConfig(filter_order=0)
    with pytest.raises(ConditioningError, match=r"unknown key conditioning\.cutoff"):
        ConditioningConfig.from_dict({"cutoff": 40})


def _th(names: tuple[str, ...], n: int, fs: float = FS, unit: str = "g",
        src: str = "m.bag") -> TimeHistory:
    return TimeHistory(names, (unit,) * len(names), fs, np.zeros((n, len(names))), source=src)


def test_alignment_errors_name_what_differs() -> None:
    m = _th(("A", "B", "C"), 100)
    assert check_alignment(m, _th(("C", "A", "B"), 100, src="s.bag")) == ("A", "B", "C")
    with pytest.raises(ConditioningError, match=r"sample rate 512.0 Hz \(m.bag\) != 256.0 Hz"):
        check_alignment(m, _th(("A", "B", "C"), 100, fs=256.0, src="s.bag"))
    with pytest.raises(ConditioningError, match=r"length 100 samples \(m.bag\) != 99 samples"):
        check_alignment(m, _th(("A", "B", "C"), 99, src="s.bag"))
    with pytest.raises(ConditioningError,
                       match=r"channels missing in s.bag: \['C'\]; channels missing in "
                             r"m.bag: \['D'\]"):
        check_alignment(m, _th(("A", "B", "D"), 100, src="s.bag"))
    with pytest.raises(ConditioningError, match=r"channel A: unit 'g' \(m.bag\) != 'm/s\^2'"):
        check_alignment(m, _th(("A", "B", "C"), 100, unit="m/s^2", src="s.bag"))
    assert check_alignment(m, _th(("B", "A"), 100, src="s.bag"), ["A", "B"]) == ("A", "B")
    with pytest.raises(ConditioningError, match=r"missing in s.bag: \['C'\]"):
        check_alignment(m, _th(("B", "A"), 100, src="s.bag"), ["A", "C"])


def test_shift_estimate_finds_delay_with_subsample_accuracy() -> None:
    x = _band_noise(int(60 * FS) + 100, 0.5, 30.0, seed=6, nch=2)[:, :]
    n = int(60 * FS)
    a = x[50:50 + n]
    # channel 0: simulation 7 samples late; channel 1: 3 samples early
    f = np.stack([x[50 - 7:50 - 7 + n, 0], x[53:53 + n, 1]], axis=1)
    est = estimate_shifts(a, f, FS, max_shift_s=0.5)
    np.testing.assert_allclose(est.shift_s * FS, [7.0, -3.0], atol=0.05)
    assert np.all(est.correlation > 0.99)
    # half-sample delay by interpolation in frequency
    spec = np.fft.rfft(a[:, 0])
    fr = np.fft.rfftfreq(n, 1 / FS)
    half = np.fft.irfft(spec * np.exp(-2j * np.pi * fr * 0.5 / FS), n)
    e2 = estimate_shifts(a[:, 0], half, FS, 0.5)
    assert e2.shift_s[0] * FS == pytest.approx(0.5, abs=0.05)


def test_segment_periodograms_average_to_welch_and_localise_a_burst() -> None:
    """The segments Welch averages, kept apart: their mean is the Welch PSD (same window,
    overlap, detrend); their band energies average to the Welch band energies; a 2 s burst of
    20-45 Hz noise in 30 s shows in the segments that hold it only."""
    n = int(30 * FS)
    x = _band_noise(n, 1.0, 60.0, seed=11, nch=2)
    burst = _band_noise(n, 20.0, 45.0, seed=12, nch=2) * 20.0
    t = np.arange(n) / FS
    x = x + np.where(((t >= 17.0) & (t < 19.0))[:, None], burst, 0.0)
    cfg = PSDConfig(segment_s=4.0)
    f, p = segment_psds(x, FS, cfg)
    assert p.shape == (14, f.size, 2)        # 4 s segments, 2 s apart, in 30 s
    np.testing.assert_allclose(p.mean(axis=0), welch_psd(x, FS, cfg).values, rtol=1e-10)
    e = segment_band_energies(f, p, FS, DEFAULT_BANDS)
    assert e.shape == (14, len(DEFAULT_BANDS), 2)
    np.testing.assert_allclose(e.mean(axis=0), band_energies(welch_psd(x, FS, cfg)),
                               rtol=1e-10)
    top = e[:, -1, 0]                        # 20-45 Hz, first channel
    starts = 2.0 * np.arange(14)
    holds = (starts < 19.0) & (starts + 4.0 > 17.0)
    assert top[holds].max() > 100.0 * top[~holds].max()   # the segment 16-20 s
    assert top[holds].min() > 5.0 * top[~holds].max()     # its neighbours: the window's tails
    with pytest.raises(PSDError, match="segment_psds"):
        segment_psds(np.zeros((1, 2)), FS, cfg)
