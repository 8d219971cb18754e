"""Plants the iteration can drive offline (the same cores the graph's nodes run).

* ``rig``: the actuator chain alone (limits + servo): responses are the actuated actuator
  displacements [m] (layout channel names). Iterating against it is the servo-compensation
  iteration a lab runs on actuator feedback.
* ``vehicle``: rig + flexible-body coach simulator (responses: sensor channels, catalog
  units), as the rig and simulator nodes chain them in the graph.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.rig.chain import ActuatorChain
from coach_rig_ros.rig.layout import RigLayout
from coach_rig_ros.rig.limits import LimitReport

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


def vehicle_plant(layout: RigLayout, mode: str, sample_rate: float, sim: object,
                  responses: tuple[str, ...], block_size: int = 128) -> ChainPlant:
    """Sensor channels ``responses`` of the coach for a drive: actuator chain, then the
    simulator from its static equilibrium (both reset per run, as the nodes do at seq 0)."""
    from coach_rig_ros.simulation import play_on_rig

    names = tuple(sim.sensors.names)  # type: ignore[attr-defined]
    missing = [r for r in responses if r not in names]
    if missing:
        raise PlantError(f"plant 'vehicle' has no channels {missing}")
    cols = [names.index(r) for r in responses]

    def run(drive: np.ndarray) -> tuple[np.ndarray, LimitReport]:
        out, report = play_on_rig(sim, layout, mode, drive, sample_rate, block_size)
        return out.data[:, cols], report  # type: ignore[return-value]

    return ChainPlant(run)
