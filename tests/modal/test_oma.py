"""SSI-cov OMA on a system whose modes are known exactly (tests/modal/chain.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from coach_rig_ros.modal.oma import (
    Excitation,
    OMAConfig,
    OMAError,
    RoadSurfaces,
    identify,
    road_harmonics,
)
from coach_rig_ros.modal.shapes import mac_matrix
from coach_rig_ros.modal.ssi import subspace_factor
from tests.modal.chain import chain

RATE = 400.0
CONFIG = OMAConfig(fmin_hz=5.0, fmax_hz=70.0)
NAMES = [f"a{k}" for k in range(6)]


@pytest.fixture(scope="module")
def record() -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    c = chain(6, damping_ratio=0.02)
    return c.simulate(120.0, RATE, seed=1, noise=0.05), c.modes()


def _pair(res, truth):
    f0, z0, s0 = truth
    out = []
    for k in range(len(f0)):
        j = int(np.argmin([abs(m.frequency_hz - f0[k]) for m in res.modes]))
        out.append((res.modes[j], f0[k], z0[k], s0[:, k]))
    return out


def test_every_mode_recovered_with_frequency_damping_and_shape(record) -> None:
    """All six modes (7.7-61.8 Hz, 2 % damping) of 120 s of accelerations with 5 % sensor
    noise: frequency within 1 %, damping within 20 %, MAC >= 0.99, and nothing else."""
    y, truth = record
    res = identify(y, RATE, NAMES, CONFIG)
    assert len(res.modes) == 6, [m.frequency_hz for m in res.modes]
    assert not res.harmonics
    for mode, f, z, shape in _pair(res, truth):
        assert abs(mode.frequency_hz / f - 1) < 0.01, (mode.frequency_hz, f)
        assert abs(mode.damping / z - 1) < 0.2, (mode.damping, z)
        assert mac_matrix(mode.shape, shape)[0, 0] > 0.99
        assert mode.mpc > 0.95  # modally damped: real modes


def test_segment_uncertainty_covers_the_error(record) -> None:
    """The segment-scatter standard deviations are estimated for every mode and cover the
    actual errors (at 3 sigma, frequency and damping, all six modes); they are not vacuous
    (each below 2 % of the value for the frequency)."""
    y, truth = record
    res = identify(y, RATE, NAMES, CONFIG)
    for mode, f, z, _ in _pair(res, truth):
        assert mode.segments_found >= 3
        assert 0 < mode.frequency_std_hz < 0.02 * f
        assert abs(mode.frequency_hz - f) < 3 * mode.frequency_std_hz + 1e-3 * f
        assert abs(mode.damping - z) < 3 * mode.damping_std


def test_truncated_factor_gives_the_full_svd_poles(record) -> None:
    y, _ = record
    y = y[:20000] - y[:20000].mean(axis=0)
    full = subspace_factor(y, RATE, 40)
    cut = subspace_factor(y, RATE, 40, max_order=40)
    for order in (12, 24, 40):
        f1, z1, s1 = full.poles(order)
        f2, z2, s2 = cut.poles(order)
        assert np.allclose(f1, f2, rtol=1e-6) and np.allclose(z1, z2, rtol=1e-4, atol=1e-7)
        assert np.all(np.diag(mac_matrix(s1, s2)) > 1 - 1e-6)


def test_a_stationary_sinusoid_is_a_harmonic_not_a_mode() -> None:
    """A sinusoidal force at 15 Hz (between the first two modes) gives an undamped pole; the
    selection reports it as a harmonic and names why; no mode is near it and every mode it
    keeps is a true one (the sinusoid takes two of the subspace's orders, so the weakest mode,
    61.8 Hz at the band's top, may miss the stability count: at least five of six)."""
    c = chain(6)
    f0 = c.modes()[0]
    y = c.simulate(120.0, RATE, seed=2, noise=0.05)
    t = np.arange(y.shape[0]) / RATE
    y = y + 3.0 * np.std(y[:, 0]) * np.sin(2 * np.pi * 15.0 * t)[:, None] * np.linspace(
        1.0, 0.4, 6)[None, :]
    res = identify(y, RATE, NAMES, CONFIG)
    assert [round(h.frequency_hz, 1) for h in res.harmonics] == [15.0]
    assert "damping" in res.harmonics[0].harmonic or "kurtosis" in res.harmonics[0].harmonic
    assert len(res.modes) >= 5
    assert all(np.min(np.abs(m.frequency_hz / f0 - 1)) < 0.01 for m in res.modes)


def test_a_known_excitation_takes_only_poles_damped_less_than_it_would(record) -> None:
    """An excitation at a mode's frequency whose apparent damping bound is below the mode's
    damping leaves the mode alone; one with a larger bound takes it for a harmonic."""
    y, truth = record
    f1 = float(truth[0][0])
    low = identify(y, RATE, NAMES, CONFIG, [Excitation(f1, 0.005, "test")])
    assert len(low.modes) == 6 and not low.harmonics
    high = identify(y, RATE, NAMES, CONFIG, [Excitation(f1, 0.05, "test road")])
    assert len(high.modes) == 5 and len(high.harmonics) == 1
    assert "test road" in high.harmonics[0].harmonic


def test_user_override_excludes_and_includes(record) -> None:
    y, truth = record
    f0 = truth[0]
    res = identify(y, RATE, NAMES, OMAConfig(fmin_hz=5.0, fmax_hz=70.0,
                                             exclude_hz=(float(f0[2]),)))
    assert len(res.modes) == 5
    assert all(abs(m.frequency_hz - f0[2]) > 1 for m in res.modes)
    strict = OMAConfig(fmin_hz=5.0, fmax_hz=70.0, min_orders_fraction=1.0)
    n_strict = len(identify(y, RATE, NAMES, strict).modes)
    forced = identify(y, RATE, NAMES, OMAConfig(fmin_hz=5.0, fmax_hz=70.0,
                                                min_orders_fraction=1.0,
                                                include_hz=tuple(float(f) for f in f0)))
    assert n_strict < 6 and len(forced.modes) == 6


def test_road_harmonics_orders_and_apparent_damping() -> None:
    """f_k = k v / lambda up to fmax; the damping bound is 3 / (2 pi f T), T = L / v."""
    ex = road_harmonics([(1.1, 41.8)], 40 / 3.6, 45.0)
    v = 40 / 3.6
    assert [round(e.frequency_hz, 6) for e in ex] == [round(k * v / 1.1, 6) for k in (1, 2, 3, 4)]
    t = 41.8 / v
    assert ex[0].damping_max == pytest.approx(3 / (2 * np.pi * ex[0].frequency_hz * t))
    assert "order 2" in ex[1].source
    with pytest.raises(OMAError, match="speed"):
        road_harmonics([(1.0, 10.0)], 0.0, 45.0)


def test_bad_input_is_named(record) -> None:
    y, _ = record
    bad = y.copy()
    bad[100, 3] = np.nan
    with pytest.raises(OMAError, match=r"column\(s\) \[3\]"):
        identify(bad, RATE, NAMES, CONFIG)
    with pytest.raises(OMAError, match="too short"):
        identify(y[:100], RATE, NAMES, CONFIG)
    with pytest.raises(OMAError, match="exceeds the record"):
        identify(y, RATE, NAMES, OMAConfig(fmax_hz=300.0))
    with pytest.raises(OMAError, match="channel names"):
        identify(y, RATE, NAMES[:3], CONFIG)
    with pytest.raises(OMAError, match="unknown key"):
        OMAConfig.from_dict({"fmax": 45})


def test_driven_speed_fitted_to_the_road_orders() -> None:
    """Poles at orders 1-3 of a 1.1 m washboard driven 4.9 % faster than the nominal 40 km/h
    (plus structural modes, damped 2 %, that match nothing) give the driven speed to 0.3 %;
    without any match the nominal speed is returned."""
    road = RoadSurfaces(((1.1, 41.8), (7.0, 140.0), (8.0, 48.0)), 40 / 3.6)
    v = 41.94 / 3.6
    f = [k * v / 1.1 for k in (1, 2, 3)] + [6.56, 14.39]
    z = [0.005, 0.003, 0.002, 0.02, 0.02]
    assert road.fit_speed(f, z, 45.0) == pytest.approx(v, rel=0.003)
    assert road.fit_speed([6.56, 14.39], [0.02, 0.02], 45.0) == 40 / 3.6
    lowest = [e for e in road.harmonics(v, 45.0) if abs(e.frequency_hz - f[0]) < 0.03 * f[0]]
    assert min(lowest, key=lambda e: e.order).order == 1


def test_a_series_of_weakly_damped_orders_is_found_without_test_conditions() -> None:
    """Bursts at 10, 20 and 30 Hz (a periodic surface crossed for 4 s, orders 1-3) look like
    poles damped 0.4, 0.2 and 0.1 %; with no excitation known they are recognised as one
    series and reported as harmonics, and the chain's modes are all still there. Without the
    rule the 10 Hz order (damped above the floor) passes for a mode."""
    c = chain(6)
    f0 = c.modes()[0]
    y = c.simulate(120.0, RATE, seed=5, noise=0.05)
    t = np.arange(y.shape[0]) / RATE
    burst = ((t > 50.0) & (t < 54.0)).astype(float)
    amp = 2.0 * np.std(y, axis=0)
    for k, share in ((1, 1.0), (2, 0.6), (3, 0.4)):
        y = y + share * amp * (burst * np.sin(2 * np.pi * 10.0 * k * t))[:, None] * np.cos(
            np.arange(6) * 0.7 * k)[None, :]
    res = identify(y, RATE, NAMES, CONFIG)
    series = [h for h in res.harmonics if "series" in h.harmonic]
    assert sorted(round(h.frequency_hz) for h in series) == [10, 20, 30]
    assert len(res.modes) >= 5
    assert all(np.min(np.abs(m.frequency_hz / f0 - 1)) < 0.01 for m in res.modes)
    off = identify(y, RATE, NAMES, dataclasses.replace(CONFIG, series_min=0))
    assert not [h for h in off.harmonics if "series" in h.harmonic]
    assert any(abs(m.frequency_hz - 10.0) < 0.1 for m in off.modes)
