"""The actuator chain of the rig, block by block: drive -> limits -> servo -> achieved motion.

For every block of drive samples (samples x channels in layout order):

1. displacement channels (all channels in ``displacement`` mode; all but the force partners
   in ``pairwise`` mode) are checked and clipped by the
   :class:`~coach_rig_ros.rig.limits.LimitEnforcer` (violations reported, or
   :class:`~coach_rig_ros.rig.limits.RigLimitError` in strict mode),
2. the limited commands pass through the :class:`~coach_rig_ros.rig.servo.ServoBank`, giving
   the achieved actuator displacements [m] that the vehicle assembly imposes on the spindles
   through the actuator rods;
3. force channels of ``pairwise`` mode are force commands [N]; they are passed on unchanged
   (``force_command``) for the vehicle simulator, whose :class:`ForceActuators` (below) apply
   them at the spindles inside the integration, with servo and limit report of those
   actuators.

Limiter and servo states carry over between blocks, so any block size gives the same result.

:class:`ForceActuators` is the force side of ``pairwise`` mode, run by the vehicle integrator
(:meth:`coach_rig_ros.vehicle.integrator.Simulator.set_force_control`): the force commands [N]
pass each force actuator's servo model (the same transfer function as in displacement, applied
to the force: the force loop of a servo-hydraulic actuator closes at the valve, at the servo's
bandwidth) and act on the spindle along the actuator axis; the resulting stroke (spindle
displacement along the axis) is checked against the actuator's stroke, velocity and
acceleration limits and violations are reported (not clipped: the specimen sets the stroke of
a force actuator). The outer PI loop of :mod:`~coach_rig_ros.rig.control` (displacement servo
behind a stiff rod) is not used by the simulator: with 50 Hz servos and 1e8 N/m rods it cannot
follow the moving spindle (see :mod:`coach_rig_ros.vehicle.integrator`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coach_rig_ros.rig.control import ControlMode
from coach_rig_ros.rig.layout import LayoutError, RigLayout
from coach_rig_ros.rig.limits import LimitEnforcer, LimitReport
from coach_rig_ros.rig.servo import Discretisation, ServoBank


@dataclass(frozen=True)
class ChainBlock:
    """Output of one block.

    Attributes:
        command: limited displacement commands of the displacement channels, samples x
            ``len(displacement_channels)`` [m].
        achieved: servo output of the same channels [m].
        force_command: drive of the force channels, samples x ``len(force_channels)`` [N]
            (zero columns in displacement mode).
        report: limit violations of this block.
    """

    command: np.ndarray
    achieved: np.ndarray
    force_command: np.ndarray
    report: LimitReport


class ActuatorChain:
    """Limits + servo of a layout in a control mode (module docstring).

    Args:
        layout: the rig layout.
        mode: ``displacement`` or ``pairwise``.
        sample_rate: drive sample rate [Hz].
        strict: raise on limit violations instead of clipping.
        method: servo discretisation.
    """

    def __init__(self, layout: RigLayout, mode: ControlMode, sample_rate: float,
                 strict: bool = False, method: Discretisation = "zoh") -> None:
        force = {p.force for p in layout.force_pairs(mode)}
        self.layout = layout
        self.mode = mode
        self.displacement_index = np.array([i for i, n in enumerate(layout.names)
                                            if n not in force], dtype=int)
        self.force_index = np.array([i for i, n in enumerate(layout.names) if n in force],
                                    dtype=int)
        acts = [layout.actuators[i] for i in self.displacement_index]
        self.displacement_channels = tuple(a.name for a in acts)
        self.force_channels = tuple(layout.names[i] for i in self.force_index)
        self.limiter = LimitEnforcer(self.displacement_channels, [a.limits for a in acts],
                                     sample_rate, strict)
        self.servo = ServoBank([a.servo for a in acts], sample_rate, method)

    def reset(self) -> None:
        """Actuators at rest at their neutral position."""
        self.limiter.reset()
        self.servo.reset()

    def process(self, drive: np.ndarray) -> ChainBlock:
        """Run one block of drive samples (samples x layout channels)."""
        d = np.asarray(drive, dtype=np.float64)
        if d.ndim != 2 or d.shape[1] != self.layout.n_channels:
            raise LayoutError(f"drive block must be samples x {self.layout.n_channels} "
                              f"({', '.join(self.layout.names)}), got {d.shape}")
        limited = self.limiter.process(d[:, self.displacement_index])
        achieved = self.servo.process(limited.signal)
        return ChainBlock(limited.signal, achieved, d[:, self.force_index], limited.report)

    def actuated(self, drive: np.ndarray) -> tuple[np.ndarray, LimitReport]:
        """One block as samples x layout channels, in layout order: achieved displacement [m]
        of the displacement channels, force command [N] of the force channels (what the rig
        hands to the vehicle), and the block's limit report."""
        out = self.process(drive)
        y = np.empty((out.achieved.shape[0], self.layout.n_channels))
        y[:, self.displacement_index] = out.achieved
        y[:, self.force_index] = out.force_command
        return y, out.report


class ForceActuators:
    """Force actuators of ``mode``'s pairs (module docstring); block by block, state carried.

    Args:
        layout: the rig layout.
        mode: control mode with force pairs (``pairwise``).
        sample_rate: [Hz] (the simulator's output rate).
        method: servo discretisation.
    """

    def __init__(self, layout: RigLayout, mode: ControlMode, sample_rate: float,
                 method: Discretisation = "zoh") -> None:
        pairs = layout.force_pairs(mode)
        if not pairs:
            raise LayoutError(f"layout {layout.name}: control mode {mode!r} has no force pairs")
        acts = [layout.actuators[layout.index(p.force)] for p in pairs]
        self.channels = tuple(a.name for a in acts)
        self.servo = ServoBank([a.servo for a in acts], sample_rate, method)
        self._check = LimitEnforcer(self.channels, [a.limits for a in acts], sample_rate)
        self.reset()

    def reset(self) -> None:
        """Servo at rest (zero dynamic force), limit report emptied."""
        self.servo.reset()
        self._check.reset()
        self.report = LimitReport(self.channels, (), (0.0,) * len(self.channels))

    def force(self, force_command: np.ndarray) -> np.ndarray:
        """Achieved forces [N] (samples x actuators) for a block of force commands [N]."""
        return self.servo.process(force_command)

    def observe(self, stroke: np.ndarray) -> None:
        """Check a block of achieved strokes [m] against the limits (report only)."""
        res = self._check.process(stroke)
        if not res.report.ok:
            self.report = self.report.merge(
                LimitReport(self.channels, res.report.violations, (0.0,) * len(self.channels)))
