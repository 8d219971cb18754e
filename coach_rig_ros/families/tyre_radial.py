r"""``tyre_radial``: the tyres' radial stiffness and damping (truth only).

Inflation pressure sets a truck tyre's radial stiffness (about proportional to it): a coach run
at another pressure than the model's, or on other tyres, has its wheel-hop modes (front about
7-10 Hz, rear axle hop about 10-12 Hz) where the model does not. ``scale`` multiplies the
radial stiffness and damping of every tyre. No model extension describes it (``tyre_long``
changes the longitudinal slip stiffness): an out-of-family effect for the open-world suite.
Proving ground only.
"""

from __future__ import annotations

import dataclasses

from coach_rig_ros.families import base


class TyreRadial(base.Family):
    name = "tyre_radial"
    order = 110
    level = "tyre"
    summary = ("tyre radial stiffness and damping of all tyres scaled (inflation pressure, "
               "another tyre); proving ground only")
    shows_on = ("vertical spindle forces and damper strokes at the wheel-hop modes (7-12 Hz), "
                "vertical body accelerations above them")
    params = (base.EffectParam("scale", "-", 1.3, "factor on the radial stiffness and damping",
                               minimum=1e-3),)
    road_only = True
    diagnosable = False

    def apply(self, parts: base.ModelParts, effect: base.Effect, index: int) -> base.ModelParts:
        if parts.tyres is None:
            return parts
        s = float(effect["scale"])
        return parts.replace(tyres={
            k: dataclasses.replace(v, radial_stiffness=v.radial_stiffness * s,
                                   radial_damping=v.radial_damping * s)
            for k, v in parts.tyres.items()})


FAMILY = TyreRadial()
