"""``mounts``: powertrain mount stiffness.

Truth: all three stiffnesses of one mount or of all four scaled (rubber hardness, ageing);
their 8-12 Hz mount modes move by sqrt(scale).

Diagnosis: all mounts, ``scale`` 0.2-5 (log; nested at 1). Plausible on an acceleration finding
in a band overlapping 3-12 Hz (the powertrain on its mounts is a dynamic absorber of the body).
"""

from __future__ import annotations

import dataclasses

from coach_rig_ros.families import base

MOUNTS = ("PT_mount_FL", "PT_mount_FR", "PT_mount_RL", "PT_mount_RR")


class Mounts(base.Family):
    name = "mounts"
    order = 30
    level = "vehicle"
    summary = ("powertrain mount stiffness: all three stiffnesses of the mounts scaled "
               "(rubber hardness/ageing); their 8-12 Hz mount modes move by sqrt(scale)")
    shows_on = ("body accelerations in 3-12 Hz (the powertrain on its mounts is a dynamic "
                "absorber of the body; ACBNVZ 8-12 Hz most); strokes and spindle forces barely")
    params = (base.EffectParam("scale", "-", 0.5, "mount stiffness factor", minimum=1e-3),
              base.EffectParam("mount", "-", "all", "one mount (PT_mount_FL/FR/RL/RR) or all",
                               kind="str", choices=("all", *MOUNTS)))

    def apply(self, parts: base.ModelParts, effect: base.Effect, index: int) -> base.ModelParts:
        cfg = parts.vehicle
        s = float(effect["scale"])
        mounts = tuple(dataclasses.replace(m, stiffness=tuple(s * k for k in m.stiffness))
                       if effect["mount"] in ("all", m.name) else m
                       for m in cfg.powertrain.mounts)
        return parts.replace(vehicle=dataclasses.replace(
            cfg, powertrain=dataclasses.replace(cfg.powertrain, mounts=mounts)))

    def extensions(self, ctx: base.ExtensionContext) -> tuple[base.Extension, ...]:
        return (base.Extension("mounts", self.name, (base.log_factor("scale", 0.2, 5.0),), (1.0,),
                               fixed=(("mount", "all"),)),)

    def plausible(self, evidence: base.Evidence) -> bool:
        return any(base.overlaps(c.band, 3.0, 12.0) for c in evidence.accelerations)


FAMILY = Mounts()
