"""``coach-rig import`` / ``export`` with real RPC III and CSV files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.bags import read_bag
from coach_rig_ros.cli import main
from coach_rig_ros.formats.rpc3 import write_rpc3
from coach_rig_ros.sample_data import random_channels
from coach_rig_ros.timehistory import TimeHistory


def test_rpc3_import_with_mapping_and_export(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                             ) -> None:
    src = random_channels(4.0, 512.0, ("ACFNHZ", "DFAVZ"), seed=4)
    # lab file: accelerations in m/s^2 under lab names, plus an extra channel
    lab = TimeHistory(("acc_fl_z", "stroke_fl", "temp"), ("m/s^2", "mm", "degC"), 512.0,
                      np.column_stack([src.data[:, 0] * 9.80665, src.data[:, 1],
                                       np.full(src.n_samples, 20.0)]))
    rsp = write_rpc3(lab, tmp_path / "run1.rsp", data_type="FLOATING_POINT")
    mapping = tmp_path / "map.yaml"
    mapping.write_text("channels:\n  acc_fl_z: ACFNVZ\n  stroke_fl: DFAVZ\n")
    bag = tmp_path / "bag"
    assert main(["import", str(rsp), "--out", str(bag), "--map", str(mapping)]) == 0
    assert "unmapped source channels (not imported): temp" in capsys.readouterr().out
    th = read_bag(bag)
    assert th.names == ("ACFNVZ", "DFAVZ") and th.units == ("g", "mm")
    np.testing.assert_allclose(th.data, src.data, rtol=1e-6, atol=1e-9)  # float32 file
    out = tmp_path / "back.csv"
    assert main(["export", str(bag), "--out", str(out)]) == 0
    assert out.read_text().splitlines()[0].startswith("time")


def test_sign_conventions_checked_against_the_catalog(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    src = random_channels(1.0, 512.0, ("FFAVX", "DFAVZ"), seed=3)
    lab = TimeHistory(("Fx_FL", "Stroke_FL"), ("kN", "mm"), 512.0,
                      np.column_stack([-src.data[:, 0] / 1000.0, -src.data[:, 1]]))
    rsp = write_rpc3(lab, tmp_path / "lab.rsp", data_type="FLOATING_POINT")
    mapping = tmp_path / "map.yaml"
    mapping.write_text("channels:\n  Fx_FL: {to: FFAVX, positive: forwards}\n"
                       "  Stroke_FL: {to: DFAVZ, positive: compression}\n")
    assert main(["import", str(rsp), "--out", str(tmp_path / "b"), "--map", str(mapping)]) == 0
    th = read_bag(tmp_path / "b")
    np.testing.assert_allclose(th.data, src.data, rtol=1e-6, atol=1e-6)  # flipped to catalog
    mapping.write_text("channels:\n  Fx_FL: {to: FFAVX, positive: upwards}\n")
    assert main(["import", str(rsp), "--out", str(tmp_path / "c"), "--map", str(mapping)]) == 2
    err = capsys.readouterr().err
    assert "'Fx_FL' is upwards positive, but catalog channel 'FFAVX' measures along x" in err
    assert not (tmp_path / "c").exists()


def test_bad_import_writes_no_bag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = random_channels(1.0, 512.0, ("ACFNHZ",), seed=1)
    rsp = write_rpc3(src, tmp_path / "a.rsp")
    rsp.write_bytes(rsp.read_bytes()[:-700])  # truncated
    bag = tmp_path / "bag"
    assert main(["import", str(rsp), "--out", str(bag)]) == 2
    err = capsys.readouterr().err
    assert "a.rsp" in err and "truncated" in err.lower()
    assert not bag.exists()
    good = write_rpc3(src, tmp_path / "b.rsp")
    assert main(["import", str(good), "--out", str(bag), "--require", "ACFNHZ,DFAVZ"]) == 2
    assert "DFAVZ" in capsys.readouterr().err
    assert not bag.exists()
