"""``modes``: mode truncation -- the truth body keeps more fixed-interface modes.

Truth: the body keeps ``n_modes`` fixed-interface Craig-Bampton modes (0: twice the nominal
count) instead of the nominal ``cb_modes``; the flex body is rebuilt -- cut from the largest
reduction of the body cached so far when that has enough modes (the mode ladder of
:func:`~coach_rig_ros.structure.craig_bampton.build_flex_body`), else by a new eigen-solution
of ``max(n_modes, reduce_modes)`` modes.

Diagnosis: ``n_modes`` from the nominal ``cb_modes`` (the lower bound, nested) to
:data:`MODES_RANGE` x it, log-coded and **integer**: the response is piecewise constant in a
count, so it has no derivative; the ``ladder`` route of :func:`~coach_rig_ros.diagnosis.
sensitivity.fit` searches the integers and takes the uncertainty from the RSS profile's
curvature (floored at the rounding variance 1/12). Every effect of the extension carries
``reduce_modes`` = the range's top count, so whichever count is built first (screening, ladder,
any worker) solves for the top once and every other count is cut from that reduction (< 1 s
instead of a reduction per count). Not paired with a second family (no joint derivative).
Plausible on an acceleration or strain finding in a structural band overlapping 12-45 Hz (the
local response above the nominal mode cut-off).
"""

from __future__ import annotations

from coach_rig_ros.diagnosis.doe import Factor
from coach_rig_ros.families import base

MODES_RANGE = 3
"""The extension keeps ``cb_modes`` to ``MODES_RANGE x cb_modes`` modes."""


class Modes(base.Family):
    name = "modes"
    order = 20
    level = "body"
    summary = ("mode truncation: the truth body keeps n_modes fixed-interface Craig-Bampton "
               "modes (0: twice the nominal count) instead of the nominal cb_modes")
    shows_on = ("local body response above the nominal cut-off: accelerations and strains in "
                "12-45 Hz")
    params = (base.EffectParam("n_modes", "-", 0.0, "fixed-interface modes of the truth (0 = 2 x "
                               "nominal)", minimum=0.0),
              base.EffectParam("reduce_modes", "-", 0.0, "modes to solve for when no cached "
                               "reduction of the body has n_modes (0 = n_modes); the body is "
                               "cut from it, equal to a direct reduction to round-off",
                               minimum=0.0))
    edits_body = True

    def apply(self, parts: base.ModelParts, effect: base.Effect, index: int) -> base.ModelParts:
        return parts.replace(n_modes=int(effect["n_modes"]) or 2 * parts.spec.cb_modes,
                             reduce_modes=int(effect["reduce_modes"]))

    def extensions(self, ctx: base.ExtensionContext) -> tuple[base.Extension, ...]:
        n0 = int(ctx.cb_modes)
        top = MODES_RANGE * n0
        return (base.Extension("modes", self.name,
                               (Factor("n_modes", n0, top, "log", integer=True),),
                               (float(n0),), fixed=(("reduce_modes", float(top)),)),)

    def plausible(self, evidence: base.Evidence) -> bool:
        return any(c.band_kind == "structural" and base.overlaps(c.band, 12.0, 45.0)
                   for c in (*evidence.accelerations, *evidence.strains))


FAMILY = Modes()
