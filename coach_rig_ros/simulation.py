"""The coach simulator as a job: build the model from a spec, run spindle motion through it.

Shared by ``coach-rig simulate`` (offline), the simulator node and the iteration's vehicle
plant, so all three build the identical model and give identical numbers:

* :func:`build_simulator`: body-in-white FE -> Craig-Bampton flex body (cached on disk) ->
  assembled, levelled coach (:func:`coach_rig_ros.vehicle.coach.coach_simulator`) with every
  catalog channel as a sensor.
* :func:`rig_to_spindle`: rig actuator channels (``FL_Z``, ``FR_Y``, ...) -> the simulator's
  spindle inputs (``FL_z``, ``FR_y``, ...) [m]; unknown or missing channels are named.
* :func:`simulate`: block by block (the integrator is block-size invariant), returning the
  sensor channels in catalog units.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from coach_rig_ros.channels import ChannelCatalog, load_catalog
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.structure.flexbody import FlexBody
from coach_rig_ros.timehistory import TimeHistory


class SimulationError(CoachRigError):
    """The model cannot be built or the input does not fit it."""


@dataclass(frozen=True)
class ModelSpec:
    """Which coach to build.

    Attributes:
        body_config: body YAML (None = bundled ``config/body.yaml``).
        element_length: mesh size override [m] (None = config's).
        cb_modes: fixed-interface normal modes of the Craig-Bampton reduction.
        damping: body modal damping law: preset name (``adams_default``, ``thesis_step``,
            ``thesis_nested_if``) or a constant ratio.
        vehicle_config: vehicle YAML (None = bundled ``config/vehicle.yaml``).
        cache_dir: reduction cache (None = user cache dir).
    """

    body_config: str | None = None
    element_length: float | None = None
    cb_modes: int = 170
    damping: str | float = "adams_default"
    vehicle_config: str | None = None
    cache_dir: str | None = None


def parse_damping(text: str | float) -> str | float:
    """A damping argument: a number is a constant modal damping ratio, else a preset name."""
    try:
        return float(text)
    except ValueError:
        return str(text)


def accelerometer_points(catalog: ChannelCatalog | None = None
                         ) -> dict[str, tuple[float, float, float]]:
    """Sensor points of the accelerometers, one per triaxial location (``ACFNH`` for
    ``ACFNHX/Y/Z``), at the catalog location [m]."""
    cat = catalog or load_catalog()
    pts: dict[str, tuple[float, float, float]] = {}
    for c in cat.select("acceleration"):
        pts.setdefault(c.name[:-1], tuple(c.location))
    return pts


@cache
def build_flexbody(spec: ModelSpec) -> FlexBody:
    """Body-in-white -> Craig-Bampton flex body with the accelerometer points (cached)."""
    from coach_rig_ros.structure.bodyinwhite import build_body, load_body_config
    from coach_rig_ros.structure.craig_bampton import CBOptions, flex_body

    overrides = {} if spec.element_length is None else {"element_length": spec.element_length}
    model = build_body(load_body_config(spec.body_config, **overrides))
    return flex_body(model, CBOptions(n_modes=spec.cb_modes),
                     sensor_points=accelerometer_points(), cache_dir=spec.cache_dir)


def build_simulator(spec: ModelSpec, mode: str = "rig") -> object:
    """Assembled, levelled coach simulator with all catalog channels as sensors."""
    from coach_rig_ros.vehicle.coach import coach_simulator

    return coach_simulator(build_flexbody(spec), spec.vehicle_config, damping=spec.damping,
                           mode=mode)


def rig_to_spindle(rig: TimeHistory, input_names: tuple[str, ...]) -> np.ndarray:
    """Rig actuator displacements (``<spindle>_<AXIS>`` [m]) as the simulator's spindle input
    matrix (samples x ``input_names``, ``<spindle>_<axis>``)."""
    by_input = {}
    for j, name in enumerate(rig.names):
        spindle, _, axis = name.partition("_")
        if rig.units[j] != "m":
            raise SimulationError(f"{rig.source or 'spindle motion'}: channel {name} in "
                                  f"{rig.units[j]!r}; the rig-mode simulator takes "
                                  "displacements [m] (pairwise force channels are not "
                                  "supported by the simulator yet)")
        by_input[f"{spindle}_{axis.lower()}"] = j
    missing = [i for i in input_names if i not in by_input]
    extra = [rig.names[j] for i, j in by_input.items() if i not in input_names]
    if missing or extra:
        raise SimulationError(f"{rig.source or 'spindle motion'}: channels do not fit the "
                              f"simulator's spindle inputs {input_names}: missing "
                              f"{missing}, not driven {extra}")
    return rig.data[:, [by_input[i] for i in input_names]]


def simulate(sim: object, spindle: TimeHistory, block_size: int = 128) -> TimeHistory:
    """Run a rig-channel spindle motion through ``sim`` from rest; all sensor channels out."""
    s = sim  # Simulator
    fs = float(s.config.sample_rate)  # type: ignore[attr-defined]
    if abs(spindle.sample_rate - fs) > 1e-9 * fs:
        raise SimulationError(f"{spindle.source or 'spindle motion'}: {spindle.sample_rate:g} Hz "
                              f"but the simulator runs at {fs:g} Hz")
    u = rig_to_spindle(spindle, tuple(s.assembly.input_names))  # type: ignore[attr-defined]
    s.reset()  # type: ignore[attr-defined]
    out = [s.step_block(u[i:i + block_size])  # type: ignore[attr-defined]
           for i in range(0, u.shape[0], block_size)]
    names = tuple(s.sensors.names)  # type: ignore[attr-defined]
    cat = load_catalog()
    units = tuple(cat[n].unit if n in cat else "" for n in names)
    return TimeHistory(names, units, spindle.sample_rate, np.concatenate(out),
                       spindle.start_time_ns, source="simulation")
