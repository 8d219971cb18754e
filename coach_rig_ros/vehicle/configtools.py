"""Building frozen config dataclasses from plain (YAML) dicts, with unknown keys rejected.

Every vehicle config object is a frozen dataclass whose fields are floats, ints, strings, tuples
of floats or nested config dataclasses. :func:`from_dict` builds one from a dict once, at load
time, and raises :class:`VehicleConfigError` naming the dotted key at fault (unknown key, missing
key, wrong type). Nothing deep inside the numerical core reads YAML dicts.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from typing import Any, TypeVar

from coach_rig_ros.errors import CoachRigError

T = TypeVar("T")


class VehicleConfigError(CoachRigError):
    """Invalid vehicle configuration (message names the dotted key)."""


def _convert(tp: Any, value: Any, where: str) -> Any:
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise VehicleConfigError(f"{where}: expected a mapping, got {type(value).__name__}")
        return from_dict(tp, value, where)  # type: ignore[arg-type]
    if origin in (typing.Union, types.UnionType):
        arms = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _convert(arms[0], value, where)
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, list | tuple):
            raise VehicleConfigError(f"{where}: expected a list, got {type(value).__name__}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, f"{where}[{i}]") for i, v in enumerate(value))
        if len(args) != len(value):
            raise VehicleConfigError(f"{where}: expected {len(args)} values, got {len(value)}")
        return tuple(_convert(a, v, f"{where}[{i}]") for i, (a, v) in enumerate(
            zip(args, value, strict=True)))
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise VehicleConfigError(f"{where}: expected a number, got {value!r}")
        if not math.isfinite(float(value)):
            raise VehicleConfigError(f"{where}: must be finite, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise VehicleConfigError(f"{where}: expected an integer, got {value!r}")
        return int(value)
    if tp is bool:
        if not isinstance(value, bool):
            raise VehicleConfigError(f"{where}: expected true/false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise VehicleConfigError(f"{where}: expected a string, got {value!r}")
        return value
    return value


def from_dict(cls: type[T], data: dict[str, Any], where: str = "") -> T:
    """Build the dataclass ``cls`` from ``data``; unknown or missing keys raise, naming the key."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - set(fields))
    if unknown:
        keys = ", ".join(f"{where}.{k}" if where else k for k in unknown)
        raise VehicleConfigError(f"unknown key(s) {keys} (allowed: {sorted(fields)})")
    kwargs: dict[str, Any] = {}
    for name, f in fields.items():
        key = f"{where}.{name}" if where else name
        if name in data:
            kwargs[name] = _convert(hints[name], data[name], key)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise VehicleConfigError(f"missing key {key}")
    try:
        return cls(**kwargs)
    except VehicleConfigError:
        raise
    except (ValueError, TypeError, CoachRigError) as exc:
        raise VehicleConfigError(f"{where or cls.__name__}: {exc}") from exc
