r"""The truth model: nominal model spec + hidden effects -> simulator, tyres, sensor transform.

The same function builds the synthesizer's truth coach and the diagnosis's extended models
(:func:`apply_effects`). Where each family acts (:mod:`~coach_rig_ros.synth.effects`):

* ``joint``, ``payload``, ``modes`` — the body config (``stiffness_scale``, payload items,
  fixed-interface mode count); the flex body is rebuilt (Craig-Bampton cache keyed by the
  changed config, so repeated builds are cheap).
* ``damping`` — the modal damping law (banded nested IF of
  :mod:`coach_rig_ros.structure.damping`).
* ``mounts``, ``damper`` — the vehicle config (mount stiffnesses; damper table forces
  :math:`F'(v) = s_r F(v)` for :math:`v > 0`, :math:`s_c F(v)` for :math:`v < 0`: still
  monotone through 0).
* ``tyre_long`` — the tyre parameters (proving ground only; :func:`apply_effects` in rig mode
  rejects it).
* ``sensor`` — the simulator's sensor set is wrapped (:class:`SensorEffects`): the triad at
  ``location`` reads :math:`R^T (a + \alpha \times d)` with :math:`R = R_z R_y R_x`,
  :math:`\alpha = \Phi_{rot,p}\ddot q` the body's angular acceleration at the point.
  Without displacement (:math:`d = 0`) the effect acts on the recorded outputs alone
  (:func:`output_only`): :func:`rotate_triads` applies the same rotation to a simulated history
  after the run, so a rotated-sensor hypothesis costs no simulation.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.simulation import ModelSpec, accelerometer_points, build_flexbody
from coach_rig_ros.structure.flexbody import FlexBody
from coach_rig_ros.synth.effects import Effect, make_effect
from coach_rig_ros.vehicle.tyre import TyreSet, load_tyres


class TruthError(CoachRigError):
    """An effect that cannot be applied to the model (message names effect and key)."""


def _by_family(effects: Iterable[Effect]) -> dict[str, list[Effect]]:
    out: dict[str, list[Effect]] = {}
    for e in effects:
        out.setdefault(e.family, []).append(e)
    return out


def truth_body(spec: ModelSpec, effects: Iterable[Effect]) -> FlexBody:
    """The flex body with the body-level effects (``joint``, ``payload``, ``modes``); the
    nominal cached body when there are none."""
    fam = _by_family(effects)
    if not any(k in fam for k in ("joint", "payload", "modes")):
        return build_flexbody(spec)
    from coach_rig_ros.structure.bodyinwhite import (
        LumpedItem,
        build_body,
        load_body_config,
    )
    from coach_rig_ros.structure.craig_bampton import CBOptions, flex_body

    over = {} if spec.element_length is None else {"element_length": spec.element_length}
    cfg = load_body_config(spec.body_config, **over)
    scale = dict(cfg.stiffness_scale)
    for e in fam.get("joint", []):
        scale[e["region"]] = scale.get(e["region"], 1.0) * float(e["scale"])
    nonstructural = dict(cfg.nonstructural)
    lumped = dict(cfg.lumped)
    for k, e in enumerate(fam.get("payload", [])):
        ps = float(e["passenger_scale"])
        if ps != 1.0:
            for name, item in nonstructural.items():
                if item.payload:
                    nonstructural[name] = dataclasses.replace(item, total_kg=item.total_kg * ps)
        if float(e["mass_kg"]) > 0:
            lumped[f"synth_payload_{k}"] = LumpedItem(
                xyz=(float(e["x"]), float(e["y"]), float(e["z"])), mass=float(e["mass_kg"]),
                spread_nodes=8, payload=True, description="hidden payload effect")
    cfg = cfg.with_changes(stiffness_scale=scale, nonstructural=nonstructural, lumped=lumped)
    n_modes = spec.cb_modes
    for e in fam.get("modes", []):
        n_modes = int(e["n_modes"]) or 2 * spec.cb_modes
    return flex_body(build_body(cfg), CBOptions(n_modes=n_modes),
                     sensor_points=accelerometer_points(), cache_dir=spec.cache_dir)


def truth_damping(spec: ModelSpec, effects: Iterable[Effect]) -> Any:
    """The modal damping law: the banded law of a ``damping`` effect, else the spec's."""
    fam = _by_family(effects)
    if "damping" not in fam:
        return spec.damping
    from coach_rig_ros.structure.damping import DampingLaw

    e = fam["damping"][-1]
    return DampingLaw(kind="banded", band_edges_hz=(10.0, 20.0, 40.0, 200.0),
                      band_ratios=(float(e["r1"]), float(e["r2"]), float(e["r3"]),
                                   float(e["r4"])), above_ratio=float(e["above"]))


def _scaled_curve(curve: Any, rebound: float, compression: float) -> Any:
    v = np.asarray(curve.velocity, float)
    f = np.asarray(curve.force, float)
    f2 = np.where(v > 0, rebound * f, compression * f)
    return dataclasses.replace(curve, force=tuple(float(x) for x in f2))


def truth_vehicle(spec: ModelSpec, effects: Iterable[Effect]) -> Any:
    """The vehicle config with ``mounts`` and ``damper`` effects."""
    from coach_rig_ros.vehicle.assembly import load_vehicle_config

    cfg = load_vehicle_config(spec.vehicle_config)
    fam = _by_family(effects)
    for e in fam.get("mounts", []):
        s = float(e["scale"])
        mounts = tuple(dataclasses.replace(m, stiffness=tuple(s * k for k in m.stiffness))
                       if e["mount"] in ("all", m.name) else m for m in cfg.powertrain.mounts)
        cfg = dataclasses.replace(cfg, powertrain=dataclasses.replace(cfg.powertrain,
                                                                      mounts=mounts))
    for e in fam.get("damper", []):
        r, c = float(e["rebound"]), float(e["compression"])
        if e["axle"] in ("both", "front"):
            cfg = dataclasses.replace(cfg, front=dataclasses.replace(
                cfg.front, damper=_scaled_curve(cfg.front.damper, r, c)))
        if e["axle"] in ("both", "rear"):
            cfg = dataclasses.replace(cfg, rear=dataclasses.replace(
                cfg.rear, damper=_scaled_curve(cfg.rear.damper, r, c)))
    return cfg


def truth_tyres(effects: Iterable[Effect], tyres: TyreSet | None = None) -> TyreSet:
    """The tyre set with ``tyre_long`` effects (longitudinal stiffness, relaxation)."""
    ts = tyres or load_tyres()
    out = dict(ts.tyres)
    for e in _by_family(effects).get("tyre_long", []):
        ks, rs = float(e["stiffness_scale"]), float(e["relaxation_scale"])
        out = {k: dataclasses.replace(v, longitudinal_stiffness=v.longitudinal_stiffness * ks,
                                      relaxation_long=v.relaxation_long * rs)
               for k, v in out.items()}
    return TyreSet(out, ts.source)


def _rotation(rx: float, ry: float, rz: float) -> np.ndarray:
    """R = Rz Ry Rx (angles in degrees)."""
    a, b, c = (math.radians(x) for x in (rx, ry, rz))
    Rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    Ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    Rz = np.array([[math.cos(c), -math.sin(c), 0], [math.sin(c), math.cos(c), 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


@dataclass(frozen=True)
class _SensorChange:
    columns: np.ndarray        # (3,) output columns of the triad x, y, z
    rot_t: np.ndarray          # (3, 3) R^T
    rot_modes: np.ndarray      # (3, n_q) rotation of the point per unit q
    offset: np.ndarray         # (3,) displacement d [m]
    scale: np.ndarray          # (3,) 1/g for channels in g, 1 for m/s^2


def _rotate_columns(y: np.ndarray, columns: np.ndarray, rot_t: np.ndarray) -> None:
    """In place: the triad's columns read :math:`R^T a` (row vectors: :math:`a^T R`)."""
    y[:, columns] = y[:, columns] @ rot_t.T


def output_only(effect: Effect) -> bool:
    """A ``sensor`` effect without displacement: it changes the recorded outputs only (a
    rotation of the triad's readings), not the run (module docstring)."""
    return effect.family == "sensor" and all(float(effect[k]) == 0.0
                                             for k in ("dx", "dy", "dz"))


def rotate_triads(history: Any, effects: Iterable[Effect]) -> Any:
    """``history`` (a :class:`~coach_rig_ros.timehistory.TimeHistory` of the simulated
    channels) with the :func:`output_only` sensor effects applied -- the operation
    :class:`SensorEffects` applies inside a run, on a copy of the data."""
    from coach_rig_ros.timehistory import TimeHistory

    data = np.array(history.data, dtype=np.float64, copy=True)
    names = list(history.names)
    for e in effects:
        if not output_only(e):
            raise TruthError(f"rotate_triads: effect {e.family} {dict(e.params)} changes the "
                             "run, not only the outputs")
        loc = str(e["location"])
        missing = [loc + ax for ax in "XYZ" if loc + ax not in names]
        if missing:
            raise TruthError(f"sensor effect: no accelerometer channels {missing} in "
                             f"{history.source or 'the simulated history'}")
        cols = np.array([names.index(loc + ax) for ax in "XYZ"])
        _rotate_columns(data, cols, _rotation(float(e["rx"]), float(e["ry"]),
                                              float(e["rz"])).T)
    return TimeHistory(history.names, history.units, history.sample_rate, data,
                       history.start_time_ns, history.source)


class SensorEffects:
    """A sensor set whose accelerometer triads are rotated/misplaced (module docstring);
    everything else is delegated to the wrapped set."""

    def __init__(self, base: Any, body: FlexBody, effects: Iterable[Effect],
                 gravity: float = 9.81) -> None:
        self.base = base
        self._effects = tuple(effects)
        self._gravity = gravity
        self._body = body
        names = list(base.names)
        units = list(base.units)
        changes = []
        for e in self._effects:
            loc = str(e["location"])
            cols = []
            for ax in "XYZ":
                if loc + ax not in names:
                    raise TruthError(f"sensor effect: no accelerometer channel {loc + ax} in "
                                     f"the sensor set")
                cols.append(names.index(loc + ax))
            try:
                ip = body.point_index(loc)
            except KeyError:
                raise TruthError(f"sensor effect: the flex body has no sensor point {loc!r}"
                                 ) from None
            sc = np.array([1.0 / gravity if units[c] == "g" else 1.0 for c in cols])
            changes.append(_SensorChange(
                np.array(cols), _rotation(float(e["rx"]), float(e["ry"]), float(e["rz"])).T,
                np.asarray(body.point_modes[ip, 3:6, :], float),
                np.array([float(e["dx"]), float(e["dy"]), float(e["dz"])]), sc))
        self._changes = tuple(changes)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.base.names)

    @property
    def units(self) -> tuple[str, ...]:
        return tuple(self.base.units)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") or name == "base":
            raise AttributeError(name)
        return getattr(self.base, name)

    def with_zero_rates(self, dofs: np.ndarray) -> SensorEffects:
        return SensorEffects(self.base.with_zero_rates(dofs), self._body, self._effects,
                             self._gravity)

    def evaluate(self, raw: Any, wheel_forces: np.ndarray | None = None) -> np.ndarray:
        y = self.base.evaluate(raw, wheel_forces)
        nq = self._body.n_modes
        for ch in self._changes:
            if np.any(ch.offset != 0.0):   # alpha x d [m/s^2] in channel units
                alpha = raw.zdd[:, :nq] @ ch.rot_modes.T
                y[:, ch.columns] += np.cross(alpha, ch.offset[None, :]) * ch.scale[None, :]
            _rotate_columns(y, ch.columns, ch.rot_t)
        return y


@dataclass(frozen=True)
class TruthModel:
    """Nominal spec + effects; builds the pieces of the truth coach."""

    spec: ModelSpec
    effects: tuple[Effect, ...] = ()

    def simulator(self, mode: str = "road") -> Any:
        """Assembled, levelled simulator with all catalog channels and the effects."""
        return apply_effects(self.spec, self.effects, mode)

    def tyres(self, base: TyreSet | None = None) -> TyreSet:
        return truth_tyres(self.effects, base)


def apply_effects(model_spec: ModelSpec, effects: Iterable[Effect | str] = (),
                  mode: str = "rig") -> Any:
    """A simulator of ``model_spec`` with ``effects`` (model extensions for the diagnosis, and
    the synthesizer's truth coach). ``effects`` may be :class:`Effect` objects or their text
    form. ``tyre_long`` needs ``mode='road'`` (pass :func:`truth_tyres` to the proving
    ground); in rig mode it raises :class:`TruthError`."""
    from coach_rig_ros.synth.effects import parse_effect
    from coach_rig_ros.vehicle.coach import coach_simulator

    effs = tuple(e if isinstance(e, Effect) else parse_effect(e) for e in effects)
    if mode != "road" and any(e.family == "tyre_long" for e in effs):
        raise TruthError("effect tyre_long acts on the tyres: proving-ground (road) mode only")
    body = truth_body(model_spec, effs)
    sim = coach_simulator(body, truth_vehicle(model_spec, effs),
                          damping=truth_damping(model_spec, effs), mode=mode)
    sens = [e for e in effs if e.family == "sensor"]
    if sens:
        sim.sensors = SensorEffects(sim.sensors, body, sens, sim.assembly.gravity)
    return sim


__all__ = ["SensorEffects", "TruthError", "TruthModel", "apply_effects", "make_effect",
           "output_only", "rotate_triads", "truth_body", "truth_damping", "truth_tyres",
           "truth_vehicle"]
