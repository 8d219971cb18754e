r"""The effect-family protocol: what a family is, the model edit it makes, how it is diagnosed.

A *family* is one way a real coach can differ from its model (a softer joint, worn dampers, a
rotated accelerometer, ...). The same family serves three users, so everything about it lives
in one module of :mod:`coach_rig_ros.families`:

* the **synthesizer** hides an :class:`Effect` of it in the truth coach
  (:mod:`coach_rig_ros.synth.truth` folds every effect's :meth:`Family.apply` into the model
  parts, and :meth:`Family.sensors` into the sensor set);
* the **diagnosis** tries it as a parameterised model extension (:meth:`Family.extensions`,
  prior ranges in physical units), when its signature is in the discrepancy picture
  (:meth:`Family.plausible`), and may refine a cause it names (:meth:`Family.refinement`);
* ``coach-rig synthesize --list-effects`` documents it (:attr:`Family.summary`,
  :attr:`Family.shows_on`, :attr:`Family.params`).

A family that is not :attr:`Family.diagnosable` is a *truth-only* effect: the synthesizer can
hide it, the diagnosis has no extension for it -- the effects a real coach has that no model
extension names (used to check that the diagnosis says ``unexplained`` instead of naming a
wrong cause).

Model edits act on :class:`ModelParts`, the pieces of a coach before assembly (body config and
kept-mode count, modal damping law, multibody vehicle config, tyres), in SI units. An edit
returns a new :class:`ModelParts` (``dataclasses.replace``); effects are applied in the order
given, so for "last one wins" parameters (a damping law, a mode count) the last effect rules.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

from coach_rig_ros.diagnosis.doe import Factor
from coach_rig_ros.errors import CoachRigError

if TYPE_CHECKING:
    from coach_rig_ros.diagnosis.discrepancy import Cell, DiscrepancyPicture
    from coach_rig_ros.simulation import ModelSpec
    from coach_rig_ros.structure.flexbody import FlexBody


class EffectError(CoachRigError):
    """Unknown effect family or parameter, or a value that does not fit (message names it)."""


@dataclass(frozen=True)
class EffectParam:
    """One parameter of an effect family: name, unit (``-`` dimensionless), default, kind
    (``float`` or ``str``), allowed values for strings (empty: any), description, minimum."""

    name: str
    unit: str
    default: float | str
    description: str
    kind: str = "float"
    choices: tuple[str, ...] = ()
    minimum: float | None = None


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
        """The CLI text form ``FAMILY:PARAM=VALUE,...``."""
        return self.family + ":" + ",".join(f"{k}={v}" for k, v in self.params)


@dataclass(frozen=True)
class ModelParts:
    """The pieces of a coach that effects edit, before assembly.

    Attributes:
        spec: the nominal model spec (read-only for edits).
        body_config: the body-in-white config (:class:`~coach_rig_ros.structure.bodyinwhite.
            BodyConfig`), loaded only when an effect's family :attr:`Family.edits_body`
            (None otherwise: the nominal cached flex body is used).
        n_modes: fixed-interface Craig-Bampton modes of the body.
        damping: the modal damping law (None: the spec's).
        vehicle: the multibody vehicle config (:class:`~coach_rig_ros.vehicle.assembly.
            VehicleConfig`).
        tyres: tyre parameters by name (:class:`~coach_rig_ros.vehicle.tyre.TyreParams`),
            proving ground only (None when the parts are for a rig run).
        reduce_modes: fixed-interface modes to solve for if the body needs a new
            eigen-solution (0: ``n_modes``; :func:`~coach_rig_ros.structure.craig_bampton.
            build_flex_body`): a numerical choice, the body is the same to round-off.
    """

    spec: ModelSpec
    body_config: Any
    n_modes: int
    damping: Any
    vehicle: Any
    tyres: Mapping[str, Any] | None
    reduce_modes: int = 0

    def replace(self, **changes: Any) -> ModelParts:
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class ExtensionContext:
    """What the diagnosis knows when it builds extensions: the nominal kept-mode count, the
    body regions to screen for region families, the accelerometer triads to try for sensor
    families, and the test mode (``vpg`` proving ground, ``rig``)."""

    cb_modes: int
    joint_regions: tuple[str, ...]
    sensor_locations: tuple[str, ...]
    mode: str = "vpg"


@dataclass(frozen=True)
class Evidence:
    """The discrepancy picture as a family's plausibility rule reads it.

    ``findings`` split by facet: accelerations (``acc*`` facets), strains, strokes and spindle
    forces; ``suspect_triads`` are the triads whose channels are outliers among their band's
    accelerations (:func:`coach_rig_ros.families.sensor.suspect_triads`).
    """

    picture: DiscrepancyPicture
    suspect_triads: tuple[str, ...]
    mode: str

    @property
    def findings(self) -> tuple[Cell, ...]:
        return tuple(self.picture.findings)

    @property
    def accelerations(self) -> tuple[Cell, ...]:
        return tuple(c for c in self.findings
                     if c.facet.startswith("acc") or c.facet == "accelerations")

    @property
    def strains(self) -> tuple[Cell, ...]:
        return tuple(c for c in self.findings if c.facet == "strains")

    @property
    def strokes_forces(self) -> tuple[Cell, ...]:
        return tuple(c for c in self.findings
                     if c.facet in ("strokes", "forces", "forces_direction"))


def band_edges(label: str) -> tuple[float, float]:
    """``"3-8 Hz"`` -> (3.0, 8.0)."""
    lo, hi = label.removesuffix(" Hz").split("-")
    return float(lo), float(hi)


def overlaps(label: str, lo: float, hi: float) -> bool:
    """The band ``label`` overlaps the open interval (lo, hi) [Hz]."""
    a, b = band_edges(label)
    return a < hi and b > lo


AXLES = ("front", "rear")
AXLE_CHOICES = ("both", *AXLES)


def edit_axles(vehicle: Any, which: str, edit: Callable[[Any], dict[str, Any]]) -> Any:
    """``vehicle`` with the suspension of each axle in ``which`` (``both``, ``front``,
    ``rear``) replaced by ``edit(suspension)``'s field changes."""
    for axle in AXLES:
        if which in ("both", axle):
            susp = getattr(vehicle, axle)
            vehicle = dataclasses.replace(vehicle, **{axle: dataclasses.replace(susp,
                                                                                **edit(susp))})
    return vehicle


def log_factor(name: str, lo: float, hi: float) -> Factor:
    """A fitted parameter coded in :math:`\\log_{10}` between ``lo`` and ``hi``."""
    return Factor(name, lo, hi, "log")


class Family:
    """Base of every effect family (module docstring). Subclasses set the class attributes and
    override what they change; the defaults change nothing.

    Class attributes:
        name: family name (CLI, ``diagnosis.json``).
        order: position in listings and in the diagnosis's hypothesis order.
        level: where it acts: ``body`` (flex body rebuilt), ``damping`` (modal damping law),
            ``vehicle`` (multibody config), ``tyre`` (proving ground only), ``sensor``
            (applied at the sensor output).
        summary: what it changes, with the physics; shows_on: where it is expected to show.
        params: its parameters.
        edits_body: :meth:`apply` edits ``parts.body_config`` or ``parts.n_modes`` and
            nothing else (the flex body is rebuilt; the other parts are assembled without
            loading the body config).
        road_only: acts on the tyres; not in rig mode.
        diagnosable: the diagnosis has extensions for it (False: truth-only effect).
        after_run: its effects act on the whole recorded history after the run
            (:meth:`apply_to_outputs`), not inside it (:meth:`sensors`).
    """

    name: ClassVar[str]
    order: ClassVar[int]
    level: ClassVar[str]
    summary: ClassVar[str]
    shows_on: ClassVar[str]
    params: ClassVar[tuple[EffectParam, ...]]
    edits_body: ClassVar[bool] = False
    road_only: ClassVar[bool] = False
    diagnosable: ClassVar[bool] = True
    after_run: ClassVar[bool] = False

    # ---------------------------------------------------------------- the effect
    def param(self, name: str) -> EffectParam:
        for p in self.params:
            if p.name == name:
                return p
        raise EffectError(f"effect {self.name}: unknown parameter {name!r}; parameters: "
                          f"{', '.join(p.name for p in self.params)}")

    def make(self, **values: Any) -> Effect:
        """An effect of this family; unknown parameters, wrong kinds, values below a
        parameter's minimum and strings outside its choices raise :class:`EffectError`."""
        for k in values:
            self.param(k)
        out: list[tuple[str, float | str]] = []
        for p in self.params:
            v = values.get(p.name, p.default)
            if p.kind == "float":
                try:
                    v = float(v)
                except (TypeError, ValueError):
                    raise EffectError(f"effect {self.name}: {p.name} must be a number "
                                      f"[{p.unit}], got {v!r}") from None
                if p.minimum is not None and v < p.minimum:
                    raise EffectError(f"effect {self.name}: {p.name} must be >= "
                                      f"{p.minimum:g}, got {v:g}")
            else:
                v = str(v)
                if p.choices and v not in p.choices:
                    raise EffectError(f"effect {self.name}: {p.name} = {v!r} not allowed; "
                                      f"choices: {', '.join(p.choices)}")
            out.append((p.name, v))
        return Effect(self.name, tuple(out))

    # ---------------------------------------------------------------- the model edit
    def apply(self, parts: ModelParts, effect: Effect, index: int) -> ModelParts:
        """``parts`` with ``effect`` applied (``index``: this effect's position among the
        effects of its family, for names that must stay unique)."""
        return parts

    def output_only(self, effect: Effect) -> bool:
        """``effect`` changes the recorded outputs only, not the run (so a diagnosis can apply
        it to a simulated history after the run: :meth:`apply_to_outputs`)."""
        return False

    def sensors(self, base: Any, body: FlexBody, effects: Sequence[Effect],
                gravity: float) -> Any:
        """The simulator's sensor set with this family's ``effects`` (default: unchanged)."""
        return base

    def apply_to_outputs(self, history: Any, effects: Sequence[Effect]) -> Any:
        """``history`` with the :meth:`output_only` ``effects`` applied."""
        raise EffectError(f"effect {self.name} does not act on the outputs alone")

    # ---------------------------------------------------------------- the diagnosis
    def extensions(self, ctx: ExtensionContext) -> tuple[Extension, ...]:
        """The model extensions (hypotheses) of this family."""
        return ()

    def plausible(self, evidence: Evidence) -> bool:
        """The picture's findings show this family's signature (:attr:`shows_on`)."""
        return False

    def plausible_without_findings(self, evidence: Evidence) -> bool:
        """Tried when the picture has no finding at all (default yes: a weak or diffuse
        effect leaves misfit without a cell past the threshold)."""
        return True

    def refinement(self, cause: str) -> Extension | None:
        """A richer extension to fit when the cause ``cause`` of this family lacks fit
        (weighted RSS per residual above the config's ``lack_of_fit``); None: no refinement."""
        return None


@dataclass(frozen=True)
class Extension:
    """A hypothesis of a family as a model extension.

    Attributes:
        name: hypothesis name (``damping``, ``joint:rear_overhang``).
        family: effect family name.
        factors: fitted parameters (physical prior ranges, coding).
        nominal: parameter values at which the extension is the nominal model (None: not
            nested).
        fixed: effect parameters held fixed (``(name, value)``).
        derived: effect parameters computed from the fitted ones: ``(effect param, fitted
            param, factor)`` -> ``effect param = factor x fitted param``.
    """

    name: str
    family: str
    factors: tuple[Factor, ...]
    nominal: tuple[float, ...] | None
    fixed: tuple[tuple[str, float | str], ...] = ()
    derived: tuple[tuple[str, str, float], ...] = ()

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.factors)

    def at_nominal(self, params: Mapping[str, float]) -> bool:
        """``params`` are the nested nominal ones (up to the coding round trip)."""
        return self.nominal is not None and all(
            abs(float(params[n]) - v) <= 1e-12 * max(1.0, abs(v))
            for n, v in zip(self.parameter_names, self.nominal, strict=True))

    def effects(self, params: Mapping[str, float]) -> tuple[Effect, ...]:
        """The effects to run at ``params``: none at the nominal parameters (the nominal
        model), else :meth:`effect`."""
        return () if self.at_nominal(params) else (self.effect(params),)

    def effect(self, params: Mapping[str, float]) -> Effect:
        """The effect of this extension at physical ``params``."""
        from coach_rig_ros.families import family

        missing = [n for n in self.parameter_names if n not in params]
        if missing:
            raise EffectError(f"extension {self.name}: parameters {missing} not given")
        values: dict[str, Any] = dict(self.fixed)
        derived = {d[1] for d in self.derived}
        for n in self.parameter_names:
            if n not in derived:
                values[n] = float(params[n])
        for target, src, factor in self.derived:
            values[target] = factor * float(params[src])
        return family(self.family).make(**values)


@dataclass(frozen=True)
class PairedExtension:
    """Two single-family extensions at once, hypothesis ``"<first>+<second>"``.

    Parameters: the first's, then the second's, named ``"<hypothesis>.<parameter>"``
    (``damper.rebound``, ``sensor:ACDOV.rx``); nominal: both members' (nested when both
    are). A member at its nominal parameters contributes no effect, so a pair with one member
    at rest is that single extension's run (shared with it, not simulated again).
    """

    first: Extension
    second: Extension

    @property
    def members(self) -> tuple[Extension, Extension]:
        return (self.first, self.second)

    @property
    def name(self) -> str:
        return f"{self.first.name}+{self.second.name}"

    @property
    def factors(self) -> tuple[Factor, ...]:
        return tuple(dataclasses.replace(f, name=f"{e.name}.{f.name}")
                     for e in self.members for f in e.factors)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.factors)

    @property
    def nominal(self) -> tuple[float, ...] | None:
        if self.first.nominal is None or self.second.nominal is None:
            return None
        return (*self.first.nominal, *self.second.nominal)

    def member_params(self, params: Mapping[str, float]) -> tuple[dict[str, float], ...]:
        """Each member's own parameters out of the pair's."""
        return tuple({n: float(params[f"{e.name}.{n}"]) for n in e.parameter_names}
                     for e in self.members)

    def at_nominal(self, params: Mapping[str, float]) -> bool:
        return all(e.at_nominal(q) for e, q in zip(self.members, self.member_params(params),
                                                   strict=True))

    def effects(self, params: Mapping[str, float]) -> tuple[Effect, ...]:
        return tuple(x for e, q in zip(self.members, self.member_params(params), strict=True)
                     for x in e.effects(q))


AnyExtension = Extension | PairedExtension

__all__ = ["AnyExtension", "Effect", "EffectError", "EffectParam", "Evidence", "Extension",
           "ExtensionContext", "Family", "ModelParts", "PairedExtension", "band_edges",
           "log_factor", "overlaps"]
