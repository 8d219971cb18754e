"""``tyre_long``: tyre longitudinal dynamics (proving ground only).

Truth: the longitudinal slip stiffness and relaxation length of all tyres scaled.

Diagnosis: the slip stiffness only, 0.2-5 (log; nested at 1; relaxation length nominal): both
shape the same 3-20 Hz fore-aft response and are nearly collinear in band energies. Never in
rig mode (the spindles are driven: no tyres). Plausible on a longitudinal spindle-force
finding (``forces X``).
"""

from __future__ import annotations

import dataclasses

from coach_rig_ros.families import base


class TyreLong(base.Family):
    name = "tyre_long"
    order = 70
    level = "tyre"
    summary = ("tyre longitudinal dynamics (proving ground only): longitudinal slip stiffness "
               "and relaxation length of all tyres scaled")
    shows_on = ("longitudinal spindle forces F*A*X (3-20 Hz fore-aft wheel modes); vertical "
                "ones unchanged")
    params = (base.EffectParam("stiffness_scale", "-", 0.4, "factor on the longitudinal slip "
                               "stiffness", minimum=1e-3),
              base.EffectParam("relaxation_scale", "-", 2.5, "factor on the longitudinal "
                               "relaxation length", minimum=1e-3))
    road_only = True

    def apply(self, parts: base.ModelParts, effect: base.Effect, index: int) -> base.ModelParts:
        if parts.tyres is None:
            return parts
        ks, rs = float(effect["stiffness_scale"]), float(effect["relaxation_scale"])
        return parts.replace(tyres={
            k: dataclasses.replace(v, longitudinal_stiffness=v.longitudinal_stiffness * ks,
                                   relaxation_long=v.relaxation_long * rs)
            for k, v in parts.tyres.items()})

    def extensions(self, ctx: base.ExtensionContext) -> tuple[base.Extension, ...]:
        stiffness = base.log_factor("stiffness_scale", 0.2, 5.0)
        return (base.Extension("tyre_long", self.name, (stiffness,), (1.0,),
                               fixed=(("relaxation_scale", 1.0),)),)

    def plausible(self, evidence: base.Evidence) -> bool:
        return any(c.group == "forces X" for c in evidence.findings)


FAMILY = TyreLong()
