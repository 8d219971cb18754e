"""``coach-rig import`` / ``export`` with real RPC III and CSV files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from asammdf import MDF

from coach_rig_ros.bags import read_bag
from coach_rig_ros.cli import main
from coach_rig_ros.formats.rpc3 import read_rpc3, read_rpc3_header, write_rpc3
from coach_rig_ros.sample_data import random_channels
from coach_rig_ros.timehistory import TimeHistory

from ..lab_data import lab_file

CANAPE_DEMO = ("ASAP2_Demo_V171.mf4",
               "40bb473c464f4ec6eda5f6dfc503b7695f3440031553c89f135298e0b0192be9")
CANEDGE_LOG = ("canedge_00000170.MF4",
               "01a5a7457d552f368b8326b6c1d236644a559614da0efb80a8ab7eb93a4a967a")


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


def test_nothing_maps_is_refused_in_one_line(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    lab = TimeHistory(("temp", "oil_p"), ("degC", "bar"), 100.0, np.ones((300, 2)))
    rsp = write_rpc3(lab, tmp_path / "lab.rsp")
    bag = tmp_path / "bag"
    assert main(["import", str(rsp), "--out", str(bag)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "nothing to import" in err and "(unmapped source channels: temp, oil_p)" in err
    assert not bag.exists()


@pytest.mark.parametrize(("data_type", "fmt"), [("FLOATING_POINT", "BINARY_IEEE_BIG_END"),
                                                ("SHORT_INTEGER", "BINARY_IEEE_BIG_END"),
                                                ("FLOATING_POINT", "BINARY_IEEE_LITTLE_END")])
def test_export_rpc3_variants(tmp_path: Path, data_type: str, fmt: str) -> None:
    src = random_channels(2.0, 256.0, ("ACFNHZ", "DFAVZ"), seed=2)
    rsp = write_rpc3(src, tmp_path / "in.rsp", data_type="FLOATING_POINT")
    assert main(["import", str(rsp), "--out", str(tmp_path / "bag")]) == 0
    out = tmp_path / "out.rsp"
    assert main(["export", str(tmp_path / "bag"), "--out", str(out), "--rpc-data-type",
                 data_type, "--rpc-format", fmt]) == 0
    hdr = read_rpc3_header(out)
    assert (hdr.format, hdr.data_type) == (fmt, data_type)
    back = read_rpc3(out)
    tol = np.abs(src.data).max(axis=0) / 32752 if data_type == "SHORT_INTEGER" else 1e-6
    np.testing.assert_allclose(back.data, src.data.astype(np.float32), rtol=0,
                               atol=np.max(tol))


# ---- real lab files (tests/data/mdf/README.md) ---------------------------------------------

DIV_10 = "ASAM.M.SCALAR.UBYTE.RAT_FUNC.DIV_10"
IDENT = "ASAM.M.SCALAR.UBYTE.IDENTICAL"


def test_canape_demo_imports_with_a_map_of_good_channels(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    demo = lab_file("mdf", *CANAPE_DEMO)
    mapping = tmp_path / "map.yaml"
    mapping.write_text(f"channels:\n  {DIV_10}: {{to: DFAVZ, unit: mm}}\n"
                       f"  {IDENT}: {{to: DFAHZ, unit: mm}}\n")
    bag = tmp_path / "bag"
    assert main(["import", str(demo), "--out", str(bag), "--map", str(mapping)]) == 0
    out = capsys.readouterr().out
    assert "unmapped source channels (not imported): " in out
    assert "ASAM.M.SCALAR.UBYTE.HYPERBOLIC" in out  # the -inf channel did not stop the import
    th = read_bag(bag)
    assert th.names == ("DFAHZ", "DFAVZ")  # file order
    assert th.n_samples == 12402
    # oracle: the stored integers through the file's conversions (DIV_10: x/10, IDENTICAL: x)
    with MDF(str(demo)) as mdf:
        raw_div = mdf.get(DIV_10, raw=True).samples.astype(np.float64)
        raw_ident = mdf.get(IDENT, raw=True).samples.astype(np.float64)
    np.testing.assert_allclose(th.channel("DFAVZ"), raw_div / 10.0, rtol=1e-12, atol=0)
    np.testing.assert_array_equal(th.channel("DFAHZ"), raw_ident)


def test_canape_demo_nothing_mapped_is_refused(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    demo = lab_file("mdf", *CANAPE_DEMO)
    mapping = tmp_path / "map.yaml"
    mapping.write_text("channels:\n  Acc_FL_Z: ACFNVZ\n")
    assert main(["import", str(demo), "--out", str(tmp_path / "bag"), "--map",
                 str(mapping)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "nothing to import: no channel of" in err and "ASAP2_Demo_V171.mf4 is mapped" in err
    assert "(unmapped source channels: ASAM.M.SCALAR.SBYTE.IDENTICAL.DISCRETE, " in err
    assert f"{DIV_10}, " in err and "DI." not in err
    assert not (tmp_path / "bag").exists()


def test_canedge_bus_log_is_recognised(tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    log = lab_file("mdf", *CANEDGE_LOG)
    assert main(["import", str(log), "--out", str(tmp_path / "bag")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert (f"{log}: undecoded CAN/LIN bus log: it holds raw bus frames (channel groups "
            f"CAN_DataFrame (2010 frames), LIN_Frame (0 frames)), no physical signals; decode "
            f"it with the bus's DBC file first") in err
    assert not (tmp_path / "bag").exists()
