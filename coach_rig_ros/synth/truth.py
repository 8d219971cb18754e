"""The truth model: nominal model spec + hidden effects -> simulator, tyres, sensor transform.

The same function builds the synthesizer's truth coach and the diagnosis's extended models
(:func:`apply_effects`). What each effect changes is its family's business
(:mod:`coach_rig_ros.families`): every effect's :meth:`~coach_rig_ros.families.base.Family.
apply` is folded, in the order given, into the :class:`~coach_rig_ros.families.base.
ModelParts` (body config and mode count, modal damping law, vehicle config, tyres); the body is
rebuilt only when a family edits it (Craig-Bampton cache keyed by the changed config, so
repeated builds are cheap), else the nominal cached flex body is used; finally every family
wraps the sensor set with its effects (:meth:`~coach_rig_ros.families.base.Family.sensors`).
Output-only effects (:func:`output_only`) can instead be applied to a simulated history after
the run (:func:`apply_to_outputs`), which costs no simulation.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.families import Effect, ModelParts, as_effect, families, family
from coach_rig_ros.simulation import (
    ModelSpec,
    accelerometer_points,
    build_flexbody,
    build_simulator,
)
from coach_rig_ros.structure.flexbody import FlexBody
from coach_rig_ros.vehicle.tyre import TyreSet, load_tyres


class TruthError(CoachRigError):
    """An effect that cannot be applied to the model (message names effect and key)."""


def _parts(spec: ModelSpec, effects: Sequence[Effect], *, body: bool, tyres: TyreSet | None
           ) -> ModelParts:
    """The model parts with every effect applied (module docstring); ``body``: load the body
    config (only needed when a family edits it)."""
    from coach_rig_ros.vehicle.assembly import load_vehicle_config

    body_cfg = None
    if body:
        from coach_rig_ros.structure.bodyinwhite import load_body_config

        over = {} if spec.element_length is None else {"element_length": spec.element_length}
        body_cfg = load_body_config(spec.body_config, **over)
    parts = ModelParts(spec, body_cfg, spec.cb_modes, spec.damping,
                       load_vehicle_config(spec.vehicle_config),
                       None if tyres is None else dict(tyres.tyres))
    seen: dict[str, int] = {}
    for e in effects:
        fam = family(e.family)
        index = seen.get(e.family, 0)
        seen[e.family] = index + 1
        if fam.edits_body and not body:
            continue   # body families edit only the body config and mode count
        parts = fam.apply(parts, e, index)
    return parts


def _edits_body(effects: Iterable[Effect]) -> bool:
    return any(family(e.family).edits_body for e in effects)


def truth_body(spec: ModelSpec, effects: Iterable[Effect]) -> FlexBody:
    """The flex body with the body-level effects; the nominal cached body when there are
    none."""
    effs = tuple(effects)
    if not _edits_body(effs):
        return build_flexbody(spec)
    from coach_rig_ros.structure.bodyinwhite import build_body
    from coach_rig_ros.structure.craig_bampton import CBOptions, flex_body

    parts = _parts(spec, effs, body=True, tyres=None)
    return flex_body(build_body(parts.body_config), CBOptions(n_modes=parts.n_modes),
                     sensor_points=accelerometer_points(), cache_dir=spec.cache_dir,
                     reduce_modes=parts.reduce_modes)


def truth_damping(spec: ModelSpec, effects: Iterable[Effect]) -> Any:
    """The modal damping law with the effects (the spec's when none changes it)."""
    return _parts(spec, tuple(effects), body=False, tyres=None).damping


def truth_vehicle(spec: ModelSpec, effects: Iterable[Effect]) -> Any:
    """The multibody vehicle config with the effects."""
    return _parts(spec, tuple(effects), body=False, tyres=None).vehicle


def truth_tyres(effects: Iterable[Effect], tyres: TyreSet | None = None) -> TyreSet:
    """The tyre set with the effects (proving ground)."""
    ts = tyres or load_tyres()
    parts = _parts(ModelSpec(), tuple(effects), body=False, tyres=ts)
    return TyreSet(dict(parts.tyres or {}), ts.source)


def output_only(effect: Effect) -> bool:
    """``effect`` changes the recorded outputs only, not the run."""
    return family(effect.family).output_only(effect)


def apply_to_outputs(history: Any, effects: Iterable[Effect]) -> Any:
    """``history`` with the output-only ``effects`` applied, family by family (the operation
    their sensor sets apply inside a run)."""
    effs = tuple(effects)
    for fam in families():
        own = [e for e in effs if e.family == fam.name]
        if own:
            history = fam.apply_to_outputs(history, own)
    return history


@dataclass(frozen=True)
class TruthModel:
    """Nominal spec + effects; builds the pieces of the truth coach."""

    spec: ModelSpec
    effects: tuple[Effect, ...] = ()

    def simulator(self, mode: str = "road") -> Any:
        """Assembled, levelled simulator with all catalog channels and the effects."""
        return apply_effects(self.spec, self.effects, mode)

    def tyres(self, base: TyreSet | None = None) -> TyreSet:
        return truth_tyres(self.effects, base)

    def record(self, history: Any) -> Any:
        """The recorded history of a run: ``history`` with the effects of the families that
        act on the whole record after the run (``after_run``, e.g. a clipped channel)."""
        late = [e for e in self.effects if family(e.family).after_run]
        return apply_to_outputs(history, late) if late else history


def apply_effects(model_spec: ModelSpec, effects: Iterable[Effect | str] = (),
                  mode: str = "rig") -> Any:
    """A simulator of ``model_spec`` with ``effects`` (model extensions for the diagnosis, and
    the synthesizer's truth coach). ``effects`` may be :class:`Effect` objects or their text
    form. Road-only families (tyres: pass :func:`truth_tyres` to the proving ground) need
    ``mode='road'``; in rig mode they raise :class:`TruthError`."""
    from coach_rig_ros.vehicle.coach import coach_simulator

    effs = tuple(as_effect(e) for e in effects)
    road_only = sorted({e.family for e in effs if family(e.family).road_only})
    if mode != "road" and road_only:
        raise TruthError(f"effect {', '.join(road_only)} acts on the tyres: proving-ground "
                         "(road) mode only")
    # one body for any rig layout (as build_simulator); the layout's inputs on the vehicle
    body = truth_body(dataclasses.replace(model_spec, rig_inputs=None), effs)
    parts = _parts(model_spec, effs, body=False, tyres=None)
    vehicle = parts.vehicle
    if model_spec.rig_inputs is not None:
        vehicle = dataclasses.replace(vehicle, rig=dataclasses.replace(
            vehicle.rig, inputs=model_spec.rig_inputs))
    sim = coach_simulator(body, vehicle, damping=parts.damping, mode=mode)
    for fam in families():
        own = [e for e in effs if e.family == fam.name]
        if own:
            sim.sensors = fam.sensors(sim.sensors, body, own, sim.assembly.gravity)
    return sim


def extended_simulator(model_spec: ModelSpec, effects: Iterable[Effect | str] = (),
                       mode: str = "rig") -> Any:
    """The simulator of the nominal ``model_spec``, extended by ``effects`` (e.g. the cause a
    diagnosis named): :func:`~coach_rig_ros.simulation.build_simulator` itself without
    effects (the nominal model, bit for bit), else :func:`apply_effects`."""
    effs = tuple(as_effect(e) for e in effects)
    if not effs:
        return build_simulator(model_spec, mode=mode)
    check_simulator_effects(effs, mode)
    return apply_effects(model_spec, effs, mode)


def check_simulator_effects(effects: Iterable[Effect | str], mode: str = "rig") -> None:
    """Refuse effects a simulator in ``mode`` cannot carry (:class:`TruthError` naming them):
    families acting on a whole record after the run (a clipped channel is the instrument, not
    the coach), and in rig mode the tyre families (the rig replaces the tyres)."""
    effs = tuple(as_effect(e) for e in effects)
    late = sorted({e.family for e in effs if family(e.family).after_run})
    if late:
        raise TruthError(f"effect {', '.join(late)} acts on a whole record after the run, not "
                         "on the coach: no simulator has it")
    road_only = sorted({e.family for e in effs if family(e.family).road_only})
    if mode != "road" and road_only:
        raise TruthError(f"effect {', '.join(road_only)} acts on the tyres: proving-ground "
                         "(road) mode only")


def parse_effects_text(text: str) -> tuple[Effect, ...]:
    """``FAMILY:P=V,...;FAMILY:...`` (:meth:`Effect.text` forms joined by ``;``, the form a
    node parameter carries) -> effects; empty text: none."""
    return tuple(as_effect(t) for t in text.split(";") if t.strip())


def effects_text(effects: Iterable[Effect]) -> str:
    """The inverse of :func:`parse_effects_text` (values in ``repr``: exact round trip)."""
    return ";".join(e.text() for e in effects)


__all__ = [
    "TruthError",
    "TruthModel",
    "apply_effects",
    "apply_to_outputs",
    "check_simulator_effects",
    "effects_text",
    "extended_simulator",
    "output_only",
    "parse_effects_text",
    "truth_body",
    "truth_damping",
    "truth_tyres",
    "truth_vehicle",
]
