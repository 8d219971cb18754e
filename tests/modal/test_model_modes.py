"""The model's modes at the sensors: the linearised coach on its tyres, its complex modes, the
exact modal simulation."""

from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.modal.model import model_modes, simulate_modal
from coach_rig_ros.simulation import ModelSpec, build_simulator
from coach_rig_ros.vehicle.linearised import StateSpaceModel, proving_ground_state_space
from tests.modal.chain import chain


def _chain_state_space() -> tuple[StateSpaceModel, np.ndarray]:
    a, b = chain(4).state_matrices()
    return StateSpaceModel(a, b, 4, tuple(f"u{k}" for k in range(4))), np.eye(4)


def test_modal_simulation_equals_the_zero_order_hold_recursion() -> None:
    """Summing every mode's exact first-order recursion (plus the feedthrough) reproduces the
    state-space ZOH simulation of the same accelerations to rounding."""
    ss, ca = _chain_state_space()
    rng = np.random.default_rng(0)
    u = rng.standard_normal((2000, 4))
    y = simulate_modal(ss, ca, u, 400.0, fmax_hz=1e9)
    ad, bd = ss.discretise(400.0)
    cy, dy = ss.acceleration_output(ca)
    x = np.zeros(8)
    ref = np.empty_like(y)
    for k in range(len(u)):
        ref[k] = cy @ x + dy @ u[k]
        x = ad @ x + bd @ u[k]
    assert np.max(np.abs(y - ref)) < 1e-9 * np.max(np.abs(ref))


def test_state_space_modes_of_the_chain_are_its_modes() -> None:
    ss, _ = _chain_state_space()
    f0, z0, _ = chain(4).modes()
    mu, _ = ss.modes()
    assert np.allclose(np.abs(mu) / (2 * np.pi), f0, rtol=1e-10)
    assert np.allclose(-mu.real / np.abs(mu), z0, rtol=1e-8)


@pytest.fixture(scope="module")
def coach_road() -> tuple:
    sim = build_simulator(ModelSpec(), mode="road")
    ss = proving_ground_state_space(sim, 40.0)
    acc = [i for i, sp in enumerate(sim.sensors.specs) if sp.quantity == "acceleration"]
    names = [sim.sensors.specs[i].name for i in acc]
    return sim, ss, sim.sensors.Ca[acc], names


def test_the_linearised_coach_on_its_tyres(coach_road) -> None:
    """Stable (no pole right of the imaginary axis beyond rounding); 12 wheel-centre force
    inputs; in 1-45 Hz the body's first torsion carries most of its energy in the body and
    has the structure's modal damping plus what the suspension adds; the energy shares of
    every mode add to one (within the 1 % the body's neglected products of inertia leave)
    and the observed shares over the band too."""
    sim, ss, ca, names = coach_road
    mu, _ = ss.modes()
    assert np.max(mu.real) < 1e-8 * np.max(np.abs(mu))
    assert len(ss.input_names) == 12 and ss.input_names[0] == "FL_x"
    mm = model_modes(ss, sim.assembly, ca, names, 1.0, 45.0)
    assert np.allclose(mm.energy.sum(axis=1), 1.0, atol=0.02)
    assert mm.observed.sum() == pytest.approx(1.0)
    flex = mm.energy[:, mm.groups.index("body_flex")]
    first = int(np.argmax(flex > 0.5))
    assert 5.0 < mm.frequency_hz[first] < 9.0            # first torsion (free-free 7.3 Hz)
    assert 0.01 <= mm.damping[first] < 0.05
    assert mm.body_share()[first] > 0.6


def test_tyres_soften_the_bounce_against_the_rig(coach_road) -> None:
    """On its tyres (in series with the suspension) the sprung mass bounces lower than with
    the spindles held by the rig, and the rig model has no tyre states."""
    from coach_rig_ros.vehicle.assembly import system_modes

    sim, ss, ca, names = coach_road
    rig = system_modes(sim.static)
    f_rig = rig.frequency_of("body_z")
    mm = model_modes(ss, sim.assembly, ca, names, 0.3, 5.0)
    bz = mm.energy[:, mm.groups.index("body_z")]
    f_road = mm.frequency_hz[int(np.argmax(bz))]
    assert f_road < f_rig
    assert ss.A.shape[0] == 2 * ss.n_dof + 12
