"""``coach-rig model import``: the imported body's summary, and one-line refusals.

``bah_plane.bdf`` is a third-party pyNastran deck found via ``tests/lab_data.py``
(``$COACH_RIG_LAB_DATA/nastran/``; sources: ``tests/data/nastran/README.md``); the tests that
read it skip when it is absent.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from coach_rig_ros.cli import main

from ..lab_data import lab_folder


def test_model_import_prints_mass_and_nastran_frequencies(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["model", "import", str(lab_folder("nastran", "bah_plane") / "bah_plane.bdf"),
                 "--modes", "8"]) == 0
    out = capsys.readouterr().out
    assert "5 CBAR" in out and "rigid-element dependent dof 84" in out
    assert re.search(r"mass:\s+18947\.4 kg", out)  # the deck's CONM2 masses (bars massless)
    rows = dict(re.findall(r"^\s+(\d+)\s+([0-9.]+)$", out, re.MULTILINE))
    assert rows["3"] == "2.4540" and rows["8"] == "22.1591"  # bah_plane.f06: 2.454016, 22.15915


def test_model_import_refuses_an_unsupported_card_in_one_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    deck = tmp_path / "solid.bdf"
    deck.write_text("$ bulk only\nGRID,1,,0.,0.,0.\nGRID,2,,1.,0.,0.\nGRID,3,,0.,1.,0.\n"
                    "GRID,4,,0.,0.,1.\nCTETRA,5,1,1,2,3,4\nPSOLID,1,1\nMAT1,1,1e9,,0.3\n"
                    "ENDDATA\n")
    assert main(["model", "import", str(deck)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("coach-rig: error:") and "\n" not in err
    assert f"{deck}:6: unsupported card CTETRA 5" in err


def test_model_export_writes_a_deck_that_model_import_reads(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "body.bdf"
    assert main(["model", "export", "--format", "bdf", "--out", str(out),
                 "--element-length", "1.0"]) == 0
    said = capsys.readouterr().out
    assert str(out) in said and "CBEAM" in said
    assert main(["model", "import", str(out), "--modes", "7"]) == 0
    rows = dict(re.findall(r"^\s+(\d+)\s+([0-9.]+)$", capsys.readouterr().out, re.MULTILINE))
    assert float(rows["6"]) < 0.01 < float(rows["7"])  # free-free: six rigid-body modes


def test_model_import_out_writes_a_body_yaml_that_model_import_reads(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    deck = lab_folder("nastran", "bah_plane") / "bah_plane.bdf"
    yml = tmp_path / "body.yaml"
    assert main(["model", "import", str(deck), "--interface", "root=2,tip=6",
                 "--out", str(yml), "--modes", "4"]) == 0
    capsys.readouterr()
    assert main(["model", "import", str(yml), "--modes", "4"]) == 0
    out = capsys.readouterr().out
    assert "interface root: GRID 2" in out and "interface tip: GRID 6" in out
    assert main(["model", "import", str(deck), "--interface", "tip=7"]) == 2  # RBE2-dependent
    assert "interface GRID 7" in capsys.readouterr().err
