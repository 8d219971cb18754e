r"""Control modes of the rig and the PI force controller of a force/displacement actuator pair.

Control modes (declared per layout in ``config/rig.yaml``):

* ``displacement`` — every actuator follows its drive channel as a displacement command [m]
  (the thesis's rig, section 3.2).
* ``pairwise`` — for each declared pair of *opposing* actuators (acting on the specimen along
  the same direction, so that their displacement difference strains it), the ``motion``
  actuator follows its displacement drive [m] and determines the specimen motion, while its
  ``force`` partner follows a **force** drive [N]: it holds the compression/tension force on the
  specimen (Plummer 2007, the missing piece the thesis names for the lateral/longitudinal
  spindle loads). All other actuators stay displacement-controlled.

The simulator models the force actuators as force servos acting on the spindles
(:class:`coach_rig_ros.rig.chain.ForceActuators`; a sampled outer PI loop around the 50 Hz
displacement servo and the 1e8 N/m rod cannot follow the moving spindle, see
:mod:`coach_rig_ros.vehicle.integrator`). The discrete PI kernel below is the controller of a
rig whose force actuators are displacement servos with a load cell (outer force loop), e.g. a
hardware-in-the-loop rig stream; its gains are declared with the pairs in ``rig.yaml``.

**PI force controller** (one per pair, vectorised over pairs). Inputs per sample: force command
:math:`F^{cmd}` [N], measured rod force :math:`F` [N] (force of the actuator rod on the spindle,
positive along the actuator's +axis), and a displacement reference :math:`x^{ref}` [m] — the
spindle displacement along the actuator axis at the force actuator (or the partner's motion; the
caller chooses and documents). With the loop stiffness :math:`k` [N/m] — the series stiffness the
force actuator works against (rod in series with the specimen path to the partner actuator;
``loop_stiffness``, default the rod stiffness) — the displacement command of the force actuator
is

.. math::

    e_k = F^{cmd}_k - F_k,\qquad I_k = \mathrm{clip}(I_{k-1} + e_k\,dt,\ \pm I_{max}),

    x^{ff}_k = x^{ref}_k + F^{cmd}_k / k,\qquad
    x^{cmd}_k = x^{ff}_k + \tau\,\frac{x^{ff}_k - x^{ff}_{k-1}}{dt}
                + \frac{K_p\,e_k + K_i\,I_k}{k},

i.e. compliance feed-forward (a perfect servo against a spring :math:`k` from :math:`x^{ref}`
gives exactly :math:`F^{cmd}`) advanced by the servo's low-frequency delay :math:`\tau`
(``reference_lead``; for the servo model of :mod:`~coach_rig_ros.rig.servo`,
:math:`\tau = \lfloor n/2\rfloor\,2\zeta/\omega_n + (n \bmod 2)/\omega_n`), so that the force
actuator does not lag the moving specimen, plus PI correction of the remaining error (an inexact
:math:`k`, servo dynamics, specimen dynamics). :math:`K_p` [-] and :math:`K_i` [1/s] are
relative to :math:`k`, so one set of gains fits any stiffness: the proportional loop gain is
:math:`K_p` (keep it below 1 for a servo with lag) and the integral closes at about
:math:`K_i` rad/s. :math:`I_{max}` is set so that the integral term can move the actuator by at
most ``integrator_limit`` [m] (anti-windup by clamping). The integrator is the backward-Euler
(ZOH-consistent) sum.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError

ControlMode = Literal["displacement", "pairwise"]
CONTROL_MODES: tuple[str, ...] = ("displacement", "pairwise")


class ControlError(CoachRigError, ValueError):
    """Invalid control-mode declaration or controller input."""


@dataclass(frozen=True)
class ForcePairConfig(ConfigModel):
    """An opposing actuator pair under force/displacement control.

    Attributes:
        motion: name of the displacement-controlled actuator (determines the motion).
        force: name of the force-controlled partner (holds the force).
        kp: proportional gain relative to the loop stiffness [-].
        ki: integral gain relative to the loop stiffness [1/s].
        integrator_limit: largest displacement the integral term may add [m].
        loop_stiffness: series stiffness the force actuator works against [N/m] (rod + specimen
            path); ``None`` = the force actuator's rod stiffness.
        reference_lead: servo-delay compensation :math:`\tau` [s]; ``None`` = the delay of the
            force actuator's servo model (:func:`servo_delay`).
    """

    invalid: ClassVar[type[Exception]] = ControlError

    motion: str
    force: str
    kp: float = 0.5
    ki: float = 100.0
    integrator_limit: float = 0.02
    loop_stiffness: float | None = None
    reference_lead: float | None = None

    def validate(self) -> None:
        """Range checks (raise ``ValueError``)."""
        if self.motion == self.force:
            raise ValueError(f"force pair {self.motion}/{self.force}: the two actuators must "
                             "differ")
        if not (self.kp >= 0 and self.ki >= 0):
            raise ValueError(f"force pair {self.motion}/{self.force}: kp, ki must be >= 0")
        if self.loop_stiffness is not None and not (self.loop_stiffness > 0):
            raise ValueError(f"force pair {self.motion}/{self.force}: loop_stiffness must be "
                             "> 0")
        if self.reference_lead is not None and not (self.reference_lead >= 0):
            raise ValueError(f"force pair {self.motion}/{self.force}: reference_lead must be "
                             ">= 0")
        if not (self.integrator_limit > 0):
            raise ValueError(f"force pair {self.motion}/{self.force}: integrator_limit must "
                             "be > 0")


class PairForceController:
    """Discrete PI force controllers for a set of pairs (module docstring for the law).

    Args:
        pairs: the force pairs.
        rod_stiffness: rod stiffness of each pair's *force* actuator [N/m]; used as the loop
            stiffness :math:`k` where a pair does not set ``loop_stiffness``.
        sample_rate: controller rate [Hz] (the integration step of the assembly).
        servo_delays: low-frequency delay of each force actuator's servo [s], used as
            ``reference_lead`` where a pair does not set it (default 0).
    """

    def __init__(self, pairs: Sequence[ForcePairConfig], rod_stiffness: Sequence[float],
                 sample_rate: float, servo_delays: Sequence[float] | None = None) -> None:
        if len(pairs) != len(rod_stiffness):
            raise ControlError(f"{len(pairs)} pairs for {len(rod_stiffness)} rod stiffnesses")
        k = np.array([p.loop_stiffness if p.loop_stiffness is not None else r
                      for p, r in zip(pairs, np.asarray(rod_stiffness, dtype=np.float64),
                                      strict=True)])
        if not (np.isfinite(k).all() and (k > 0).all()):
            raise ControlError(f"rod/loop stiffness must be finite and > 0, got {k.tolist()}")
        if not (sample_rate > 0):
            raise ControlError(f"sample_rate must be > 0, got {sample_rate}")
        self.pairs = tuple(pairs)
        self.dt = 1.0 / float(sample_rate)
        self._k = k
        self._kp = np.array([p.kp for p in pairs])
        self._ki = np.array([p.ki for p in pairs])
        with np.errstate(divide="ignore"):
            delays = [0.0] * len(pairs) if servo_delays is None else list(servo_delays)
        if len(delays) != len(pairs):
            raise ControlError(f"{len(delays)} servo delays for {len(pairs)} pairs")
        self._lead = np.array([p.reference_lead if p.reference_lead is not None else d
                               for p, d in zip(pairs, delays, strict=True)])
        self._imax = np.where(self._ki > 0,
                                  np.array([p.integrator_limit for p in pairs]) * k
                                  / np.where(self._ki > 0, self._ki, 1.0), np.inf)
        self.reset()

    @property
    def n_pairs(self) -> int:
        """Number of controlled pairs."""
        return len(self.pairs)

    def reset(self) -> None:
        """Zero the integrators; the feed-forward history starts at rest (``x_ff = 0``)."""
        self._integral = np.zeros(self.n_pairs)
        self._ff_prev = np.zeros(self.n_pairs)

    def get_state(self) -> np.ndarray:
        """``(2, pairs)``: integrator states [N s] and previous feed-forward position [m]."""
        return np.vstack([self._integral, self._ff_prev])

    def set_state(self, state: np.ndarray) -> None:
        """Restore a state from :meth:`get_state`."""
        st = np.asarray(state, dtype=np.float64)
        if st.shape != (2, self.n_pairs):
            raise ControlError(f"set_state: need shape (2, {self.n_pairs}), got {st.shape}")
        self._integral, self._ff_prev = st[0].copy(), st[1].copy()

    def step(self, force_command: np.ndarray, force_measured: np.ndarray,
             x_ref: np.ndarray) -> np.ndarray:
        """One controller sample: displacement commands of the force actuators [m], (pairs,)."""
        fc = np.asarray(force_command, dtype=np.float64)
        fm = np.asarray(force_measured, dtype=np.float64)
        xr = np.asarray(x_ref, dtype=np.float64)
        if not (fc.shape == fm.shape == xr.shape == (self.n_pairs,)):
            raise ControlError(f"step: need ({self.n_pairs},) arrays, got {fc.shape}, "
                               f"{fm.shape}, {xr.shape}")
        e = fc - fm
        self._integral = np.clip(self._integral + e * self.dt, -self._imax, self._imax)
        ff = xr + fc / self._k
        lead = self._lead * (ff - self._ff_prev) / self.dt
        self._ff_prev = ff
        return ff + lead + (self._kp * e + self._ki * self._integral) / self._k

    def process(self, force_command: np.ndarray, force_measured: np.ndarray,
                x_ref: np.ndarray) -> np.ndarray:
        """:meth:`step` over a block (samples x pairs) whose measured forces are known."""
        fc = np.asarray(force_command, dtype=np.float64)
        out = np.empty_like(fc)
        for k in range(fc.shape[0]):
            out[k] = self.step(fc[k], np.asarray(force_measured)[k], np.asarray(x_ref)[k])
        return out


def servo_delay(bandwidth_hz: float, damping: float, order: int) -> float:
    """Low-frequency delay [s] of the servo model: ``n//2 * 2 zeta / w + (n % 2) / w``."""
    w = 2 * np.pi * bandwidth_hz
    return (order // 2) * 2 * damping / w + (order % 2) / w
