"""Every bundled YAML in config/ loads through its schema, and an unknown key anywhere in it is
rejected with an error that names the file and the key (no YAML is read unchecked)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import yaml

from coach_rig_ros.channels import config_dir, load_catalog
from coach_rig_ros.errors import CoachRigError


def _loaders() -> dict[str, Callable[[Path], Any]]:
    from coach_rig_ros.analysis import load_correlation_config
    from coach_rig_ros.diagnosis.config import load_diagnosis_config
    from coach_rig_ros.iteration.job import load_iteration_config
    from coach_rig_ros.modal.measured import load_modal_config
    from coach_rig_ros.rig.layout import load_rig_file
    from coach_rig_ros.structure.bodyinwhite import load_body_config
    from coach_rig_ros.synth.synthesize import load_synth_config
    from coach_rig_ros.vehicle.assembly import load_vehicle_config
    from coach_rig_ros.vehicle.road import load_tracks
    from coach_rig_ros.vehicle.tyre import load_tyres

    def catalog(p: Path) -> Any:
        from coach_rig_ros import channels

        channels._load_cached.cache_clear()
        return load_catalog(p)

    return {"channels.yaml": catalog, "body.yaml": load_body_config,
            "vehicle.yaml": load_vehicle_config, "rig.yaml": load_rig_file,
            "iteration.yaml": load_iteration_config, "tracks.yaml": load_tracks,
            "tyre.yaml": load_tyres, "correlation.yaml": load_correlation_config,
            "diagnosis.yaml": load_diagnosis_config, "synth.yaml": load_synth_config,
            "modal.yaml": load_modal_config}


#: where to put an unknown key: the first mapping below the top level, unless a file's
#: validated content sits deeper (templates of tyre.yaml are only YAML anchors).
INJECT_AT = {"tracks.yaml": ("tracks", "*"), "tyre.yaml": ("tyres", "*")}


def test_every_config_file_has_a_loader() -> None:
    bundled = {p.name for p in config_dir().glob("*.yaml")}
    missing = bundled - set(_loaders())
    assert not missing, f"config files without a schema loader: {missing}"


@pytest.mark.parametrize("name", sorted(_loaders()))
def test_bundled_config_loads(name: str) -> None:
    assert _loaders()[name](config_dir() / name) is not None


def _inject(doc: Any, name: str) -> tuple[Any, str]:
    """Put an unknown key into the first mapping below the top level (or at INJECT_AT)."""
    if name in INJECT_AT:
        node = doc
        for k in INJECT_AT[name]:
            node = node[next(iter(node))] if k == "*" else node[k]
        node["not_a_key"] = 1
        return doc, "not_a_key"
    for v in doc.values():
        if isinstance(v, dict):
            v["not_a_key"] = 1
            return doc, "not_a_key"
    doc["not_a_key"] = 1
    return doc, "not_a_key"


@pytest.mark.parametrize("name", sorted(_loaders()))
def test_unknown_key_is_named(name: str, tmp_path: Path) -> None:
    doc = yaml.safe_load((config_dir() / name).read_text())
    doc, key = _inject(doc, name)
    p = tmp_path / name
    p.write_text(yaml.safe_dump(doc))
    with pytest.raises(CoachRigError, match=key) as exc:
        _loaders()[name](p)
    assert name in str(exc.value) or str(p) in str(exc.value)


@pytest.mark.parametrize("name", sorted(_loaders()))
def test_top_level_unknown_key_is_named(name: str, tmp_path: Path) -> None:
    doc = yaml.safe_load((config_dir() / name).read_text())
    doc["surely_not_allowed"] = 1
    p = tmp_path / name
    p.write_text(yaml.safe_dump(doc))
    with pytest.raises(CoachRigError, match="surely_not_allowed"):
        _loaders()[name](p)


def test_driver_section_of_tracks_is_validated(tmp_path: Path) -> None:
    from coach_rig_ros.vehicle.driver import load_driver

    doc = yaml.safe_load((config_dir() / "tracks.yaml").read_text())
    load_driver(config_dir() / "tracks.yaml")
    doc["driver"]["not_a_key"] = 1
    p = tmp_path / "tracks.yaml"
    p.write_text(yaml.safe_dump(doc))
    with pytest.raises(CoachRigError, match="not_a_key"):
        load_driver(p)


def test_nested_world_section_of_synth_is_validated(tmp_path: Path) -> None:
    from coach_rig_ros.synth.synthesize import load_synth_config

    doc = yaml.safe_load((config_dir() / "synth.yaml").read_text())
    doc["world"]["road"]["not_a_key"] = 1
    p = tmp_path / "synth.yaml"
    p.write_text(yaml.safe_dump(doc))
    with pytest.raises(CoachRigError, match=r"world\.road\.not_a_key"):
        load_synth_config(p)
