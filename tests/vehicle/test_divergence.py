"""Divergence guard of the integrator: NaN/Inf in the state, Newton non-convergence beyond the
tolerated share and runaway energy stop with a SimulationDivergence naming block, sample and
dof / row; ``coach-rig simulate`` then prints one line and writes no bag."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.bags import write_bag
from coach_rig_ros.cli import main
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.rig.layout import load_layout
from coach_rig_ros.timehistory import TimeHistory
from coach_rig_ros.vehicle.assembly import (
    build_coach,
    load_vehicle_config,
    required_body_mass_properties,
    static_equilibrium,
)
from coach_rig_ros.vehicle.integrator import (
    IntegratorConfig,
    IntegratorError,
    SimulationDivergence,
    Simulator,
)
from coach_rig_ros.vehicle.synthetic_body import synthetic_flexbody

CFG = load_vehicle_config()


@pytest.fixture(scope="module")
def coach() -> tuple[object, object]:
    t = required_body_mass_properties(CFG)
    body = synthetic_flexbody(mass=t.body_mass, cog=(t.body_cog_x, 0.0, 1.3), n_flex=4)
    a = build_coach(body, CFG)
    return a, static_equilibrium(a)


def _drive(n: int, n_in: int, amp: float = 0.002) -> np.ndarray:
    t = np.arange(n)[:, None] / 512.0
    return amp * np.sin(2 * np.pi * (2.0 + np.arange(n_in)) * t) * np.minimum(t / 0.1, 1.0)


def test_normal_drive_passes_the_guard(coach: tuple) -> None:
    a, st = coach
    sim = Simulator(a, static=st)
    raw = sim.step_raw(_drive(512, len(a.input_names)))
    assert np.isfinite(raw.z).all() and sim.n_blocks == 1


def test_nan_in_the_state_names_block_sample_and_dof(coach: tuple) -> None:
    a, st = coach
    sim = Simulator(a, static=st)
    sim.step_raw(_drive(64, len(a.input_names)))
    z, zd, _ = sim.state
    i = a.part_dofs(a.parts[0].name).start + 2
    zd[i] = np.nan
    sim.set_state(z, zd)
    with pytest.raises(SimulationDivergence) as exc:
        sim.step_raw(_drive(32, len(a.input_names)))
    text = str(exc.value)
    assert isinstance(exc.value, CoachRigError)
    assert "block 1 at sample 64" in text and "non-finite" in text, text
    assert f"part {a.parts[0].name} dof 2" in text or "row " in text, text
    with pytest.raises(SimulationDivergence, match="reset the simulator first"):
        sim.step_raw(_drive(4, len(a.input_names)))
    sim.reset()  # recovers
    assert np.isfinite(sim.step_raw(_drive(16, len(a.input_names))).z).all()


def test_newton_non_convergence_beyond_tolerance(coach: tuple) -> None:
    a, st = coach
    sim = Simulator(a, IntegratorConfig(newton_tol=1e-15, newton_max_iter=1,
                                        newton_miss_grace=5, newton_miss_fraction=0.0),
                    static=st)
    with pytest.raises(SimulationDivergence) as exc:
        sim.step_raw(_drive(128, len(a.input_names)))
    text = str(exc.value)
    assert "Newton did not converge" in text and "in 6 sub-steps" in text, text
    assert "worst row " in text and "block 0 at sample" in text, text
    # isolated misses within the tolerance pass
    ok = Simulator(a, IntegratorConfig(newton_tol=1e-15, newton_max_iter=1,
                                       newton_miss_fraction=1.0), static=st)
    ok.step_raw(_drive(64, len(a.input_names)))
    assert ok.newton_failures > 0


def test_runaway_energy(coach: tuple) -> None:
    a, st = coach
    n_in = len(a.input_names)
    # an absurd 1 m step of one spindle in one sample: beyond the absolute bound
    d = np.zeros((64, n_in))
    d[10:, 1] = 1.0
    with pytest.raises(SimulationDivergence, match=r"at sample 10 .*runaway energy .*"
                                                    r"\(max_energy\); largest share"):
        Simulator(a, static=st).step_raw(d)
    # relative bound: a passive coach from rest holds E <= input work (+ 1 J) with factor 1 ...
    sim = Simulator(a, IntegratorConfig(energy_factor=1.0, energy_floor=1.0), static=st)
    sim.step_raw(_drive(256, n_in))
    # ... so more energy than a millionth of that work is reported
    with pytest.raises(SimulationDivergence, match=r"energy_factor 1e-06 x \(floor 0.001 J "
                                                    r"\+ start 0 J \+ input work"):
        Simulator(a, IntegratorConfig(energy_factor=1e-6, energy_floor=1e-3),
                  static=st).step_raw(_drive(64, n_in))
    with pytest.raises(IntegratorError, match="max_energy"):
        IntegratorConfig(max_energy=0.0)


def test_simulate_cli_prints_one_line_and_writes_no_bag(tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    layout = load_layout("10ch")
    d = np.zeros((512, 10))
    d[100:, layout.names.index("FL_Z")] = 2.0  # a 2 m step: absurd
    bag = write_bag(tmp_path / "spindle", {"/rig/spindle": TimeHistory(
        layout.names, ("m",) * 10, 512.0, d)})
    code = main(["simulate", "--spindle", str(bag), "--out", str(tmp_path / "out"),
                 "--element-length", "1.0", "--cb-modes", "60"])
    err = capsys.readouterr().err.strip()
    assert code != 0
    assert len(err.splitlines()) == 1, err
    assert "simulation diverged in block 0 at sample 100" in err and "runaway energy" in err
    assert not (tmp_path / "out").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]


def test_road_mode_nan_tyre_force_stops_before_the_hook_sees_it(coach: tuple) -> None:
    a, st = coach
    sim = Simulator(a, static=st, mode="road")
    loads = np.array([f for _, f in st.wheel_loads])
    seen: list[bool] = []

    def tyre(t: float, ws: object) -> np.ndarray:
        seen.append(bool(np.isfinite(ws.position).all()))  # type: ignore[attr-defined]
        f = loads.copy()
        if len(seen) == 30:
            f[2, 2] = np.nan  # a broken tyre model
        return f

    sim.step_road(20, tyre)
    with pytest.raises(SimulationDivergence, match=r"block 1 at sample 29 .*non-finite"):
        sim.step_road(40, tyre)
    assert len(seen) == 30 and all(seen)
