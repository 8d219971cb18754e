"""The vehicle configuration (``config/vehicle.yaml``) and the default coach's parts.

:class:`VehicleConfig` holds the suspensions, the powertrain, the rig rods (:class:`RigConfig`)
and the static axle-load targets (:class:`TargetsConfig`); :func:`load_vehicle_config` reads and
validates it. :func:`coach_subsystem` builds the default coach's rigid parts and elements;
:func:`required_body_mass_properties` gives the body mass and CoG the structure model must be
tuned to so that statics (:mod:`.statics`) meets the axle-load targets.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from coach_rig_ros import config as cfgmod
from coach_rig_ros.channels import config_dir
from coach_rig_ros.vehicle.powertrain import PowertrainConfig, build_powertrain
from coach_rig_ros.vehicle.suspension import (
    FrontSuspensionConfig,
    RearAxleConfig,
    build_front_suspension,
    build_rear_axle,
)
from coach_rig_ros.vehicle.topology import Subsystem

DEFAULT_CONFIG = config_dir() / "vehicle.yaml"
AXES = ("x", "y", "z")


class VehicleConfigError(cfgmod.ConfigError):
    """Invalid vehicle configuration (the message names the file and the dotted key)."""


@dataclass(frozen=True)
class RigConfig:
    """Actuator rods at the spindles: stiffness [N/m] and damping [N s/m] per rod; ``inputs``
    lists the driven spindle directions ``<wheel>_<axis>`` (wheels FL, FR, RL, RR; axes x, y, z);
    directions not listed are free (no rod)."""

    rod_stiffness: float = 1.0e8
    rod_damping: float = 2.0e4
    inputs: tuple[str, ...] = tuple(f"{w}_{a}" for w in ("FL", "FR", "RL", "RR") for a in AXES)


@dataclass(frozen=True)
class TargetsConfig:
    """Static axle loads [kg] (front, rear) and the relative tolerance of the check."""

    front_axle_load: float
    rear_axle_load: float
    tolerance: float = 0.005


@dataclass(frozen=True)
class VehicleConfig:
    """Complete multibody configuration (``config/vehicle.yaml``)."""

    gravity: float
    body_damping_ratio: float
    front: FrontSuspensionConfig
    rear: RearAxleConfig
    powertrain: PowertrainConfig
    rig: RigConfig
    targets: TargetsConfig


def load_vehicle_config(path: str | Path | None = None,
                        overrides: dict[str, Any] | None = None) -> VehicleConfig:
    """Read and validate the vehicle config (default ``config/vehicle.yaml``); ``overrides`` is a
    nested dict merged over the file contents before validation."""
    p = Path(path) if path is not None else DEFAULT_CONFIG
    try:
        data = cfgmod.load_yaml(p)
    except cfgmod.ConfigError as exc:
        raise VehicleConfigError(str(exc)) from None
    if not isinstance(data, dict):
        raise VehicleConfigError(f"{p}: top level must be a mapping")

    def merge(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
        out = dict(a)
        for k, v in b.items():
            out[k] = merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k),
                                                                            dict) else v
        return out

    if overrides:
        data = merge(data, overrides)
    return cfgmod.build(VehicleConfig, data, source=str(p), error=VehicleConfigError)


@dataclass(frozen=True)
class BodyMassTarget:
    """Body (FlexBody) mass [kg] and CoG x [m] that give the configured axle loads with the
    configured multibody masses, and the multibody mass [kg] and its CoG [m]."""

    body_mass: float
    body_cog_x: float
    parts_mass: float
    parts_cog: np.ndarray


def required_body_mass_properties(cfg: VehicleConfig) -> BodyMassTarget:
    """Statics: total mass = front + rear axle load, moment about the front axle (x = 0)
    = rear load x wheelbase; subtract the rigid parts (coordinate with the structure model)."""
    parts = coach_subsystem(cfg).parts
    m_p = float(sum(p.mass for p in parts))
    c_p = sum((p.mass * np.asarray(p.cog, dtype=np.float64) for p in parts), np.zeros(3)) / m_p
    x_rear = cfg.rear.wheel_centre[0]
    total = cfg.targets.front_axle_load + cfg.targets.rear_axle_load
    moment = cfg.targets.rear_axle_load * x_rear
    m_b = total - m_p
    return BodyMassTarget(m_b, (moment - m_p * c_p[0]) / m_b, m_p, c_p)


def coach_subsystem(cfg: VehicleConfig) -> Subsystem:
    """Front suspension + rear axle + powertrain of the default coach."""
    return (build_front_suspension(cfg.front) + build_rear_axle(cfg.rear)
            + build_powertrain(cfg.powertrain))
