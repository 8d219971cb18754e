"""Effect families: one module per family, found and ordered by this registry.

Every module of this package other than :mod:`.base` defines ``FAMILY``, an instance of a
:class:`~.base.Family` subclass (the protocol: parameters with units, the model edit, whether
it acts on outputs only, extension ranges, plausibility rule). The registry imports them all
(:func:`families`, sorted by ``order``), so a new family is one new module plus its test;
the synthesizer, the truth model, the diagnosis and ``--list-effects`` iterate the registry.

Text form of an effect (CLI ``--effect``): ``FAMILY[:PARAM=VALUE,...]``, e.g.
``joint:region=rear_overhang,scale=0.6`` or ``damping`` (all defaults).
"""

from __future__ import annotations

import importlib
import pkgutil
from functools import cache
from typing import Any

from coach_rig_ros.families.base import (
    AnyExtension,
    Effect,
    EffectError,
    EffectParam,
    Evidence,
    Extension,
    ExtensionContext,
    Family,
    ModelParts,
    PairedExtension,
)


@cache
def families() -> tuple[Family, ...]:
    """Every registered family, in ``order``."""
    found: list[Family] = []
    for info in pkgutil.iter_modules(__path__):
        if info.name == "base" or info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        fam = getattr(module, "FAMILY", None)
        if not isinstance(fam, Family):
            raise EffectError(f"{module.__name__}: a family module defines FAMILY, an "
                              "instance of families.base.Family")
        found.append(fam)
    names = [f.name for f in found]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise EffectError(f"effect families registered twice: {dup}")
    return tuple(sorted(found, key=lambda f: (f.order, f.name)))


def family(name: str) -> Family:
    """The family ``name`` (:class:`EffectError` lists the known ones)."""
    for f in families():
        if f.name == name:
            return f
    raise EffectError(f"unknown effect family {name!r}; families: "
                      f"{', '.join(f.name for f in families())}")


def diagnosable() -> tuple[Family, ...]:
    """The families the diagnosis has model extensions for, in order."""
    return tuple(f for f in families() if f.diagnosable)


def make_effect(name: str, **values: Any) -> Effect:
    """An effect of family ``name`` (:meth:`~.base.Family.make`)."""
    return family(name).make(**values)


def parse_effect(text: str) -> Effect:
    """``FAMILY[:PARAM=VALUE,...]`` -> :class:`Effect`."""
    name, _, rest = text.strip().partition(":")
    values: dict[str, str] = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, val = item.partition("=")
        if not eq or not key.strip():
            raise EffectError(f"effect {text!r}: expected PARAM=VALUE, got {item!r}")
        values[key.strip()] = val.strip()
    return make_effect(name.strip(), **values)


def effect_from_dict(data: dict[str, Any]) -> Effect:
    """Inverse of :meth:`Effect.as_dict`."""
    try:
        return make_effect(str(data["family"]), **dict(data.get("params") or {}))
    except (KeyError, TypeError):
        raise EffectError(f"effect entry {data!r}: expected {{family, params}}") from None


def as_effect(e: Effect | str) -> Effect:
    """An :class:`Effect`, or its text form parsed."""
    return e if isinstance(e, Effect) else parse_effect(e)


def list_effects_text() -> str:
    """Human-readable registry (``coach-rig synthesize --list-effects``)."""
    lines = []
    for f in families():
        lines.append(f"{f.name}  [{f.level}]"
                     + ("" if f.diagnosable else "  truth only: no diagnosis extension"))
        lines.append(f"    changes:  {f.summary}")
        lines.append(f"    shows on: {f.shows_on}")
        for p in f.params:
            extra = f" (one of: {', '.join(p.choices)})" if p.choices else ""
            lines.append(f"    {p.name:16s} default {p.default!s:20s} [{p.unit}]  "
                         f"{p.description}{extra}")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


__all__ = ["AnyExtension", "Effect", "EffectError", "EffectParam", "Evidence", "Extension",
           "ExtensionContext", "Family", "ModelParts", "PairedExtension", "as_effect",
           "diagnosable", "effect_from_dict", "families", "family", "list_effects_text",
           "make_effect", "parse_effect"]
