"""``coach-rig modal`` on a bag: modal.json, the stabilisation diagram, config errors; the
road harmonics from a track's periodic surfaces."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.bags import write_bag
from coach_rig_ros.cli import main
from coach_rig_ros.timehistory import TimeHistory
from coach_rig_ros.vehicle.road import load_tracks
from tests.modal.chain import chain


@pytest.fixture(scope="module")
def chain_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, np.ndarray]:
    """The chain's accelerations in g (the catalog unit) plus a strain channel the OMA must
    leave out, as a bag."""
    c = chain(6)
    y = c.simulate(90.0, 400.0, seed=3, noise=0.05) / 9.80665
    strain = np.random.default_rng(0).standard_normal((y.shape[0], 1))
    th = TimeHistory(tuple(f"ACC{k}Z" for k in range(6)) + ("STRAIN",),
                     ("g",) * 6 + ("um/m",), 400.0, np.hstack([y, strain]))
    path = tmp_path_factory.mktemp("bag") / "chain"
    write_bag(path, {"/measured/sensors": th})
    return path, c.modes()[0]


def test_modal_cli_writes_the_modes_and_the_diagram(chain_bag, tmp_path: Path,
                                                    capsys: pytest.CaptureFixture) -> None:
    bag, f0 = chain_bag
    cfg = tmp_path / "modal.yaml"
    cfg.write_text("oma: {fmin_hz: 5.0, fmax_hz: 70.0}\n")
    assert main(["modal", "--measured", str(bag), "--out", str(tmp_path / "m"),
                 "--config", str(cfg)]) == 0
    d = json.loads((tmp_path / "m" / "modal.json").read_text())
    assert d["channels"] == [f"ACC{k}Z" for k in range(6)]
    found = np.array([m["frequency_hz"] for m in d["modes"]])
    assert len(found) == 6
    assert np.max(np.abs(np.sort(found) / f0 - 1)) < 0.01
    assert all(m["efdd"] is None or abs(m["efdd"]["frequency_hz"] / m["frequency_hz"] - 1)
               < 0.02 for m in d["modes"])
    assert (tmp_path / "m" / "stabilisation.png").stat().st_size > 10_000
    assert "6 mode(s) of 6 acceleration channels" in capsys.readouterr().out


def test_modal_cli_config_errors_name_the_file(chain_bag, tmp_path: Path,
                                               capsys: pytest.CaptureFixture) -> None:
    bag, _ = chain_bag
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("oma: {fmax: 45}\n")
    assert main(["modal", "--measured", str(bag), "--out", str(tmp_path / "x"),
                 "--config", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert "bad.yaml" in err and "fmax" in err


def test_periodic_surfaces_of_the_default_track() -> None:
    """Washboards at their laid wavelength, pave at its block length, with their lengths."""
    track = load_tracks().get(None)
    surfaces = dict(track.periodic_surfaces)
    assert surfaces[0.2] == pytest.approx(116.0)
    assert surfaces[7.0] == pytest.approx(140.0) and surfaces[8.0] == pytest.approx(48.0)
    lam = [w for w in surfaces if abs(w - 1.1) < 0.01]
    assert len(lam) == 1 and 41.8 / lam[0] == pytest.approx(round(41.8 / 1.1))
