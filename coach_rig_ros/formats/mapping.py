"""Channel mapping: lab channel names -> catalog names, with scale, sign and unit fixes.

Mapping file (YAML)::

    schema_version: 1          # optional
    passthrough: true          # optional (default true): channels already named like a
                               # catalog channel map onto themselves
    channels:
      Acc_FA_R_X: ACFNHX                      # short form: target name only
      SG_03:      {to: TCX03_HB, unit: ustrain}
      DamperFL:   {to: DFAVZ, sign: -1}       # lab measures compression positive
      F_FL_Z:     {to: FFAVZ, scale: 1.02, unit: kN}

Per channel: ``to`` (catalog name, required), ``scale`` (finite, non-zero, default 1),
``sign`` (+1 or -1, default +1), ``unit`` (the source channel's true unit, overriding the
file's unit string — for files with missing or wrong units), ``positive`` (the lab's positive
direction of the channel: ``rearwards``/``forwards``, ``rightwards``/``leftwards``,
``upwards``/``downwards``, ``rebound``/``compression``). Unknown keys anywhere are rejected
with :class:`MappingError` naming the key.

``positive`` is checked against the catalog (:func:`apply_mapping` with
``catalog_directions``): its axis must be the catalog channel's axis (``forwards`` on a
vertical channel is an error naming both), and the opposite sense flips the sign, so a lab's
forwards-positive longitudinal force becomes the catalog's rearwards-positive one. Giving both
``positive`` and ``sign: -1`` would flip twice and is rejected.

Applied to a source channel :math:`x` in source unit :math:`u` (file unit or ``unit``):

.. math::  y = \\mathrm{sign}\\cdot\\mathrm{scale}\\cdot c_{u \\to u_{cat}}\\; x

where :math:`c` is the unit conversion factor (:mod:`coach_rig_ros.formats.units`) to the
catalog unit :math:`u_{cat}`. ``sign`` is how a lab's sign convention is made to match the
catalog's (x rearwards, y rightwards, z upwards; damper rebound positive).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
import yaml

from coach_rig_ros import config as cfgmod
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.formats.units import UnitError, canonical_unit, conversion_factor
from coach_rig_ros.timehistory import TimeHistory

#: positive direction -> (catalog axis or quantity, sense relative to the catalog convention)
POSITIVE_DIRECTIONS = {"rearwards": ("x", 1), "forwards": ("x", -1), "rightwards": ("y", 1),
                       "leftwards": ("y", -1), "upwards": ("z", 1), "downwards": ("z", -1),
                       "rebound": ("stroke", 1), "compression": ("stroke", -1)}


class MappingError(CoachRigError):
    """Invalid mapping file, or a mapping that does not fit the data or the catalog."""


Positive = Literal["rearwards", "forwards", "rightwards", "leftwards", "upwards", "downwards",
                   "rebound", "compression"]


@dataclass(frozen=True)
class MappingEntry(cfgmod.ConfigModel):
    """One entry under ``channels:`` as written (the short form ``NAME: TARGET`` is ``to``
    alone); see the module docstring for the keys."""

    invalid: ClassVar[type[Exception]] = MappingError

    to: str
    scale: float = 1.0
    sign: Literal[1, -1] = 1
    unit: str | None = None
    positive: Positive | None = None

    def validate(self) -> None:
        if not self.to:
            raise ValueError("to must be a catalog channel name")
        if self.scale == 0:
            raise ValueError("scale must be a finite non-zero number, got 0")
        if self.unit is not None:
            try:
                canonical_unit(self.unit)  # the key path names the channel
            except UnitError as exc:
                raise ValueError(f"unit: {exc}") from None
        if self.positive is not None and self.sign != 1:
            raise ValueError("give either 'positive' or 'sign', not both (the sign follows "
                             "from 'positive')")


@dataclass(frozen=True)
class MappingFile(cfgmod.ConfigModel):
    """A mapping file as written."""

    read_error: ClassVar[type[Exception]] = MappingError

    schema_version: Literal[1] = 1
    passthrough: bool = True
    channels: dict[str, str | MappingEntry] = field(default_factory=dict)


@dataclass(frozen=True)
class ChannelMap:
    """How one source channel becomes one catalog channel."""

    source: str
    target: str
    scale: float = 1.0
    sign: int = 1
    unit: str | None = None
    positive: str | None = None


@dataclass(frozen=True)
class ChannelMapping:
    """A validated mapping file."""

    channels: tuple[ChannelMap, ...]
    passthrough: bool = True
    source: str = ""

    @classmethod
    def from_dict(cls, raw: Any, source: str = "") -> ChannelMapping:
        """Build and validate from the plain dict of a YAML file (errors name the key)."""
        where = source or "mapping"
        spec = MappingFile.from_dict(raw, where)
        out = []
        for name, entry in spec.channels.items():
            e = MappingEntry(entry) if isinstance(entry, str) else entry
            out.append(ChannelMap(name, e.to, e.scale, e.sign, e.unit, e.positive))
        targets = [c.target for c in out]
        dup = sorted({t for t in targets if targets.count(t) > 1})
        if dup:
            srcs = [c.source for c in out if c.target == dup[0]]
            raise MappingError(f"{where}: catalog channel {dup[0]!r} is the target of several "
                               f"source channels {srcs}")
        return cls(tuple(out), spec.passthrough, source)

    def get(self, source: str) -> ChannelMap | None:
        return next((c for c in self.channels if c.source == source), None)


def load_mapping(path: str | Path) -> ChannelMapping:
    """Read and validate a mapping YAML file."""
    try:
        raw = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise MappingError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        raise MappingError(f"{path}: invalid YAML: {exc}") from None
    return ChannelMapping.from_dict(raw, str(path))


@dataclass(frozen=True)
class MappingResult:
    """Outcome of :func:`apply_mapping`; unpacks as ``history, unmapped = result``."""

    history: TimeHistory
    unmapped: tuple[str, ...]
    """Source channels that were not mapped (and are not in ``history``)."""

    def __iter__(self) -> Iterator[Any]:
        yield self.history
        yield list(self.unmapped)


def apply_mapping(th: TimeHistory, mapping: ChannelMapping | None,
                  catalog_units: Mapping[str, str],
                  required: list[str] | tuple[str, ...] = (),
                  catalog_directions: Mapping[str, str] | None = None) -> MappingResult:
    """Rename, scale, sign-flip and unit-convert ``th`` into catalog channels.

    Args:
        th: source time history (file channel names and units).
        mapping: the mapping; ``None`` = passthrough only.
        catalog_units: catalog name -> catalog unit for every catalog channel.
        required: catalog names that must be present afterwards.
        catalog_directions: catalog name -> ``x``/``y``/``z`` (or ``stroke`` for damper
            strokes) to check each entry's ``positive`` against (module docstring).

    Returns:
        :class:`MappingResult` with the mapped history (channels in source order) and the
        source channels left unmapped.

    Raises:
        MappingError: a target is not in the catalog; a unit is missing, unknown or of the
            wrong dimension (names channel and unit); two sources end up on one target;
            required channels are missing (all named, with the unmapped source channels).
            Mapping entries whose source channel the data lack are not an error (one mapping
            file may serve several lab files); they are named if a required channel is missing.
    """
    mapping = mapping or ChannelMapping((), True)
    where = th.source or "time history"
    absent = [c.source for c in mapping.channels if c.source not in th.names]
    names, units, cols, unmapped = [], [], [], []
    for i, src_name in enumerate(th.names):
        entry = mapping.get(src_name)
        if entry is None and mapping.passthrough and src_name in catalog_units:
            entry = ChannelMap(src_name, src_name)
        if entry is None:
            unmapped.append(src_name)
            continue
        if entry.target not in catalog_units:
            raise MappingError(f"{where}: channel {src_name!r} maps to {entry.target!r}, "
                               f"which is not a catalog channel")
        if entry.target in names:
            raise MappingError(f"{where}: catalog channel {entry.target!r} would be filled "
                               f"twice (from {src_name!r} and another source channel)")
        src_unit = entry.unit if entry.unit is not None else th.units[i]
        if not src_unit:
            raise MappingError(f"{where}: channel {src_name!r} has no unit; give 'unit' in "
                               f"the mapping")
        try:
            factor = conversion_factor(src_unit, catalog_units[entry.target],
                                       f"{src_name} -> {entry.target}")
        except UnitError as exc:
            raise MappingError(f"{where}: {exc}") from None
        sign = entry.sign
        if entry.positive is not None:
            axis, sense = POSITIVE_DIRECTIONS[entry.positive]
            expected = (catalog_directions or {}).get(entry.target)
            if expected is None:
                raise MappingError(f"{where}: channel {src_name!r}: 'positive' needs the "
                                   f"catalog direction of {entry.target!r}")
            if axis != expected:
                raise MappingError(f"{where}: channel {src_name!r} is {entry.positive} "
                                   f"positive, but catalog channel {entry.target!r} measures "
                                   f"along {expected} (sign convention mismatch)")
            sign = sense
        names.append(entry.target)
        units.append(catalog_units[entry.target])
        cols.append(sign * entry.scale * factor * th.data[:, i])
    missing = [r for r in required if r not in names]
    if missing:
        hint = f"; mapping entries without data: {absent}" if absent else ""
        raise MappingError(f"{where}: required catalog channels missing after mapping: "
                           f"{missing} (unmapped source channels: {unmapped}){hint}")
    data = np.column_stack(cols) if cols else np.zeros((th.n_samples, 0))
    out = TimeHistory(tuple(names), tuple(units), th.sample_rate, data, th.start_time_ns,
                      th.source)
    return MappingResult(out, tuple(unmapped))
