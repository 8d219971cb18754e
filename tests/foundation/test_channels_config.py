from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import pytest

from coach_rig_ros.channels import ChannelError, load_catalog
from coach_rig_ros.config import ConfigError, build, load, schema_of


def test_catalog_has_the_thesis_channels() -> None:
    cat = load_catalog()
    assert len(cat) == 58
    assert len(cat.select("acceleration")) == 36
    assert len(cat.select("stroke")) == 6
    assert len(cat.select("force")) == 12
    assert len(cat.select("strain")) == 4
    assert {c.name for c in cat.channels if not c.recorded} == {"ACBNHZ", "ACBOHX", "ACBOHY",
                                                                "ACBOHZ"}
    assert len(cat.recorded_names()) == 54
    assert len(cat.resolve("accelerations")) == 32
    assert cat["FFAHY"].unit == "N" and cat["FFAHY"].frame == "wheel"
    assert cat["DFAVZ"].unit == "mm"
    assert cat["TCX09_BAK"].unit == "um/m"
    groups = cat.groups()
    assert sum(len(v) for v in groups.values()) == 58
    assert groups["strains"] == ["TCX03_HB", "TCX04_VB", "TCX04_VF", "TCX09_BAK"]


def test_catalog_resolve_names_every_unknown_channel() -> None:
    cat = load_catalog()
    assert cat.resolve("ACFNHZ, DFAVZ") == ("ACFNHZ", "DFAVZ")
    mixed = cat.resolve("accelerations,FFAHX,ACFNHZ,FFAHY")  # keywords and names, each once
    assert mixed == (*cat.resolve("accelerations"), "FFAHX", "FFAHY")
    with pytest.raises(ChannelError, match=r"\['NOPE', 'ALSO'\]"):
        cat.resolve("ACFNHZ,NOPE,ALSO")


def test_catalog_rejects_wrong_unit(tmp_path: Path) -> None:
    p = tmp_path / "c.yaml"
    p.write_text("schema_version: 1\nchannels:\n  - {name: A, quantity: acceleration, unit: mm, "
                 "direction: z, sign: 1, location: [0, 0, 0], recorded: true, description: x}\n")
    with pytest.raises(ConfigError, match=r"c.yaml: channels\[0\].*unit 'mm' does not fit"):
        load_catalog(p)


@dataclass(frozen=True)
class _Inner:
    gain: float = 0.5
    mode: Literal["displacement", "pairwise"] = "displacement"


@dataclass(frozen=True)
class _Outer:
    name: str
    inner: _Inner = _Inner()
    bands: tuple[tuple[float, float], ...] = ((0.0, 3.0),)
    limit: float | None = None


def test_config_builds_nested_frozen_dataclasses() -> None:
    cfg = build(_Outer, {"name": "a", "inner": {"gain": 1}, "bands": [[0, 3], [3, 8]]})
    assert cfg.inner.gain == 1.0 and isinstance(cfg.inner.gain, float)
    assert cfg.bands == ((0.0, 3.0), (3.0, 8.0))
    assert cfg.limit is None


@pytest.mark.parametrize(("data", "match"), [
    ({"name": "a", "inner": {"gian": 1}}, r"f.yaml: unknown key inner.gian; allowed keys: gain, "
                                          r"mode"),
    ({}, r"f.yaml: missing required key name"),
    ({"name": "a", "inner": {"mode": "force"}}, r"inner.mode value 'force' not allowed; allowed: "
                                                r"'displacement', 'pairwise'"),
    ({"name": 3}, r"f.yaml: name expected a string, got 3"),
    ({"name": "a", "bands": [[0, 3, 4]]}, r"bands\[0\] expected 2 values"),
    ({"name": "a", "inner": {"gain": True}}, r"inner.gain expected a number"),
])
def test_config_errors_name_file_and_key(data: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        build(_Outer, data, source="f.yaml")


def test_config_yaml_errors_name_file_and_line(tmp_path: Path) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text("name: a\ninner: {gain: [1\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: line \d+ invalid YAML"):
        load(_Outer, p)
    with pytest.raises(ConfigError, match=r"missing.yaml: cannot read"):
        load(_Outer, tmp_path / "missing.yaml")


def test_schema_documents_every_key() -> None:
    keys = [r[0] for r in schema_of(_Outer)]
    assert keys == ["name", "inner.gain", "inner.mode", "bands", "limit"]
