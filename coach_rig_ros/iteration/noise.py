r"""Band-limited random noise drives for system identification (thesis 2.9.1).

The identification drive :math:`\{u_{si}(t)\}_{m\times 1}` is "uncorrelated white-pink noise
defined by the user in a frequency domain vector" (thesis 2.9.1). It is generated here as an
**independent random-phase multisine per drive** on the DFT grid of the whole record
(:math:`\Delta f = 1/T`, ``T`` = record length):

.. math::

    U_d(f_k) = A(f_k)\,e^{j\varphi_{d,k}},\qquad
    \varphi_{d,k} \sim \mathcal U[0, 2\pi)\ \text{i.i.d. over drives } d \text{ and lines } k,

    A(f_k) = \begin{cases} 1 & \text{white} \\ f_k^{-1/2} & \text{pink (PSD} \propto 1/f)
    \end{cases}\quad f_{lo} \le f_k \le f_{hi},\ f_k > 0;\qquad A = 0 \text{ otherwise},

    u_d(t) = \mathrm{IDFT}\{U_d\}\ \text{scaled so that}\ \sqrt{\overline{u_d^2}} = \mathrm{rms}_d .

Why a multisine rather than filtered Gaussian noise: the band edges are exact (no filter skirt
exciting the rig outside the band), the PSD has exactly the requested shape with no random
dips, and the RMS per drive is exact. Because the phases are independent across drives, the
expected cross-spectrum between two drives is zero: the drives are mutually uncorrelated. A
Welch segment (much shorter than ``T``) sees a sum of many random-phase lines, i.e. practically
Gaussian noise, so the H1 averaging of :mod:`coach_rig_ros.iteration.frf` works as with random
noise.

Fade-in/out: a half-cosine (Hann) taper of ``fade`` seconds at each end lets the actuators start
and stop from rest. The RMS refers to the untapered signal: the tapers lower the RMS of the
whole record to :math:`\mathrm{rms}_d\sqrt{1 - 5\,t_{fade}/(4T)}` (the energy of two
half-cosine ramps is ``3/8`` of their length each).

Units: the drive unit of the channel (m for displacement actuators, N for force actuators).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError


class NoiseError(CoachRigError, ValueError):
    """Invalid noise-drive request."""


@dataclass(frozen=True)
class NoiseConfig(ConfigModel):
    """Identification noise drive.

    Attributes:
        duration: record length ``T`` [s].
        band: ``(f_lo, f_hi)`` excited band [Hz]; DC is never excited.
        spectrum: ``"white"`` (flat PSD) or ``"pink"`` (PSD proportional to 1/f).
        rms: RMS per drive in drive units (m or N); one value for all drives or one per drive.
        force_rms: RMS [N] of force drives (pairwise control) when ``rms`` is one value: a job
            that knows its drive units (:func:`coach_rig_ros.iteration.job.run_job`) expands
            ``rms`` to one value per drive, ``force_rms`` for drives in N.
        seed: seed of the random phases (``numpy.random.default_rng``).
        fade: length of the half-cosine fade-in and fade-out [s] (0 = none).
    """

    invalid: ClassVar[type[Exception]] = NoiseError

    duration: float = 60.0
    band: tuple[float, float] = (0.5, 50.0)
    spectrum: Literal["white", "pink"] = "pink"
    rms: tuple[float, ...] = (1e-3,)
    force_rms: float = 4000.0
    seed: int = 0
    fade: float = 1.0

    def validate(self) -> None:
        """Cross-field checks (raise ``ValueError``; wrapped into a ``ConfigError`` on load)."""
        lo, hi = self.band
        if not (self.duration > 0):
            raise ValueError(f"noise duration must be > 0 s, got {self.duration}")
        if not (0 <= lo < hi):
            raise ValueError(f"noise band must satisfy 0 <= f_lo < f_hi, got {self.band}")
        if not self.rms or any(not (r > 0) for r in self.rms):
            raise ValueError(f"noise rms must be one or more values > 0, got {self.rms}")
        if not (self.force_rms > 0):
            raise ValueError(f"noise force_rms must be > 0 N, got {self.force_rms}")
        if not (0 <= 2 * self.fade < self.duration):
            raise ValueError(f"noise fade must satisfy 0 <= 2*fade < duration, got {self.fade}")
        if self.spectrum not in ("white", "pink"):
            raise ValueError(f"noise spectrum must be 'white' or 'pink', got {self.spectrum!r}")


def fade_window(n_samples: int, n_fade: int) -> np.ndarray:
    """Half-cosine fade-in over the first and fade-out over the last ``n_fade`` samples."""
    w = np.ones(n_samples)
    if n_fade > 0:
        ramp = 0.5 * (1.0 - np.cos(np.pi * np.arange(n_fade) / n_fade))
        w[:n_fade] = ramp
        w[n_samples - n_fade:] = ramp[::-1]
    return w


def noise_drive(config: NoiseConfig, n_drives: int, sample_rate: float) -> np.ndarray:
    """Independent random-phase multisine drives, samples x drives (see the module docstring).

    Args:
        config: band, spectrum, RMS, seed and fade.
        n_drives: number of drive channels ``m``.
        sample_rate: [Hz]; ``band[1]`` must not exceed the Nyquist frequency.

    Returns:
        ``(round(duration * sample_rate), n_drives)`` float64 array in drive units.
    """
    if n_drives < 1:
        raise NoiseError(f"noise_drive: n_drives must be >= 1, got {n_drives}")
    if not (sample_rate > 0):
        raise NoiseError(f"noise_drive: sample_rate must be > 0, got {sample_rate}")
    lo, hi = config.band
    if hi > sample_rate / 2:
        raise NoiseError(f"noise_drive: band upper limit {hi} Hz exceeds Nyquist "
                         f"{sample_rate / 2} Hz")
    if len(config.rms) not in (1, n_drives):
        raise NoiseError(f"noise_drive: {len(config.rms)} rms values for {n_drives} drives "
                         "(give one value or one per drive)")
    n = round(config.duration * sample_rate)
    freq = np.fft.rfftfreq(n, 1.0 / sample_rate)
    lines = (freq >= lo) & (freq <= hi) & (freq > 0)
    if not lines.any():
        raise NoiseError(f"noise_drive: band {config.band} Hz contains no DFT line at "
                         f"resolution {sample_rate / n:.4g} Hz")
    amp = np.zeros(freq.size)
    amp[lines] = 1.0 if config.spectrum == "white" else freq[lines] ** -0.5
    rng = np.random.default_rng(config.seed)
    phase = rng.uniform(0.0, 2.0 * np.pi, size=(freq.size, n_drives))
    spec = amp[:, None] * np.exp(1j * phase)
    if n % 2 == 0:
        spec[-1] = spec[-1].real  # the Nyquist line of an even-length record is real
    x = np.fft.irfft(spec, n=n, axis=0)
    rms = np.broadcast_to(np.asarray(config.rms, dtype=np.float64), (n_drives,))
    x *= rms / np.sqrt(np.mean(x**2, axis=0))
    x *= fade_window(n, round(config.fade * sample_rate))[:, None]
    return x
