"""JSON forms of results: non-finite floats as ``null``, and the JSON-Schema subset checker.

Result files (``report.json``, ``diagnosis.json``, ``iteration.json``) are strict JSON
(``allow_nan=False``): a float that is not finite (a TDDI of a flat channel, a gain with no
baseline) is written as ``null`` and read back as ``nan``. :func:`schema_errors` interprets the
subset of JSON Schema (draft 2020-12) the project's schemas use -- type, required, properties,
additionalProperties, items, min/maxItems, enum, const, minimum, exclusiveMinimum, ``$ref``
into ``$defs`` -- so results validate without the optional ``jsonschema`` package.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def json_value(v: Any) -> Any:
    """JSON form of a scalar or tuple: non-finite floats -> None, tuples and arrays -> lists,
    numpy scalars -> Python scalars; anything else unchanged."""
    if isinstance(v, tuple | np.ndarray):
        return [json_value(x) for x in v]
    if isinstance(v, bool | np.bool_):
        return bool(v)
    if isinstance(v, int | np.integer):
        return int(v)
    if isinstance(v, float | np.floating):
        return float(v) if math.isfinite(v) else None
    return v


def json_float(x: float) -> float | None:
    """``x`` as a JSON number, None when not finite."""
    return float(x) if math.isfinite(x) else None


def from_json_float(x: float | None) -> float:
    """Inverse of :func:`json_float`: None -> nan."""
    return math.nan if x is None else float(x)


def from_json_value(v: Any) -> Any:
    """Inverse of :func:`json_value` for floats and tuples: None -> nan, lists -> tuples."""
    if v is None:
        return math.nan
    if isinstance(v, list):
        return tuple(from_json_value(x) for x in v)
    return v


_TYPES: dict[str, tuple[type, ...]] = {
    "object": (dict,), "array": (list,), "string": (str,), "boolean": (bool,),
    "integer": (int,), "number": (int, float), "null": (type(None),)}


def _is_type(v: Any, t: str) -> bool:
    if t in ("integer", "number") and isinstance(v, bool):
        return False
    return isinstance(v, _TYPES[t])


def _check(v: Any, sch: dict[str, Any], root: dict[str, Any], path: str,
           errors: list[str]) -> None:
    if "$ref" in sch:
        ref = sch["$ref"].removeprefix("#/$defs/")
        sch = root["$defs"][ref]
    if "type" in sch:
        types = sch["type"] if isinstance(sch["type"], list) else [sch["type"]]
        if not any(_is_type(v, t) for t in types):
            errors.append(f"{path}: expected {' or '.join(types)}, got {type(v).__name__}")
            return
    if "const" in sch and v != sch["const"]:
        errors.append(f"{path}: must be {sch['const']!r}, got {v!r}")
    if "enum" in sch and v not in sch["enum"]:
        errors.append(f"{path}: {v!r} not one of {sch['enum']}")
    if isinstance(v, int | float) and not isinstance(v, bool):
        if "minimum" in sch and v < sch["minimum"]:
            errors.append(f"{path}: {v} < minimum {sch['minimum']}")
        if "exclusiveMinimum" in sch and v <= sch["exclusiveMinimum"]:
            errors.append(f"{path}: {v} <= exclusive minimum {sch['exclusiveMinimum']}")
    if isinstance(v, dict):
        for k in sch.get("required", []):
            if k not in v:
                errors.append(f"{path}: missing required key {k!r}")
        props = sch.get("properties", {})
        extra = sch.get("additionalProperties", True)
        for k, item in v.items():
            if k in props:
                _check(item, props[k], root, f"{path}.{k}", errors)
            elif extra is False:
                errors.append(f"{path}: unknown key {k!r}")
            elif isinstance(extra, dict):
                _check(item, extra, root, f"{path}.{k}", errors)
    if isinstance(v, list):
        if "minItems" in sch and len(v) < sch["minItems"]:
            errors.append(f"{path}: fewer than {sch['minItems']} items")
        if "maxItems" in sch and len(v) > sch["maxItems"]:
            errors.append(f"{path}: more than {sch['maxItems']} items")
        if "items" in sch:
            for i, item in enumerate(v):
                _check(item, sch["items"], root, f"{path}[{i}]", errors)


def schema_errors(value: Any, schema: dict[str, Any], path: str = "$") -> list[str]:
    """Every place where ``value`` does not follow ``schema`` (module docstring's subset),
    as ``"<path>: <what>"``; empty when it follows."""
    errors: list[str] = []
    _check(value, schema, schema, path, errors)
    return errors


__all__ = ["from_json_float", "from_json_value", "json_float", "json_value", "schema_errors"]
