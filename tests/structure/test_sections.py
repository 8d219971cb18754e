"""Thin-walled tube section properties against independent calculations."""

from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.structure.sections import Material, RectTube, SectionError


def _numeric_second_moments(b: float, h: float, t: float, n: int = 801) -> tuple[float, ...]:
    y = np.linspace(-b / 2, b / 2, n)
    z = np.linspace(-h / 2, h / 2, n)
    Y, Z = np.meshgrid(y, z, indexing="ij")
    inside = (np.abs(Y) <= b / 2 - t) & (np.abs(Z) <= h / 2 - t)
    w = np.where(inside, 0.0, 1.0) * (y[1] - y[0]) * (z[1] - z[0])
    return float(w.sum()), float((w * Z**2).sum()), float((w * Y**2).sum())


def test_area_and_second_moments_match_numeric_integration() -> None:
    s = RectTube(0.05, 0.08, 0.004)
    A, Iy, Iz = _numeric_second_moments(0.05, 0.08, 0.004)
    assert s.area == pytest.approx(A, rel=2e-2)
    assert s.Iy == pytest.approx(Iy, rel=2e-2)
    assert s.Iz == pytest.approx(Iz, rel=2e-2)
    assert s.Iy > s.Iz  # taller than wide: stiffer about local y
    assert s.Ip == pytest.approx(s.Iy + s.Iz)


def test_bredt_batho_torsion_constant_of_thin_square_tube() -> None:
    # thin square tube of mid-line side a: J = 4 a^4 t / (4 a) = a^3 t
    a, t = 0.1, 0.001
    s = RectTube(a + t, a + t, t)
    assert pytest.approx(a**3 * t, rel=1e-12) == s.J
    # closed section torsion constant is far larger than the open one (~ p t^3 / 3)
    assert 100 * (4 * a * t**3 / 3) < s.J


def test_shear_areas_and_fibres() -> None:
    s = RectTube(0.06, 0.1, 0.003)
    assert s.shear_area_z == pytest.approx(2 * 0.003 * 0.097)
    assert s.shear_area_y == pytest.approx(2 * 0.003 * 0.057)
    assert (s.c_y, s.c_z) == (0.03, 0.05)
    assert s.mass_per_length(Material()) == pytest.approx(7850 * s.area)


def test_invalid_tube_is_rejected() -> None:
    with pytest.raises(SectionError, match="too thick"):
        RectTube(0.04, 0.04, 0.02)
    with pytest.raises(SectionError, match="must be > 0"):
        RectTube(0.04, -0.04, 0.002)


def test_material_shear_modulus() -> None:
    assert pytest.approx(210e9 / 2.6) == Material().G
