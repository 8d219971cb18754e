"""Hidden-effect families of the truth model: the registry (names, parameters, what they change).

A *truth* coach is the nominal model plus zero or more effects; each effect is a parameterised
change of one family (design.md §5). The same effects serve as *model extensions* for the
diagnosis (:func:`coach_rig_ros.synth.truth.apply_effects` builds a simulator with them).

Text form (CLI ``--effect``): ``FAMILY[:PARAM=VALUE,...]``, e.g. ``joint:region=rear_overhang,
scale=0.6`` or ``damping`` (all defaults). :func:`list_effects_text` is ``coach-rig synthesize
--list-effects``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from coach_rig_ros.errors import CoachRigError


class EffectError(CoachRigError):
    """Unknown effect family or parameter, or a value that does not fit (message names it)."""


@dataclass(frozen=True)
class EffectParam:
    """One parameter of an effect family: name, unit (``-`` dimensionless), default, kind
    (``float`` or ``str``), allowed values for strings (empty: any), description."""

    name: str
    unit: str
    default: float | str
    description: str
    kind: str = "float"
    choices: tuple[str, ...] = ()
    minimum: float | None = None


@dataclass(frozen=True)
class EffectFamily:
    """A family of hidden effects: what it changes and on which channels it shows.

    Attributes:
        name: family name (CLI).
        level: where it acts: ``body`` (flex body rebuilt), ``damping`` (modal damping law),
            ``vehicle`` (multibody config), ``tyre`` (proving ground only), ``sensor``
            (applied at the sensor output).
        summary: what it changes, with the physics.
        shows_on: the channels/bands where it is expected to be visible.
        params: its parameters.
    """

    name: str
    level: str
    summary: str
    shows_on: str
    params: tuple[EffectParam, ...]

    def param(self, name: str) -> EffectParam:
        for p in self.params:
            if p.name == name:
                return p
        raise EffectError(f"effect {self.name}: unknown parameter {name!r}; parameters: "
                          f"{', '.join(p.name for p in self.params)}")


def _region_choices() -> tuple[str, ...]:
    from coach_rig_ros.structure.bodyinwhite import REGIONS

    return tuple(REGIONS)


FAMILIES: tuple[EffectFamily, ...] = (
    EffectFamily(
        "damping", "damping",
        "structural damping: the body's modal damping ratios follow the banded nested-IF "
        "CRATIO law (thesis expression #2) with ratios r1..r4 in 0-10/10-20/20-40/40-200 Hz "
        "and 'above' beyond, instead of the nominal law",
        "body accelerations and strains at body resonances (3-45 Hz) lose energy when the "
        "ratios exceed the nominal 1 %",
        (EffectParam("r1", "-", 0.034, "damping ratio of modes below 10 Hz", minimum=0.0),
         EffectParam("r2", "-", 0.092, "damping ratio 10-20 Hz", minimum=0.0),
         EffectParam("r3", "-", 0.27, "damping ratio 20-40 Hz", minimum=0.0),
         EffectParam("r4", "-", 0.211, "damping ratio 40-200 Hz", minimum=0.0),
         EffectParam("above", "-", 1.0, "damping ratio above 200 Hz", minimum=0.0))),
    EffectFamily(
        "modes", "body",
        "mode truncation: the truth body keeps n_modes fixed-interface Craig-Bampton modes "
        "(0: twice the nominal count) instead of the nominal cb_modes",
        "local body response above the nominal cut-off: accelerations and strains in "
        "12-45 Hz",
        (EffectParam("n_modes", "-", 0.0, "fixed-interface modes of the truth (0 = 2 x "
                     "nominal)", minimum=0.0),)),
    EffectFamily(
        "joint", "body",
        "local joint stiffness: E and G of the beam elements of a named body region scaled "
        "(structure.bodyinwhite stiffness_scale; weak joints/bonding), mass unchanged",
        "strains in or near the region (TCX03_HB for the right door portals) and the global "
        "torsion/bending modes (3-8 Hz body accelerations)",
        (EffectParam("region", "-", "right_door_portals", "body-in-white region", kind="str",
                     choices=_region_choices()),
         EffectParam("scale", "-", 0.3, "stiffness factor", minimum=1e-3))),
    EffectFamily(
        "mounts", "vehicle",
        "powertrain mount stiffness: all three stiffnesses of the mounts scaled (rubber "
        "hardness/ageing); their 8-12 Hz mount modes move by sqrt(scale)",
        "body accelerations in 3-12 Hz (the powertrain on its mounts is a dynamic absorber "
        "of the body; ACBNVZ 8-12 Hz most); strokes and spindle forces barely",
        (EffectParam("scale", "-", 0.5, "mount stiffness factor", minimum=1e-3),
         EffectParam("mount", "-", "all", "one mount (PT_mount_FL/FR/RL/RR) or all",
                     kind="str", choices=("all", "PT_mount_FL", "PT_mount_FR", "PT_mount_RL",
                                          "PT_mount_RR")))),
    EffectFamily(
        "damper", "vehicle",
        "damper characteristic: rebound (v > 0) and compression (v < 0) forces of the "
        "digressive force-velocity table scaled separately (asymmetry/wear)",
        "damper strokes and spindle forces (0-3 Hz sprung-mass and 8-20 Hz wheel-hop "
        "bands), body accelerations 0-3 Hz everywhere; vertical body accelerations above "
        "20 Hz barely",
        (EffectParam("rebound", "-", 0.5, "rebound force factor", minimum=1e-3),
         EffectParam("compression", "-", 0.7, "compression force factor", minimum=1e-3),
         EffectParam("axle", "-", "both", "which dampers", kind="str",
                     choices=("both", "front", "rear")))),
    EffectFamily(
        "payload", "body",
        "payload mass and CoG: an extra payload item of mass_kg at (x, y, z) (luggage, "
        "passengers seated at the rear) and the passenger mass scaled; the levelling adapts "
        "the air-spring pressures",
        "strains 0-3 and 12-20 Hz (load distribution, modes of the laden body), rear "
        "spindle lateral/longitudinal forces, lateral accelerations at D/B; damper strokes "
        "barely (the levelling restores the ride height)",
        (EffectParam("mass_kg", "kg", 1500.0, "extra payload mass (0: none)", minimum=0.0),
         EffectParam("x", "m", 8.0, "its position x (rearwards)"),
         EffectParam("y", "m", 0.0, "its position y (rightwards)"),
         EffectParam("z", "m", 1.4, "its position z"),
         EffectParam("passenger_scale", "-", 1.0, "factor on the passenger mass",
                     minimum=0.0))),
    EffectFamily(
        "tyre_long", "tyre",
        "tyre longitudinal dynamics (proving ground only): longitudinal slip stiffness and "
        "relaxation length of all tyres scaled",
        "longitudinal spindle forces F*A*X (3-20 Hz fore-aft wheel modes); vertical ones "
        "unchanged",
        (EffectParam("stiffness_scale", "-", 0.4, "factor on the longitudinal slip "
                     "stiffness", minimum=1e-3),
         EffectParam("relaxation_scale", "-", 2.5, "factor on the longitudinal relaxation "
                     "length", minimum=1e-3))),
    EffectFamily(
        "sensor", "sensor",
        "accelerometer orientation/placement: the triaxial accelerometer at 'location' is "
        "rotated by (rx, ry, rz) (x-y-z rotation sequence, reading R^T a) and displaced by "
        "(dx, dy, dz) on the body (a + alpha x d, small rotations)",
        "only the three channels of that accelerometer",
        (EffectParam("location", "-", "ACDOV", "accelerometer (channel name without axis "
                     "letter)", kind="str"),
         EffectParam("rx", "deg", 15.0, "rotation about x"),
         EffectParam("ry", "deg", 0.0, "rotation about y"),
         EffectParam("rz", "deg", 0.0, "rotation about z"),
         EffectParam("dx", "m", 0.0, "displacement x"),
         EffectParam("dy", "m", 0.0, "displacement y"),
         EffectParam("dz", "m", 0.0, "displacement z"))),
)

_BY_NAME = {f.name: f for f in FAMILIES}


def family(name: str) -> EffectFamily:
    """The family ``name`` (:class:`EffectError` lists the known ones)."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise EffectError(f"unknown effect family {name!r}; families: "
                          f"{', '.join(_BY_NAME)}") from None


@dataclass(frozen=True)
class Effect:
    """One hidden effect: family name and every parameter value (defaults filled in)."""

    family: str
    params: tuple[tuple[str, float | str], ...]

    def __getitem__(self, name: str) -> Any:
        for k, v in self.params:
            if k == name:
                return v
        raise EffectError(f"effect {self.family}: no parameter {name!r}")

    def as_dict(self) -> dict[str, Any]:
        """``{"family": ..., "params": {...}}`` (JSON form of truth.json)."""
        return {"family": self.family, "params": dict(self.params)}

    def text(self) -> str:
        """The CLI text form."""
        return self.family + ":" + ",".join(f"{k}={v}" for k, v in self.params)


def make_effect(name: str, **values: Any) -> Effect:
    """An effect of family ``name``; unknown parameters, wrong kinds, values below a
    parameter's minimum and strings outside its choices raise :class:`EffectError`."""
    fam = family(name)
    for k in values:
        fam.param(k)
    out: list[tuple[str, float | str]] = []
    for p in fam.params:
        v = values.get(p.name, p.default)
        if p.kind == "float":
            try:
                v = float(v)
            except (TypeError, ValueError):
                raise EffectError(f"effect {name}: {p.name} must be a number [{p.unit}], got "
                                  f"{v!r}") from None
            if p.minimum is not None and v < p.minimum:
                raise EffectError(f"effect {name}: {p.name} must be >= {p.minimum:g}, got {v:g}")
        else:
            v = str(v)
            if p.choices and v not in p.choices:
                raise EffectError(f"effect {name}: {p.name} = {v!r} not allowed; choices: "
                                  f"{', '.join(p.choices)}")
        out.append((p.name, v))
    return Effect(name, tuple(out))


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


def list_effects_text() -> str:
    """Human-readable registry (``coach-rig synthesize --list-effects``)."""
    lines = []
    for f in FAMILIES:
        lines.append(f"{f.name}  [{f.level}]")
        lines.append(f"    changes:  {f.summary}")
        lines.append(f"    shows on: {f.shows_on}")
        for p in f.params:
            extra = f" (one of: {', '.join(p.choices)})" if p.choices else ""
            lines.append(f"    {p.name:16s} default {p.default!s:20s} [{p.unit}]  "
                         f"{p.description}{extra}")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"
