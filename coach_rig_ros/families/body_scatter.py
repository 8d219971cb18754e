r"""``body_scatter``: scatter of the body structure (a nuisance).

Sheet thicknesses, weld and bonding quality and section tolerances make every region of a real
body a little stiffer or softer than drawn, and its trim and equipment a little heavier or
lighter. This truth-only family draws, from its ``seed``, one stiffness factor per primary
body region (:data:`~coach_rig_ros.structure.bodyinwhite.PRIMARY_REGIONS`: E and G of its beam
elements, on top of any configured or hidden-effect scale) and one mass factor per
non-structural and lumped mass item, with the truncated normal law of
:func:`coach_rig_ros.families.scatter.factor` (2-sigma = the tolerance, truncated there). The
body's mass tuning (``tuning``: total mass and CoG of the body without payload) would restore
the total, so the items' scatter redistributes the mass and the tuning target itself is drawn
with half the item tolerance (a weighed coach differs from its mass budget by about 1-3 %). The
flex body is rebuilt. Not diagnosable: a nuisance the diagnosis weighs, not a cause.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from coach_rig_ros.families import base
from coach_rig_ros.families.scatter import factor


def draws(effect: base.Effect, body_config: Any) -> dict[str, float]:
    """Every factor ``effect`` applies to ``body_config``: ``region.<name>`` and
    ``mass.<item>`` -> factor."""
    from coach_rig_ros.structure.bodyinwhite import PRIMARY_REGIONS

    seed, ts, tm = int(effect["seed"]), float(effect["stiffness"]), float(effect["mass"])
    out = {f"region.{r}": factor(seed, f"body.region.{r}", ts) for r in PRIMARY_REGIONS}
    for name in (*body_config.nonstructural, *body_config.lumped):
        out[f"mass.{name}"] = factor(seed, f"body.mass.{name}", tm)
    out["mass.total"] = factor(seed, "body.mass.total", 0.5 * tm)
    return out


class BodyScatter(base.Family):
    name = "body_scatter"
    order = 210
    level = "body"
    summary = ("body scatter (nuisance): every primary body region's stiffness and every "
               "non-structural/lumped mass item drawn within its tolerance from the seed")
    shows_on = "a little everywhere in the body's structural bands (3-45 Hz)"
    params = (base.EffectParam("seed", "-", 0.0, "draw seed", minimum=0.0),
              base.EffectParam("stiffness", "-", 0.08, "tolerance of region stiffness "
                               "(relative)", minimum=0.0),
              base.EffectParam("mass", "-", 0.05, "tolerance of trim/equipment masses "
                               "(relative)", minimum=0.0))
    edits_body = True
    diagnosable = False

    def apply(self, parts: base.ModelParts, effect: base.Effect, index: int) -> base.ModelParts:
        cfg = parts.body_config
        f = draws(effect, cfg)
        scale = dict(cfg.stiffness_scale)
        for key, v in f.items():
            if key.startswith("region."):
                region = key.removeprefix("region.")
                scale[region] = scale.get(region, 1.0) * v
        nonstructural = {k: dataclasses.replace(v, total_kg=v.total_kg * f[f"mass.{k}"])
                         for k, v in cfg.nonstructural.items()}
        lumped = {k: dataclasses.replace(v, mass=v.mass * f[f"mass.{k}"])
                  for k, v in cfg.lumped.items()}
        tuning = dataclasses.replace(cfg.tuning,
                                     target_mass=cfg.tuning.target_mass * f["mass.total"])
        return parts.replace(body_config=cfg.with_changes(
            stiffness_scale=scale, nonstructural=nonstructural, lumped=lumped, tuning=tuning))


FAMILY = BodyScatter()
