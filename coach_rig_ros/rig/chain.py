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
   (``force_command``) for the vehicle assembly, which closes the force loop with
   :meth:`RigLayout.force_controller` at its integration step, including servo and limits of
   those actuators.

Limiter and servo states carry over between blocks, so any block size gives the same result.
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
