r"""Sensor outputs of the simulator from channel definitions (the channel catalog).

Every channel of the list is computed from the recorded states of a block
(:class:`~coach_rig_ros.vehicle.integrator.RawBlock`), recorded in the measurement or not.
Quantities, units and sign conventions (``sign`` multiplies the value along ``+direction``):

``acceleration`` [g or m/s²]
    Dynamic part at a body point, :math:`a = d\cdot\Phi_p \ddot q / g`. Gravity-free
    convention: a measured accelerometer reading minus the static 1 g, which for an
    accelerometer that keeps its static orientation is the inertial acceleration (0 g at rest).
    With ``tilt=True`` the first-order gravity component of the rotation θ of the point
    relative to the static state is added, as a body-fixed accelerometer senses it:
    :math:`(a_x - g\theta_y,\ a_y + g\theta_x,\ a_z)` (specific force :math:`R^T(a - g)`
    linearised, static 1 g removed). The point is the body point named like the channel (or its
    name without the axis letter), else the body point nearest to ``location`` (≤ 0.5 m).
``stroke`` [mm or m]
    Damper stroke, + rebound (extension), relative to the static equilibrium (transducers
    zeroed on the vehicle at rest): :math:`(s - s_{static})` of the damper row ``element``
    (catalog: the damper's body attachment name, e.g. ``FS_R_damper``).
``force`` [N or kN]
    Spindle force on the wheel (the force the rig rod or the tyre applies at the wheel centre,
    like a wheel force transducer; includes the static wheel load, transducers being zeroed
    with the wheel unloaded), in wheel-fixed axes for ``frame='wheel'``: rotated by the steer
    angle δ (rotation of the wheel carrier about z),
    :math:`F_{x,w} = F_x\cos\delta + F_y\sin\delta`, :math:`F_{y,w} = -F_x\sin\delta +
    F_y\cos\delta` (camber and the small tilt of the axle are neglected).
``strain`` [µm/m or m/m]
    Axial fibre strain at the gauge relative to the static state (bridges zeroed at rest):
    :math:`\Psi_g (q - q_{static})`.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.vehicle.assembly import AXES, Assembly, StaticSolution
from coach_rig_ros.vehicle.force_elements import KIND_DAMPER
from coach_rig_ros.vehicle.integrator import rowwise_affine

UNIT_SCALE: dict[str, dict[str, float]] = {
    "acceleration": {"g": 1.0, "m/s^2": 1.0},   # "g": divided by the assembly's gravity
    "stroke": {"mm": 1e3, "m": 1.0},
    "force": {"N": 1.0, "kN": 1e-3},
    "strain": {"um/m": 1e6, "µm/m": 1e6, "m/m": 1.0},
}
MAX_SNAP = 0.5


class SensorError(CoachRigError):
    """A channel that cannot be computed (message names the channel)."""


@dataclass(frozen=True)
class ChannelSpec:
    """One output channel (same fields as a catalog :class:`~coach_rig_ros.channels.Channel`).

    Attributes:
        name, quantity (acceleration | stroke | force | strain), unit, direction (x | y | z),
        sign (±1), location [m] (body point search), element (damper row for strokes),
        frame (body | wheel), wheel (FL | FR | RL | RR for forces).
    """

    name: str
    quantity: str
    unit: str
    direction: str = "z"
    sign: float = 1.0
    location: tuple[float, float, float] | None = None
    element: str = ""
    frame: str = "body"
    wheel: str = ""

    def __post_init__(self) -> None:
        if self.quantity not in UNIT_SCALE:
            raise SensorError(f"channel {self.name}: unknown quantity {self.quantity!r}")
        if self.unit not in UNIT_SCALE[self.quantity]:
            raise SensorError(f"channel {self.name}: unit {self.unit!r} does not fit "
                              f"{self.quantity} (allowed {sorted(UNIT_SCALE[self.quantity])})")
        if self.direction not in AXES:
            raise SensorError(f"channel {self.name}: direction must be x, y or z")
        if self.frame not in ("body", "wheel"):
            raise SensorError(f"channel {self.name}: frame must be 'body' or 'wheel'")


_SPEC_FIELDS = ("name", "quantity", "unit", "direction", "sign", "location", "element", "frame",
                "wheel")


def channel_specs(channels: Iterable[Any]) -> tuple[ChannelSpec, ...]:
    """Channel specs from catalog channels (objects with the ChannelSpec attributes), plain
    dicts (unknown keys other than ``recorded``/``description`` rejected) or ChannelSpecs."""
    out: list[ChannelSpec] = []
    for c in channels:
        if isinstance(c, ChannelSpec):
            out.append(c)
            continue
        if isinstance(c, dict):
            extra = set(c) - set(_SPEC_FIELDS) - {"recorded", "description"}
            if extra:
                raise SensorError(f"channel {c.get('name', '?')}: unknown keys {sorted(extra)}")
            d = {k: c[k] for k in _SPEC_FIELDS if k in c}
        else:
            d = {k: getattr(c, k) for k in _SPEC_FIELDS if hasattr(c, k)}
        if d.get("location") is not None:
            d["location"] = tuple(float(x) for x in d["location"])
        out.append(ChannelSpec(**d))
    names = [s.name for s in out]
    if len(set(names)) != len(names):
        raise SensorError(f"duplicate channels {sorted({n for n in names if names.count(n) > 1})}")
    return tuple(out)


class SensorSet:
    """Linear output operators for a list of channels on an assembly (module docstring).

    ``evaluate(raw)`` returns (samples x channels) in channel units, in the order of
    ``names``; ``units`` gives the units.
    """

    def __init__(self, static: StaticSolution, channels: Iterable[Any],
                 tilt: bool = False) -> None:
        self.specs = channel_specs(channels)
        self.static = static
        a: Assembly = static.assembly
        self.assembly = a
        self.tilt = tilt
        g = a.gravity
        n = a.n_dof
        body = a.body
        nc = len(self.specs)
        self.Ca = np.zeros((nc, n))          # × z̈
        self.Cx = np.zeros((nc, n))          # × (z − z_static)
        self.Cs = np.zeros((nc, a.n_rows))   # × (s − s_static)
        # (column, wheel index, axis, wheel-fixed frame, factor)
        self.force_ch: list[tuple[int, int, int, int, float]] = []
        wheels = [w.name for w in a.wheels]
        self._steer = np.array([a.part_dofs(w.part).start + 5 if w.steered else -1
                                for w in a.wheels], dtype=np.int64)
        for c, sp in enumerate(self.specs):
            ax = AXES.index(sp.direction)
            scale = UNIT_SCALE[sp.quantity][sp.unit]
            if sp.quantity == "acceleration":
                ip = self._point(sp)
                phi = body.point_modes[ip]
                f = sp.sign / g if sp.unit == "g" else sp.sign
                self.Ca[c, :a.n_q] = f * phi[ax]
                if tilt and ax < 2:
                    # x: −g θ_y ; y: +g θ_x
                    rot = phi[4] if ax == 0 else phi[3]
                    self.Cx[c, :a.n_q] = f * g * (-rot if ax == 0 else rot)
            elif sp.quantity == "stroke":
                r = self._damper_row(sp)
                self.Cs[c, r] = sp.sign * scale
            elif sp.quantity == "strain":
                if sp.name not in body.gauge_names:
                    raise SensorError(f"channel {sp.name}: flex body has no strain gauge of that "
                                      f"name (gauges {list(body.gauge_names)})")
                gi = body.gauge_names.index(sp.name)
                self.Cx[c, :a.n_q] = sp.sign * scale * body.gauge_strain_modes[gi]
            else:
                if sp.wheel not in wheels:
                    raise SensorError(f"channel {sp.name}: unknown wheel {sp.wheel!r} "
                                      f"(wheels {wheels})")
                self.force_ch.append((c, wheels.index(sp.wheel), ax,
                                      1 if sp.frame == "wheel" else 0, sp.sign * scale))
        fc = np.array(self.force_ch, dtype=float).reshape(-1, 5)
        self._force_index = (fc[:, 0].astype(np.int64), fc[:, 1].astype(np.int64),
                             fc[:, 2].astype(np.int64), fc[:, 3] > 0, fc[:, 4])
        self._prepare()

    def _prepare(self) -> None:
        """Non-zero blocks of the output operators with their static offsets."""
        st = self.static
        self._blocks: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]] = []
        for which, (C, ref) in enumerate(((self.Ca, None), (self.Cx, st.z),
                                          (self.Cs, st.strokes))):
            rows = np.flatnonzero(np.any(C != 0.0, axis=1))
            if rows.size:
                cols = np.flatnonzero(np.any(C[rows] != 0.0, axis=0))
                Cr = np.ascontiguousarray(C[np.ix_(rows, cols)])
                off = np.zeros(rows.size) if ref is None else -(Cr @ ref[cols])
                self._blocks.append((Cr, rows, cols, off, which))

    def with_zero_rates(self, dofs: np.ndarray) -> SensorSet:
        """A copy for a simulator whose state dofs ``dofs`` have identically zero rates (its
        quasi-static modes): their acceleration columns drop out of the output products (same
        values, less work). The original is unchanged."""
        out = copy.copy(self)
        out.Ca = self.Ca.copy()
        out.Ca[:, np.asarray(dofs, dtype=np.int64)] = 0.0
        out._prepare()
        return out

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.specs)

    @property
    def units(self) -> tuple[str, ...]:
        return tuple(s.unit for s in self.specs)

    def _point(self, sp: ChannelSpec) -> int:
        body = self.assembly.body
        for cand in (sp.name, sp.name[:-1]):
            if cand in body.point_names:
                return body.point_index(cand)
        if sp.location is None:
            raise SensorError(f"channel {sp.name}: no body point of that name and no location")
        d = np.linalg.norm(np.asarray(body.point_xyz) - np.asarray(sp.location), axis=1)
        ip = int(np.argmin(d))
        if d[ip] > MAX_SNAP:
            raise SensorError(f"channel {sp.name}: nearest body point {body.point_names[ip]} is "
                              f"{d[ip]:.2f} m from {sp.location} (> {MAX_SNAP} m)")
        return ip

    def _damper_row(self, sp: ChannelSpec) -> int:
        a = self.assembly
        name = sp.element or sp.name
        try:
            r = a.row_index(name)
        except CoachRigError:
            raise SensorError(f"channel {sp.name}: no damper element {name!r} in the assembly"
                              ) from None
        if a.laws.kind[r] != KIND_DAMPER:
            raise SensorError(f"channel {sp.name}: element {name!r} is not a damper")
        return r

    def wheel_forces(self, forces: np.ndarray) -> np.ndarray:
        """(samples, n_wheels, 3) force on each spindle [N], vehicle axes, from the rod forces
        (−F_rod along its axis; directions without a rod are 0)."""
        a = self.assembly
        out = np.zeros((forces.shape[0], len(a.wheels), 3))
        wheels = [w.name for w in a.wheels]
        for r in np.flatnonzero(a.input_index >= 0):
            w, _, ax = a.input_names[a.input_index[r]].partition("_")
            out[:, wheels.index(w), AXES.index(ax)] -= forces[:, r]
        return out

    def evaluate(self, raw: Any, wheel_forces: np.ndarray | None = None) -> np.ndarray:
        """Outputs (samples x channels) of a recorded block (``raw.wheel_forces`` or the rod
        forces give the spindle forces)."""
        ns = raw.z.shape[0]
        y = np.zeros((ns, len(self.specs)))
        for Cr, rows, cols, off, which in self._blocks:
            data = (raw.zdd, raw.z, raw.s)[which]
            part = np.empty((ns, rows.size))
            # row by row: a sample's output does not depend on the block size
            rowwise_affine(np.ascontiguousarray(data[:, cols]), Cr, off, np.ones(rows.size),
                           part)
            y[:, rows] += part
        if self.force_ch:
            wf = wheel_forces if wheel_forces is not None else getattr(raw, "wheel_forces",
                                                                       None)
            if wf is None:
                wf = self.wheel_forces(raw.forces)
            steered = self._steer >= 0
            dl = np.zeros((ns, wf.shape[1]))
            dl[:, steered] = raw.z[:, self._steer[steered]]
            cs, sn = np.cos(dl), np.sin(dl)
            fx, fy = wf[:, :, 0], wf[:, :, 1]
            wheel = np.stack([fx * cs + fy * sn, -fx * sn + fy * cs, wf[:, :, 2]], axis=2)
            cols, wi, ax, frame, fac = self._force_index
            vals = np.where(frame[None, :], wheel[:, wi, ax], wf[:, wi, ax])
            y[:, cols] = fac[None, :] * vals
        return y
