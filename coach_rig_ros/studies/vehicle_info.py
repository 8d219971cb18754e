r"""The vehicle part of ``coach-rig model info``: the assembled coach on the rig and on its tyres.

Two linearisations of the same levelled coach (:func:`~coach_rig_ros.simulation.build_simulator`)
about its static state:

* **on the rig** -- the spindles held by the actuator rods (``config/vehicle.yaml`` ``rig``):
  :func:`~coach_rig_ros.vehicle.assembly.vehicle_summary` (total mass, CoG, axle loads against
  the targets, levelled air-spring pressures, wheel loads, sprung-mass bounce / pitch / roll and
  the powertrain-dominated modes of the undamped system);
* **free on its tyres** at a driving speed (the default track's unless given): the complex modes
  of :func:`~coach_rig_ros.vehicle.linearised.proving_ground_state_space` (tyre radial and slip
  stiffnesses, wheel spin), each named by the group that holds the largest share of its kinetic
  energy (:func:`~coach_rig_ros.vehicle.assembly.modal_energy`): the body's rigid-body modes
  (bounce, pitch, roll, lateral, yaw), and the modes each unsprung part (wheel hop, axle
  tramp, steering) and the powertrain dominate, with frequency :math:`|\mu|/2\pi` and
  damping ratio :math:`-\mathrm{Re}\,\mu/|\mu|`.

The two differ as a test engineer expects: on its tyres the body's bounce and pitch sit lower
(the tyres in series with the suspension) and the wheels hop on the tyre stiffness, which on the
rig is replaced by the far stiffer rods.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from coach_rig_ros.simulation import ModelSpec, build_simulator

RIGID_BODY = (("body_z", "bounce"), ("body_pitch", "pitch"), ("body_roll", "roll"),
              ("body_y", "lateral"), ("body_yaw", "yaw"))
"""The body's rigid-body groups and their names, in the order printed."""
RIGID_BAND_HZ = (0.2, 5.0)
"""Where a body rigid-body mode is looked for [Hz] (below: the rolling coach's drift)."""
PART_BAND_HZ = (0.2, 25.0)
"""Where the parts' modes are looked for [Hz]."""
DOMINANT_SHARE = 0.5
"""A part's mode: one whose kinetic energy is more than this share in the part."""


@dataclass(frozen=True)
class FreeMode:
    """One mode of the coach on its tyres: what it is, frequency [Hz], damping ratio, and the
    share of its kinetic energy in its group."""

    name: str
    frequency_hz: float
    damping: float
    share: float


def free_modes(spec: ModelSpec, speed_kmh: float) -> list[FreeMode]:
    """The named modes of the coach of ``spec`` on its tyres at ``speed_kmh`` (module
    docstring): the body's rigid-body modes (the largest share of each group in
    :data:`RIGID_BAND_HZ`), then each unsprung part's and the powertrain's own modes (share above
    :data:`DOMINANT_SHARE`), by ascending frequency within each part."""
    from coach_rig_ros.vehicle.assembly import modal_energy
    from coach_rig_ros.vehicle.linearised import proving_ground_state_space

    sim = build_simulator(spec, "road")
    model = proving_ground_state_space(sim, speed_kmh)
    mu, psi = scipy.linalg.eig(model.A)
    f = np.abs(mu) / (2.0 * np.pi)
    idx = np.nonzero((mu.imag > 0) & (f >= PART_BAND_HZ[0]) & (f <= PART_BAND_HZ[1]))[0]
    idx = idx[np.argsort(f[idx])]
    energy, groups = modal_energy(sim.static.assembly, psi[:model.n_dof, idx])
    zeta = -mu.real[idx] / np.abs(mu[idx])

    def best(group: str, band: tuple[float, float], name: str) -> FreeMode | None:
        g = groups.index(group)
        inside = (f[idx] >= band[0]) & (f[idx] <= band[1])
        if not inside.any():
            return None
        k = int(np.argmax(np.where(inside, energy[:, g], -1.0)))
        return FreeMode(name, float(f[idx][k]), float(zeta[k]), float(energy[k, g]))

    out = [m for g, name in RIGID_BODY if g in groups
           and (m := best(g, RIGID_BAND_HZ, f"body {name}")) is not None]
    for g, group in enumerate(groups):  # each part's own modes: where it holds most energy
        if not group.startswith("body_"):
            out += [FreeMode(group, float(f[idx][k]), float(zeta[k]), float(energy[k, g]))
                    for k in np.nonzero(energy[:, g] > DOMINANT_SHARE)[0]]
    return out


def vehicle_info_text(spec: ModelSpec, speed_kmh: float | None = None) -> str:
    """The vehicle part of ``coach-rig model info`` (module docstring); ``speed_kmh`` defaults
    to the default track's driving speed."""
    from coach_rig_ros.vehicle.assembly import load_vehicle_config, vehicle_summary
    from coach_rig_ros.vehicle.road import load_tracks

    speed = load_tracks().get().speed_kmh if speed_kmh is None else speed_kmh
    rig = build_simulator(spec, "rig")
    lines = ["vehicle on the rig (spindles held by the actuator rods; modes undamped):",
             *("  " + ln for ln in vehicle_summary(
                 rig.static, load_vehicle_config(spec.vehicle_config).targets).splitlines()),
             f"vehicle free on its tyres at {speed:g} km/h (linearised; frequency, damping "
             "ratio, energy share):"]
    lines += [f"  {m.name:24s} {m.frequency_hz:6.2f} Hz  {100 * m.damping:5.1f} %  "
              f"{100 * m.share:3.0f} %" for m in free_modes(spec, speed)]
    return "\n".join(lines)
