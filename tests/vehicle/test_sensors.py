"""Sensors: catalog channels, static zero points, signs, wheel-fixed forces, tilt convention."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from coach_rig_ros.channels import load_catalog
from coach_rig_ros.vehicle.assembly import (
    build_coach,
    load_vehicle_config,
    required_body_mass_properties,
    static_equilibrium,
)
from coach_rig_ros.vehicle.integrator import IntegratorConfig, Simulator
from coach_rig_ros.vehicle.sensors import ChannelSpec, SensorError, SensorSet, channel_specs
from coach_rig_ros.vehicle.synthetic_body import synthetic_flexbody

CFG = load_vehicle_config()
FS = 512.0


@pytest.fixture(scope="module")
def rig():
    t = required_body_mass_properties(CFG)
    body = synthetic_flexbody(mass=t.body_mass, cog=(t.body_cog_x, 0.0, 1.3), n_flex=4)
    st = static_equilibrium(build_coach(body, CFG))
    sensors = SensorSet(st, load_catalog().channels)
    return st, sensors


def test_all_catalog_channels_are_simulated_and_zero_at_rest(rig) -> None:
    st, sensors = rig
    cat = load_catalog()
    assert sensors.names == cat.names
    assert sensors.units == tuple(c.unit for c in cat.channels)
    sim = Simulator(st.assembly, IntegratorConfig(sample_rate=FS), sensors=sensors, static=st)
    y = sim.step_block(np.zeros((8, len(st.assembly.input_names))))
    loads = dict(st.wheel_loads)
    for j, c in enumerate(cat.channels):
        if c.quantity == "force":
            # wheel-fixed: the static steer angle from the link compliance is ~1e-4 rad
            ref = loads[c.wheel]["xyz".index(c.direction)]
            assert y[-1, j] == pytest.approx(ref, abs=2.0)
        else:
            assert abs(y[-1, j]) < 1e-9, c.name
    # vertical spindle loads carry the vehicle: sum = 14.5 t
    fz = [j for j, c in enumerate(cat.channels) if c.quantity == "force" and c.direction == "z"]
    assert np.sum(y[-1, fz]) == pytest.approx(14500.0 * CFG.gravity, rel=1e-9)


def test_signs_of_stroke_force_and_acceleration(rig) -> None:
    st, sensors = rig
    a = st.assembly
    sim = Simulator(a, IntegratorConfig(sample_rate=FS), sensors=sensors, static=st)
    n = int(2.0 * FS)
    d = np.zeros((n, len(a.input_names)))
    t = np.arange(n) / FS
    lift = 0.01 * 0.5 * (1 - np.cos(np.pi * np.minimum(t / 1.5, 1.0)))   # smooth 10 mm lift
    d[:, a.input_names.index("FR_z")] = lift
    y = sim.step_block(d)
    col = {nm: j for j, nm in enumerate(sensors.names)}
    # wheel up -> damper compressed (rebound positive, so negative), in mm; the anti-roll bar
    # makes the body corner follow part of the lift
    assert -10.0 < y[-1, col["DFAHZ"]] < -2.0
    assert abs(y[-1, col["DFAVZ"]]) < abs(y[-1, col["DFAHZ"]])
    # the lifted wheel carries more load, the diagonal one less or equal
    static_fz = dict(st.wheel_loads)["FR"][2]
    assert y[-1, col["FFAHZ"]] > static_fz + 1000.0
    # vertical acceleration over the front right corner: upward first (positive g)
    k = int(0.4 * FS)
    assert y[k, col["ACFNHZ"]] > 0.0
    # acceleration channel = d · Φ_p q̈ / g with the channel's body point
    raw = sim._advance(d[:1] * 0 + d[-1], np.zeros((1, a.n_dof)))
    ip = a.body.point_index("ACFNH")
    expected = a.body.point_modes[ip, 2] @ raw.zdd[0, :a.n_q] / CFG.gravity
    assert sensors.evaluate(raw)[0, col["ACFNHZ"]] == pytest.approx(expected, abs=1e-12)


def test_front_spindle_forces_rotate_with_steer(rig) -> None:
    st, sensors = rig
    a = st.assembly
    col = {nm: j for j, nm in enumerate(sensors.names)}
    z = st.z.copy()
    delta = 0.1
    z[a.part_dofs("front_carrier_L").start + 5] = delta

    class Raw:
        pass

    raw = Raw()
    raw.z = z[None, :]
    raw.zdd = np.zeros((1, a.n_dof))
    raw.s = st.strokes[None, :]
    raw.forces = st.forces[None, :]
    wf = np.zeros((1, 4, 3))
    wf[0, 0] = (1000.0, 0.0, 5000.0)       # FL
    wf[0, 2] = (1000.0, 0.0, 5000.0)       # RL (not steered)
    y = sensors.evaluate(raw, wheel_forces=wf)
    assert y[0, col["FFAVX"]] == pytest.approx(1000.0 * np.cos(delta))
    assert y[0, col["FFAVY"]] == pytest.approx(-1000.0 * np.sin(delta))
    assert y[0, col["FFAVZ"]] == pytest.approx(5000.0)
    assert y[0, col["FDAVX"]] == pytest.approx(1000.0)
    assert y[0, col["FDAVY"]] == pytest.approx(0.0)


def test_tilt_convention_adds_gravity_component(rig) -> None:
    st, _ = rig
    a = st.assembly
    specs = [ChannelSpec("ACFNHX", "acceleration", "g", "x", 1, (0.3, 1.2, 0.8)),
             ChannelSpec("ACFNHY", "acceleration", "g", "y", 1, (0.3, 1.2, 0.8))]
    s_in = SensorSet(st, specs)
    s_tilt = SensorSet(st, specs, tilt=True)
    q = np.zeros(a.n_dof)
    q[4] = 1e-3 * np.sqrt(a.body.inertia[1, 1])      # body pitch θ_y = 1 mrad (rigid mode)
    q[3] = 2e-3 * np.sqrt(a.body.inertia[0, 0])      # roll θ_x = 2 mrad

    class Raw:
        pass

    raw = Raw()
    raw.z = (st.z + q)[None, :]
    raw.zdd = np.zeros((1, a.n_dof))
    raw.s = st.strokes[None, :]
    raw.forces = st.forces[None, :]
    assert np.allclose(s_in.evaluate(raw), 0.0)
    np.testing.assert_allclose(s_tilt.evaluate(raw)[0], [-1e-3, 2e-3], rtol=1e-9)


def test_channel_spec_validation() -> None:
    with pytest.raises(SensorError, match="unit 'mm' does not fit acceleration"):
        ChannelSpec("X", "acceleration", "mm")
    with pytest.raises(SensorError, match="unknown keys"):
        channel_specs([{"name": "X", "quantity": "strain", "unit": "um/m", "colour": 1}])
    with pytest.raises(SensorError, match="duplicate"):
        channel_specs([ChannelSpec("X", "strain", "um/m")] * 2)


def test_unresolvable_channels_are_named(rig) -> None:
    st, _ = rig
    with pytest.raises(SensorError, match=r"FAR.*nearest body point"):
        SensorSet(st, [ChannelSpec("FAR", "acceleration", "g", "z", 1, (30.0, 0.0, 0.0))])
    with pytest.raises(SensorError, match="no damper element 'FS_X_damper'"):
        SensorSet(st, [ChannelSpec("D", "stroke", "mm", element="FS_X_damper")])
    with pytest.raises(SensorError, match="not a damper"):
        SensorSet(st, [ChannelSpec("D", "stroke", "mm", element="FS_L_airspring")])
    with pytest.raises(SensorError, match="no strain gauge"):
        SensorSet(st, [ChannelSpec("TCX99", "strain", "um/m")])
    c = dataclasses.replace(load_catalog()["FFAVX"])
    with pytest.raises(SensorError, match="unknown wheel"):
        SensorSet(st, [dataclasses.replace(channel_specs([c])[0], wheel="XX")])


def test_coach_simulator_factory_builds_the_catalog_outputs() -> None:
    from coach_rig_ros.vehicle.coach import coach_simulator

    t = required_body_mass_properties(CFG)
    body = synthetic_flexbody(mass=t.body_mass, cog=(t.body_cog_x, 0.0, 1.3), n_flex=4)
    sim = coach_simulator(body, damping="adams_default", check_axle_loads=True)
    assert np.allclose(sim.assembly.zeta[6:], 0.01)
    y = sim.step_block(np.zeros((4, len(sim.assembly.input_names))))
    assert y.shape == (4, len(load_catalog()))
    assert sim.sensors.names == load_catalog().names
    heavy = synthetic_flexbody(mass=1.1 * t.body_mass, cog=(t.body_cog_x, 0.0, 1.3), n_flex=0)
    from coach_rig_ros.vehicle.assembly import AssemblyError

    with pytest.raises(AssemblyError, match="miss targets"):
        coach_simulator(heavy, check_axle_loads=True)
