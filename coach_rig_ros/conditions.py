"""Test conditions: what a measurement was driven by, carried with the measurement.

A diagnosis compares the measurement with simulations of the same test, so it must know the
test: on the proving ground the track, the speed and the recorded duration; on the rig the
drive the rig played. A real bag has no synthesizer truth file, so these conditions travel
**with the measurement**, never with the answer:

* in the bag's own metadata (rosbag2 ``metadata.yaml`` ``custom_data``, string keys
  :data:`KEYS` under the prefix ``test.``: ``test.mode``, ``test.track``, ``test.speed_kmh``,
  ``test.duration_s``, ``test.drive``), written by ``coach-rig synthesize`` (any rosbag2
  writer can set them);
* or in a **test-log file** a lab writes next to its runs: YAML with the same keys without the
  prefix (``mode: vpg``, ``track: rough``, ``speed_kmh: 60``, ``duration_s: 30``; or
  ``mode: rig``, ``drive: path/to/drive_bag``), given as ``coach-rig diagnose --test-log``;
* or as arguments.

Units: speed [km/h], duration [s]; a relative drive path in a test log is relative to the log.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from coach_rig_ros.errors import CoachRigError

PREFIX = "test."
KEYS = ("mode", "track", "speed_kmh", "duration_s", "drive")
MODES = ("vpg", "rig")


class ConditionsError(CoachRigError):
    """Invalid test conditions (message names the source and the key)."""


@dataclass(frozen=True)
class TestConditions:
    """The test a measurement comes from (module docstring). ``source`` says where the
    conditions were read (``bag metadata``, the test log's path, ``arguments``)."""

    mode: str = "vpg"
    track: str | None = None
    speed_kmh: float | None = None
    duration_s: float | None = None
    drive: str | None = None
    source: str = "arguments"

    def __post_init__(self) -> None:
        where = self.source
        if self.mode not in MODES:
            raise ConditionsError(f"{where}: test mode must be one of {MODES}, got "
                                  f"{self.mode!r}")
        for key in ("speed_kmh", "duration_s"):
            v = getattr(self, key)
            if v is not None and not (math.isfinite(v) and v > 0):
                raise ConditionsError(f"{where}: {key} must be a positive number, got {v!r}")
        if self.mode == "rig" and (self.track is not None or self.speed_kmh is not None):
            raise ConditionsError(f"{where}: a rig test has a drive, not a track or speed")
        if self.mode == "vpg" and self.drive is not None:
            raise ConditionsError(f"{where}: a proving-ground test has no rig drive")

    def to_custom_data(self) -> dict[str, str]:
        """The rosbag2 ``custom_data`` entries (strings; unset keys left out)."""
        out = {}
        for key in KEYS:
            v = getattr(self, key)
            if v is not None:
                out[PREFIX + key] = repr(float(v)) if isinstance(v, float) else str(v)
        return out


def _parse(values: dict[str, Any], source: str, base: Path | None = None) -> TestConditions:
    unknown = sorted(set(values) - set(KEYS))
    if unknown:
        raise ConditionsError(f"{source}: unknown test-condition keys {unknown}; known: "
                              f"{', '.join(KEYS)}")
    kw: dict[str, Any] = {"source": source}
    for key in KEYS:
        v = values.get(key)
        if v is None:
            continue
        if key in ("speed_kmh", "duration_s"):
            try:
                kw[key] = float(v)
            except (TypeError, ValueError):
                raise ConditionsError(f"{source}: {key} must be a number, got {v!r}") from None
        elif key == "drive":
            p = Path(str(v))
            kw[key] = str((base / p if base is not None and not p.is_absolute() else p)
                          .resolve())
        else:
            kw[key] = str(v)
    return TestConditions(**kw)


def conditions_from_custom_data(custom: dict[str, str], source: str) -> TestConditions | None:
    """The conditions in a bag's ``custom_data`` (None when it has none)."""
    values = {k.removeprefix(PREFIX): v for k, v in custom.items() if k.startswith(PREFIX)}
    return _parse(values, source) if values else None


def read_bag_conditions(bag: str | Path) -> TestConditions | None:
    """The test conditions in ``bag``'s metadata, None when it records none."""
    from coach_rig_ros.bags import bag_info

    return conditions_from_custom_data(bag_info(bag).custom_data, f"{bag} (bag metadata)")


def read_test_log(path: str | Path) -> TestConditions:
    """A lab's test-log file (YAML mapping of :data:`KEYS`)."""
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConditionsError(f"{p}: cannot read the test log ({exc})") from None
    except yaml.YAMLError as exc:
        raise ConditionsError(f"{p}: not valid YAML ({exc})") from None
    if not isinstance(data, dict):
        raise ConditionsError(f"{p}: a test log is a mapping of {', '.join(KEYS)}")
    return _parse(data, str(p), p.parent)


__all__ = ["KEYS", "PREFIX", "ConditionsError", "TestConditions",
           "conditions_from_custom_data", "read_bag_conditions", "read_test_log"]
