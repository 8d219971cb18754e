"""The one config mechanism: every bundled config round-trips through the builder, checks run
once at construction, tagged unions dispatch on ``type``, non-finite numbers are refused."""

from __future__ import annotations

import dataclasses
import importlib
import pkgutil
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import pytest

import coach_rig_ros
from coach_rig_ros import config as cfgmod
from coach_rig_ros.errors import CoachRigError


def _bundled() -> list[Any]:
    from coach_rig_ros.analysis import load_correlation_config
    from coach_rig_ros.diagnosis.config import load_diagnosis_config
    from coach_rig_ros.iteration.rpc import IterationConfig
    from coach_rig_ros.modal.measured import load_modal_config
    from coach_rig_ros.rig.layout import load_rig_file
    from coach_rig_ros.structure.bodyinwhite import load_body_config
    from coach_rig_ros.synth.synthesize import load_synth_config
    from coach_rig_ros.vehicle.assembly.config import load_vehicle_config
    from coach_rig_ros.vehicle.driver import load_driver
    from coach_rig_ros.vehicle.road import load_tracks
    from coach_rig_ros.vehicle.vpg import load_vpg_config

    tracks = load_tracks()
    return [load_correlation_config(), load_diagnosis_config(), IterationConfig.from_yaml(),
            load_modal_config(), load_rig_file(), load_body_config(), load_synth_config(),
            load_vehicle_config(), load_driver(), load_vpg_config(),
            *tracks.tracks.values()]


@pytest.mark.parametrize("cfg", _bundled(), ids=lambda c: type(c).__name__)
def test_bundled_configs_round_trip_through_the_builder(cfg: Any) -> None:
    plain = cfgmod.to_dict(cfg)
    assert cfgmod.build(type(cfg), plain, "round trip") == cfg
    # what to_dict writes is plain data: YAML/JSON types only
    def plain_only(v: Any) -> bool:
        if isinstance(v, dict):
            return all(isinstance(k, str) and plain_only(x) for k, x in v.items())
        if isinstance(v, list):
            return all(plain_only(x) for x in v)
        return v is None or isinstance(v, bool | int | float | str)
    assert plain_only(plain)


def test_every_config_with_checks_runs_them_at_construction() -> None:
    """A dataclass with ``validate()`` that is not a ConfigModel would be checked only when
    some caller remembers to: none may exist in the package."""
    stray, checked = [], 0
    for mod in pkgutil.walk_packages(coach_rig_ros.__path__, "coach_rig_ros."):
        if ".nodes" in mod.name or mod.name.endswith((".graph", ".ros_env")):
            continue
        m = importlib.import_module(mod.name)
        for obj in vars(m).values():
            if (isinstance(obj, type) and dataclasses.is_dataclass(obj)
                    and obj.__module__ == m.__name__ and "validate" in vars(obj)):
                checked += 1
                if not issubclass(obj, cfgmod.ConfigModel):
                    stray.append(f"{m.__name__}.{obj.__name__}")
    assert stray == []
    assert checked >= 40  # the walk saw the package's config classes


class _ShapeError(CoachRigError):
    """The error the test configs raise."""


@dataclass(frozen=True)
class _Counted(cfgmod.ConfigModel):
    invalid: ClassVar[type[Exception]] = _ShapeError
    invalid_prefix: ClassVar[str] = "counted: "
    calls: ClassVar[list[int]] = []

    lo: float = 0.0
    hi: float = 1.0

    def validate(self) -> None:
        self.calls.append(1)
        if not self.lo < self.hi:
            raise ValueError(f"need lo < hi, got {self.lo}, {self.hi}")


@dataclass(frozen=True)
class _Disc:
    r: float
    type: Literal["disc"] = "disc"


@dataclass(frozen=True)
class _Box:
    a: float
    b: float = 1.0
    type: Literal["box"] = "box"


@dataclass(frozen=True)
class _Shapes(cfgmod.ConfigModel):
    read_error: ClassVar[type[Exception]] = _ShapeError
    config_key: ClassVar[str] = "shapes"

    items: tuple[_Disc | _Box, ...] = ()
    limits: _Counted = field(default_factory=_Counted)


def test_checks_run_once_and_raise_the_class_error() -> None:
    _Counted.calls.clear()
    cfgmod.build(_Counted, {"lo": 1.0, "hi": 2.0})
    assert len(_Counted.calls) == 1          # the builder does not check a second time
    with pytest.raises(_ShapeError, match=r"counted: need lo < hi, got 3.0, 2.0"):
        _Counted(lo=3.0, hi=2.0)             # made in code: the same check, the same error
    with pytest.raises(cfgmod.ConfigError, match=r"f\.yaml: counted: need lo < hi"):
        cfgmod.build(_Counted, {"lo": 3.0, "hi": 2.0}, "f.yaml")


def test_tagged_union_dispatches_on_type_and_names_the_tags() -> None:
    s = _Shapes.from_dict({"items": [{"type": "box", "a": 2}, {"type": "disc", "r": 0.5}]})
    assert s.items == (_Box(2.0), _Disc(0.5))
    assert _Shapes.from_dict(s.to_dict()) == s
    with pytest.raises(_ShapeError, match=r"shapes\.items\[0\]\.type must be one of disc, box; "
                                   r"got 'cone'"):
        _Shapes.from_dict({"items": [{"type": "cone", "r": 1}]})
    with pytest.raises(_ShapeError, match=r"unknown key shapes\.items\[0\]\.r; allowed keys: a, b, "
                                   r"type"):
        _Shapes.from_dict({"items": [{"type": "box", "a": 1, "r": 1}]})  # the box's own keys
    with pytest.raises(_ShapeError, match=r"type must be one of"):
        _Shapes.from_dict({"items": [{"r": 1}]})  # no tag: not guessed from the keys


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_numbers_are_refused(bad: float) -> None:
    with pytest.raises(_ShapeError, match=r"shapes\.limits\.hi must be finite"):
        _Shapes.from_dict({"limits": {"hi": bad}})
