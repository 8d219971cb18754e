"""Dict -> frozen-dataclass helpers shared by the signals configs (unknown keys rejected)."""

from __future__ import annotations

from dataclasses import fields
from typing import Any


def reject_unknown(cls: type, d: Any, where: str, error: type[Exception]) -> None:
    """Raise ``error`` naming ``where`` and every key of ``d`` that is not a field of ``cls``."""
    if not isinstance(d, dict):
        raise error(f"{where}: expected a mapping, got {type(d).__name__}")
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(d) - names)
    if unknown:
        raise error(f"{where}: unknown key(s) {unknown}; allowed: {sorted(names)}")


def as_dict(obj: Any) -> dict[str, Any]:
    """Shallow ``{field: value}`` of a dataclass instance (tuples become lists for JSON)."""
    out: dict[str, Any] = {}
    for f in fields(obj):
        v = getattr(obj, f.name)
        out[f.name] = [list(x) if isinstance(x, tuple) else x for x in v] \
            if isinstance(v, tuple) else v
    return out
