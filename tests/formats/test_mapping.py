from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.formats.mapping import (
    ChannelMap,
    ChannelMapping,
    MappingError,
    apply_mapping,
    load_mapping,
)
from coach_rig_ros.formats.units import G_STANDARD
from coach_rig_ros.timehistory import TimeHistory

CATALOG = {"ACFNHX": "g", "DFAVZ": "mm", "FFAVZ": "N", "TCX03_HB": "um/m", "DFAHZ": "mm"}

MAPPING_YAML = """\
schema_version: 1
channels:
  Acc_FA_R_X: ACFNHX
  DamperFL: {to: DFAVZ, sign: -1, unit: m}
  F_FL_Z: {to: FFAVZ, scale: 1.5}
  SG_03: {to: TCX03_HB, unit: ustrain}
"""


@pytest.fixture
def lab() -> TimeHistory:
    data = np.array([[G_STANDARD, 0.01, 2.0, 100.0, 1.0, 7.0],
                     [-G_STANDARD, -0.02, 4.0, -50.0, 2.0, 8.0]])
    return TimeHistory(("Acc_FA_R_X", "DamperFL", "F_FL_Z", "SG_03", "DFAHZ", "Temp"),
                       ("m/s^2", "", "kN", "", "mm", "degC"), 512.0, data, 0, "lab.csv")


def test_load_and_apply(tmp_path: Path, lab: TimeHistory) -> None:
    p = tmp_path / "map.yaml"
    p.write_text(MAPPING_YAML)
    mapping = load_mapping(p)
    assert mapping.get("DamperFL") == ChannelMap("DamperFL", "DFAVZ", 1.0, -1, "m")
    th, unmapped = apply_mapping(lab, mapping, CATALOG, required=["ACFNHX", "DFAVZ"])
    assert th.names == ("ACFNHX", "DFAVZ", "FFAVZ", "TCX03_HB", "DFAHZ")  # DFAHZ: passthrough
    assert th.units == ("g", "mm", "N", "um/m", "mm")
    assert unmapped == ["Temp"]
    np.testing.assert_allclose(th.channel("ACFNHX"), [1.0, -1.0])
    np.testing.assert_allclose(th.channel("DFAVZ"), [-10.0, 20.0])  # m -> mm, sign flip
    np.testing.assert_allclose(th.channel("FFAVZ"), [3000.0, 6000.0])  # kN -> N, x1.5
    np.testing.assert_allclose(th.channel("TCX03_HB"), [100.0, -50.0])


def test_unknown_keys_rejected() -> None:
    with pytest.raises(MappingError, match=r"m\.yaml: unknown key chanels; allowed keys: channels"):
        ChannelMapping.from_dict({"chanels": {}}, "m.yaml")
    with pytest.raises(MappingError, match=r"unknown key channels\.A\.sgn; allowed keys: positive"):
        ChannelMapping.from_dict({"channels": {"A": {"to": "ACFNHX", "sgn": -1}}}, "m.yaml")


@pytest.mark.parametrize(("entry", "match"), [
    ({"to": "X", "sign": 2}, r"channels\.A\.sign value 2 not allowed; allowed: 1, -1"),
    ({"to": "X", "scale": 0}, r"channels\.A scale must be a finite non-zero"),
    ({"to": "X", "unit": "furlong"}, r"channels\.A unit: unknown unit 'furlong'"),
    ({"sign": -1}, r"missing required key channels\.A\.to"),
    (["X"], r"channels\.A \['X'\] matches none of str \| MappingEntry"),
])
def test_bad_entries(entry: object, match: str) -> None:
    with pytest.raises(MappingError, match=match):
        ChannelMapping.from_dict({"channels": {"A": entry}}, "m.yaml")


def test_duplicate_target() -> None:
    with pytest.raises(MappingError, match=r"'ACFNHX' is the target of several source channels "
                                           r"\['A', 'B'\]"):
        ChannelMapping.from_dict({"channels": {"A": "ACFNHX", "B": "ACFNHX"}})


def test_unknown_unit_in_data_names_channel(lab: TimeHistory) -> None:
    mapping = ChannelMapping.from_dict({"channels": {"Temp": "FFAVZ"}})
    with pytest.raises(MappingError, match=r"lab\.csv: channel 'Temp -> FFAVZ': unknown unit "
                                           r"'degC'"):
        apply_mapping(lab, mapping, CATALOG)


def test_missing_unit_names_channel(lab: TimeHistory) -> None:
    mapping = ChannelMapping.from_dict({"channels": {"SG_03": "TCX03_HB"}})
    with pytest.raises(MappingError, match=r"channel 'SG_03' has no unit"):
        apply_mapping(lab, mapping, CATALOG)


def test_target_not_in_catalog(lab: TimeHistory) -> None:
    mapping = ChannelMapping.from_dict({"channels": {"Temp": "T_OIL"}})
    with pytest.raises(MappingError, match=r"'Temp' maps to 'T_OIL', which is not a catalog"):
        apply_mapping(lab, mapping, CATALOG)


def test_unmapped_required_channel_named(lab: TimeHistory) -> None:
    mapping = ChannelMapping.from_dict({"channels": {"Acc_FA_R_X": "ACFNHX"}})
    with pytest.raises(MappingError, match=r"lab\.csv: required catalog channels missing after "
                                           r"mapping: \['FFAVZ', 'TCX03_HB'\]"):
        apply_mapping(lab, mapping, CATALOG, required=["ACFNHX", "FFAVZ", "TCX03_HB"])


def test_passthrough_off(lab: TimeHistory) -> None:
    mapping = ChannelMapping.from_dict({"passthrough": False, "channels": {}})
    result = apply_mapping(lab, mapping, CATALOG)
    assert result.history.names == ()
    assert "DFAHZ" in result.unmapped


def test_positive_directions_are_the_file_choices() -> None:
    from typing import get_args

    from coach_rig_ros.formats.mapping import POSITIVE_DIRECTIONS, Positive
    assert set(get_args(Positive)) == set(POSITIVE_DIRECTIONS)
