r"""Known-drive targets: what the iteration must find back (until proving-ground data exist).

A *road-like* rig drive (:func:`road_like_drive`) is a spindle displacement whose velocity is
white in a band (default 0.5-30 Hz, 4th-order Butterworth band-pass of Gaussian noise),
integrated to displacement (so the displacement PSD falls as :math:`1/f^2`, as a road profile
seen at constant speed), high-passed at the band's lower edge (2nd-order Butterworth, zero
phase) against integration drift, mean-free, and scaled per actuator axis to an RMS
displacement [m] (default 4 mm vertical, 1 mm longitudinal/lateral).

:func:`known_drive_targets` plays such a drive through the actuator chain and the coach
simulator (the vehicle plant of :mod:`coach_rig_ros.iteration.plants`) and returns the
recorded sensor channels (the catalog's ``recorded`` set: the 54 channels of a measured bag),
i.e. a synthetic "measured" time history whose drive is known exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.signal

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.rig.layout import RigLayout
from coach_rig_ros.timehistory import TimeHistory

if TYPE_CHECKING:
    from coach_rig_ros.vehicle.integrator import Simulator


class SyntheticTargetError(CoachRigError, ValueError):
    """Invalid parameters of a synthetic drive."""


@dataclass(frozen=True)
class RoadLikeDrive:
    """Parameters of :func:`road_like_drive`.

    Attributes:
        duration: [s].
        band: velocity band [Hz] (low edge also the drift high-pass).
        rms_vertical: RMS displacement of ``*_Z`` actuators [m].
        rms_horizontal: RMS displacement of ``*_X`` / ``*_Y`` actuators [m].
        seed: random seed (drives are uncorrelated across actuators).
    """

    duration: float = 30.0
    band: tuple[float, float] = (0.5, 30.0)
    rms_vertical: float = 0.004
    rms_horizontal: float = 0.001
    seed: int = 1


def road_like_drive(layout: RigLayout, sample_rate: float,
                    params: RoadLikeDrive | None = None) -> np.ndarray:
    """Displacement drive, samples x ``layout.names`` [m] (module docstring)."""
    p = params or RoadLikeDrive()
    lo, hi = p.band
    if not (0 < lo < hi < sample_rate / 2):
        raise SyntheticTargetError(f"road-like drive: band {p.band} Hz must satisfy "
                                   f"0 < lo < hi < {sample_rate / 2} Hz")
    n = round(p.duration * sample_rate)
    if n < 16:
        raise SyntheticTargetError(f"road-like drive: duration {p.duration} s is too short")
    rng = np.random.default_rng(p.seed)
    sos = scipy.signal.butter(4, [lo, hi], btype="bandpass", fs=sample_rate, output="sos")
    v = scipy.signal.sosfilt(sos, rng.standard_normal((n, layout.n_channels)), axis=0)
    d = np.cumsum(v, axis=0) / sample_rate
    hp = scipy.signal.butter(2, lo, btype="highpass", fs=sample_rate, output="sos")
    d = scipy.signal.sosfiltfilt(hp, d, axis=0)
    d -= d.mean(axis=0)
    rms = np.array([p.rms_vertical if a.axis == "Z" else p.rms_horizontal
                    for a in layout.actuators])
    return d * (rms / d.std(axis=0))


def known_drive_targets(sim: Simulator, layout: RigLayout, drive: np.ndarray,
                        sample_rate: float, block_size: int = 128) -> TimeHistory:
    """Recorded sensor channels of the coach for a displacement ``drive`` (samples x layout
    channels [m]) through the displacement-controlled actuator chain, from static equilibrium.
    """
    from coach_rig_ros.channels import load_catalog
    from coach_rig_ros.rig.chain import ActuatorChain
    from coach_rig_ros.simulation import simulate

    y, _report = ActuatorChain(layout, "displacement", sample_rate).actuated(drive)
    out = simulate(sim, TimeHistory(layout.names, layout.drive_units("displacement"),
                                    sample_rate, y), block_size)
    recorded = [n for n in load_catalog().recorded_names() if n in out.names]
    return out.select(recorded)
