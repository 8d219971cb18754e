r"""Actuator stroke, velocity and acceleration limits: enforced, reported, never silent.

**Detection** (on the *command*, samples :math:`x_k`, ``dt = 1 / fs``, the actuator at rest at
its previous position before the first sample):

.. math::

    v_k = (x_k - x_{k-1}) / dt, \qquad a_k = (v_k - v_{k-1}) / dt,

a violation is a maximal run of consecutive samples with :math:`x_k \notin [s_{min}, s_{max}]`,
:math:`|v_k| > v_{max}` or :math:`|a_k| > a_{max}`; each run is reported with channel, kind,
time span (s, from the first sample of the stream), sample count, peak value and the limit.

**Clipping** (the signal that is actually played) is a causal tracking limiter, per sample:

.. math::

    \ell = x^{cmd}_{k-1} - x_{k-1},\qquad
    v^{des} = v^{cmd}_k + \mathrm{sign}(\ell)\min\!\left(|\ell|/dt,\
              \sqrt{h^2 + 2 a_{max} |\ell|} - h\right),\quad h = a_{max} dt / 2,

    v_k = \mathrm{clip}\big(\mathrm{clip}(v^{des}, v_{k-1} \pm a_{max} dt), \pm v_{max}\big),\qquad
    x_k = \mathrm{clip}(x_{k-1} + v_k\,dt,\ s_{min}, s_{max}).

While the command respects every limit the output equals it exactly (:math:`\ell = 0`); when it
does not, the output moves at the velocity/acceleration limits and catches up with the command
along a discrete braking profile instead of overshooting (residual overshoot below
:math:`a_{max} dt^2`). Stroke is a hard clip;
at the end stop the acceleration bound is not honoured (an end-stop impact, reported as a stroke
violation). The limiter state is carried between blocks.

``strict=True`` raises :class:`RigLimitError` instead of clipping. Units SI: m, m/s, m/s².
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar, Literal

import numba
import numpy as np

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError

Kind = Literal["stroke", "velocity", "acceleration"]
KINDS: tuple[str, ...] = ("stroke", "velocity", "acceleration")


class RigLimitError(CoachRigError):
    """An actuator command violates a limit in strict mode (or invalid limits)."""


@dataclass(frozen=True)
class ActuatorLimits(ConfigModel):
    """Limits of one actuator.

    Attributes:
        stroke: ``(min, max)`` displacement [m], ``min < 0 < max`` around the neutral position.
        max_velocity: [m/s] (> 0).
        max_acceleration: [m/s²] (> 0).
    """

    invalid: ClassVar[type[Exception]] = RigLimitError

    stroke: tuple[float, float] = (-0.1, 0.1)
    max_velocity: float = 1.0
    max_acceleration: float = 100.0

    def validate(self) -> None:
        """Range checks (raise ``ValueError``)."""
        lo, hi = self.stroke
        if not (lo < 0 < hi):
            raise ValueError(f"stroke must satisfy min < 0 < max, got {self.stroke}")
        if not (self.max_velocity > 0):
            raise ValueError(f"max_velocity must be > 0, got {self.max_velocity}")
        if not (self.max_acceleration > 0):
            raise ValueError(f"max_acceleration must be > 0, got {self.max_acceleration}")


@dataclass(frozen=True)
class LimitViolation:
    """One run of consecutive violating samples of one channel.

    Attributes:
        channel: actuator name.
        kind: ``stroke``, ``velocity`` or ``acceleration``.
        first_sample, last_sample: sample indices (inclusive) from the start of the stream.
        t_start, t_end: the same as times [s].
        peak: the worst commanded value in the run (signed; m, m/s or m/s²).
        limit: the limit it exceeds (signed, on the side of the peak).
    """

    channel: str
    kind: Kind
    first_sample: int
    last_sample: int
    t_start: float
    t_end: float
    peak: float
    limit: float

    @property
    def n_samples(self) -> int:
        """Number of violating samples in the run."""
        return self.last_sample - self.first_sample + 1

    def describe(self) -> str:
        """One line naming channel, kind, peak, limit and time span."""
        unit = {"stroke": "m", "velocity": "m/s", "acceleration": "m/s^2"}[self.kind]
        return (f"{self.channel}: {self.kind} {self.peak:.4g} {unit} beyond limit "
                f"{self.limit:.4g} {unit} at t = {self.t_start:.4f}-{self.t_end:.4f} s "
                f"({self.n_samples} samples)")


@dataclass(frozen=True)
class LimitReport:
    """All violations of a stream (or block) and how much clipping changed each channel.

    Attributes:
        channels: actuator names.
        violations: in order of channel, kind and time.
        max_correction: per channel, max :math:`|x^{out} - x^{cmd}|` [m].
    """

    channels: tuple[str, ...]
    violations: tuple[LimitViolation, ...]
    max_correction: tuple[float, ...]

    @property
    def ok(self) -> bool:
        """True when nothing was violated."""
        return not self.violations

    def summary(self, max_lines: int = 10) -> str:
        """Human-readable list of (at most ``max_lines``) violations."""
        if self.ok:
            return "no actuator limit violations"
        lines = [v.describe() for v in self.violations[:max_lines]]
        if len(self.violations) > max_lines:
            lines.append(f"... and {len(self.violations) - max_lines} more")
        return "\n".join(lines)

    def merge(self, later: LimitReport) -> LimitReport:
        """Join with the report of the following block; runs across the boundary are fused."""
        if later.channels != self.channels:
            raise RigLimitError(f"merge: channels differ {self.channels} vs {later.channels}")
        out = list(self.violations)
        for v in later.violations:
            for i, u in enumerate(out):
                if (u.channel, u.kind) == (v.channel, v.kind) and u.last_sample + 1 == \
                        v.first_sample:
                    worse = v if abs(v.peak) > abs(u.peak) else u
                    out[i] = LimitViolation(u.channel, u.kind, u.first_sample, v.last_sample,
                                            u.t_start, v.t_end, worse.peak, worse.limit)
                    break
            else:
                out.append(v)
        out.sort(key=lambda v: (self.channels.index(v.channel), KINDS.index(v.kind),
                                v.first_sample))
        corr = tuple(max(a, b) for a, b in zip(self.max_correction, later.max_correction,
                                               strict=True))
        return LimitReport(self.channels, tuple(out), corr)


@dataclass(frozen=True)
class LimitResult:
    """Limited signal (samples x actuators, m) and its report."""

    signal: np.ndarray
    report: LimitReport


@numba.njit(cache=True, nogil=True)
def _limit_kernel(cmd: np.ndarray, dt: float, lo: np.ndarray, hi: np.ndarray,
                  vmax: np.ndarray, amax: np.ndarray, state: np.ndarray) -> np.ndarray:
    """Tracking limiter (module docstring); ``state[c] = (x_prev, v_prev, cmd_prev)``."""
    n, m = cmd.shape
    out = np.empty_like(cmd)
    for c in range(m):
        x_prev, v_prev, c_prev = state[c, 0], state[c, 1], state[c, 2]
        for k in range(n):
            xc = cmd[k, c]
            vc = (xc - c_prev) / dt
            lag = c_prev - x_prev
            if lag == 0.0:
                vdes = vc
            else:
                d = abs(lag)
                # fastest approach that can still stop in d with discrete steps of a*dt:
                # v^2 / (2 a) + v dt / 2 = d
                h = 0.5 * amax[c] * dt
                catch = min(d / dt, np.sqrt(h * h + 2.0 * amax[c] * d) - h)
                vdes = vc + catch if lag > 0 else vc - catch
            v = min(max(vdes, v_prev - amax[c] * dt), v_prev + amax[c] * dt)
            v = min(max(v, -vmax[c]), vmax[c])
            x = xc if (lag == 0.0 and v == vdes) else x_prev + v * dt
            if x > hi[c] or x < lo[c]:
                x = min(max(x, lo[c]), hi[c])
                v = (x - x_prev) / dt
            out[k, c] = x
            x_prev, v_prev, c_prev = x, v, xc
        state[c, 0], state[c, 1], state[c, 2] = x_prev, v_prev, c_prev
    return out


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Inclusive ``(start, end)`` index pairs of the True runs of a 1-D mask."""
    if not mask.any():
        return []
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1).tolist(), (np.flatnonzero(d == -1) - 1).tolist(),
                    strict=True))


class LimitEnforcer:
    """Checks and clips actuator commands block by block (state carried between blocks).

    Args:
        names: actuator names (one per column).
        limits: one :class:`ActuatorLimits` per actuator.
        sample_rate: [Hz].
        strict: raise :class:`RigLimitError` on any violation instead of clipping.
    """

    def __init__(self, names: Sequence[str], limits: Sequence[ActuatorLimits],
                 sample_rate: float, strict: bool = False) -> None:
        if len(names) != len(limits) or not names:
            raise RigLimitError(f"{len(names)} names for {len(limits)} limits")
        if not (sample_rate > 0):
            raise RigLimitError(f"sample_rate must be > 0, got {sample_rate}")
        self.names = tuple(names)
        self.limits = tuple(limits)
        self.sample_rate = float(sample_rate)
        self.strict = strict
        self._lo = np.array([lim.stroke[0] for lim in limits])
        self._hi = np.array([lim.stroke[1] for lim in limits])
        self._vmax = np.array([lim.max_velocity for lim in limits])
        self._amax = np.array([lim.max_acceleration for lim in limits])
        self.reset()

    def reset(self) -> None:
        """Actuators at rest at 0 (neutral), stream time back to sample 0."""
        self._state = np.zeros((len(self.names), 3))  # x_prev, v_prev, cmd_prev
        self._cmd_v_prev = np.zeros(len(self.names))  # commanded velocity of the last sample
        self._next_sample = 0

    def _detect(self, x: np.ndarray, first: int) -> list[LimitViolation]:
        fs = self.sample_rate
        prev_cmd = self._state[:, 2]
        v = np.diff(np.vstack([prev_cmd, x]), axis=0) * fs
        a = np.diff(np.vstack([self._cmd_v_prev, v]), axis=0) * fs
        found: list[LimitViolation] = []
        for c, name in enumerate(self.names):
            checks: list[tuple[Kind, np.ndarray, np.ndarray, float, float]] = [
                ("stroke", x[:, c], (x[:, c] > self._hi[c]) | (x[:, c] < self._lo[c]),
                 self._lo[c], self._hi[c]),
                ("velocity", v[:, c], np.abs(v[:, c]) > self._vmax[c], -self._vmax[c],
                 self._vmax[c]),
                ("acceleration", a[:, c], np.abs(a[:, c]) > self._amax[c], -self._amax[c],
                 self._amax[c]),
            ]
            for kind, val, mask, lo, hi in checks:
                for s, e in _runs(mask):
                    seg = val[s:e + 1]
                    j = int(np.argmax(np.abs(seg)))
                    peak = float(seg[j])
                    found.append(LimitViolation(name, kind, first + s, first + e,
                                                (first + s) / fs, (first + e) / fs, peak,
                                                float(hi if peak > 0 else lo)))
        return found

    def process(self, command: np.ndarray) -> LimitResult:
        """Check and limit the next block of commands (samples x actuators) [m]."""
        x = np.ascontiguousarray(command, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != len(self.names):
            raise RigLimitError(f"command must be samples x {len(self.names)} "
                                f"({', '.join(self.names)}), got {x.shape}")
        if not np.isfinite(x).all():
            bad = [self.names[c] for c in np.flatnonzero(~np.isfinite(x).all(axis=0))]
            raise RigLimitError(f"non-finite command samples in {', '.join(bad)}")
        first = self._next_sample
        violations = self._detect(x, first)
        if violations and self.strict:
            raise RigLimitError("actuator limits violated (strict mode):\n"
                                + LimitReport(self.names, tuple(violations),
                                              (0.0,) * len(self.names)).summary())
        if x.shape[0]:
            v_last = (x[-1] - (x[-2] if x.shape[0] > 1 else self._state[:, 2])) \
                * self.sample_rate
        else:
            v_last = self._cmd_v_prev
        if violations or np.any(self._state[:, 0] != self._state[:, 2]):
            out = _limit_kernel(x, 1.0 / self.sample_rate, self._lo, self._hi, self._vmax,
                                self._amax, self._state)
        else:  # fast path: a clean command on a tracking actuator passes through unchanged
            out = x.copy()
            if x.shape[0]:
                self._state[:, 0] = x[-1]
                self._state[:, 1] = v_last
                self._state[:, 2] = x[-1]
        self._cmd_v_prev = np.asarray(v_last, dtype=np.float64)
        self._next_sample = first + x.shape[0]
        corr = np.max(np.abs(out - x), axis=0) if x.shape[0] else np.zeros(len(self.names))
        return LimitResult(out, LimitReport(self.names, tuple(violations),
                                            tuple(float(c) for c in corr)))


def enforce_limits(command: np.ndarray, names: Sequence[str], limits: Sequence[ActuatorLimits],
                   sample_rate: float, strict: bool = False) -> LimitResult:
    """Check and limit a whole command signal (one block, actuators starting at rest at 0)."""
    return LimitEnforcer(names, limits, sample_rate, strict).process(command)
