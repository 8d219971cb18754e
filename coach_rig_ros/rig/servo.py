r"""Per-actuator servo dynamics: commanded -> achieved actuator displacement.

Each actuator's closed displacement loop is modelled as a unit-DC-gain low-pass of configurable
order ``n`` built from ``n // 2`` identical second-order sections and, for odd ``n``, one
first-order section, all with the same natural / corner frequency
:math:`\omega_n = 2\pi f_{bw}`:

.. math::

    G(s) = \left(\frac{\omega_n^2}{s^2 + 2\zeta\omega_n s + \omega_n^2}\right)^{\lfloor n/2\rfloor}
           \left(\frac{\omega_n}{s + \omega_n}\right)^{n \bmod 2}.

For ``order = 2`` and :math:`\zeta = 1/\sqrt 2` the -3 dB bandwidth equals ``bandwidth_hz``.

Discretisation at the rig sample rate (``dt = 1 / fs``):

* ``zoh`` (default): zero-order hold, *exact* for a command that is held constant over each
  sample (a DAC output) — the matrix exponential of the state-space model
  (``scipy.signal.cont2discrete``);
* ``bilinear``: Tustin transform with frequency pre-warping at :math:`\omega_n`, so the discrete
  resonance sits exactly at ``bandwidth_hz``.

Vectorised over actuators: actuators with identical settings share one ``lfilter`` call over
all their columns. The filter state is carried from block to block, so the output is identical
whatever the block size (samples x actuators in and out, SI: m).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
import scipy.signal

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError

Discretisation = Literal["zoh", "bilinear"]


class ServoError(CoachRigError, ValueError):
    """Invalid servo settings or signal shape."""


@dataclass(frozen=True)
class ServoConfig(ConfigModel):
    """Servo model of one actuator.

    Attributes:
        bandwidth_hz: natural frequency (order >= 2) or corner frequency (order 1) [Hz].
        damping: damping ratio :math:`\\zeta` of the second-order sections (> 0).
        order: model order 1..6.
    """

    invalid: ClassVar[type[Exception]] = ServoError

    bandwidth_hz: float = 60.0
    damping: float = 0.7
    order: int = 2

    def validate(self) -> None:
        """Range checks (raise ``ValueError``)."""
        if not (self.bandwidth_hz > 0):
            raise ValueError(f"servo bandwidth_hz must be > 0, got {self.bandwidth_hz}")
        if not (self.damping > 0):
            raise ValueError(f"servo damping must be > 0, got {self.damping}")
        if not (1 <= self.order <= 6):
            raise ValueError(f"servo order must be 1..6, got {self.order}")

    def continuous_tf(self, omega: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Numerator and denominator of :math:`G(s)` (module docstring)."""
        w = 2 * np.pi * self.bandwidth_hz if omega is None else omega
        num, den = np.array([1.0]), np.array([1.0])
        for _ in range(self.order // 2):
            num = np.polymul(num, [w * w])
            den = np.polymul(den, [1.0, 2 * self.damping * w, w * w])
        if self.order % 2:
            num = np.polymul(num, [w])
            den = np.polymul(den, [1.0, w])
        return num, den

    def discrete_tf(self, sample_rate: float,
                    method: Discretisation = "zoh") -> tuple[np.ndarray, np.ndarray]:
        """Discrete ``(b, a)`` of the servo at ``sample_rate`` (module docstring)."""
        dt = 1.0 / sample_rate
        w = 2 * np.pi * self.bandwidth_hz
        if method == "zoh":
            num, den = self.continuous_tf()
            b, a, _ = scipy.signal.cont2discrete((num, den), dt, method="zoh")
        elif method == "bilinear":
            if w * dt / 2 >= np.pi / 2:
                raise ServoError(f"servo bandwidth {self.bandwidth_hz} Hz is at or above the "
                                 f"Nyquist frequency {sample_rate / 2} Hz")
            warped = 2.0 / dt * np.tan(w * dt / 2.0)
            num, den = self.continuous_tf(warped)
            b, a = scipy.signal.bilinear(num, den, sample_rate)
        else:
            raise ServoError(f"servo discretisation must be 'zoh' or 'bilinear', got {method!r}")
        b = np.atleast_1d(np.squeeze(b))
        a = np.atleast_1d(np.squeeze(a))
        b = np.concatenate([b, np.zeros(a.size - b.size)]) if b.size < a.size else b
        return b / a[0], a / a[0]


class ServoBank:
    """Servo dynamics of all actuators of a rig, block-wise with carried state.

    Args:
        configs: one :class:`ServoConfig` per actuator (column).
        sample_rate: [Hz].
        method: discretisation, ``zoh`` or ``bilinear``.
    """

    def __init__(self, configs: Sequence[ServoConfig], sample_rate: float,
                 method: Discretisation = "zoh") -> None:
        if not configs:
            raise ServoError("ServoBank needs at least one actuator")
        if not (sample_rate > 0):
            raise ServoError(f"ServoBank sample_rate must be > 0, got {sample_rate}")
        self.configs = tuple(configs)
        self.sample_rate = float(sample_rate)
        self.method = method
        groups: dict[ServoConfig, list[int]] = {}
        for i, c in enumerate(self.configs):
            groups.setdefault(c, []).append(i)
        self._groups = []
        for c, idx in groups.items():
            b, a = c.discrete_tf(sample_rate, method)
            self._groups.append((np.array(idx), b, a))
        self._zi = [np.zeros((a.size - 1, idx.size)) for idx, _b, a in self._groups]

    @property
    def n_actuators(self) -> int:
        """Number of actuators (columns)."""
        return len(self.configs)

    def reset(self, position: np.ndarray | None = None) -> None:
        """Rest at ``position`` (per actuator, m; default 0): steady state, zero velocity."""
        pos = np.zeros(self.n_actuators) if position is None else np.asarray(position, float)
        if pos.shape != (self.n_actuators,):
            raise ServoError(f"reset: need {self.n_actuators} positions, got {pos.shape}")
        self._zi = [scipy.signal.lfilter_zi(b, a)[:, None] * pos[idx][None, :]
                    for idx, b, a in self._groups]

    def get_state(self) -> list[np.ndarray]:
        """Copy of the filter states (for checkpointing)."""
        return [z.copy() for z in self._zi]

    def set_state(self, state: Sequence[np.ndarray]) -> None:
        """Restore states from :meth:`get_state`."""
        if len(state) != len(self._zi) or any(np.shape(s) != z.shape
                                              for s, z in zip(state, self._zi, strict=True)):
            raise ServoError("set_state: state does not match this servo bank")
        self._zi = [np.array(s, dtype=np.float64) for s in state]

    def process(self, command: np.ndarray) -> np.ndarray:
        """Achieved displacement for a block of commands (samples x actuators) [m]."""
        x = np.asarray(command, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self.n_actuators:
            raise ServoError(f"servo command must be samples x {self.n_actuators}, got "
                             f"{x.shape}")
        out = np.empty_like(x)
        for g, (idx, b, a) in enumerate(self._groups):
            out[:, idx], self._zi[g] = scipy.signal.lfilter(b, a, x[:, idx], axis=0,
                                                            zi=self._zi[g])
        return out

    def frequency_response(self, freq: np.ndarray) -> np.ndarray:
        """Discrete FRF per actuator ``(nf, n_actuators)`` at ``freq`` [Hz]."""
        f = np.asarray(freq, dtype=np.float64)
        h = np.empty((f.size, self.n_actuators), dtype=complex)
        for idx, b, a in self._groups:
            h[:, idx] = scipy.signal.freqz(b, a, worN=f, fs=self.sample_rate)[1][:, None]
        return h
