"""MAC / MPC properties, and the EFDD second method on an exact bell and on the chain."""

from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.modal.fdd import FDDSpectrum, efdd_mode, fdd_spectrum, peak_frequencies
from coach_rig_ros.modal.shapes import mac, mac_matrix, mpc, normalised
from tests.modal.chain import chain


def test_mac_is_scale_and_phase_free_and_zero_for_orthogonal_shapes() -> None:
    rng = np.random.default_rng(0)
    a = rng.standard_normal(8) + 1j * rng.standard_normal(8)
    assert mac(a, (2.5 - 3.0j) * a) == pytest.approx(1.0)
    b = rng.standard_normal(8)
    b -= (b @ a.real) / (a.real @ a.real) * a.real
    assert mac(a.real, b) == pytest.approx(0.0, abs=1e-12)
    m = mac_matrix(np.stack([a, b], 1), np.stack([b, a], 1))
    assert m.shape == (2, 2) and m[0, 1] == pytest.approx(1.0)


def test_mpc_one_for_a_real_mode_zero_for_a_travelling_wave() -> None:
    real = np.array([1.0, -0.5, 0.3, 2.0])
    assert mpc((0.6 + 0.8j) * real) == pytest.approx(1.0)
    wave = np.exp(1j * np.pi / 2 * np.arange(4))  # equal real and imaginary scatter
    assert mpc(wave) == pytest.approx(0.0, abs=1e-12)
    z = normalised((0.6 - 0.8j) * real)
    assert np.linalg.norm(z) == pytest.approx(1.0) and z[3].imag == pytest.approx(0.0)
    assert z[3].real > 0


@pytest.mark.parametrize("fn", [7.67, 22.5, 47.6])
def test_efdd_on_an_exact_sdof_bell(fn: float) -> None:
    """The SDOF bell of an exact single-mode spectrum gives its frequency and damping."""
    f = np.arange(0.0, 100.0001, 1 / 16)
    zeta = 0.02
    s1 = 1.0 / ((fn ** 2 - f ** 2) ** 2 + (2 * zeta * fn * f) ** 2)
    spec = FDDSpectrum(f, np.stack([s1, 1e-3 * s1], 1), np.ones((len(f), 3), complex))
    m = efdd_mode(spec, fn)
    assert m is not None
    assert m.frequency_hz == pytest.approx(fn, rel=1e-3)
    assert m.damping == pytest.approx(zeta, rel=0.03)


def test_fdd_peaks_and_efdd_on_the_chain() -> None:
    """FDD finds every mode of the chain as a peak (within 1 %); EFDD at the two lowest,
    best separated modes: frequency within 1 %, damping within 25 %, MAC >= 0.99."""
    c = chain(6)
    f0, z0, s0 = c.modes()
    y = c.simulate(120.0, 200.0, seed=1, noise=0.05)
    spec = fdd_spectrum(y, 200.0, segment_s=16.0)
    peaks = peak_frequencies(spec, 2.0, 90.0)
    for f in f0:
        assert np.min(np.abs(peaks - f)) < 0.01 * f, (f, peaks)
    for k in (0, 1):
        m = efdd_mode(spec, float(f0[k]))
        assert m is not None
        assert m.frequency_hz == pytest.approx(f0[k], rel=0.01)
        assert m.damping == pytest.approx(z0[k], rel=0.25)
        assert mac(m.shape, s0[:, k]) > 0.99
