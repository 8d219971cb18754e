"""Lab files -> catalog channels, as `coach-rig import` does it (minus the bag)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.channels import load_catalog
from coach_rig_ros.formats.importer import ImporterError, read_many
from coach_rig_ros.formats.mapping import apply_mapping, load_mapping
from coach_rig_ros.formats.rpc3 import write_rpc3
from coach_rig_ros.formats.units import G_STANDARD
from coach_rig_ros.timehistory import TimeHistory

MAPPING = """\
channels:
  acc_fa_r_x: ACFNHX
  stroke_fl: {to: DFAVZ, sign: -1}
  sg3: {to: TCX03_HB, unit: µε}
"""


def _f32(x: np.ndarray) -> np.ndarray:
    """What a FLOATING_POINT RPC III file stores, as float64."""
    return x.astype(np.float32).astype(np.float64)


def test_rpc_files_to_catalog_channels(tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    n = 2048
    acc = rng.normal(size=n) * 3.0  # m/s^2
    stroke = rng.normal(size=n) * 0.02  # m, compression positive in the lab
    strain = rng.normal(size=n) * 150.0  # microstrain, file says "uE"
    write_rpc3(TimeHistory(("acc_fa_r_x", "stroke_fl"), ("m/s^2", "m"), 512.0,
                           np.column_stack([acc, stroke])), tmp_path / "run1_acc.rsp",
               data_type="FLOATING_POINT")
    write_rpc3(TimeHistory(("sg3", "temp"), ("uE", "degC"), 512.0,
                           np.column_stack([strain, np.full(n, 20.0)])),
               tmp_path / "run1_sg.rsp", data_type="FLOATING_POINT")
    (tmp_path / "map.yaml").write_text(MAPPING, encoding="utf-8")
    catalog = load_catalog()
    units = {c.name: c.unit for c in catalog.channels}
    merged = read_many([tmp_path / "run1_acc.rsp", tmp_path / "run1_sg.rsp"])
    th, unmapped = apply_mapping(merged, load_mapping(tmp_path / "map.yaml"), units,
                                 required=["ACFNHX", "DFAVZ", "TCX03_HB"])
    assert unmapped == ["temp"]
    assert th.units == catalog.units_of(list(th.names))
    np.testing.assert_allclose(th.channel("ACFNHX"), _f32(acc) / G_STANDARD, rtol=1e-12)
    np.testing.assert_allclose(th.channel("DFAVZ"), -1000.0 * _f32(stroke), rtol=1e-12)
    np.testing.assert_allclose(th.channel("TCX03_HB"), _f32(strain), rtol=1e-12)


def test_mixed_rate_rpc_files_need_rate(tmp_path: Path) -> None:
    write_rpc3(TimeHistory(("a",), ("g",), 512.0, np.zeros((600, 1))), tmp_path / "a.rsp")
    write_rpc3(TimeHistory(("b",), ("g",), 409.6, np.zeros((600, 1))), tmp_path / "b.rsp")
    with pytest.raises(ImporterError, match=r"a\.rsp: 512 Hz, .*b\.rsp: 409\.6 Hz"):
        read_many([tmp_path / "a.rsp", tmp_path / "b.rsp"])
    assert read_many([tmp_path / "a.rsp", tmp_path / "b.rsp"], rate=512.0).n_samples == 600
