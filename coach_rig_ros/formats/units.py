"""Unit conversion between lab units and the channel catalog's units.

Every unit this module knows is a linear multiple of an SI unit of one *dimension*:

.. math::  x_{SI} = k_u \\, x_u, \\qquad x_v = \\frac{k_u}{k_v}\\, x_u

(no offsets: temperatures in °C/°F are deliberately not supported). A conversion between two
units of different dimensions (e.g. ``mm`` to ``g``) or from a spelling that is not in the table
raises :class:`UnitError` naming the channel and the unit.

Spellings are normalised before lookup: surrounding whitespace and brackets (``[mm]``,
``(g)``) are removed, ``²``/``^2``/``2`` exponents, ``s-2``, ``s/s`` and the micro sign (µ, μ, u)
are unified, and the lookup is case-insensitive (there are no case collisions in the table;
``g`` always means standard gravity, never gram — this is a durability tool).

Catalog units (``config/channels.yaml``): ``g``, ``mm``, ``N``, ``um/m``. Canonical spellings
returned by :func:`canonical_unit`: ``g m/s^2 mm cm m um N kN um/m mm/m m/m rad mrad deg
m/s mm/s km/h rad/s deg/s rpm N*m kN*m s ms Hz Pa kPa MPa bar 1``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from coach_rig_ros.errors import CoachRigError

G_STANDARD = 9.80665
"""Standard gravity [m/s^2] (CGPM 1901), the factor of the unit ``g``."""


class UnitError(CoachRigError):
    """Unknown unit spelling or incompatible dimensions."""


@dataclass(frozen=True)
class Unit:
    """A unit: canonical spelling, dimension and SI factor ``k`` (x_SI = k * x)."""

    name: str
    dimension: str
    factor: float


def _table() -> dict[str, Unit]:
    rows: list[tuple[str, str, float, tuple[str, ...]]] = [
        # name, dimension, factor to SI, accepted spellings (normalised form, lower case)
        ("g", "acceleration", G_STANDARD, ("g", "gn", "g0", "gee", "g's")),
        ("m/s^2", "acceleration", 1.0, ("m/s^2", "ms^-2", "m*s^-2", "m/s/s", "mps2")),
        ("mm/s^2", "acceleration", 1e-3, ("mm/s^2", "mms^-2", "mm*s^-2")),
        ("m", "length", 1.0, ("m", "meter", "metre", "meters", "metres")),
        ("cm", "length", 1e-2, ("cm",)),
        ("mm", "length", 1e-3, ("mm", "millimeter", "millimetre", "millimeters")),
        ("um", "length", 1e-6, ("um", "micron", "microns", "micrometer", "micrometre")),
        ("N", "force", 1.0, ("n", "newton", "newtons")),
        ("kN", "force", 1e3, ("kn", "kilonewton", "kilonewtons")),
        ("um/m", "strain", 1e-6, ("um/m", "ustrain", "microstrain", "ue", "uepsilon", "ueps",
                                  "ustr", "micro-strain", "µε", "με", "uε")),
        ("mm/m", "strain", 1e-3, ("mm/m", "mstrain", "millistrain")),
        ("m/m", "strain", 1.0, ("m/m", "strain", "epsilon")),
        ("rad", "angle", 1.0, ("rad", "radian", "radians")),
        ("mrad", "angle", 1e-3, ("mrad", "milliradian", "milliradians")),
        ("deg", "angle", np.pi / 180.0, ("deg", "°", "degree", "degrees")),
        ("m/s", "velocity", 1.0, ("m/s", "ms^-1", "m*s^-1", "mps")),
        ("mm/s", "velocity", 1e-3, ("mm/s", "mms^-1", "mm*s^-1")),
        ("km/h", "velocity", 1.0 / 3.6, ("km/h", "kmh", "kph", "kmh^-1", "km*h^-1")),
        ("rad/s", "angular_velocity", 1.0, ("rad/s", "rads^-1", "rad*s^-1")),
        ("deg/s", "angular_velocity", np.pi / 180.0, ("deg/s", "°/s", "degs^-1", "deg*s^-1")),
        ("rpm", "angular_velocity", 2.0 * np.pi / 60.0, ("rpm", "1/min", "u/min", "min^-1")),
        ("N*m", "moment", 1.0, ("n*m", "nm", "n.m", "n-m", "newton-meter", "newtonmeter")),
        ("kN*m", "moment", 1e3, ("kn*m", "knm", "kn.m", "kn-m")),
        ("s", "time", 1.0, ("s", "sec", "second", "seconds")),
        ("ms", "time", 1e-3, ("ms", "msec", "millisecond", "milliseconds")),
        ("Hz", "frequency", 1.0, ("hz", "1/s", "s^-1")),
        ("Pa", "pressure", 1.0, ("pa", "n/m^2")),
        ("kPa", "pressure", 1e3, ("kpa",)),
        ("MPa", "pressure", 1e6, ("mpa", "n/mm^2")),
        ("bar", "pressure", 1e5, ("bar",)),
        ("1", "dimensionless", 1.0, ("1", "-", "none", "unitless", "dimensionless")),
    ]
    table: dict[str, Unit] = {}
    for name, dim, factor, spellings in rows:
        unit = Unit(name, dim, float(factor))
        for key in {_normalise(x) for x in (*spellings, name)}:
            if key in table and table[key] != unit:
                raise AssertionError(f"unit table: spelling {key!r} is ambiguous")
            table[key] = unit
    return table


def _normalise(spelling: str) -> str:
    """Lower-case, bracket-free, exponent-unified form of a unit spelling (the table key)."""
    s = spelling.strip()
    if len(s) >= 2 and s[0] + s[-1] in ("[]", "()", "{}", "<>"):
        s = s[1:-1].strip()
    s = s.replace("\u00b5", "u").replace("\u03bc", "u")  # micro sign, Greek mu
    s = s.replace("\u00b2", "^2").replace("\u207b\u00b9", "^-1").replace("\u207b\u00b2", "^-2")
    s = s.replace("\u00b7", "*").replace("\u22c5", "*").replace("**", "^")
    s = re.sub(r"\s+", "", s).lower()
    s = s.replace("sec", "s") if s not in ("sec", "msec") else s
    s = re.sub(r"/s2$", "/s^2", s)              # m/s2   -> m/s^2
    s = re.sub(r"s-(\d)$", r"s^-\1", s)         # ms-2   -> ms^-2
    return re.sub(r"/\(s\^2\)$|/\(s\*s\)$|/s\*s$", "/s^2", s)


_TABLE = _table()


def lookup(unit: str, channel: str = "") -> Unit:
    """The :class:`Unit` for a spelling; :class:`UnitError` naming ``channel`` if unknown."""
    key = _normalise(unit)
    try:
        return _TABLE[key]
    except KeyError:
        where = f"channel {channel!r}: " if channel else ""
        raise UnitError(f"{where}unknown unit {unit!r}") from None


def canonical_unit(unit: str, channel: str = "") -> str:
    """Canonical spelling of ``unit`` (e.g. ``'µε'`` -> ``'um/m'``, ``'m/s²'`` -> ``'m/s^2'``)."""
    return lookup(unit, channel).name


def known_unit(unit: str) -> bool:
    """Whether ``unit`` is a spelling this module understands."""
    return _normalise(unit) in _TABLE


def conversion_factor(from_unit: str, to_unit: str, channel: str = "") -> float:
    """Factor ``c`` with ``x_to = c * x_from`` (c = k_from / k_to).

    Raises:
        UnitError: either spelling unknown, or the dimensions differ (message names channel,
            both units and both dimensions).
    """
    src = lookup(from_unit, channel)
    dst = lookup(to_unit, channel)
    if src.dimension != dst.dimension:
        where = f"channel {channel!r}: " if channel else ""
        raise UnitError(f"{where}cannot convert {from_unit!r} ({src.dimension}) to "
                        f"{to_unit!r} ({dst.dimension})")
    return src.factor / dst.factor


def convert(values: np.ndarray, from_unit: str, to_unit: str, channel: str = "") -> np.ndarray:
    """``values`` (in ``from_unit``) expressed in ``to_unit``; a new float64 array."""
    return np.asarray(values, dtype=np.float64) * conversion_factor(from_unit, to_unit, channel)
