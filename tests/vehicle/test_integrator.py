"""Integrator: analytic single-dof damper case, Radau reference, energy balance, block-size
invariance, road/tyre hook."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.signal import butter, sosfiltfilt

from coach_rig_ros.channels import load_catalog
from coach_rig_ros.structure.flexbody import FlexBody
from coach_rig_ros.vehicle.assembly import (
    build_assembly,
    build_coach,
    load_vehicle_config,
    required_body_mass_properties,
    static_equilibrium,
)
from coach_rig_ros.vehicle.force_elements import KIND_DAMPER, DamperCurve, LinearLaw
from coach_rig_ros.vehicle.integrator import IntegratorConfig, IntegratorError, Simulator
from coach_rig_ros.vehicle.sensors import SensorSet
from coach_rig_ros.vehicle.synthetic_body import synthetic_flexbody
from coach_rig_ros.vehicle.topology import BODY, GROUND, Attachment, Strut, Subsystem

CFG = load_vehicle_config()
FS = 512.0


def _body(n_flex: int = 4) -> FlexBody:
    t = required_body_mass_properties(CFG)
    return synthetic_flexbody(mass=t.body_mass, cog=(t.body_cog_x, 0.0, 1.3), n_flex=n_flex)


def _one_dof_body(m: float) -> FlexBody:
    phi = np.zeros((1, 6, 1))
    phi[0, 2, 0] = 1.0 / math.sqrt(m)
    return FlexBody(frequencies_hz=np.zeros(1), n_rigid=1, point_names=("P",),
                    point_xyz=np.zeros((1, 3)), point_modes=phi, gauge_names=(),
                    gauge_strain_modes=np.zeros((0, 1)),
                    gravity_modes=np.array([[0.0], [0.0], [math.sqrt(m)]]), mass=m,
                    cog=np.zeros(3), inertia=np.eye(3))


def _spindle_noise(n: int, n_in: int, amp: float, f_hi: float, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    sos = butter(4, f_hi, fs=FS, output="sos")
    d = sosfiltfilt(sos, rng.standard_normal((n + 200, n_in)), axis=0)[100:-100]
    d *= amp / np.std(d, axis=0)
    ramp = np.minimum(np.arange(n) / (0.2 * FS), 1.0)[:, None]
    return d * ramp


def test_single_dof_damper_free_decay_matches_analytic() -> None:
    m, k, zeta = 1000.0, 4.0e5, 0.2
    c = 2.0 * zeta * math.sqrt(k * m)
    damper = DamperCurve((-1.0, 0.0, 1.0), (-c, 0.0, c))
    sub = Subsystem(elements=(Strut("strut", Attachment(GROUND, (0.0, 0.0, -1.0)),
                                    Attachment(BODY, "P"), (LinearLaw(k), damper)),))
    a = build_assembly(_one_dof_body(m), sub, rig=None, zeta=0.0, gravity=9.81)
    st = static_equilibrium(a)
    assert st.z[0] / math.sqrt(m) == pytest.approx(-m * 9.81 / k)
    sim = Simulator(a, IntegratorConfig(sample_rate=FS, substeps=2), static=st)
    x0 = 0.05
    sim.set_state(st.z + math.sqrt(m) * x0, np.zeros(1))
    n = int(2.0 * FS)
    raw = sim.step_raw(np.zeros((n, 0)))
    t = np.arange(1, n + 1) / FS
    w = math.sqrt(k / m)
    wd = w * math.sqrt(1.0 - zeta ** 2)
    x_ref = x0 * np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta ** 2)
                                          * np.sin(wd * t))
    x = (raw.z[:, 0] - st.z[0]) / math.sqrt(m)
    assert np.max(np.abs(x - x_ref)) < 1e-3 * x0
    # the damper row force is c * velocity
    i = a.row_index("strut/1")
    v = raw.zd[:, 0] / math.sqrt(m)
    np.testing.assert_allclose(raw.forces[:, i], c * v, atol=1e-6 * c * x0 * w)


def _reference(a, st, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """solve_ivp Radau on the same problem, interval by interval (kinks of the piecewise-linear
    input at the samples); returns z and z̈ at the samples."""
    n = a.n_dof
    Bd = a.B.toarray()
    nin = d.shape[1]
    dd = np.vstack([np.zeros((1, nin)), d])

    y = np.concatenate([st.z, np.zeros(n)])
    zs, zdds = [], []
    for k in range(d.shape[0]):
        t0, t1 = k / FS, (k + 1) / FS
        rate = (dd[k + 1] - dd[k]) * FS

        def dof(t, yy, t0=t0, rate=rate, k=k):
            dk = dd[k] + (t - t0) * rate
            return np.concatenate([yy[n:], a.acceleration(yy[:n], yy[n:], dk, rate)])

        def jac(t, yy, t0=t0, rate=rate, k=k):
            dk = dd[k] + (t - t0) * rate
            _, kt, ct = a.row_forces(yy[:n], yy[n:], dk, rate)
            K = np.diag(a.stiffness) + Bd.T @ (kt[:, None] * Bd)
            C = np.diag(a.damping) + Bd.T @ (ct[:, None] * Bd)
            J = np.zeros((2 * n, 2 * n))
            J[:n, n:] = np.eye(n)
            J[n:, :n] = -K / a.mass[:, None]
            J[n:, n:] = -C / a.mass[:, None]
            return J

        sol = solve_ivp(dof, (t0, t1), y, method="Radau", rtol=1e-9, atol=1e-12, jac=jac)
        assert sol.success
        y = sol.y[:, -1]
        zs.append(y[:n].copy())
        zdds.append(dof(t1, y)[n:])
    return np.array(zs), np.array(zdds)


@pytest.mark.slow
def test_matches_radau_reference_within_1_percent_rms() -> None:
    a = build_coach(_body(4), CFG)
    st = static_equilibrium(a)
    n = int(0.6 * FS)
    d = _spindle_noise(n, len(a.input_names), amp=0.01, f_hi=15.0)
    sim = Simulator(a, IntegratorConfig(sample_rate=FS), static=st)
    raw = sim.step_raw(d)
    assert sim.newton_failures == 0
    z_ref, zdd_ref = _reference(st.assembly, st, d)
    body = a.body
    pts = [body.point_index(p) for p in ("ACFNH", "ACDOV", "ACBNV", "PT_mount_RR")]
    phi = body.point_modes[pts][:, :3, :].reshape(-1, a.n_q)

    def rel(x: np.ndarray, ref: np.ndarray) -> float:
        ref0 = ref - ref.mean(axis=0)
        return float(np.max(np.sqrt(np.mean((x - ref) ** 2, axis=0))
                            / np.sqrt(np.mean(ref0 ** 2, axis=0))))

    acc, acc_ref = raw.zdd[:, :a.n_q] @ phi.T, zdd_ref[:, :a.n_q] @ phi.T
    keep = np.std(acc_ref, axis=0) > 1e-3        # skip directions hardly excited
    assert rel(acc[:, keep], acc_ref[:, keep]) < 0.01
    Bd = st.assembly.B.toarray()
    s, s_ref = raw.s, z_ref @ Bd.T
    dampers = np.flatnonzero(st.assembly.laws.kind == KIND_DAMPER)
    assert rel(s[:, dampers], s_ref[:, dampers]) < 0.01
    # rod deflections s - d (the elastic part of the spindle forces) in the 0-45 Hz evaluation
    # band: unfiltered they also carry the ~65-75 Hz carrier-on-rod modes excited by the kinks
    # of the piecewise-linear input (1.0 % rms at 3 sub-steps, 0.6 % at 4)
    rods = np.flatnonzero(st.assembly.input_index >= 0)
    dr = d[:, st.assembly.input_index[rods]]
    sos = butter(6, 45.0, fs=FS, output="sos")
    assert rel(sosfiltfilt(sos, s[:, rods] - dr, axis=0),
               sosfiltfilt(sos, s_ref[:, rods] - dr, axis=0)) < 0.01
    assert rel(s[:, rods] - dr, s_ref[:, rods] - dr) < 0.02


def _lossless(cfg):
    zero = DamperCurve((-1.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    f = dataclasses.replace(cfg.front, link_damping=0.0, damper=zero)
    r = dataclasses.replace(cfg.rear, link_damping=0.0, damper=zero)
    pt = dataclasses.replace(cfg.powertrain, loss_factor=0.0)
    rig = dataclasses.replace(cfg.rig, rod_damping=0.0)
    return dataclasses.replace(cfg, body_damping_ratio=0.0, front=f, rear=r, powertrain=pt,
                               rig=rig)


def _kick(st, body: FlexBody) -> np.ndarray:
    """Initial velocity: body heave 0.3 m/s, pitch 0.05 rad/s, roll 0.05 rad/s, flex modes."""
    zd = np.zeros(st.assembly.n_dof)
    zd[2] = 0.3 * math.sqrt(body.mass)
    zd[3] = 0.05 * math.sqrt(body.inertia[0, 0])
    zd[4] = 0.05 * math.sqrt(body.inertia[1, 1])
    zd[6:body.n_modes] = 0.02
    return zd


def test_energy_is_conserved_without_damping_and_inputs() -> None:
    """Undamped, unforced (spindles held, gravity on): trapezoidal rule (α = 0); tolerance
    0.1 % of the initial kinetic energy over 2 s (O(h²) error of the nonlinear air springs)."""
    cfg = _lossless(CFG)
    body = _body(4)
    a = build_coach(body, cfg)
    st = static_equilibrium(a)
    sim = Simulator(a, IntegratorConfig(sample_rate=FS, substeps=2, alpha=0.0), static=st)
    zd0 = _kick(st, body)
    sim.set_state(st.z, zd0)
    aa = st.assembly
    e0 = aa.energy(st.z, zd0)
    ke0 = 0.5 * float(np.sum(aa.mass * zd0 ** 2))
    raw = sim.step_raw(np.zeros((int(2 * FS), len(aa.input_names))))
    e = np.array([aa.energy(z, v) for z, v in zip(raw.z, raw.zd, strict=True)])
    # the motion is substantial (strokes of several cm) and energy stays put
    assert np.ptp(raw.s[:, aa.row_index("FS_L_airspring")]) > 0.02
    assert np.max(np.abs(e - e0)) < 1e-3 * ke0


def test_energy_dissipated_equals_damper_work() -> None:
    """Only the dampers dissipate: E(0) − E(T) = ∫ Σ F_d ṡ_d dt (trapezoid at 2048 Hz)."""
    cfg = _lossless(CFG)
    cfg = dataclasses.replace(cfg, front=dataclasses.replace(cfg.front, damper=CFG.front.damper),
                              rear=dataclasses.replace(cfg.rear, damper=CFG.rear.damper))
    body = _body(4)
    a = build_coach(body, cfg)
    st = static_equilibrium(a)
    fs = 2048.0
    sim = Simulator(a, IntegratorConfig(sample_rate=fs, substeps=1, alpha=0.0), static=st)
    zd0 = _kick(st, body)
    sim.set_state(st.z, zd0)
    aa = st.assembly
    raw = sim.step_raw(np.zeros((int(1.5 * fs), len(aa.input_names))))
    e0 = aa.energy(st.z, zd0)
    e_end = aa.energy(raw.z[-1], raw.zd[-1])
    dampers = np.flatnonzero(aa.laws.kind == KIND_DAMPER)
    Bd = aa.B.toarray()
    sd = np.vstack([Bd[dampers] @ zd0, raw.zd @ Bd[dampers].T])
    f0, _, _ = aa.row_forces(st.z, zd0)
    fd = np.vstack([f0[dampers], raw.forces[:, dampers]])
    power = np.sum(fd * sd, axis=1)
    work = float(np.trapezoid(power, dx=1.0 / fs))
    assert work > 0.3 * (0.5 * float(np.sum(aa.mass * zd0 ** 2)))   # dampers did real work
    assert e0 - e_end == pytest.approx(work, rel=0.01)


@pytest.mark.parametrize("high_modes", [False, True])
def test_results_identical_whatever_the_block_size(high_modes: bool) -> None:
    if high_modes:   # includes quasi-static modes (> 200 Hz)
        t = required_body_mass_properties(CFG)
        body = synthetic_flexbody(mass=t.body_mass, cog=(t.body_cog_x, 0.0, 1.3), n_flex=8,
                                  frequencies_hz=np.r_[np.linspace(6, 30, 5), 300, 900, 2e3])
    else:
        body = _body(4)
    a = build_coach(body, CFG)
    st = static_equilibrium(a)
    d = _spindle_noise(240, len(a.input_names), amp=0.02, f_hi=25.0, seed=3)
    cfg = IntegratorConfig(sample_rate=FS)
    sensors = SensorSet(st, load_catalog().channels)
    sim1 = Simulator(a, cfg, static=st)
    one = sim1.step_raw(d)
    y_one = sensors.evaluate(one)
    for sizes in ([1] * 240, [7] * 34 + [2], [100, 100, 40]):
        sim = Simulator(a, cfg, static=st)
        parts, i = [], 0
        for b in sizes:
            parts.append(sim.step_raw(d[i:i + b]))
            i += b
        for name in ("z", "zd", "zdd", "s", "forces"):
            got = np.concatenate([getattr(p, name) for p in parts])
            assert np.array_equal(got, getattr(one, name)), (sizes[0], name)
        y = np.concatenate([sensors.evaluate(p) for p in parts])
        assert np.array_equal(y, y_one), sizes[0]
    # reset returns to the same trajectory
    sim.reset()
    assert np.array_equal(sim.step_raw(d).z, one.z)


def test_input_shape_and_values_are_checked() -> None:
    a = build_coach(_body(0), CFG)
    sim = Simulator(a)
    with pytest.raises(IntegratorError, match="FL_x"):
        sim.step_raw(np.zeros((5, 3)))
    bad = np.zeros((5, len(a.input_names)))
    bad[2, 1] = np.nan
    with pytest.raises(IntegratorError, match="NaN"):
        sim.step_raw(bad)
    with pytest.raises(IntegratorError, match="alpha"):
        IntegratorConfig(alpha=0.2)


def test_road_mode_tyre_hook_holds_static_and_responds() -> None:
    a = build_coach(_body(0), CFG)
    st = static_equilibrium(a)
    sim = Simulator(a, IntegratorConfig(sample_rate=FS), static=st, mode="road")
    assert not np.any(sim.assembly.laws.par[sim.assembly.input_index >= 0, 0])
    loads = np.array([f for _, f in st.wheel_loads])
    p0 = sim.wheel_states().position.copy()
    kt, ct = 8.0e5, 2.0e3
    bump = {"on": False}

    def tyre(t: float, ws) -> np.ndarray:
        f = loads.copy()
        f[:, 2] -= kt * (ws.position[:, 2] - p0[:, 2]) + ct * ws.velocity[:, 2]
        f[:, :2] -= 1e6 * (ws.position[:, :2] - p0[:, :2]) + 1e3 * ws.velocity[:, :2]
        if bump["on"]:
            f[0, 2] += 20e3
        return f

    raw = sim.step_road(50, tyre)
    assert np.max(np.abs(raw.zdd)) < 1e-6
    np.testing.assert_allclose(raw.wheel_forces[-1], loads, atol=1e-6)
    bump["on"] = True
    raw = sim.step_road(100, tyre)
    ws = sim.wheel_states()
    assert ws.position[0, 2] - p0[0, 2] > 0.005          # front-left wheel pushed up
    assert raw.wheel_forces.shape == (100, 4, 3)


def test_quasi_static_high_modes_match_the_full_model() -> None:
    """Body modes above ``quasi_static_above_hz`` handled quasi-statically (massless limit of
    the same scheme) change the outputs by far less than 1 %."""
    t = required_body_mass_properties(CFG)
    body = synthetic_flexbody(mass=t.body_mass, cog=(t.body_cog_x, 0.0, 1.3), n_flex=30,
                              frequencies_hz=np.r_[np.linspace(5, 40, 20),
                                                   np.geomspace(250, 3000, 10)])
    a = build_coach(body, CFG)
    st = static_equilibrium(a)
    sensors = SensorSet(st, load_catalog().channels)
    d = _spindle_noise(int(FS), len(a.input_names), amp=0.01, f_hi=25.0, seed=5)
    full = Simulator(a, IntegratorConfig(quasi_static_above_hz=None), sensors=sensors,
                     static=st)
    qs = Simulator(a, IntegratorConfig(quasi_static_above_hz=200.0), sensors=sensors,
                   static=st)
    assert (full.n_quasi_static, qs.n_quasi_static) == (0, 10)
    held = qs.step_raw(np.zeros((20, len(a.input_names))))
    assert np.max(np.abs(held.z - st.z)) < 1e-12
    qs.reset()
    y_full = full.step_block(d)
    y_qs = np.concatenate([qs.step_block(d[:300]), qs.step_block(d[300:])])
    ref = y_full - y_full.mean(axis=0)
    err = np.sqrt(np.mean((y_qs - y_full) ** 2, axis=0)) / np.maximum(
        np.sqrt(np.mean(ref ** 2, axis=0)), 1e-300)
    quantities = [c.quantity for c in load_catalog().channels]
    live = np.std(y_full, axis=0) > 0
    acc = np.array([q == "acceleration" for q in quantities]) & live
    assert np.max(err[acc]) < 0.01
    assert np.max(err[~acc & live]) < 1e-3
