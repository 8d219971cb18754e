"""Test-analysis pairing by MAC, and ``coach-rig modal --model`` on the linearised coach."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.bags import write_bag
from coach_rig_ros.cli import main
from coach_rig_ros.conditions import TestConditions as Conditions
from coach_rig_ros.modal.model import ModelModes, simulate_modal
from coach_rig_ros.modal.oma import OMAConfig, identify
from coach_rig_ros.modal.pairing import pair_modes
from coach_rig_ros.modal.shapes import normalised
from coach_rig_ros.timehistory import TimeHistory
from tests.modal.chain import chain


def _chain_model(drop: int | None = None) -> ModelModes:
    f, z, s = chain(6).modes()
    keep = [k for k in range(6) if k != drop]
    observed = np.full(len(keep), 1.0 / len(keep))
    return ModelModes(f[keep], z[keep], normalised(s[:, keep]), np.ones((len(keep), 1)),
                      ("body_flex",), observed, -z[keep] * 2 * np.pi * f[keep] + 0j,
                      tuple(f"a{k}" for k in range(6)))


@pytest.fixture(scope="module")
def chain_result():
    y = chain(6).simulate(120.0, 400.0, seed=1, noise=0.05)
    return identify(y, 400.0, [f"a{k}" for k in range(6)], OMAConfig(fmin_hz=5.0,
                                                                      fmax_hz=70.0))


def test_every_identified_mode_pairs_with_its_model_mode(chain_result) -> None:
    p = pair_modes(chain_result.modes, _chain_model())
    assert [(q.test, q.model) for q in p.pairs] == [(k, k) for k in range(6)]
    assert all(q.mac > 0.99 and abs(q.frequency_error) < 0.01 for q in p.pairs)
    assert all(abs(q.damping_ratio - 1) < 0.2 for q in p.pairs)
    assert not p.unpaired_test and not p.unseen_model


def test_a_mode_the_model_lacks_stays_unpaired_and_is_named(chain_result) -> None:
    """Without its 3rd mode the model cannot explain the test's 36 Hz mode: it is reported
    unpaired (not matched to a neighbour: the shapes differ). A model mode the test misses is
    reported unseen."""
    p = pair_modes(chain_result.modes, _chain_model(drop=2))
    assert p.unpaired_test == (2,)
    assert len(p.pairs) == 5
    q = pair_modes(chain_result.modes[:5], _chain_model())
    assert q.unseen_model == (5,)
    assert "unseen_model_hz" in q.to_dict(chain_result.modes[:5], _chain_model())


def test_modal_cli_with_the_model_pairs_the_linearised_coach(tmp_path: Path,
                                                             capsys: pytest.CaptureFixture
                                                             ) -> None:
    """A bag simulated from the linearised coach on its tyres (30 s, white wheel-centre
    forces, the catalog's accelerometers in g) analysed with ``--model``: the first torsion
    pairs with the model's at MAC > 0.99 and within 1 %; modal.json carries the pairing and
    modal.html the correlation table, the stabilisation diagram and the MAC matrix."""
    from coach_rig_ros.simulation import ModelSpec, build_simulator
    from coach_rig_ros.vehicle.linearised import proving_ground_state_space

    sim = build_simulator(ModelSpec(), mode="road")
    model = proving_ground_state_space(sim, 40.0)
    acc = [i for i, sp in enumerate(sim.sensors.specs) if sp.quantity == "acceleration"]
    names = tuple(sim.sensors.specs[i].name for i in acc)
    units = tuple(sim.sensors.specs[i].unit for i in acc)
    rng = np.random.default_rng(4)
    u = 2000.0 * rng.standard_normal((30 * 256, len(model.input_names)))
    y = simulate_modal(model, sim.sensors.Ca[acc], u, 256.0, 80.0)
    bag = tmp_path / "lin"
    write_bag(bag, {"/measured/sensors": TimeHistory(names, units, 256.0, y)},
              custom_data=Conditions(track="proving_ground", speed_kmh=40.0)
              .to_custom_data())
    assert main(["modal", "--measured", str(bag), "--out", str(tmp_path / "m"),
                 "--model"]) == 0
    d = json.loads((tmp_path / "m" / "modal.json").read_text())
    torsion = [p for p in d["pairing"]["pairs"] if 6.0 < p["model_frequency_hz"] < 7.0]
    assert len(torsion) == 1
    assert torsion[0]["mac"] > 0.99 and abs(torsion[0]["frequency_error"]) < 0.01
    page = (tmp_path / "m" / "modal.html").read_text()
    assert "Test-analysis correlation" in page and page.count("<img ") == 2
    assert "test-analysis pairing" in capsys.readouterr().out
