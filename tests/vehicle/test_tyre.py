"""Tyre: static deflection, lift-off, enveloping of a cleat and a step, slip slopes, relaxation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, optimize

from coach_rig_ros.config import ConfigError
from coach_rig_ros.vehicle import road, tyre


@pytest.fixture(scope="module")
def tyres() -> tyre.TyreSet:
    return tyre.load_tyres()


@pytest.fixture(scope="module")
def front(tyres: tyre.TyreSet) -> tyre.TyreParams:
    return tyres.get("front")


def test_config_values_are_plausible_for_295_80r22_5(tyres: tyre.TyreSet) -> None:
    f, d = tyres.get("front"), tyres.get("drive")
    assert f.unloaded_radius == pytest.approx(0.522, abs=0.005)
    assert 0.9e6 <= f.radial_stiffness <= 1.0e6
    assert d.count == 2
    assert d.as_array()[tyre.P_K] == pytest.approx(2 * f.radial_stiffness)
    with pytest.raises(tyre.TyreError, match="no tyre position 'rear'"):
        tyres.get("rear")


@pytest.mark.parametrize("position", ["front", "drive"])
def test_static_deflection_is_the_equilibrium_of_the_force_law(tyres: tyre.TyreSet,
                                                               position: str) -> None:
    """``static_deflection(load)`` is where the tyre carries ``load``: the root of
    F_z(z_w = r0 - rho) - load [N], bracketed on the force law itself (scipy brentq, not the
    formula load / (count k)), for a single tyre and a twin. The force law is a linear spring
    from zero: the quasi-static work over the deflection, int_0^rho F_z d rho' [J], is
    1/2 load rho (Clapeyron), which a progressive, preloaded or offset law would violate."""
    p = tyres.get(position)
    t = tyre.Tyre(p)
    r0 = p.unloaded_radius
    load = 27.5e3

    def fz(rho: float) -> float:
        return t.evaluate(z_w=r0 - rho).fz

    rho = p.static_deflection(load)
    root = optimize.brentq(lambda r: fz(r) - load, 1e-9, 0.5 * r0, xtol=1e-15, rtol=1e-14)
    assert rho == pytest.approx(root, rel=1e-9)
    assert integrate.quad(fz, 0.0, rho)[0] == pytest.approx(0.5 * load * rho, rel=1e-9)
    assert t.evaluate(z_w=r0 - rho).deflection == pytest.approx(rho)
    # on a raised road the same deflection gives the same force
    assert t.evaluate(z_w=0.1 + r0 - rho, road=(0.1, 0.0, 0.0)).fz == pytest.approx(load)


def test_twin_tyres_act_in_parallel(tyres: tyre.TyreSet) -> None:
    """Two tyres of a twin at the deflection of one single tyre carry twice its load."""
    front = tyres.get("front")
    rho = 0.02
    single = tyre.Tyre(front).evaluate(z_w=front.unloaded_radius - rho).fz
    twin = tyre.Tyre(tyres.get("drive")).evaluate(z_w=front.unloaded_radius - rho).fz
    assert twin == pytest.approx(2.0 * single)


def test_rolling_radius_is_the_free_rolling_kinematics_of_the_flattened_tread(
        front: tyre.TyreParams) -> None:
    r"""The effective rolling radius from the contact geometry (Rajamani, *Vehicle Dynamics and
    Control*, effective tyre radius): a tread element crosses the contact chord
    :math:`2 r_0 \sin\varphi` while the wheel turns :math:`2\varphi`,
    :math:`\cos\varphi = (r_0 - \rho)/r_0`, so

    .. math:: r_e = V/\Omega = r_0 \frac{\sin\varphi}{\varphi}
              = r_0 - \frac{\rho}{3} - \frac{r_0 \varphi^4}{180} + O(\varphi^6)

    (the radial-tyre rule r0 - rho/3; 0.036 mm apart at the 29 mm static deflection of the front
    tyre, tolerance twice that). Measured kinematically, not read from the model's formula: the
    spin Omega [rad/s] at which the longitudinal slip state stays zero when free rolling
    (brentq on d kappa'/dt), r_e = V / Omega; it lies between the loaded and unloaded radii,
    and the reported ``rolling_radius`` is that radius."""
    t = tyre.Tyre(front)
    r0 = front.unloaded_radius
    rho = front.static_deflection(27.5e3)
    z_w, v = r0 - rho, 10.0
    omega = optimize.brentq(lambda om: t.evaluate(z_w=z_w, omega=om, v_fwd=v).dkappa,
                            v / r0, v / (r0 - rho), xtol=1e-14, rtol=1e-15)
    r_e = v / omega
    phi = math.acos((r0 - rho) / r0)
    assert r_e == pytest.approx(r0 * math.sin(phi) / phi, abs=r0 * phi**4 / 90.0)
    assert r0 - rho < r_e < r0
    assert t.evaluate(z_w=z_w).rolling_radius == pytest.approx(r_e, rel=1e-12)


def test_lift_off_no_tensile_force(front: tyre.TyreParams) -> None:
    t = tyre.Tyre(front)
    assert t.evaluate(z_w=front.unloaded_radius + 0.01).fz == 0.0
    # in contact but unloading fast: damping would pull, the force is clipped at zero
    out = t.evaluate(z_w=front.unloaded_radius - 0.001, zdot_w=5.0)
    assert out.fz == 0.0
    assert out.fx == 0.0
    assert t.evaluate(z_w=front.unloaded_radius - 0.01, zdot_w=-0.1).fz == pytest.approx(
        front.radial_stiffness * 0.01 + front.radial_damping * 0.1)


def _cleat_road(kind: str) -> road.RoadGrid:
    if kind == "cleat":  # 20 mm x 20 mm rectangular cleat
        ob = road.Bump(at=5.0, length=0.02, height=0.02, shape="trapezoid", ramp=0.0)
    else:  # 20 mm step up (a long plateau)
        ob = road.Bump(at=5.0, length=4.0, height=0.02, shape="trapezoid", ramp=0.0)
    cfg = road.TrackConfig(name=kind, sections=(road.Section(length=12.0, obstacles=(ob,)),),
                           ds=0.002, dy=0.1, width=0.6)
    return road.build_track(cfg).grid


def test_enveloping_smooths_a_step(front: tyre.TyreParams) -> None:
    g = _cleat_road("step")
    cg = tyre.envelop(g, front)
    w = cg.data[:, 3, tyre.C_W]
    s = g.s
    assert w[s < 4.0].max() == pytest.approx(0.0, abs=1e-12)
    assert w[(s > 6.0) & (s < 8.0)].min() == pytest.approx(0.02)
    assert np.all(np.diff(w[(s > 4.0) & (s < 6.0)]) >= -1e-12)  # monotone ramp
    ramp = s[(w > 0.001) & (w < 0.019) & (s < 7.0)]
    assert 0.2 < ramp.max() - ramp.min() < 0.6  # spread over about the footprint + cam reach
    assert np.abs(cg.data[:, 3, tyre.C_DWDS]).max() < 0.2  # the road itself: 10 (0.02 / 0.002)
    assert cg.data[:, 3, tyre.C_TANB].max() > 0.05  # effective slope while climbing


def _quarter_car_peak(t: tyre.Tyre, cg: tyre.ContactGrid, speed: float) -> float:
    """Peak tyre force of a quarter car (2750 kg body, 450 kg wheel) driven over the road."""
    ms, mu, ks, cs = 2750.0, 450.0, 1.8e5, 1.2e4
    g0 = 9.81
    p = t.params
    load = (ms + mu) * g0
    zw = p.unloaded_radius - p.static_deflection(load)
    zs = zw + ms * g0 / ks
    vs = vw = 0.0
    x = 2.0
    dt = 2e-5
    s_axis = cg.s0 + cg.ds * np.arange(cg.data.shape[0])
    lane = cg.data[:, 3, :]
    peak = 0.0
    while x < 8.0:
        road3 = (float(np.interp(x, s_axis, lane[:, 0])), float(np.interp(x, s_axis, lane[:, 1])),
                 float(np.interp(x, s_axis, lane[:, 2])))
        out = t.evaluate(z_w=zw, zdot_w=vw, v_fwd=speed, road=road3)
        fs = ks * (zs - zw - ms * g0 / ks) + cs * (vs - vw)
        vs += dt * (-fs / ms - g0)
        vw += dt * ((fs + out.fz) / mu - g0)
        zs += dt * vs
        zw += dt * vw
        x += speed * dt
        if x > 4.0:
            peak = max(peak, out.fz)
    return peak - load


def test_enveloping_attenuates_a_short_cleat(front: tyre.TyreParams) -> None:
    g = _cleat_road("cleat")
    env = tyre.Tyre(front)
    point = env.with_envelope(model="point")
    cg_env = tyre.envelop(g, env.params)
    cg_point = tyre.envelop(g, point.params)
    # effective height: the 20 mm cleat is seen as ~12 mm spread over ~0.5 m
    w = cg_env.data[:, 3, tyre.C_W]
    assert 0.005 < w.max() < 0.016
    assert cg_point.data[:, 3, tyre.C_W].max() == pytest.approx(0.02)
    speed = 30.0 / 3.6
    peak_env = _quarter_car_peak(env, cg_env, speed)
    peak_point = _quarter_car_peak(point, cg_point, speed)
    assert 0.0 < peak_env < 0.6 * peak_point


def test_slip_initial_slopes_equal_configured_stiffness(front: tyre.TyreParams) -> None:
    t = tyre.Tyre(front)
    fz0 = front.nominal_load
    h = 1e-7
    fl, _ = t.steady_slip_forces(np.array([-h, h]), 0.0, fz0)
    assert (fl[1] - fl[0]) / (2 * h) == pytest.approx(front.longitudinal_stiffness, rel=1e-6)
    _, ft = t.steady_slip_forces(0.0, np.array([-h, h]), fz0)
    assert -(ft[1] - ft[0]) / (2 * h) == pytest.approx(front.cornering_stiffness, rel=1e-6)
    # load dependence C(N) = C0 (N / Fz0)^q
    fl2, _ = t.steady_slip_forces(np.array([-h, h]), 0.0, 0.5 * fz0)
    assert (fl2[1] - fl2[0]) / (2 * h) == pytest.approx(
        front.longitudinal_stiffness * 0.5**front.load_exponent_kappa, rel=1e-6)
    # saturation at mu Fz, sliding below the peak
    kap = np.linspace(0.0, 1.0, 2001)
    fl3, _ = t.steady_slip_forces(kap, 0.0, fz0)
    assert fl3.max() == pytest.approx(front.friction * fz0, rel=1e-4)
    assert fl3[-1] < fl3.max()
    # combined slip stays on the friction circle
    fl4, ft4 = t.steady_slip_forces(0.3, 0.3, fz0)
    assert math.hypot(fl4, ft4) <= front.friction * fz0 * (1 + 1e-12)


def test_relaxation_length_first_order_lag(front: tyre.TyreParams) -> None:
    """A step in lateral slip is followed as 1 - exp(-x / sigma_alpha) of distance rolled."""
    t = tyre.Tyre(front)
    v = 10.0
    v_lat = 0.2  # -> steady alpha' = 0.02
    alpha = kappa = 0.0
    r_e = t.evaluate(z_w=0.49).rolling_radius
    omega = v / r_e  # free rolling: no longitudinal slip
    dt = 1e-4
    xs, al = [], []

    def rates(a: float, k: float) -> tuple[float, float]:
        o = t.evaluate(z_w=0.49, omega=omega, v_fwd=v, v_lat=v_lat, kappa=k, alpha=a)
        return o.dalpha, o.dkappa

    for i in range(int(0.3 / dt)):  # Heun's method on the kernel's state derivatives
        da1, dk1 = rates(alpha, kappa)
        da2, dk2 = rates(alpha + dt * da1, kappa + dt * dk1)
        alpha += 0.5 * dt * (da1 + da2)
        kappa += 0.5 * dt * (dk1 + dk2)
        xs.append((i + 1) * dt * v)
        al.append(alpha)
    x = np.array(xs)
    expected = 0.02 * (1.0 - np.exp(-x / front.relaxation_lat))
    np.testing.assert_allclose(al, expected, rtol=1e-6, atol=1e-12)
    assert abs(kappa) < 1e-12
    # lagged force: at x = sigma the lateral force is 63 % of the steady one
    k = int(np.searchsorted(x, front.relaxation_lat))
    f_lag = t.evaluate(z_w=0.49, v_fwd=v, alpha=al[k], omega=omega).fy
    f_ss = t.evaluate(z_w=0.49, v_fwd=v, alpha=0.02, omega=omega).fy
    assert f_lag / f_ss == pytest.approx(1 - math.exp(-1.0), rel=0.02)


def test_longitudinal_relaxation_and_forces_signs(front: tyre.TyreParams) -> None:
    t = tyre.Tyre(front)
    z = 0.49
    re = t.evaluate(z_w=z).rolling_radius
    # driving: spin faster than rolling -> kappa' grows to (omega re - v)/v; traction forwards
    v, omega = 10.0, 10.0 * 1.02 / re
    out = t.evaluate(z_w=z, omega=omega, v_fwd=v, kappa=0.0)
    assert out.dkappa == pytest.approx((omega * re - v) / front.relaxation_long)
    drive = t.evaluate(z_w=z, omega=omega, v_fwd=v, kappa=0.02)
    assert drive.fx < 0  # forwards = -x (vehicle x is rearwards)
    assert drive.t_spin < 0  # the road resists the driven wheel
    # sliding to the right (v_lat > 0, alpha' > 0) -> force to the left (-y)
    assert t.evaluate(z_w=z, v_fwd=v, alpha=0.01).fy < 0
    # climbing an effective slope pushes the wheel back (+x), vertical part cos(beta)
    up = t.evaluate(z_w=z, v_fwd=v, road=(0.0, 0.0, 0.2))
    assert up.fx > 0
    assert up.fz == pytest.approx(up.load / math.sqrt(1.04))


def test_tyre_step_kernel_matches_single_evaluations(front: tyre.TyreParams,
                                                     tyres: tyre.TyreSet) -> None:
    cfg = road.TrackConfig(name="k", sections=(road.Section(length=30.0, iso_class="D"),),
                           ds=0.01, dy=0.1, width=3.0, seed=3)
    g = road.build_track(cfg).grid
    cg_f = tyre.envelop(g, front)
    cg_d = tyre.envelop(g, tyres.get("drive"))
    params = np.stack([front.as_array(), front.as_array(), tyres.get("drive").as_array(),
                       tyres.get("drive").as_array()])
    n = 4
    s_c = np.array([12.0, 12.0, 5.9, 5.9])
    y_c = np.array([-1.025, 1.025, -1.025, 1.025])
    z_w = np.full(n, 0.49)
    rng = np.random.default_rng(0)
    zd, om, vf, vl = (rng.normal(0, 0.1, n), np.full(n, 21.0), np.full(n, 11.0),
                      rng.normal(0, 0.1, n))
    slip = rng.normal(0, 0.01, (n, 2))
    out = np.zeros((n, tyre.N_OUT))
    dslip = np.zeros((n, 2))
    tyre.tyre_step((cg_f.data, cg_d.data), g.s0, g.ds, g.y0, g.dy, g.period,
                   np.array([0, 0, 1, 1]),
                   params, s_c, y_c, z_w, zd, om, vf, vl, slip, out, dslip)
    for k, (tp, cg) in enumerate([(front, cg_f), (front, cg_f), (tyres.get("drive"), cg_d),
                                  (tyres.get("drive"), cg_d)]):
        r = cg.lookup(s_c[k], y_c[k])
        o = tyre.Tyre(tp).evaluate(z_w[k], zd[k], om[k], vf[k], vl[k], slip[k, 0], slip[k, 1],
                                   (float(r[0]), float(r[1]), float(r[2])))
        assert out[k, tyre.OUT_FZ] == pytest.approx(o.fz)
        assert out[k, tyre.OUT_FX] == pytest.approx(o.fx)
        assert dslip[k, 1] == pytest.approx(o.dalpha)


def test_config_errors_name_the_key() -> None:
    with pytest.raises(ConfigError, match=r"tyres\.x\.radial_stifness"):
        tyre.TyreParams.from_dict({"radial_stifness": 1.0}, "tyre.yaml", "tyres.x")
    with pytest.raises(ConfigError, match="shape must be in"):
        tyre.TyreParams.from_dict({"shape": 2.5}, "tyre.yaml", "tyres.x")
    with pytest.raises(ConfigError, match=r"envelope\.n_lines"):
        tyre.TyreParams.from_dict({"envelope": {"n_lines": 0.5}}, "tyre.yaml", "tyres.x")


def test_contact_grid_of_a_loop_wraps(front: tyre.TyreParams) -> None:
    cfg = road.TrackConfig(name="loop", sections=(road.Section(length=40.0, iso_class="D"),),
                           ds=0.01, dy=0.1, width=1.0, seed=5, loop=True)
    g = road.build_track(cfg).grid
    cg = tyre.envelop(g, front)
    assert cg.period == g.period
    np.testing.assert_array_equal(cg.data[-1], cg.data[0])
    s = np.array([0.0, 0.05, 0.3, 39.9])
    np.testing.assert_allclose(cg.lookup(s + 40.0, 0.2), cg.lookup(s, 0.2), atol=1e-12)
    # the enveloped height across the joint is as smooth as elsewhere
    w = cg.data[:, 5, tyre.C_W]
    d = np.abs(np.diff(w))
    assert max(d[0], d[-1]) <= np.percentile(d, 99.9)


def test_rolling_resistance_is_a_moment(front: tyre.TyreParams) -> None:
    """A free-rolling wheel (no drive torque) settles where the slip force is -f_r N."""
    t = tyre.Tyre(front)
    z, v = 0.49, 10.0
    ref = t.evaluate(z_w=z, v_fwd=v)
    assert ref.fx == 0.0  # no horizontal force at zero slip
    assert ref.t_spin == pytest.approx(-front.rolling_resistance * ref.load * (front.unloaded_radius
                                                                              - ref.deflection),
                                       rel=1e-9)
    ratio = ref.load / front.nominal_load
    c_k = front.longitudinal_stiffness * ratio**front.load_exponent_kappa
    kap = -front.rolling_resistance * ref.load / c_k
    free = t.evaluate(z_w=z, v_fwd=v, kappa=kap)
    assert abs(free.t_spin) < 1e-3 * abs(ref.t_spin)
    assert free.fx == pytest.approx(front.rolling_resistance * ref.load, rel=1e-3)  # rearwards
