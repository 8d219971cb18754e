r"""``damper``: the damper characteristic (asymmetry, wear).

Truth: rebound (:math:`v > 0`) and compression (:math:`v < 0`) forces of the digressive
force-velocity table scaled separately, :math:`F'(v) = s_r F(v)` for :math:`v > 0`,
:math:`s_c F(v)` for :math:`v < 0` (still monotone through 0); front, rear or both axles.

Diagnosis: both axles, ``rebound`` and ``compression`` 0.3-3 each (log; nested at 1, 1).
Plausible on a stroke or spindle-force finding overlapping 0-3 or 8-20 Hz, or an acceleration
finding in the rigid-body band.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from coach_rig_ros.families import base


def scaled_curve(curve: Any, rebound: float, compression: float) -> Any:
    """The force-velocity ``curve`` with rebound forces x ``rebound``, compression forces x
    ``compression``."""
    v = np.asarray(curve.velocity, float)
    f = np.asarray(curve.force, float)
    f2 = np.where(v > 0, rebound * f, compression * f)
    return dataclasses.replace(curve, force=tuple(float(x) for x in f2))


class Damper(base.Family):
    name = "damper"
    order = 50
    level = "vehicle"
    summary = ("damper characteristic: rebound (v > 0) and compression (v < 0) forces of the "
               "digressive force-velocity table scaled separately (asymmetry/wear)")
    shows_on = ("damper strokes and spindle forces (0-3 Hz sprung-mass and 8-20 Hz wheel-hop "
                "bands), body accelerations 0-3 Hz everywhere; vertical body accelerations "
                "above 20 Hz barely")
    params = (base.EffectParam("rebound", "-", 0.5, "rebound force factor", minimum=1e-3),
              base.EffectParam("compression", "-", 0.7, "compression force factor", minimum=1e-3),
              base.EffectParam("axle", "-", "both", "which dampers", kind="str",
                               choices=base.AXLE_CHOICES))

    def apply(self, parts: base.ModelParts, effect: base.Effect, index: int) -> base.ModelParts:
        r, c = float(effect["rebound"]), float(effect["compression"])
        return parts.replace(vehicle=base.edit_axles(parts.vehicle, str(effect["axle"]), lambda q: {
            "damper": scaled_curve(q.damper, r, c)}))

    def extensions(self, ctx: base.ExtensionContext) -> tuple[base.Extension, ...]:
        return (base.Extension("damper", self.name, (base.log_factor("rebound", 0.3, 3.0),
                                                     base.log_factor("compression", 0.3, 3.0)),
                               (1.0, 1.0), fixed=(("axle", "both"),)),)

    def plausible(self, evidence: base.Evidence) -> bool:
        return any(base.overlaps(c.band, 0.0, 3.0) or base.overlaps(c.band, 8.0, 20.0)
                   for c in evidence.strokes_forces) or any(
            c.band_kind == "rigid" for c in evidence.accelerations)


FAMILY = Damper()
