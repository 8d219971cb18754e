r"""VPG driver: PI speed controller and preview steering PID (thesis 3.5.1).

The thesis tuned "the steering PID controller and trajectory preview distance ... to keep the
coach in a straight path during simulations and to eliminate heavy steering corrections", and
found that driver corrections distort the front lateral spindle forces. So the gains are config
(``driver:`` in ``config/tracks.yaml``) and the driver reports its steering activity
(:class:`DriverActivity`: rms steer angle and rate, peaks, lateral offset).

**Speed** (2-DOF PI with set-point weight ``b``, anti-windup by conditional integration):

.. math:: T = K_p\,(b\,v_{ref} - v) + K_i \int (v_{ref} - v)\,dt,\qquad
          -T_{brake,max} \le T \le T_{drive,max}

``T`` [N m] is the total wheel torque request (> 0 drive, < 0 brake) to be split by the
assembly over the driven/braked wheels. The integrator starts bumpless (``T = 0`` at the first
step) and is frozen while ``T`` is saturated in the direction of the error. For a vehicle of
mass ``m`` and rolling radius ``r``, :math:`m r \dot v = T - r F_{res}` gives a closed loop with
:math:`\omega_n^2 = K_i/(m r)` and :math:`2\zeta\omega_n = K_p/(m r)`; the defaults (6000 N m s/m,
1800 N m/m, m r ≈ 14500 kg × 0.51 m) give ω_n ≈ 0.49 rad/s, ζ ≈ 0.83.

**Steering** (PID on the previewed lateral error, plus curvature feed-forward):

.. math:: e_p = e_y - L_p \sin\psi,\qquad
          \delta = L\,\kappa_{path} + K_p e_p + K_i\!\int e_p\,dt + K_d\,\dot{\bar e}_p

``e_y`` [m] lateral offset of the vehicle reference point from the path, **rightwards positive**
(vehicle y); ``ψ`` [rad] heading relative to the path tangent, positive = turned left
(counter-clockwise about +z); so ``e_p`` is the offset predicted ``L_p`` ahead. ``δ`` [rad] is the
mean front road-wheel steer angle, positive = steering left (about +z). :math:`\dot{\bar e}_p` is
the derivative of ``e_p`` low-passed with time constant ``derivative_tau``; ``δ`` is limited to
``±steer_max`` and its rate to ``±steer_rate_max`` (integration frozen while limited).
For a kinematic single track (:math:`\dot\psi = V\delta/L`, :math:`\dot e_y = -V\psi`) the PD
part gives :math:`\ddot e_y + (V K_p L_p/L)\,\dot e_y + (V^2 K_p/L)\,e_y = 0`, i.e.
:math:`\omega_n = V\sqrt{K_p/L}`, :math:`\zeta = (L_p/2)\sqrt{K_p/L}`: the defaults (K_p = 0.02
rad/m, L_p = 25 m, L = 6.1 m) give ω_n ≈ 0.63 rad/s (0.1 Hz) at 11 m/s and ζ ≈ 0.72 — a smooth
driver that does not chase road-induced yaw disturbances.

:func:`driver_step` is the numba kernel (flat parameter and state arrays, see ``DP_*``/``DS_*``);
:class:`Driver` wraps it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import numba
import numpy as np

from coach_rig_ros import config as cfgmod
from coach_rig_ros.channels import config_dir
from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError

DEFAULT_DRIVER_FILE = config_dir() / "tracks.yaml"


class DriverError(CoachRigError):
    """Invalid driver parameters or inputs; the message names the key/input."""


@dataclass(frozen=True)
class SpeedGains(ConfigModel):
    """Speed PI (module docstring). kp [N m per m/s], ki [N m per m], setpoint_weight b [-],
    torque limits [N m] (> 0)."""

    kp: float = 6000.0
    ki: float = 1800.0
    setpoint_weight: float = 0.6
    torque_drive_max: float = 20000.0
    torque_brake_max: float = 60000.0

    def validate(self) -> None:
        if self.kp < 0 or self.ki < 0:
            raise ValueError("kp and ki must be >= 0")
        if not 0.0 <= self.setpoint_weight <= 1.0:
            raise ValueError(f"setpoint_weight must be in [0, 1], got {self.setpoint_weight}")
        if not (self.torque_drive_max > 0 and self.torque_brake_max > 0):
            raise ValueError("torque_drive_max and torque_brake_max must be > 0")


@dataclass(frozen=True)
class SteeringGains(ConfigModel):
    """Steering PID (module docstring). preview L_p [m]; kp [rad/m], ki [rad/(m s)],
    kd [rad s/m]; derivative_tau [s]; steer_max [rad]; steer_rate_max [rad/s]; wheelbase L [m]
    for the curvature feed-forward (0 disables it)."""

    preview: float = 25.0
    kp: float = 0.02
    ki: float = 0.002
    kd: float = 0.004
    derivative_tau: float = 0.2
    steer_max: float = 0.35
    steer_rate_max: float = 0.5
    wheelbase: float = 6.1

    def validate(self) -> None:
        for n in ("preview", "kp", "ki", "kd", "wheelbase"):
            if getattr(self, n) < 0:
                raise ValueError(f"{n} must be >= 0, got {getattr(self, n)}")
        for n in ("derivative_tau", "steer_max", "steer_rate_max"):
            if not getattr(self, n) > 0:
                raise ValueError(f"{n} must be > 0, got {getattr(self, n)}")


@dataclass(frozen=True)
class DriverParams(ConfigModel):
    """Driver configuration (``driver:`` block of ``tracks.yaml``)."""

    config_key: ClassVar[str] = "driver"

    speed: SpeedGains = field(default_factory=SpeedGains)
    steering: SteeringGains = field(default_factory=SteeringGains)

    def as_array(self) -> np.ndarray:
        """(N_DRIVER_PARAMS,) parameter vector for :func:`driver_step` (columns ``DP_*``)."""
        s, t = self.speed, self.steering
        return np.array([s.kp, s.ki, s.setpoint_weight, s.torque_drive_max, s.torque_brake_max,
                         t.preview, t.kp, t.ki, t.kd, t.derivative_tau, t.steer_max,
                         t.steer_rate_max, t.wheelbase], dtype=np.float64)


def load_driver(path: str | Path = DEFAULT_DRIVER_FILE) -> DriverParams:
    """The ``driver:`` block of a tracks YAML file (defaults if the block is absent)."""
    data = cfgmod.load_yaml(path)
    block = data.get("driver") if isinstance(data, dict) else None
    return DriverParams.from_dict(block or {}, str(path), "driver")


(DP_VKP, DP_VKI, DP_VB, DP_TMAX, DP_BMAX, DP_PREV, DP_SKP, DP_SKI, DP_SKD, DP_TAU, DP_DMAX,
 DP_RMAX, DP_WB) = range(13)
N_DRIVER_PARAMS = 13
(DS_IV, DS_IE, DS_XF, DS_DELTA, DS_INIT, DS_N, DS_SUM_D2, DS_SUM_R2, DS_MAX_D, DS_MAX_R,
 DS_SUM_E2, DS_MAX_E) = range(12)
N_DRIVER_STATE = 12


@numba.njit(cache=True, nogil=True)
def driver_step(p: np.ndarray, state: np.ndarray, v: float, v_ref: float, e_y: float,
                psi: float, curvature: float, dt: float, out: np.ndarray) -> None:
    """One driver step: ``out[0]`` = wheel torque request [N m], ``out[1]`` = steer angle [rad].

    ``state`` (N_DRIVER_STATE,) zeros at start (columns ``DS_*``: integrators, derivative filter,
    last steer angle, activity accumulators). Inputs as in the module docstring; ``dt`` [s] > 0.
    """
    first = state[DS_INIT] == 0.0
    # ---- speed PI
    err_v = v_ref - v
    prop = p[DP_VKP] * (p[DP_VB] * v_ref - v)
    if first:
        state[DS_IV] = -prop
    torque = prop + state[DS_IV]
    sat_hi = torque > p[DP_TMAX]
    sat_lo = torque < -p[DP_BMAX]
    torque = min(max(torque, -p[DP_BMAX]), p[DP_TMAX])
    if not ((sat_hi and err_v > 0.0) or (sat_lo and err_v < 0.0)):
        state[DS_IV] += p[DP_VKI] * err_v * dt
    # ---- steering PID on the previewed error
    e_p = e_y - p[DP_PREV] * math.sin(psi)
    if first:
        state[DS_XF] = e_p
    deriv = (e_p - state[DS_XF]) / p[DP_TAU]
    state[DS_XF] += dt * deriv
    cmd = (p[DP_WB] * curvature + p[DP_SKP] * e_p + p[DP_SKI] * state[DS_IE]
           + p[DP_SKD] * deriv)
    prev = state[DS_DELTA]
    step_max = p[DP_RMAX] * dt
    delta = min(max(cmd, prev - step_max), prev + step_max)
    delta = min(max(delta, -p[DP_DMAX]), p[DP_DMAX])
    if delta == cmd or (cmd > delta and e_p < 0.0) or (cmd < delta and e_p > 0.0):
        state[DS_IE] += e_p * dt
    rate = (delta - prev) / dt
    state[DS_DELTA] = delta
    state[DS_INIT] = 1.0
    # ---- activity
    state[DS_N] += 1.0
    state[DS_SUM_D2] += delta * delta
    state[DS_SUM_R2] += rate * rate
    state[DS_MAX_D] = max(state[DS_MAX_D], abs(delta))
    state[DS_MAX_R] = max(state[DS_MAX_R], abs(rate))
    state[DS_SUM_E2] += e_y * e_y
    state[DS_MAX_E] = max(state[DS_MAX_E], abs(e_y))
    out[0] = torque
    out[1] = delta


@dataclass(frozen=True)
class DriverCommand:
    """One step's output: wheel torque request [N m] (> 0 drive) and steer angle [rad] (left +)."""

    torque: float
    steer: float


@dataclass(frozen=True)
class DriverActivity:
    """Steering activity over the steps so far (thesis 3.5.1: heavy corrections distort the
    front lateral forces). Angles [rad], rates [rad/s], offsets [m]."""

    steps: int
    rms_steer: float
    rms_steer_rate: float
    max_steer: float
    max_steer_rate: float
    rms_lateral_offset: float
    max_lateral_offset: float


def activity_from_state(state: np.ndarray) -> DriverActivity:
    """:class:`DriverActivity` from a :func:`driver_step` state vector."""
    n = int(state[DS_N])
    k = max(n, 1)
    return DriverActivity(steps=n, rms_steer=math.sqrt(state[DS_SUM_D2] / k),
                          rms_steer_rate=math.sqrt(state[DS_SUM_R2] / k),
                          max_steer=float(state[DS_MAX_D]), max_steer_rate=float(state[DS_MAX_R]),
                          rms_lateral_offset=math.sqrt(state[DS_SUM_E2] / k),
                          max_lateral_offset=float(state[DS_MAX_E]))


class Driver:
    """Stepping driver (wraps :func:`driver_step`)."""

    def __init__(self, params: DriverParams | None = None) -> None:
        self.params = params or DriverParams()
        self._p = self.params.as_array()
        self.state = np.zeros(N_DRIVER_STATE)
        self._out = np.zeros(2)

    def reset(self) -> None:
        """Forget integrators, filter and activity."""
        self.state[:] = 0.0

    def step(self, v: float, v_ref: float, e_y: float, psi: float, dt: float,
             curvature: float = 0.0) -> DriverCommand:
        """Advance by ``dt`` [s]; see the module docstring for inputs and signs."""
        if not dt > 0:
            raise DriverError(f"dt must be > 0, got {dt}")
        for name, val in (("v", v), ("v_ref", v_ref), ("e_y", e_y), ("psi", psi),
                          ("curvature", curvature)):
            if not math.isfinite(val):
                raise DriverError(f"driver input {name} is not finite ({val})")
        driver_step(self._p, self.state, v, v_ref, e_y, psi, curvature, dt, self._out)
        return DriverCommand(torque=float(self._out[0]), steer=float(self._out[1]))

    def activity(self) -> DriverActivity:
        """Steering activity so far."""
        return activity_from_state(self.state)
