r"""``sensor``: accelerometer orientation and placement.

Truth: the triaxial accelerometer at ``location`` reads :math:`R^T (a + \alpha \times d)` with
:math:`R = R_z R_y R_x` (angles rx, ry, rz [deg], x-y-z sequence) and
:math:`\alpha = \Phi_{rot,p}\ddot q` the body's angular acceleration at the point, displaced by
:math:`d` [m] (small rotations). The simulator's sensor set is wrapped (:class:`SensorEffects`).
Without displacement (:math:`d = 0`) the effect acts on the recorded outputs alone
(:meth:`Sensor.output_only`): :func:`rotate_triads` applies the same rotation to a simulated
history after the run, so a rotated-sensor hypothesis costs no simulation.

Diagnosis: ``sensor:<location>``, one per suspect triad (:func:`suspect_triads`), the three
rotations fitted in +-:data:`SENSOR_ANGLE_DEG` (linear; nested at 0). A displacement of a few
centimetres changes the readings by :math:`\alpha \times d`, below the noise of band energies,
and would need the modal accelerations the history does not keep, so it is not fitted. A
rotated sensor changes its own three channels and nothing else, so it is plausible only for a
suspect triad, with or without findings.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from coach_rig_ros.diagnosis.doe import Factor
from coach_rig_ros.families import base

if TYPE_CHECKING:
    from coach_rig_ros.channels import ChannelCatalog
    from coach_rig_ros.diagnosis.discrepancy import DiscrepancyPicture
    from coach_rig_ros.structure.flexbody import FlexBody
    from coach_rig_ros.timehistory import TimeHistory

SENSOR_ANGLE_DEG = 30.0
"""The extension's rotations range over +-30 deg."""
SUSPECT_Z = 3.0
"""Robust z-score beyond which a channel is an outlier among the accelerations of its band."""


def rotation(rx: float, ry: float, rz: float) -> np.ndarray:
    """:math:`R = R_z R_y R_x` (angles in degrees)."""
    a, b, c = (math.radians(x) for x in (rx, ry, rz))
    Rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    Ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    Rz = np.array([[math.cos(c), -math.sin(c), 0], [math.sin(c), math.cos(c), 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _rotate_columns(y: np.ndarray, columns: np.ndarray, rot_t: np.ndarray) -> None:
    """In place: the triad's columns read :math:`R^T a` (row vectors: :math:`a^T R`)."""
    y[:, columns] = y[:, columns] @ rot_t.T


def _effect_rotation(e: base.Effect) -> np.ndarray:
    return rotation(float(e["rx"]), float(e["ry"]), float(e["rz"]))


def rotate_triads(history: TimeHistory, effects: Sequence[base.Effect]) -> TimeHistory:
    """``history`` (the simulated channels) with the output-only sensor ``effects`` applied
    -- the operation :class:`SensorEffects` applies inside a run, on a copy of the data."""
    from coach_rig_ros.timehistory import TimeHistory

    data = np.array(history.data, dtype=np.float64, copy=True)
    names = list(history.names)
    for e in effects:
        if not FAMILY.output_only(e):
            raise base.EffectError(f"rotate_triads: effect {e.family} {dict(e.params)} changes the "
                                   "run, not only the outputs")
        loc = str(e["location"])
        missing = [loc + ax for ax in "XYZ" if loc + ax not in names]
        if missing:
            raise base.EffectError(f"sensor effect: no accelerometer channels {missing} in "
                                   f"{history.source or 'the simulated history'}")
        cols = np.array([names.index(loc + ax) for ax in "XYZ"])
        _rotate_columns(data, cols, _effect_rotation(e).T)
    return TimeHistory(history.names, history.units, history.sample_rate, data,
                       history.start_time_ns, history.source)


@dataclass(frozen=True)
class _SensorChange:
    columns: np.ndarray        # (3,) output columns of the triad x, y, z
    rot_t: np.ndarray          # (3, 3) R^T
    rot_modes: np.ndarray      # (3, n_q) rotation of the point per unit q
    offset: np.ndarray         # (3,) displacement d [m]
    scale: np.ndarray          # (3,) 1/g for channels in g, 1 for m/s^2


class SensorEffects:
    """A sensor set whose accelerometer triads are rotated/misplaced (module docstring);
    everything else is delegated to the wrapped set."""

    def __init__(self, base: Any, body: FlexBody, effects: Sequence[base.Effect],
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
                    raise base.EffectError(f"sensor effect: no accelerometer channel {loc + ax} in "
                                           f"the sensor set")
                cols.append(names.index(loc + ax))
            try:
                ip = body.point_index(loc)
            except KeyError:
                raise base.EffectError(f"sensor effect: the flex body has no sensor point {loc!r}"
                                  ) from None
            sc = np.array([1.0 / gravity if units[c] == "g" else 1.0 for c in cols])
            changes.append(_SensorChange(
                np.array(cols), _effect_rotation(e).T,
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


def accelerometer_triads(catalog: ChannelCatalog | None = None) -> tuple[str, ...]:
    """Locations (channel name without the axis letter) of the catalog's triaxial
    accelerometers: acceleration channels ``<loc>X``, ``<loc>Y``, ``<loc>Z`` all present."""
    from coach_rig_ros.channels import load_catalog

    cat = catalog or load_catalog()
    acc = {c.name for c in cat.channels if c.quantity == "acceleration"}
    locs = dict.fromkeys(n[:-1] for n in sorted(acc) if n[-1] in "XYZ")
    return tuple(loc for loc in locs if all(loc + ax in acc for ax in "XYZ"))


def suspect_triads(picture: DiscrepancyPicture, catalog: ChannelCatalog | None = None
                   ) -> tuple[str, ...]:
    """Triads with a channel among the picture's worst channels that is an **outlier** among
    the accelerations of that band, in worst-channel order.

    A rotated accelerometer changes its own three channels and nothing else, so its signature
    is one channel far off while the accelerations around it are not -- unlike a model error
    that moves every acceleration of a band together (the worst channels are then merely the
    extremes of a broad finding). A worst channel :math:`c` in band :math:`b` is an outlier
    when its :math:`\\rho_{cb}` is beyond the picture's threshold and differs from the median
    :math:`m_b` of the other triads' accelerations in that band by more than
    :math:`\\max(\\ln t, z\\,s_b)`, :math:`s_b = 1.4826\\,\\mathrm{MAD}` (robust std),
    :math:`z` = :data:`SUSPECT_Z`.
    """
    triads = set(accelerometer_triads(catalog))
    lim = math.log(picture.threshold)
    rho = np.asarray(picture.log_ratio, dtype=np.float64)
    rows = [(i, n[:-1]) for i, n in enumerate(picture.channels) if n[:-1] in triads]
    out: list[str] = []
    for w in picture.worst:
        loc = w.name[:-1]
        if loc not in triads or not abs(w.log_ratio) > lim:
            continue
        b = picture.bands.index(w.band)
        others = np.array([rho[i, b] for i, t in rows if t != loc])
        others = others[np.isfinite(others)]
        if others.size == 0:
            continue
        med = float(np.median(others))
        scale = 1.4826 * float(np.median(np.abs(others - med)))
        if abs(w.log_ratio - med) > max(lim, SUSPECT_Z * scale):
            out.append(loc)
    return tuple(dict.fromkeys(out))


class Sensor(base.Family):
    name = "sensor"
    order = 80
    level = "sensor"
    summary = ("accelerometer orientation/placement: the triaxial accelerometer at 'location' "
               "is rotated by (rx, ry, rz) (x-y-z rotation sequence, reading R^T a) and "
               "displaced by (dx, dy, dz) on the body (a + alpha x d, small rotations)")
    shows_on = "only the three channels of that accelerometer"
    params = (base.EffectParam("location", "-", "ACDOV", "accelerometer (channel name without axis "
                               "letter)", kind="str"),
              base.EffectParam("rx", "deg", 15.0, "rotation about x"),
              base.EffectParam("ry", "deg", 0.0, "rotation about y"),
              base.EffectParam("rz", "deg", 0.0, "rotation about z"),
              base.EffectParam("dx", "m", 0.0, "displacement x"),
              base.EffectParam("dy", "m", 0.0, "displacement y"),
              base.EffectParam("dz", "m", 0.0, "displacement z"))

    def output_only(self, effect: base.Effect) -> bool:
        return all(float(effect[k]) == 0.0 for k in ("dx", "dy", "dz"))

    def sensors(self, base: Any, body: FlexBody, effects: Sequence[base.Effect],
                gravity: float) -> Any:
        return SensorEffects(base, body, effects, gravity) if effects else base

    def apply_to_outputs(self, history: Any, effects: Sequence[base.Effect]) -> Any:
        return rotate_triads(history, effects)

    def extensions(self, ctx: base.ExtensionContext) -> tuple[base.Extension, ...]:
        triads = accelerometer_triads()
        bad = [loc for loc in ctx.sensor_locations if loc not in triads]
        if bad:
            raise base.EffectError(f"diagnosis: no triaxial accelerometer {bad}; triads: "
                                   f"{', '.join(triads)}")
        a = SENSOR_ANGLE_DEG
        return tuple(base.Extension(f"sensor:{loc}", self.name,
                                    tuple(Factor(r, -a, a) for r in ("rx", "ry", "rz")),
                                    (0.0, 0.0, 0.0),
                                    fixed=(("location", loc), ("dx", 0.0), ("dy", 0.0),
                                      ("dz", 0.0))) for loc in ctx.sensor_locations)

    def plausible(self, evidence: base.Evidence) -> bool:
        return bool(evidence.suspect_triads)

    def plausible_without_findings(self, evidence: base.Evidence) -> bool:
        return bool(evidence.suspect_triads)


FAMILY = Sensor()
