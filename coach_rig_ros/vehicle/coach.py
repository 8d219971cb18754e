"""The default coach, ready to run: flex body + vehicle config + damping law + channels.

One call for the simulator node and the offline CLI, so both build the identical model::

    sim = coach_simulator(body, damping="adams_default")
    y = sim.step_block(spindle_motion)          # (samples x channels), sim.sensors.names

Steps: :func:`~coach_rig_ros.vehicle.assembly.build_coach` (suspensions, axle, powertrain, rig
rods) with modal damping ratios from the structure package's damping law, static equilibrium
with air-spring levelling (:func:`~coach_rig_ros.vehicle.assembly.static_equilibrium`),
sensors from the channel catalog (:class:`~coach_rig_ros.vehicle.sensors.SensorSet`) and the
HHT-α :class:`~coach_rig_ros.vehicle.integrator.Simulator`.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from coach_rig_ros.structure.flexbody import FlexBody
from coach_rig_ros.vehicle.assembly import (
    VehicleConfig,
    build_coach,
    load_vehicle_config,
    static_equilibrium,
)
from coach_rig_ros.vehicle.integrator import IntegratorConfig, Simulator
from coach_rig_ros.vehicle.sensors import SensorSet


def modal_damping(body: FlexBody, damping: Any) -> np.ndarray | float | None:
    """Damping ratios per body mode: ``None`` (config default), a number, an array (n_q,), or
    a damping law of :mod:`coach_rig_ros.structure.damping` (preset name or mapping)."""
    if damping is None or isinstance(damping, int | float):
        return damping
    if isinstance(damping, np.ndarray | list | tuple):
        return np.asarray(damping, dtype=float)
    from coach_rig_ros.structure.damping import modal_damping_ratios

    return modal_damping_ratios(np.asarray(body.frequencies_hz), damping, body.n_rigid)


def coach_simulator(body: FlexBody, vehicle: VehicleConfig | str | Path | None = None,
                    damping: Any = None, channels: Iterable[Any] | None = None,
                    integrator: IntegratorConfig | None = None, mode: str = "rig",
                    tilt: bool = False, check_axle_loads: bool = False) -> Simulator:
    """Assembled, levelled coach simulator (module docstring).

    Args:
        body: the flexible body (structure package or synthetic).
        vehicle: vehicle config object or YAML path (default ``config/vehicle.yaml``).
        damping: body modal damping (see :func:`modal_damping`).
        channels: channel specs (default: every channel of the catalog).
        integrator: integration settings (default :class:`IntegratorConfig`).
        mode: ``'rig'`` (spindle motion through actuator rods) or ``'road'`` (tyre hook).
        tilt: accelerometers sense the gravity component of their rotation.
        check_axle_loads: raise if the static axle loads miss the configured targets.
    """
    cfg = vehicle if isinstance(vehicle, VehicleConfig) else load_vehicle_config(vehicle)
    assembly = build_coach(body, cfg, modal_damping(body, damping))
    static = static_equilibrium(assembly)
    if check_axle_loads:
        static.check(cfg.targets)
    if channels is None:
        from coach_rig_ros.channels import load_catalog

        channels = load_catalog().channels
    sensors = SensorSet(static, channels, tilt=tilt)
    return Simulator(assembly, integrator, sensors=sensors, static=static, mode=mode)
