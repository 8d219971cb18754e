"""Assembly: config, static equilibrium with levelling, axle loads, sprung and powertrain modes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from coach_rig_ros.vehicle.assembly import (
    AssemblyError,
    build_coach,
    load_vehicle_config,
    required_body_mass_properties,
    static_equilibrium,
    system_modes,
)
from coach_rig_ros.vehicle.assembly.config import VehicleConfigError
from coach_rig_ros.vehicle.powertrain import mount_modes
from coach_rig_ros.vehicle.synthetic_body import coach_points, synthetic_flexbody

CFG = load_vehicle_config()


def _body(n_flex: int = 6, mass_factor: float = 1.0, dx: float = 0.0):
    t = required_body_mass_properties(CFG)
    return synthetic_flexbody(mass=t.body_mass * mass_factor, cog=(t.body_cog_x + dx, 0.0, 1.3),
                              n_flex=n_flex)


@pytest.fixture(scope="module")
def static():
    return static_equilibrium(build_coach(_body(), CFG))


def test_config_rejects_unknown_and_bad_keys(tmp_path) -> None:
    with pytest.raises(VehicleConfigError, match=r"front\.airspring\.colour"):
        load_vehicle_config(overrides={"front": {"airspring": {"colour": 1}}})
    with pytest.raises(VehicleConfigError, match=r"rear\.axle_mass expected a number"):
        load_vehicle_config(overrides={"rear": {"axle_mass": "heavy"}})
    with pytest.raises(VehicleConfigError, match=r"powertrain\.mounts"):
        load_vehicle_config(overrides={"powertrain": {"mounts": []}})
    p = tmp_path / "v.yaml"
    p.write_text("gravity: [1\n")
    with pytest.raises(VehicleConfigError, match="invalid YAML"):
        load_vehicle_config(p)


def test_unsprung_and_powertrain_masses_in_brief_ranges() -> None:
    assert 550.0 <= CFG.front.carrier_mass <= 650.0
    assert 1300.0 <= CFG.rear.axle_mass <= 1500.0
    assert 1100.0 <= CFG.powertrain.mass <= 1300.0


def test_static_equilibrium_reproduces_axle_loads_and_levels(static) -> None:
    ef, er = static.axle_load_errors(CFG.targets)
    assert abs(ef) < 0.005
    assert abs(er) < 0.005
    static.check(CFG.targets)
    assert static.total_mass == pytest.approx(14500.0)
    assert static.cog[0] == pytest.approx(6.1 * 8900.0 / 14500.0, abs=1e-9)
    a = static.assembly
    # levelling: every circuit's bags at design height, pressures plausible (2-8 bar)
    for _circuit, idx in a.levelling:
        assert abs(np.mean(static.strokes[list(idx)])) < 1e-9
    for _, p in static.pressures:
        assert 2e5 < p < 8e5
    # the residual of the equations of motion vanishes
    zdd = a.acceleration(static.z, np.zeros(a.n_dof), np.zeros(len(a.input_names)))
    assert np.max(np.abs(zdd)) < 1e-6
    # vertical wheel loads carry the weight
    fz = sum(f[2] for _, f in static.wheel_loads)
    assert fz == pytest.approx(14500.0 * CFG.gravity, rel=1e-9)


def test_axle_load_check_fails_for_a_mistuned_body() -> None:
    st = static_equilibrium(build_coach(_body(n_flex=0, dx=0.3), CFG))
    with pytest.raises(AssemblyError, match=r"miss targets\.front_axle_load"):
        st.check(CFG.targets)


def test_missing_body_point_is_named() -> None:
    pts = coach_points()
    del pts["RA_L_upper_link"]
    t = required_body_mass_properties(CFG)
    body = synthetic_flexbody(mass=t.body_mass, cog=(t.body_cog_x, 0, 1.3), n_flex=0,
                              points=pts)
    with pytest.raises(AssemblyError, match="RA_L_upper_link"):
        build_coach(body, CFG)


def test_required_body_mass_properties_close_the_balance() -> None:
    t = required_body_mass_properties(CFG)
    assert t.body_mass + t.parts_mass == pytest.approx(14500.0)
    moment = t.body_mass * t.body_cog_x + t.parts_mass * t.parts_cog[0]
    assert moment == pytest.approx(8900.0 * 6.1)


@pytest.mark.parametrize("n_flex", [0, 6])
def test_sprung_mass_bounce_and_pitch_between_1_and_2_hz(n_flex: int) -> None:
    st = static_equilibrium(build_coach(_body(n_flex=n_flex), CFG))
    modes = system_modes(st)
    bounce = modes.frequency_of("body_z")
    pitch = modes.frequency_of("body_pitch")
    assert 1.0 <= bounce <= 2.0
    assert 1.0 <= pitch <= 2.0
    assert bounce != pitch
    # the dominant motions are really rigid-body bounce / pitch of the body
    assert modes.energy[modes.dominant("body_z"), modes.groups.index("body_z")] > 0.4
    assert modes.energy[modes.dominant("body_pitch"), modes.groups.index("body_pitch")] > 0.4


def test_powertrain_mount_modes_between_8_and_12_hz() -> None:
    pm = mount_modes(CFG.powertrain)
    assert np.all((pm.frequencies_hz >= 8.0) & (pm.frequencies_hz <= 12.0))
    assert sorted(pm.labels) == sorted(("x", "y", "z", "roll", "pitch", "yaw"))
    # in the assembled coach (rigid body): the six powertrain-dominated modes stay in the band
    st = static_equilibrium(build_coach(_body(n_flex=0), CFG))
    modes = system_modes(st)
    share = modes.energy[:, modes.groups.index("powertrain")]
    f_pt = modes.frequencies_hz[share > 0.5]
    assert f_pt.size == 6
    assert np.all((f_pt >= 8.0) & (f_pt <= 12.0))


def test_soft_mounts_leave_the_band() -> None:
    soft = dataclasses.replace(CFG.powertrain, mounts=tuple(
        dataclasses.replace(m, stiffness=tuple(0.3 * k for k in m.stiffness))
        for m in CFG.powertrain.mounts))
    assert mount_modes(soft).frequencies_hz[0] < 8.0


def test_vehicle_summary_reports_loads_pressures_and_modes(static) -> None:
    from coach_rig_ros.vehicle.assembly import vehicle_summary

    text = vehicle_summary(static, CFG.targets)
    assert "axle loads front   5600.0 kg" in text
    assert "(targets 5600.0 / 8900.0 kg: " in text
    assert "bounce" in text and "pitch" in text and "powertrain-dominated" in text
    assert text.count("bar") == 4


@pytest.mark.parametrize("inputs", [
    None,   # config default: 10-channel rig
    ["FL_x", "FL_y", "FL_z", "FR_x", "FR_y", "FR_z", "RL_x", "RL_z", "RR_x", "RR_y", "RR_z"],
    [f"{w}_{ax}" for w in ("FL", "FR", "RL", "RR") for ax in "xyz"],
])
def test_rig_layouts_hold_the_coach_with_zeroed_horizontal_rods(inputs) -> None:
    cfg = load_vehicle_config(overrides={"rig": {"inputs": inputs}} if inputs else None)
    st = static_equilibrium(build_coach(_body(n_flex=0), cfg))
    st.check(cfg.targets)
    for _, f in st.wheel_loads:
        assert abs(f[0]) < 1e-6 and abs(f[1]) < 1e-6      # rig zeroed its x/y actuators
        assert 2.0e4 < f[2] < 5.0e4
