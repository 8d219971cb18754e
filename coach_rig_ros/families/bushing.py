r"""``bushing``: the rubber bushings of one axle's links softer or harder (truth only).

Every suspension link is modelled as an axial spring of the link with its two rubber bushings
in series (``link_stiffness``, ``link_damping`` of the axle in ``config/vehicle.yaml``); aged or
wrongly specified bushings scale that stiffness (and their loss with it). The links carry the
fore-aft and lateral wheel loads, so the wheels' longitudinal and lateral compliance moves:
fore-aft spindle forces, the fore-aft wheel modes (3-20 Hz) and the body's longitudinal
accelerations. No model extension describes it (``tyre_long`` changes the tyre's, not the
suspension's, longitudinal compliance): an out-of-family effect for the open-world suite.
"""

from __future__ import annotations

from coach_rig_ros.families import base


class Bushing(base.Family):
    name = "bushing"
    order = 100
    level = "vehicle"
    summary = ("link bushing stiffness: the axial stiffness (and damping) of the links of one "
               "or both axles scaled (ageing, wrong rubber hardness)")
    shows_on = ("longitudinal/lateral spindle forces and fore-aft wheel modes (3-20 Hz), "
                "longitudinal body accelerations")
    params = (base.EffectParam("scale", "-", 0.3, "factor on the link stiffness and damping",
                               minimum=1e-3),
              base.EffectParam("axle", "-", "rear", "which axle's links", kind="str",
                               choices=base.AXLE_CHOICES))
    diagnosable = False

    def apply(self, parts: base.ModelParts, effect: base.Effect, index: int) -> base.ModelParts:
        s = float(effect["scale"])
        return parts.replace(vehicle=base.edit_axles(parts.vehicle, str(effect["axle"]), lambda q: {
            "link_stiffness": q.link_stiffness * s, "link_damping": q.link_damping * s}))


FAMILY = Bushing()
