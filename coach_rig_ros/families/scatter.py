r"""``scatter``: manufacturing scatter of the multibody model and the tyres (a nuisance).

A real coach differs from its model everywhere a little: every spring, bushing, damper and mass
is within a production tolerance of its drawing value. This truth-only family draws, from its
``seed``, one factor per model quantity (:data:`QUANTITIES`: name, category, where it sits)

.. math:: f = 1 + \delta, \qquad \delta \sim N(0, (t_c/2)^2) \text{ truncated to } |\delta| \le t_c

-- a normal law whose 2-sigma is the category's tolerance :math:`t_c`, truncated there -- and
multiplies the quantity by it: ``stiffness`` (links, steering, anti-roll bars, powertrain
mounts -- each mount its own factor --, bump stops, the air springs' gas volume),
``damping`` (damper force tables per axle, link and anti-roll-bar damping, the mounts' loss
factor), ``mass`` (front carriers, rear axle, powertrain, with their inertias) and ``tyre``
(radial stiffness and damping, longitudinal and cornering stiffness, each tyre of the set its
own factor). The left and right sides of an axle share the axle's factor (the multibody
configuration is mirrored). Draws are keyed by quantity name, so adding a quantity does not
change the others' draws; :func:`draws` lists every factor (the synthesizer's sidecar records
them).

Not diagnosable: it is the model-form nuisance the diagnosis must weigh, not a cause.
"""

from __future__ import annotations

import dataclasses
import zlib
from typing import Any

import numpy as np
from scipy.special import ndtr, ndtri

from coach_rig_ros.families import base

QUANTITIES: tuple[tuple[str, str], ...] = (
    ("front.link_stiffness", "stiffness"), ("front.steering_stiffness", "stiffness"),
    ("front.arb.torsional_stiffness", "stiffness"), ("rear.link_stiffness", "stiffness"),
    ("rear.arb.torsional_stiffness", "stiffness"), ("front.bumpstop", "stiffness"),
    ("rear.bumpstop", "stiffness"), ("front.airspring.volume", "stiffness"),
    ("rear.airspring.volume", "stiffness"),
    ("front.damper", "damping"), ("rear.damper", "damping"),
    ("front.link_damping", "damping"), ("rear.link_damping", "damping"),
    ("front.arb.damping", "damping"), ("rear.arb.damping", "damping"),
    ("powertrain.loss_factor", "damping"),
    ("front.carrier_mass", "mass"), ("rear.axle_mass", "mass"), ("powertrain.mass", "mass"),
)
"""Vehicle-config quantities and their tolerance category (mount stiffnesses and tyre
quantities are added per mount / per tyre)."""
TYRE_QUANTITIES = ("radial_stiffness", "radial_damping", "longitudinal_stiffness",
                   "cornering_stiffness")
CATEGORIES = ("stiffness", "damping", "mass", "tyre")


def truncated_normal(rng: np.random.Generator, sigma: float, limit: float = 2.0) -> float:
    r"""A draw of :math:`N(0, \sigma^2)` truncated at :math:`\pm` ``limit`` sigma (inverse
    CDF of a uniform draw between :math:`\Phi(-c)` and :math:`\Phi(c)`; not clipped, so no
    probability mass piles up at the limits)."""
    if sigma <= 0:
        return 0.0
    u = rng.uniform(ndtr(-limit), ndtr(limit))
    return float(sigma * ndtri(u))


def factor(seed: int, name: str, tolerance: float) -> float:
    """The drawn factor of quantity ``name`` (module docstring); 1 for a zero tolerance."""
    if tolerance <= 0:
        return 1.0
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), zlib.crc32(name.encode())]))
    return 1.0 + truncated_normal(rng, 0.5 * tolerance)


def _tolerances(effect: base.Effect) -> dict[str, float]:
    return {c: float(effect[c]) for c in CATEGORIES}


def draws(effect: base.Effect, vehicle: Any, tyre_names: tuple[str, ...] = ()
          ) -> dict[str, float]:
    """Every factor ``effect`` applies: quantity name -> factor."""
    seed, tol = int(effect["seed"]), _tolerances(effect)
    out = {name: factor(seed, name, tol[cat]) for name, cat in QUANTITIES}
    for m in vehicle.powertrain.mounts:
        out[f"powertrain.{m.name}.stiffness"] = factor(seed, f"powertrain.{m.name}.stiffness",
                                                       tol["stiffness"])
    for t in tyre_names:
        for q in TYRE_QUANTITIES:
            out[f"tyre.{t}.{q}"] = factor(seed, f"tyre.{t}.{q}", tol["tyre"])
    return out


def _scaled(obj: Any, fields: dict[str, float]) -> Any:
    return dataclasses.replace(obj, **{k: getattr(obj, k) * f for k, f in fields.items()})


def _suspension(cfg: Any, axle: str, f: dict[str, float]) -> Any:
    s = getattr(cfg, axle)
    mass_key = "carrier" if axle == "front" else "axle"
    d = f[f"{axle}.damper"]
    changes: dict[str, Any] = {
        "link_stiffness": s.link_stiffness * f[f"{axle}.link_stiffness"],
        "link_damping": s.link_damping * f[f"{axle}.link_damping"],
        f"{mass_key}_mass": getattr(s, f"{mass_key}_mass") * f[f"{axle}.{mass_key}_mass"],
        f"{mass_key}_inertia": tuple(x * f[f"{axle}.{mass_key}_mass"]
                                     for x in getattr(s, f"{mass_key}_inertia")),
        "arb": _scaled(s.arb, {"torsional_stiffness": f[f"{axle}.arb.torsional_stiffness"],
                               "damping": f[f"{axle}.arb.damping"]}),
        "bumpstop": _scaled(s.bumpstop, {"k1": f[f"{axle}.bumpstop"],
                                         "k3": f[f"{axle}.bumpstop"]}),
        "airspring": _scaled(s.airspring, {"volume": f[f"{axle}.airspring.volume"]}),
        "damper": dataclasses.replace(s.damper, force=tuple(x * d for x in s.damper.force)),
    }
    if axle == "front":
        changes["steering_stiffness"] = s.steering_stiffness * f["front.steering_stiffness"]
    return dataclasses.replace(s, **changes)


class Scatter(base.Family):
    name = "scatter"
    order = 200
    level = "vehicle"
    summary = ("manufacturing scatter (nuisance): every stiffness, damping and mass of the "
               "multibody model and the tyres drawn within its tolerance (2-sigma of a "
               "truncated normal) from the seed")
    shows_on = ("a little everywhere: the spread a real coach shows against its drawing values "
                "(the model-form error the diagnosis weighs)")
    params = (base.EffectParam("seed", "-", 0.0, "draw seed", minimum=0.0),
              base.EffectParam("stiffness", "-", 0.10, "tolerance of stiffnesses (relative)",
                               minimum=0.0),
              base.EffectParam("damping", "-", 0.15, "tolerance of damping (relative)",
                               minimum=0.0),
              base.EffectParam("mass", "-", 0.03, "tolerance of masses (relative)",
                               minimum=0.0),
              base.EffectParam("tyre", "-", 0.08, "tolerance of tyre stiffness/damping "
                               "(relative)", minimum=0.0))
    diagnosable = False

    def apply(self, parts: base.ModelParts, effect: base.Effect, index: int) -> base.ModelParts:
        cfg = parts.vehicle
        tyre_names = tuple(sorted(parts.tyres)) if parts.tyres is not None else ()
        f = draws(effect, cfg, tyre_names)
        pt = cfg.powertrain
        mounts = tuple(dataclasses.replace(m, stiffness=tuple(
            k * f[f"powertrain.{m.name}.stiffness"] for k in m.stiffness)) for m in pt.mounts)
        pt = dataclasses.replace(pt, mounts=mounts, mass=pt.mass * f["powertrain.mass"],
                                 loss_factor=pt.loss_factor * f["powertrain.loss_factor"])
        cfg = dataclasses.replace(cfg, front=_suspension(cfg, "front", f),
                                  rear=_suspension(cfg, "rear", f), powertrain=pt)
        tyres = None
        if parts.tyres is not None:
            tyres = {t: _scaled(p, {q: f[f"tyre.{t}.{q}"] for q in TYRE_QUANTITIES})
                     for t, p in parts.tyres.items()}
        return parts.replace(vehicle=cfg, tyres=tyres)


FAMILY = Scatter()
