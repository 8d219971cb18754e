r"""``airspring``: air-spring gas volume (truth only: no model extension names it).

The polytropic air spring's vertical stiffness about its design height is
:math:`k = n\,(p + p_{atm})\,A^2 / V + p\,a_1` (:class:`~coach_rig_ros.vehicle.force_elements.
AirSpringLaw`: gauge pressure :math:`p`, area :math:`A`, gas volume :math:`V`, area gradient
:math:`a_1`, exponent :math:`n`), so a bag with an auxiliary reservoir shut off, or a wrong
reservoir volume, changes the gas term by :math:`1/s` for a volume scaled by :math:`s`: the
sprung-mass bounce/pitch frequencies move (0.7-2 Hz) and with them damper strokes, body
accelerations 0-3 Hz and spindle forces. The levelling keeps the static heights.

This is an effect a real coach can have that none of the diagnosis's extensions describes
(the damper family changes the damping of the same modes, not their stiffness): the open-world
test suite hides it to check that the diagnosis answers ``unexplained`` or ``ambiguous``
instead of naming a wrong cause with confidence.
"""

from __future__ import annotations

import dataclasses

from coach_rig_ros.families import base


class AirSpring(base.Family):
    name = "airspring"
    order = 90
    level = "vehicle"
    summary = ("air-spring gas volume: the volume of the air springs of one or both axles "
               "scaled (reservoir shut off or mis-sized); the gas stiffness n (p + p_atm) A^2 / "
               "V scales by 1/volume_scale, the levelling keeps the heights")
    shows_on = ("damper strokes, spindle forces and body accelerations at the sprung-mass "
                "modes (0-3 Hz), vertical and pitch")
    params = (base.EffectParam("volume_scale", "-", 0.6, "factor on the gas volume", minimum=0.05),
              base.EffectParam("axle", "-", "both", "which air springs", kind="str",
                               choices=base.AXLE_CHOICES))
    diagnosable = False

    def apply(self, parts: base.ModelParts, effect: base.Effect, index: int) -> base.ModelParts:
        s = float(effect["volume_scale"])
        return parts.replace(vehicle=base.edit_axles(parts.vehicle, str(effect["axle"]), lambda q: {
            "airspring": dataclasses.replace(q.airspring, volume=q.airspring.volume * s)}))


FAMILY = AirSpring()
