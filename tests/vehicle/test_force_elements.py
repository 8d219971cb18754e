"""Force laws: damper tables, polytropic air spring, bump stops, linear rows."""

from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.vehicle.force_elements import (
    AirSpringLaw,
    BumpStopLaw,
    DamperCurve,
    ForceElementError,
    LinearLaw,
    eval_laws,
    law_potential,
    pack_laws,
)

DAMPER = DamperCurve(
    velocity=(-1.0, -0.52, -0.30, -0.13, -0.05, 0.0, 0.05, 0.13, 0.30, 0.52, 1.0),
    force=(-5200.0, -3600.0, -2700.0, -1700.0, -800.0, 0.0, 1500.0, 3400.0, 5600.0, 7300.0,
           10000.0))
AIR = AirSpringLaw(pressure=4.3e5, volume=0.026, area=0.05, area_gradient=0.12)


def _eval(law, s: np.ndarray, sd: np.ndarray) -> tuple[np.ndarray, ...]:
    pack = pack_laws([law] * s.size)
    f, kt, ct = np.zeros(s.size), np.zeros(s.size), np.zeros(s.size)
    eval_laws(pack.kind, pack.par, pack.tab_x, pack.tab_y, pack.tab_m, s, sd, f, kt, ct)
    return f, kt, ct


def test_damper_interpolates_table_monotone_and_asymmetric() -> None:
    v = np.linspace(-1.5, 1.5, 3001)
    f, _, c = _eval(DAMPER, np.zeros_like(v), v)
    # passes through every knot
    fk, _, _ = _eval(DAMPER, np.zeros(11), np.array(DAMPER.velocity))
    np.testing.assert_allclose(fk, DAMPER.force, atol=1e-9)
    assert np.all(np.diff(f) >= 0.0)
    assert np.all(c >= 0.0)
    # slope equals finite difference of the force
    np.testing.assert_allclose(np.gradient(f, v)[5:-5], c[5:-5], rtol=2e-2, atol=50.0)
    # rebound stronger than compression, digressive (slope falls with speed)
    fr, _, cr = _eval(DAMPER, np.zeros(2), np.array([0.3, 0.01]))
    fc, _, _ = _eval(DAMPER, np.zeros(1), np.array([-0.3]))
    assert fr[0] > 1.5 * abs(fc[0])
    assert cr[1] > 3 * (DAMPER.force[-1] - DAMPER.force[-2]) / 0.48
    # linear extrapolation outside the table with the end slope
    fo, _, co = _eval(DAMPER, np.zeros(2), np.array([2.0, 3.0]))
    assert fo[1] - fo[0] == pytest.approx(co[0])


@pytest.mark.parametrize(("v", "f", "match"), [
    ((0.0, 1.0), (0.0, -1.0), "monotone"),
    ((0.0, 0.0, 1.0), (0.0, 0.0, 1.0), "strictly increasing"),
    ((-1.0, 1.0), (-1.0, 3.0), "v = 0 must be 0"),
    ((1.0, 2.0), (1.0, 2.0), "span v = 0"),
])
def test_damper_table_validation(v: tuple, f: tuple, match: str) -> None:
    with pytest.raises(ForceElementError, match=match):
        DamperCurve(v, f)


def test_air_spring_static_force_stiffness_and_potential() -> None:
    s = np.linspace(-0.08, 0.08, 161)
    f, k, _ = _eval(AIR, s, np.zeros_like(s))
    i0 = 80
    assert f[i0] == pytest.approx(-AIR.static_force())
    assert k[i0] == pytest.approx(AIR.static_stiffness())
    np.testing.assert_allclose(np.gradient(f, s)[1:-1], k[1:-1], rtol=2e-3)
    # progressive: stiffer in compression than in rebound
    assert k[0] > 1.3 * k[i0] > 1.3 * k[-1]
    # F = dU/ds (conservative)
    u = law_potential(pack_laws([AIR] * s.size), s)
    np.testing.assert_allclose(np.gradient(u, s)[1:-1], f[1:-1], rtol=1e-4)
    assert u[i0] == 0.0


def test_air_spring_continues_linearly_beyond_gas_law_limits() -> None:
    s_min, _ = AIR.stroke_limits()
    s = np.array([s_min - 0.02, s_min - 0.01, s_min])
    f, k, _ = _eval(AIR, s, np.zeros(3))
    assert np.all(np.isfinite(f))
    assert f[0] - f[1] == pytest.approx(-k[2] * 0.01, rel=1e-9)


def test_air_spring_validation() -> None:
    with pytest.raises(ForceElementError, match="polytropic"):
        AirSpringLaw(4e5, 0.02, 0.05, polytropic_exponent=1.6)
    with pytest.raises(ForceElementError, match="area_gradient"):
        AirSpringLaw(4e5, 0.02, 0.05, area_gradient=-1.0)


def test_bump_stops_clearance_and_progression() -> None:
    comp = BumpStopLaw(clearance=0.07, k1=2e5, k3=5e8, side="compression")
    reb = BumpStopLaw(clearance=0.08, k1=5e5, k3=1e9, side="rebound")
    s = np.array([-0.10, -0.07, 0.0, 0.08, 0.10])
    fc, kc, _ = _eval(comp, s, np.zeros(5))
    fr, _, _ = _eval(reb, s, np.zeros(5))
    assert fc[0] == pytest.approx(-(2e5 * 0.03 + 5e8 * 0.03 ** 3))   # pushes apart
    assert kc[0] == pytest.approx(2e5 + 3 * 5e8 * 0.03 ** 2)
    assert np.all(fc[1:] == 0.0)
    assert fr[4] == pytest.approx(5e5 * 0.02 + 1e9 * 0.02 ** 3)     # pulls together
    assert np.all(fr[:4] == 0.0)
    with pytest.raises(ForceElementError, match="side"):
        BumpStopLaw(0.05, 1e5, side="up")


def test_linear_law_and_potential() -> None:
    law = LinearLaw(stiffness=1e5, damping=2e3, preload=10.0)
    f, k, c = _eval(law, np.array([0.01]), np.array([0.5]))
    assert f[0] == pytest.approx(1e5 * 0.01 + 2e3 * 0.5 + 10.0)
    assert (k[0], c[0]) == (1e5, 2e3)
    u = law_potential(pack_laws([law]), np.array([0.01]))
    assert u[0] == pytest.approx(0.5 * 1e5 * 1e-4 + 0.1)
