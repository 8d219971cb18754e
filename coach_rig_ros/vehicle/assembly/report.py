"""The vehicle part of ``coach-rig model info``: static and modal summary of the assembly.

:func:`vehicle_summary` prints the static solution (:mod:`.statics`: mass, CoG, axle loads
against the targets, levelled air-spring pressures, wheel loads) and the system modes
(:mod:`.modes`: sprung-mass bounce, pitch, roll; powertrain-dominated modes).
"""

from __future__ import annotations

from coach_rig_ros.vehicle.assembly.config import TargetsConfig
from coach_rig_ros.vehicle.assembly.modes import system_modes
from coach_rig_ros.vehicle.assembly.statics import StaticSolution


def vehicle_summary(st: StaticSolution, targets: TargetsConfig | None = None) -> str:
    """Human-readable static and modal summary (``coach-rig model info``, vehicle part)."""
    a = st.assembly
    lines = [f"vehicle mass {st.total_mass:9.1f} kg   CoG ({st.cog[0]:.3f}, {st.cog[1]:.3f}, "
             f"{st.cog[2]:.3f}) m   body {a.body.mass:.1f} kg + parts "
             f"{sum(p.mass for p in a.parts):.1f} kg",
             f"axle loads front {st.axle_loads[0]:8.1f} kg   rear {st.axle_loads[1]:8.1f} kg"]
    if targets is not None:
        ef, er = st.axle_load_errors(targets)
        lines[-1] += (f"   (targets {targets.front_axle_load:.1f} / {targets.rear_axle_load:.1f}"
                      f" kg: {100 * ef:+.2f} / {100 * er:+.2f} %)")
    lines.append("levelled air-spring pressures: " + ", ".join(
        f"{c} {p / 1e5:.2f} bar" for c, p in st.pressures))
    for w, f in st.wheel_loads:
        lines.append(f"  wheel {w}: Fx {f[0]:9.1f}  Fy {f[1]:9.1f}  Fz {f[2]:9.1f} N")
    modes = system_modes(st)
    for g, label in (("body_z", "bounce"), ("body_pitch", "pitch"), ("body_roll", "roll")):
        i = modes.dominant(g)
        lines.append(f"sprung-mass {label:6s} {modes.frequencies_hz[i]:6.2f} Hz "
                     f"({100 * modes.energy[i, modes.groups.index(g)]:.0f} % of its energy)")
    pt = modes.energy[:, modes.groups.index("powertrain")] > 0.5
    lines.append("powertrain-dominated modes: " + ", ".join(
        f"{f:.2f}" for f in modes.frequencies_hz[pt]) + " Hz")
    return "\n".join(lines)
