"""diagnosis.html: verdict, before/after table, heat maps, candidate ranking, PSD overlays;
the CLI writes it next to diagnosis.json and links it from an existing report.html."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from coach_rig_ros.simulation import ModelSpec
from coach_rig_ros.synth.synthesize import synthesize

pytestmark = pytest.mark.slow


def closed_world_config(tmp: Path) -> Path:
    """A diagnosis config with noise-only weights (the closed world: the bag is the model's
    own output plus the effect, so the CLI's fitting path runs)."""
    p = tmp / "closed_world.yaml"
    p.write_text("diagnosis:\n  budget: {members: 0}\n", encoding="utf-8")
    return p


def test_cli_diagnose_writes_json_and_report(tmp_path: Path) -> None:
    spec = ModelSpec(element_length=1.0, cb_modes=60, cache_dir=str(tmp_path / "cb"))
    bag = synthesize(tmp_path / "measured", duration_s=6.0, seed=3, model_spec=spec,
                     effects=["mounts:scale=0.5"], fidelity="exact")
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.html").write_text("<html><body><h1>Correlation report</h1></body></html>",
                                     encoding="utf-8")
    res = subprocess.run(
        [str(Path(sys.executable).with_name("coach-rig")), "diagnose", "--measured", str(bag),
         "--out", str(out), "--families", "mounts", "--element-length", "1.0",
         "--cb-modes", "60", "--cache-dir", str(tmp_path / "cb"),
         "--config", str(closed_world_config(tmp_path))],
        capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    doc = json.loads((out / "diagnosis.json").read_text("utf-8"))
    assert doc["cause"] == "mounts"
    assert "diagnosis runs" in res.stderr               # the progress bar
    page = (out / "diagnosis.html").read_text("utf-8")
    assert "<b>mounts</b>" in page and "median |ln Drel|" in page
    for png in ("diagnosis_heatmap_before.png", "diagnosis_heatmap_after.png",
                "diagnosis_candidates.png", "diagnosis_psd.png"):
        assert (out / png).stat().st_size > 5000, png
        assert f"data-file='{png}'" in page
    # the printed table is diagnosis.json's
    b = doc["before"]["targets"]["mean_tddi"]
    a = doc["after"]["targets"]["mean_tddi"]
    assert f"mean TDDI{b:23.3f} {a:9.3f}" in res.stdout
    report = (out / "report.html").read_text("utf-8")
    assert "href='diagnosis.html'" in report and report.count("diagnosis-link") == 1


def test_cli_diagnose_a_rig_measurement(tmp_path: Path) -> None:
    """``coach-rig synthesize --drive`` then ``diagnose --mode rig``: the drive comes from the
    sidecar, every simulation plays it; ``--drive`` without rig mode is refused."""
    from tests.diagnosis.test_hidden_effects import rig_noise_drive

    exe = str(Path(sys.executable).with_name("coach-rig"))
    small = ["--element-length", "1.0", "--cb-modes", "60"]
    env = {**os.environ, "COACH_RIG_CACHE": str(tmp_path / "cb")}
    drive = rig_noise_drive(tmp_path / "drive", duration_s=4.0)
    res = subprocess.run([exe, "synthesize", "--out", str(tmp_path / "rigm"), "--drive",
                          str(drive), "--effect", "damper:rebound=0.5,compression=0.7",
                          "--fidelity", "exact",
                          "--seed", "5", *small], capture_output=True, text=True, timeout=600,
                         env=env)
    assert res.returncode == 0, res.stdout + res.stderr
    out = tmp_path / "out"
    res = subprocess.run([exe, "diagnose", "--measured", str(tmp_path / "rigm"), "--mode",
                          "rig", "--out", str(out), "--families", "damper", "--quiet", *small,
                          "--config", str(closed_world_config(tmp_path))],
                         capture_output=True, text=True, timeout=600, env=env)
    assert res.returncode == 0, res.stdout + res.stderr
    doc = json.loads((out / "diagnosis.json").read_text("utf-8"))
    assert doc["cause"] == "damper" and doc["setup"]["mode"] == "rig"
    assert doc["setup"]["drive"] == str(drive.resolve())
    assert doc["parameters"]["rebound"]["value"] == pytest.approx(0.5, rel=0.1)
    assert "rig runs" in res.stdout
    res = subprocess.run([exe, "diagnose", "--measured", str(tmp_path / "rigm"), "--out",
                          str(out), "--drive", str(drive)], capture_output=True, text=True)
    assert res.returncode == 2 and "--mode rig" in res.stderr
    res = subprocess.run([exe, "diagnose", "--measured", str(tmp_path / "rigm"), "--out",
                          str(out), "--quiet", *small], capture_output=True, text=True)
    assert res.returncode == 2 and "measured in rig mode, not vpg" in res.stderr


def test_cli_diagnose_reports_a_none_verdict(tmp_path: Path) -> None:
    """A bag with no hidden effect in the model but one accelerometer clipped (its amplifier
    range set too small), the bundled config (model-form budget on): the clipped channel is
    reported and left out of the evidence, and the rest is ``none`` in diagnosis.json (within
    the budget, nothing fitted), the table and the HTML page (PSD of the worst channels, no
    'after' heat map), and the CLI exits 0."""
    spec = ModelSpec(element_length=1.0, cb_modes=60, cache_dir=str(tmp_path / "cb"))
    bag = synthesize(tmp_path / "measured", duration_s=6.0, seed=11, model_spec=spec,
                     fidelity="exact", effects=["clipping:channel=ACFNHZ,level=1.5"])
    out = tmp_path / "out"
    res = subprocess.run(
        [str(Path(sys.executable).with_name("coach-rig")), "diagnose", "--measured", str(bag),
         "--out", str(out), "--families", "mounts", "--element-length", "1.0",
         "--cb-modes", "60", "--cache-dir", str(tmp_path / "cb"), "--quiet"],
        capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    doc = json.loads((out / "diagnosis.json").read_text("utf-8"))
    assert doc["cause"] == "none" and doc["effects"] == []
    assert doc["outcome"]["kind"] == "none" and doc["budget"]["members"] == 16
    from coach_rig_ros.diagnosis.result import validate_diagnosis_dict

    validate_diagnosis_dict(doc)
    # the table says why the verdict is none, not what the selection alone would have said
    assert res.stdout.splitlines()[0] == f"cause: none ({doc['outcome']['reason']})"
    faults = doc["data_quality"]["faults"]
    assert doc["data_quality"]["excluded"] and {f["channel"] for f in faults} == {"ACFNHZ"}
    assert {f["kind"] for f in faults} == {"clipped"}
    assert "data quality: 2 channel fault(s), left out of the evidence: ACFNHZ clipped" \
        in res.stdout
    assert doc["before"]["targets"]["n_channels"] == 31   # 32 accelerations, one left out
    # 6 s are too short for the modal evidence, and the answer says so
    assert doc["modal"] is None and "shorter than modal.min_duration_s" in doc["modal_note"]
    page = (out / "diagnosis.html").read_text("utf-8")
    assert "<b>none</b>" in page and "data quality (left out of the evidence)" in page
    assert "<h2>Modal evidence</h2><p>None: record of 6 s is shorter" in page
    assert (out / "diagnosis_psd.png").stat().st_size > 5000
    assert not (out / "diagnosis_heatmap_after.png").exists()
