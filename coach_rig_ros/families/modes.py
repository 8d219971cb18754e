"""``modes``: mode truncation -- the truth body keeps more fixed-interface modes.

Truth: the body keeps ``n_modes`` fixed-interface Craig-Bampton modes (0: twice the nominal
count) instead of the nominal ``cb_modes``; the flex body is rebuilt (reductions cached on disk
by count).

Diagnosis: ``n_modes`` from the nominal ``cb_modes`` (the lower bound, nested) to
:data:`MODES_RANGE` x it, log-coded and **integer**: the response is piecewise constant in a
count, so it has no derivative; the ``ladder`` route of :func:`~coach_rig_ros.diagnosis.
sensitivity.fit` searches the integers and takes the uncertainty from the RSS profile's
curvature (floored at the rounding variance 1/12). Not paired with a second family (no joint
derivative). Plausible on an acceleration or strain finding in a structural band overlapping
12-45 Hz (the local response above the nominal mode cut-off).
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
                               "nominal)", minimum=0.0),)
    edits_body = True

    def apply(self, parts: base.ModelParts, effect: base.Effect, index: int) -> base.ModelParts:
        return parts.replace(n_modes=int(effect["n_modes"]) or 2 * parts.spec.cb_modes)

    def extensions(self, ctx: base.ExtensionContext) -> tuple[base.Extension, ...]:
        n0 = int(ctx.cb_modes)
        return (base.Extension("modes", self.name,
                               (Factor("n_modes", n0, MODES_RANGE * n0, "log", integer=True),),
                               (float(n0),)),)

    def plausible(self, evidence: base.Evidence) -> bool:
        return any(c.band_kind == "structural" and base.overlaps(c.band, 12.0, 45.0)
                   for c in (*evidence.accelerations, *evidence.strains))


FAMILY = Modes()
