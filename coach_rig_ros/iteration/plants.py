"""Plants the iteration can drive offline (the same cores the graph's nodes run).

* ``rig``: the actuator chain alone (limits + servo): responses are the actuated actuator
  displacements [m] (layout channel names). Iterating against it is the servo-compensation
  iteration a lab runs on actuator feedback.
* ``vehicle``: rig + flexible-body coach simulator (responses: sensor channels, catalog
  units), as the rig and simulator nodes chain them in the graph.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.rig.chain import ActuatorChain
from coach_rig_ros.rig.control import ControlMode
from coach_rig_ros.rig.layout import RigLayout
from coach_rig_ros.rig.limits import LimitReport
from coach_rig_ros.timehistory import TimeHistory

if TYPE_CHECKING:
    from coach_rig_ros.vehicle.integrator import Simulator

PlantFunction = Callable[[np.ndarray], np.ndarray]


class PlantError(CoachRigError):
    """Unknown plant or a plant that cannot give the requested responses."""


class ChainPlant:
    """A plant behind the rig's actuator chain: ``plant(drive) -> responses``.

    ``limit_report`` holds the :class:`~coach_rig_ros.rig.limits.LimitReport` of the last run
    (``None`` before the first), so the iteration can report clipped drives
    (:func:`coach_rig_ros.iteration.rpc.identify` warns when the identification noise is
    clipped: clipping is a nonlinearity that biases ``H``).
    """

    def __init__(self, run: Callable[[np.ndarray], tuple[np.ndarray, LimitReport]]) -> None:
        self._run = run
        self.limit_report: LimitReport | None = None

    def __call__(self, drive: np.ndarray) -> np.ndarray:
        y, self.limit_report = self._run(drive)
        return y


def rig_plant(layout: RigLayout, mode: str, sample_rate: float,
              responses: tuple[str, ...]) -> ChainPlant:
    """Actuated displacement of ``responses`` (layout channels) for a drive; actuators start at
    rest for every run, as the rig node does at ``seq`` 0."""
    missing = [r for r in responses if r not in layout.names]
    if missing:
        raise PlantError(f"plant 'rig' has responses {layout.names}; not {missing}")
    cols = [layout.names.index(r) for r in responses]

    def run(drive: np.ndarray) -> tuple[np.ndarray, LimitReport]:
        y, report = ActuatorChain(layout, mode, sample_rate).actuated(drive)  # type: ignore[arg-type]
        return y[:, cols], report

    return ChainPlant(run)


def vehicle_plant(layout: RigLayout, mode: ControlMode, sample_rate: float, sim: Simulator,
                  responses: tuple[str, ...], block_size: int = 128) -> ChainPlant:
    """Sensor channels ``responses`` of the coach for a drive: actuator chain, then the
    simulator from its static equilibrium (both reset per run, as the nodes do at seq 0)."""
    from coach_rig_ros.simulation import play_on_rig

    if sim.sensors is None:
        raise PlantError("plant 'vehicle': the simulator has no sensors")
    names = tuple(sim.sensors.names)
    missing = [r for r in responses if r not in names]
    if missing:
        raise PlantError(f"plant 'vehicle' has no channels {missing}")
    cols = [names.index(r) for r in responses]

    def run(drive: np.ndarray) -> tuple[np.ndarray, LimitReport]:
        out, report = play_on_rig(sim, layout, mode, drive, sample_rate, block_size)
        return out.data[:, cols], report  # type: ignore[return-value]

    return ChainPlant(run)


#: The channels the iteration aims at when none are named, per plant: the vehicle's recorded
#: accelerations (the thesis's 32 iteration targets); the rig alone: its actuator channels.
DEFAULT_TARGETS = {"vehicle": "accelerations", "rig": "actuators"}


def select_targets(measured: TimeHistory, selection: str | Sequence[str], plant: str,
                   layout: RigLayout, where: str = "") -> TimeHistory:
    """The target channels of ``measured`` for an iteration on ``plant`` (``vehicle`` or
    ``rig``): ``selection`` is a catalog selection (comma string or list; vehicle) or actuator
    names (rig); empty: :data:`DEFAULT_TARGETS`. The CLI, the iteration node's parameter and its
    action goals all use this, so an empty selection means the same everywhere.

    Raises :class:`PlantError` naming the channels not in ``measured`` (``where``: its file or
    topic), and the flat ones (constant over the record, or not finite): a flat target cannot
    be reached by adjusting the drive -- it measures nothing the drive moves (e.g. a lateral
    spindle force on a rig without lateral actuators)."""
    if plant not in DEFAULT_TARGETS:
        raise PlantError(f"plant must be one of {sorted(DEFAULT_TARGETS)}, got {plant!r}")
    items = ([s.strip() for s in selection.split(",") if s.strip()]
             if isinstance(selection, str) else [s for s in selection if s.strip()])
    if plant == "rig":
        names = [n for item in items for n in
                 (layout.names if item == DEFAULT_TARGETS["rig"] else (item,))] \
            or list(layout.names)
    else:
        from coach_rig_ros.channels import load_catalog

        names = list(load_catalog().resolve(items or DEFAULT_TARGETS["vehicle"]))
    src = where or measured.source or "the measured run"
    missing = [n for n in names if n not in measured.names]
    if missing:
        raise PlantError(f"{src}: target channels {missing} not in the bag")
    target = measured.select(names)
    data = np.asarray(target.data)
    flat = [n for n, col in zip(target.names, data.T, strict=True)
            if not np.all(np.isfinite(col)) or np.ptp(col) == 0.0]
    if flat:
        raise PlantError(f"{src}: target channel(s) {flat} are flat or not finite over the "
                         f"record: no drive reaches them; leave them out of the targets")
    return target
