"""The hypotheses of a diagnosis: the registry's families as model extensions.

Every diagnosable family (:func:`coach_rig_ros.families.diagnosable`) contributes its
extensions (:meth:`~coach_rig_ros.families.base.Family.extensions`: parameters, prior ranges,
nesting) and its plausibility rule on a discrepancy picture
(:meth:`~coach_rig_ros.families.base.Family.plausible`); this module only iterates them:

* :func:`extensions` -- the hypotheses of the chosen families, in registry order;
* :func:`plausible_families` -- the families whose signature the picture's findings show; when
  the picture has **no finding at all**, every family that is plausible without one (an effect
  too weak or too diffuse to push a whole group x band cell past the ratio threshold still
  leaves a misfit the fits can explain, and a bag of noise alone goes through the same
  significance guard);
* :func:`screened_families` -- what a diagnosis tries: every family when the model-form
  budget calibrates each hypothesis's evidence, else the plausible ones;
* :func:`pair_partners` -- second-family candidates from what an adopted single leaves;
* :func:`refinement` -- the richer extension of a cause that lacks fit.
"""

from __future__ import annotations

from collections.abc import Sequence

from coach_rig_ros.channels import ChannelCatalog
from coach_rig_ros.diagnosis.discrepancy import DiscrepancyPicture
from coach_rig_ros.diagnosis.setup import PipelineError
from coach_rig_ros.families import (
    AnyExtension,
    EffectError,
    Evidence,
    Extension,
    ExtensionContext,
    diagnosable,
    family,
)
from coach_rig_ros.families.sensor import accelerometer_triads, suspect_triads
from coach_rig_ros.simulation import ModelSpec

EXTENSION_FAMILIES = tuple(f.name for f in diagnosable())
"""Families :func:`extensions` can build (the registry's diagnosable families, in order)."""
DEFAULT_JOINT_REGIONS = ("front_overhang", "rear_overhang", "between_axles",
                         "right_door_portals")
"""Regions of the ``joint`` family screened unless the caller names others."""


def extensions(families: Sequence[str] | None = None,
               joint_regions: Sequence[str] = DEFAULT_JOINT_REGIONS, *,
               cb_modes: int | None = None, sensor_locations: Sequence[str] | None = None,
               mode: str = "vpg") -> tuple[Extension, ...]:
    """The extensions of ``families`` (default :data:`EXTENSION_FAMILIES`), in the order
    given; ``joint`` expands to one extension per region of ``joint_regions``, ``sensor`` to
    one per location of ``sensor_locations`` (default every :func:`accelerometer_triads`);
    ``modes`` counts from the nominal ``cb_modes`` (default :class:`ModelSpec`'s)."""
    fams = tuple(families) if families is not None else EXTENSION_FAMILIES
    unknown = [f for f in fams if f not in EXTENSION_FAMILIES]
    if unknown:
        raise PipelineError(f"diagnosis: no model extension for families {unknown}; "
                            f"available: {', '.join(EXTENSION_FAMILIES)}")
    ctx = ExtensionContext(
        cb_modes=int(cb_modes if cb_modes is not None else ModelSpec().cb_modes),
        joint_regions=tuple(joint_regions),
        sensor_locations=tuple(sensor_locations if sensor_locations is not None
                               else accelerometer_triads()), mode=mode)
    try:
        return tuple(x for f in fams for x in family(f).extensions(ctx))
    except EffectError as exc:
        raise PipelineError(str(exc)) from None


def evidence(picture: DiscrepancyPicture, mode: str = "vpg",
             catalog: ChannelCatalog | None = None) -> Evidence:
    """The picture as the families' plausibility rules read it."""
    return Evidence(picture, suspect_triads(picture, catalog), mode)


def plausible_families(picture: DiscrepancyPicture, mode: str = "vpg",
                       catalog: ChannelCatalog | None = None) -> tuple[str, ...]:
    """Families whose signature the picture's findings show (each family's rule), in
    :data:`EXTENSION_FAMILIES` order; every family plausible without findings when there is
    no finding at all; road-only families never in ``rig`` mode (the spindles are driven)."""
    ev = evidence(picture, mode, catalog)
    rule = (lambda f: f.plausible(ev)) if ev.findings else (
        lambda f: f.plausible_without_findings(ev))
    return tuple(f.name for f in diagnosable()
                 if (mode == "vpg" or not f.road_only) and rule(f))


def screened_families(picture: DiscrepancyPicture, mode: str = "vpg", *, every: bool,
                      catalog: ChannelCatalog | None = None) -> tuple[str, ...]:
    """The families a diagnosis tries: with ``every`` (the model-form budget's calibrated
    evidence, which tests each hypothesis against its own null with Bonferroni over all of
    them) every family the mode allows -- the picture's signatures were made on the closed
    world, and a stiffer tyre whose longitudinal forces a window median no longer shows past
    the picture's threshold is still a stiffer tyre; the sensor family's triads stay the
    picture's suspects (:func:`extensions`); else :func:`plausible_families`."""
    if not every:
        return plausible_families(picture, mode, catalog)
    return tuple(f.name for f in diagnosable() if mode == "vpg" or not f.road_only)


def pair_partners(residual: DiscrepancyPicture, first: AnyExtension, mode: str,
                  joint_regions: Sequence[str], cb_modes: int,
                  catalog: ChannelCatalog | None = None) -> tuple[Extension, ...]:
    """Second-family candidates from what the adopted single extension leaves: the plausible
    families of the residual picture when it still has findings (else only ``sensor``, when a
    triad is still suspect), without the first's family; ``sensor`` for the residual
    picture's suspect triads. Extensions with an integer parameter (``modes``) are left out,
    as partners and as the first (a named ``modes`` gets no pair): no derivative, so no joint
    LM fit."""
    if not isinstance(first, Extension) or any(f.integer for f in first.factors):
        return ()
    triads = suspect_triads(residual, catalog)
    if residual.findings:
        fams = plausible_families(residual, mode, catalog)
    else:
        fams = ("sensor",) if triads else ()
    fams = tuple(f for f in fams if f != first.family and (f != "sensor" or triads))
    return tuple(e for e in extensions(fams, joint_regions, cb_modes=cb_modes,
                                       sensor_locations=triads, mode=mode)
                 if not any(f.integer for f in e.factors))


def refinement(cause: str) -> Extension | None:
    """The richer extension of the named single cause (its family's
    :meth:`~coach_rig_ros.families.base.Family.refinement`), None when it has none."""
    if "+" in cause or cause == "none":
        return None
    fam = cause.partition(":")[0]
    if fam not in EXTENSION_FAMILIES:
        return None
    return family(fam).refinement(cause)


__all__ = ["DEFAULT_JOINT_REGIONS", "EXTENSION_FAMILIES", "accelerometer_triads", "evidence",
           "extensions", "pair_partners", "plausible_families", "refinement", "screened_families",
           "suspect_triads"]
