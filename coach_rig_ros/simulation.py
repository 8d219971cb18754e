"""The coach simulator as a job: build the model from a spec, run spindle motion through it.

Shared by ``coach-rig simulate`` (offline), the simulator node and the iteration's vehicle
plant, so all three build the identical model and give identical numbers:

* :func:`build_simulator`: body-in-white FE -> Craig-Bampton flex body (cached on disk) ->
  assembled, levelled coach (:func:`coach_rig_ros.vehicle.coach.coach_simulator`) with every
  catalog channel as a sensor.
* :func:`rig_to_spindle`: rig actuator channels (``FL_Z``, ``FR_Y``, ...) -> the simulator's
  spindle inputs (``FL_z``, ``FR_y``, ...): displacements [m], and in pairwise control the
  force commands [N] of the force-holding actuators; unknown or missing channels are named.
* :func:`configure_force_control`: puts the simulator's force actuators
  (:class:`~coach_rig_ros.rig.chain.ForceActuators`: force servo and limit report of the
  force-holding actuators, acting inside the integration) on the channels of a rig stream
  that are in ``N``; displacement-only streams remove them again.
* :func:`drive_rig`: a rig drive (actuator commands) through the actuator chain (limits +
  servo, :class:`~coach_rig_ros.rig.chain.ActuatorChain`) and the coach -- the iteration's
  vehicle plant, on a whole record: what a physical rig plays into the coach.
* :func:`simulate`: block by block (the integrator is block-size invariant), returning the
  sensor channels in catalog units. A blow-up (NaN/Inf, Newton non-convergence beyond the
  tolerated share, runaway energy: the integrator's divergence guard) raises
  :class:`SimulationDivergence` naming the input, block, sample and dof / row / channel; nothing
  is returned, so nothing is written.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING, Any

import numpy as np

from coach_rig_ros.channels import ChannelCatalog, load_catalog
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.structure.flexbody import FlexBody
from coach_rig_ros.timehistory import TimeHistory
from coach_rig_ros.vehicle.integrator import SimulationDivergence, Simulator

if TYPE_CHECKING:
    from coach_rig_ros.rig.control import ControlMode
    from coach_rig_ros.rig.layout import RigLayout
    from coach_rig_ros.rig.limits import LimitReport

__all__ = ["ModelSpec", "SimulationDivergence", "SimulationError", "build_flexbody",
           "build_simulator", "configure_force_control", "drive_rig", "play_on_rig",
           "rig_to_spindle", "simulate"]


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
        rig_inputs: driven spindle directions (actuator rods, e.g. ``FL_y``) instead of the
            vehicle config's ``rig.inputs`` (None); :func:`rig_inputs_for` gives them for a rig
            layout (the 11-channel rig drives ``FL_y`` too).
    """

    body_config: str | None = None
    element_length: float | None = None
    cb_modes: int = 170
    damping: str | float = "adams_default"
    vehicle_config: str | None = None
    cache_dir: str | None = None
    rig_inputs: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if self.rig_inputs is not None:  # from JSON: a list
            object.__setattr__(self, "rig_inputs", tuple(self.rig_inputs))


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
        x, y, z = c.location
        pts.setdefault(c.name[:-1], (x, y, z))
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


def build_simulator(spec: ModelSpec, mode: str = "rig") -> Simulator:
    """Assembled, levelled coach simulator with all catalog channels as sensors."""
    import dataclasses

    from coach_rig_ros.vehicle.assembly import load_vehicle_config
    from coach_rig_ros.vehicle.coach import coach_simulator

    vehicle: Any = spec.vehicle_config
    if spec.rig_inputs is not None:
        vehicle = load_vehicle_config(spec.vehicle_config)
        vehicle = dataclasses.replace(vehicle, rig=dataclasses.replace(
            vehicle.rig, inputs=spec.rig_inputs))
    body = build_flexbody(dataclasses.replace(spec, rig_inputs=None))  # one body for any rig
    return coach_simulator(body, vehicle, damping=spec.damping, mode=mode)


def rig_inputs_for(layout_name: str, vehicle_config: str | None = None,
                   ) -> tuple[str, ...] | None:
    """Spindle inputs of the simulator for a rig layout: ``None`` when the vehicle config's
    ``rig.inputs`` already are the layout's directions, else those directions in the vehicle
    order (wheels FL, FR, RL, RR; axes x, y, z)."""
    from coach_rig_ros.rig.layout import load_layout
    from coach_rig_ros.vehicle.assembly import load_vehicle_config

    wanted = {_input_name(n) for n in load_layout(layout_name).names}
    if wanted == set(load_vehicle_config(vehicle_config).rig.inputs):
        return None
    order = [f"{w}_{a}" for w in ("FL", "FR", "RL", "RR") for a in "xyz"]
    return tuple(i for i in order if i in wanted)


def _input_name(channel: str) -> str:
    spindle, _, axis = channel.partition("_")
    return f"{spindle}_{axis.lower()}"


def layout_for(names: tuple[str, ...]) -> RigLayout:
    """The rig layout of ``config/rig.yaml`` whose actuators are exactly ``names``."""
    from coach_rig_ros.rig.layout import load_layout, load_rig_file

    for key in load_rig_file().layouts:
        layout = load_layout(key)
        if set(layout.names) == set(names):
            return layout
    raise SimulationError(f"no rig layout has exactly the actuators {list(names)}")


def configure_force_control(sim: Simulator, names: tuple[str, ...], units: tuple[str, ...],
                            layout: RigLayout | None = None) -> tuple[str, ...]:
    """Match the simulator's force loop to a rig stream (channel ``names`` and ``units``).

    Channels in ``N`` are the force actuators of the layout's ``pairwise`` mode (``layout``
    default: the one with exactly these actuators). Nothing changes (and nothing is reset)
    when the simulator already fits; else it is reset. Returns the force-controlled inputs.
    """
    from coach_rig_ros.rig.chain import ForceActuators

    s = sim  # Simulator
    force = tuple(n for n, u in zip(names, units, strict=True) if u == "N")
    bad = [f"{n} [{u}]" for n, u in zip(names, units, strict=True) if u not in ("m", "N")]
    if bad:
        raise SimulationError(f"rig channels {bad}: the simulator takes displacements [m] and "
                              "(pairwise control) force commands [N]")
    if not force:
        if s.force_inputs:
            s.set_force_control((), None)
        return ()
    lay = layout if layout is not None else layout_for(tuple(names))
    pairs = lay.force_pairs("pairwise")
    expected = tuple(p.force for p in pairs)
    if set(force) != set(expected):
        raise SimulationError(f"force channels {list(force)} [N] are not the force actuators "
                              f"{list(expected)} of layout {lay.name}'s pairwise mode")
    inputs = tuple(_input_name(c) for c in expected)
    if s.force_inputs != inputs:
        fs = float(s.config.sample_rate)
        s.set_force_control(inputs, ForceActuators(lay, "pairwise", fs))
    return inputs


def rig_to_spindle(rig: TimeHistory, input_names: tuple[str, ...],
                   force_inputs: tuple[str, ...] = ()) -> np.ndarray:
    """Rig actuator channels (``<spindle>_<AXIS>``) as the simulator's spindle input matrix
    (samples x ``input_names``, ``<spindle>_<axis>``): displacements [m], force commands [N]
    on the ``force_inputs`` (the simulator's force-controlled inputs)."""
    by_input = {}
    for j, name in enumerate(rig.names):
        inp = _input_name(name)
        unit = "N" if inp in force_inputs else "m"
        if rig.units[j] != unit:
            raise SimulationError(f"{rig.source or 'spindle motion'}: channel {name} in "
                                  f"{rig.units[j]!r}, but the simulator takes it in {unit!r} "
                                  f"(force-controlled inputs: {list(force_inputs) or 'none'}; "
                                  "see configure_force_control)")
        by_input[inp] = j
    missing = [i for i in input_names if i not in by_input]
    extra = [rig.names[j] for i, j in by_input.items() if i not in input_names]
    if missing or extra:
        raise SimulationError(f"{rig.source or 'spindle motion'}: channels do not fit the "
                              f"simulator's spindle inputs {input_names}: missing "
                              f"{missing}, not driven {extra}")
    return rig.data[:, [by_input[i] for i in input_names]]


def simulate(sim: Simulator, spindle: TimeHistory, block_size: int = 128) -> TimeHistory:
    """Run a rig-channel stream through ``sim`` from rest; all sensor channels out.

    Channels in ``N`` (pairwise control) close the simulator's force loop on those actuators
    (:func:`configure_force_control`)."""
    s = sim  # Simulator
    fs = float(s.config.sample_rate)
    if abs(spindle.sample_rate - fs) > 1e-9 * fs:
        raise SimulationError(f"{spindle.source or 'spindle motion'}: {spindle.sample_rate:g} Hz "
                              f"but the simulator runs at {fs:g} Hz")
    force = configure_force_control(s, tuple(spindle.names), tuple(spindle.units))
    u = rig_to_spindle(spindle, tuple(s.assembly.input_names), force)
    s.reset()
    try:
        out = [s.step_block(u[i:i + block_size])
               for i in range(0, u.shape[0], block_size)]
    except SimulationDivergence as exc:
        raise SimulationDivergence(f"{spindle.source or 'spindle motion'}: {exc}") from None
    if s.sensors is None:
        raise SimulationError("simulate: the simulator has no sensors (build_simulator makes "
                              "every catalog channel one)")
    names = tuple(s.sensors.names)
    cat = load_catalog()
    units = tuple(cat[n].unit if n in cat else "" for n in names)
    return TimeHistory(names, units, spindle.sample_rate, np.concatenate(out),
                       spindle.start_time_ns, source="simulation")


def drive_rig(sim: Simulator, drive: TimeHistory, block_size: int = 128) -> TimeHistory:
    """Play a rig ``drive`` into the rig-mode coach ``sim``: all sensor channels.

    The drive's channels are a layout's actuators (``config/rig.yaml``; the layout with exactly
    these channels, :func:`layout_for`), in any order: displacement commands [m], and in
    pairwise control the force commands [N] of the force-holding actuators (control mode
    ``pairwise`` when any channel is in N, else ``displacement``). The actuator chain (limits,
    servo) runs from rest, then :func:`simulate` from the static equilibrium -- the
    iteration's vehicle plant (:func:`coach_rig_ros.iteration.plants.vehicle_plant`).
    """
    lay = layout_for(tuple(drive.names))
    mode: ControlMode = "pairwise" if "N" in drive.units else "displacement"
    units = lay.drive_units(mode)
    names = tuple(lay.names)
    got = dict(zip(drive.names, drive.units, strict=True))
    bad = [f"{n} [{got[n]}] (layout {lay.name}, {mode}: {u})"
           for n, u in zip(names, units, strict=True) if got[n] != u]
    if bad:
        raise SimulationError(f"{drive.source or 'rig drive'}: drive units do not fit the "
                              f"layout: {bad}")
    u = drive.data[:, [drive.names.index(n) for n in names]]
    history, _report = play_on_rig(sim, lay, mode, u, drive.sample_rate, block_size,
                                   drive.start_time_ns, drive.source)
    return history


def play_on_rig(sim: Simulator, layout: RigLayout, mode: ControlMode, drive: np.ndarray,
                sample_rate: float, block_size: int = 128, start_time_ns: int = 0,
                source: str = "") -> tuple[TimeHistory, LimitReport]:
    """``drive`` (samples x ``layout``'s channels, in layout order) through the actuator chain
    (limits + servo, from rest) and :func:`simulate`: all sensor channels and the chain's
    :class:`~coach_rig_ros.rig.limits.LimitReport` -- the one rig run that :func:`drive_rig`
    and the iteration's vehicle plant share."""
    from coach_rig_ros.rig.chain import ActuatorChain

    achieved, report = ActuatorChain(layout, mode, sample_rate).actuated(drive)
    units = layout.drive_units(mode)
    spindle = TimeHistory(tuple(layout.names), units, sample_rate, achieved,
                          start_time_ns, source=source)
    return simulate(sim, spindle, block_size), report
