"""Pairwise rig control in the simulator: force actuators inside the integration."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.iteration.synthetic import RoadLikeDrive, road_like_drive
from coach_rig_ros.rig.chain import ActuatorChain, ForceActuators
from coach_rig_ros.rig.layout import load_layout
from coach_rig_ros.simulation import (
    ModelSpec,
    SimulationError,
    build_simulator,
    configure_force_control,
    rig_to_spindle,
    simulate,
)
from coach_rig_ros.timehistory import TimeHistory
from coach_rig_ros.vehicle.integrator import IntegratorError

FS = 512.0


@pytest.fixture(scope="module")
def sim(tmp_path_factory: pytest.TempPathFactory) -> object:
    cache = Path(tmp_path_factory.mktemp("cb"))
    return build_simulator(ModelSpec(element_length=1.0, cb_modes=40, cache_dir=str(cache)))


def _pairwise_stream(seconds: float = 3.0) -> tuple[TimeHistory, np.ndarray]:
    layout = load_layout("10ch")
    d = road_like_drive(layout, FS, RoadLikeDrive(duration=seconds, seed=4))
    units = layout.drive_units("pairwise")
    t = np.arange(d.shape[0]) / FS
    force = [i for i, u in enumerate(units) if u == "N"]
    d[:, force] = 0.0
    d[:, force[0]] = 4000.0 * np.sin(2 * np.pi * 3.0 * t)  # RL_X
    d[:, force[1]] = 2000.0 * np.sin(2 * np.pi * 7.0 * t)  # RR_X
    y, _ = ActuatorChain(layout, "pairwise", FS).actuated(d)
    return TimeHistory(layout.names, units, FS, y), d[:, force]


def test_force_actuators_apply_the_servo_filtered_command(sim: object) -> None:
    s = sim  # Simulator
    stream, fcmd = _pairwise_stream()
    inputs = configure_force_control(s, stream.names, stream.units)
    assert inputs == ("RL_x", "RR_x")
    u = rig_to_spindle(stream, tuple(s.assembly.input_names), inputs)  # type: ignore[attr-defined]
    s.reset()  # type: ignore[attr-defined]
    raw = s.step_raw(u)  # type: ignore[attr-defined]
    expected = ForceActuators(load_layout("10ch"), "pairwise", FS).force(fcmd)
    rows = [s.assembly.row_index(f"rod_{i}") for i in inputs]  # type: ignore[attr-defined]
    f0 = s.static.forces[rows]  # type: ignore[attr-defined]
    on_spindle = -(raw.forces[:, rows] - f0)
    np.testing.assert_allclose(on_spindle, expected, atol=1e-9 * np.abs(expected).max())
    assert np.abs(expected[:, 0]).max() > 3000.0  # the 3 Hz command passes the 50 Hz servo
    # the force actuators' strokes are the spindle motion along their axes, and they move
    stroke = raw.inputs[:, [s.assembly.input_names.index(i) for i in inputs]]  # type: ignore[attr-defined]
    assert np.all(np.abs(stroke[-1]) > 0) and np.abs(stroke).max() < 0.075
    assert s.newton_failures == 0  # type: ignore[attr-defined]


def test_pairwise_is_block_size_invariant(sim: object) -> None:
    stream, _ = _pairwise_stream(2.0)
    a = simulate(sim, stream, block_size=128)
    b = simulate(sim, stream, block_size=37)
    np.testing.assert_array_equal(a.data, b.data)
    assert np.isfinite(a.data).all()


def test_zero_force_command_keeps_the_static_state(sim: object) -> None:
    layout = load_layout("10ch")
    zero = TimeHistory(layout.names, layout.drive_units("pairwise"), FS,
                       np.zeros((256, layout.n_channels)))
    out = simulate(sim, zero)
    acc = [i for i, n in enumerate(out.names) if n.startswith("AC")]
    assert np.abs(out.data[:, acc]).max() < 1e-6  # [g]


def test_back_to_displacement_control_gives_the_displacement_result(sim: object) -> None:
    layout = load_layout("10ch")
    d = road_like_drive(layout, FS, RoadLikeDrive(duration=1.0, seed=5))
    disp = TimeHistory(layout.names, layout.drive_units("displacement"), FS, d)
    first = simulate(sim, disp)
    simulate(sim, _pairwise_stream(1.0)[0])
    assert sim.force_inputs  # type: ignore[attr-defined]
    again = simulate(sim, disp)
    assert sim.force_inputs == ()  # type: ignore[attr-defined]
    np.testing.assert_array_equal(first.data, again.data)


def test_force_channel_errors(sim: object) -> None:
    layout = load_layout("10ch")
    units = ["m"] * layout.n_channels
    units[layout.index("FL_X")] = "N"  # a motion actuator cannot be force controlled
    with pytest.raises(SimulationError, match="not the force actuators"):
        configure_force_control(sim, layout.names, tuple(units))
    th = TimeHistory(layout.names, layout.drive_units("pairwise"), FS,
                     np.zeros((4, layout.n_channels)))
    with pytest.raises(SimulationError, match="force-controlled inputs: none"):
        rig_to_spindle(th, tuple(sim.assembly.input_names))  # type: ignore[attr-defined]
    with pytest.raises(IntegratorError, match="unknown inputs"):
        sim.set_force_control(("FL_q",), None)  # type: ignore[attr-defined]
