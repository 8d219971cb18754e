"""``payload``: payload mass and centre of gravity.

Truth: an extra payload item of ``mass_kg`` at (x, y, z) [m] (luggage, passengers seated at
the rear; spread over 8 body nodes) and the passenger mass scaled; the levelling adapts the
air-spring pressures. The flex body is rebuilt.

Diagnosis: the mass only, 0-4000 kg (linear; nested at 0), at the effect's default position
(rear luggage, x = 8 m, z = 1.4 m) -- at mass 0 a position is not identifiable (zero Jacobian
column). Plausible on a strain finding overlapping 0-3 or 12-20 Hz, a lateral/longitudinal
spindle-force finding (``forces Y`` / ``forces X``), or a lateral acceleration finding at
section B or D (``acc Y ... B|D``).
"""

from __future__ import annotations

import dataclasses

from coach_rig_ros.diagnosis.doe import Factor
from coach_rig_ros.families import base


class Payload(base.Family):
    name = "payload"
    order = 60
    level = "body"
    summary = ("payload mass and CoG: an extra payload item of mass_kg at (x, y, z) (luggage, "
               "passengers seated at the rear) and the passenger mass scaled; the levelling "
               "adapts the air-spring pressures")
    shows_on = ("strains 0-3 and 12-20 Hz (load distribution, modes of the laden body), rear "
                "spindle lateral/longitudinal forces, lateral accelerations at D/B; damper "
                "strokes barely (the levelling restores the ride height)")
    params = (base.EffectParam("mass_kg", "kg", 1500.0, "extra payload mass (0: none)",
                               minimum=0.0),
              base.EffectParam("x", "m", 8.0, "its position x (rearwards)"),
              base.EffectParam("y", "m", 0.0, "its position y (rightwards)"),
              base.EffectParam("z", "m", 1.4, "its position z"),
              base.EffectParam("passenger_scale", "-", 1.0, "factor on the passenger mass",
                               minimum=0.0))
    edits_body = True

    def apply(self, parts: base.ModelParts, effect: base.Effect, index: int) -> base.ModelParts:
        from coach_rig_ros.structure.bodyinwhite import LumpedItem

        cfg = parts.body_config
        nonstructural = dict(cfg.nonstructural)
        lumped = dict(cfg.lumped)
        ps = float(effect["passenger_scale"])
        if ps != 1.0:
            for name, item in nonstructural.items():
                if item.payload:
                    nonstructural[name] = dataclasses.replace(item, total_kg=item.total_kg * ps)
        if float(effect["mass_kg"]) > 0:
            lumped[f"synth_payload_{index}"] = LumpedItem(
                xyz=(float(effect["x"]), float(effect["y"]), float(effect["z"])),
                mass=float(effect["mass_kg"]), spread_nodes=8, payload=True,
                description="hidden payload effect")
        return parts.replace(body_config=cfg.with_changes(nonstructural=nonstructural,
                                                          lumped=lumped))

    def extensions(self, ctx: base.ExtensionContext) -> tuple[base.Extension, ...]:
        return (base.Extension("payload", self.name, (Factor("mass_kg", 0.0, 4000.0),), (0.0,),
                               fixed=(("x", 8.0), ("y", 0.0), ("z", 1.4),
                                 ("passenger_scale", 1.0))),)

    def plausible(self, evidence: base.Evidence) -> bool:
        return (any(base.overlaps(c.band, 0.0, 3.0) or base.overlaps(c.band, 12.0, 20.0)
                    for c in evidence.strains)
                or any(c.group in ("forces X", "forces Y") for c in evidence.findings)
                or any(c.group.startswith("acc Y") and c.group.split()[-1] in ("B", "D")
                       for c in evidence.accelerations))


FAMILY = Payload()
