"""``joint``: local joint stiffness of a named body region.

Truth: E and G of the beam elements of a region scaled (``structure.bodyinwhite``
``stiffness_scale``: weak joints, bonding), mass unchanged; the flex body is rebuilt.

Diagnosis: one hypothesis ``joint:<region>`` per region of the context (``scale`` 0.1-3, log;
nested at 1). Plausible on a strain finding, or an acceleration finding overlapping 3-8 Hz
(the global torsion/bending modes).
"""

from __future__ import annotations

from coach_rig_ros.families import base


def _regions() -> tuple[str, ...]:
    from coach_rig_ros.structure.bodyinwhite import REGIONS

    return tuple(REGIONS)


class Joint(base.Family):
    name = "joint"
    order = 40
    level = "body"
    summary = ("local joint stiffness: E and G of the beam elements of a named body region "
               "scaled (structure.bodyinwhite stiffness_scale; weak joints/bonding), mass "
               "unchanged")
    shows_on = ("strains in or near the region (TCX03_HB for the right door portals) and the "
                "global torsion/bending modes (3-8 Hz body accelerations)")
    params = (base.EffectParam("region", "-", "right_door_portals", "body-in-white region",
                               kind="str", choices=_regions()),
              base.EffectParam("scale", "-", 0.3, "stiffness factor", minimum=1e-3))
    edits_body = True

    def apply(self, parts: base.ModelParts, effect: base.Effect, index: int) -> base.ModelParts:
        cfg = parts.body_config
        scale = dict(cfg.stiffness_scale)
        region = str(effect["region"])
        scale[region] = scale.get(region, 1.0) * float(effect["scale"])
        return parts.replace(body_config=cfg.with_changes(stiffness_scale=scale))

    def extensions(self, ctx: base.ExtensionContext) -> tuple[base.Extension, ...]:
        known = _regions()
        bad = [r for r in ctx.joint_regions if r not in known]
        if bad:
            raise base.EffectError(f"diagnosis: unknown joint regions {bad}; regions: "
                                   f"{', '.join(known)}")
        return tuple(base.Extension(f"joint:{r}", self.name, (base.log_factor("scale", 0.1, 3.0),),
                                    (1.0,), fixed=(("region", r),)) for r in ctx.joint_regions)

    def plausible(self, evidence: base.Evidence) -> bool:
        return bool(evidence.strains) or any(base.overlaps(c.band, 3.0, 8.0)
                                             for c in evidence.accelerations)


FAMILY = Joint()
