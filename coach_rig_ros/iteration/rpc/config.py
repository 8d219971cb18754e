"""Iteration settings: :class:`IterationConfig` (YAML ``iteration`` section, JSON round trip) and
the iteration errors (:class:`IterationError`, :class:`IterationConfigError`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Literal

from coach_rig_ros.channels import config_dir
from coach_rig_ros.config import ConfigError, ConfigModel, build, load_yaml
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.iteration.frf import WelchConfig
from coach_rig_ros.iteration.inverse import InverseConfig
from coach_rig_ros.iteration.noise import NoiseConfig


class IterationError(CoachRigError):
    """Invalid iteration input, plant output or state."""


class IterationConfigError(IterationError, ValueError):
    """Invalid :class:`IterationConfig` (a ``ValueError`` so config loading names the key)."""


@dataclass(frozen=True)
class IterationConfig(ConfigModel):
    """Iteration settings (built from YAML with :meth:`from_dict`; unknown keys rejected).

    Attributes:
        n_drives: number of drive channels ``m`` (actuators).
        sample_rate: [Hz] of drives, responses and targets.
        max_iterations: last iteration index (iteration 0 is ``u0 = J w``).
        target_tddi: stop when the mean TDDI of an accepted iteration is at or below this.
        gain: global iteration gain :math:`\\alpha` in (0, 10]; on a linear plant with an exact
            FRF values above 1 overshoot and values of 2 or more diverge (the guard then
            reverts and reduces the gain). Typical: 0.5-1.
        drive_gains: per-drive gains ``g`` (one per drive) or ``None`` for all 1.
        response_weights: ``W`` diagonal (one per response, >= 0) or ``None`` for all 1.
        response_scaling: ``"unit"`` -- ``W`` acts on the responses in their own units;
            ``"target_rms"`` -- each weight is divided by the squared RMS of its (in-band)
            target, :math:`W_r = w_r / \\sigma_{w,r}^2`, so the inverse minimises the *relative*
            error of every channel, as TDDI measures it. Needed when targets of different
            units are iterated together (accelerations [m/s^2] beside spindle forces [N]:
            unscaled, the forces' 1e4-times larger numbers decide the least-squares fit alone).
        inverse: regularisation method, epsilon and band (:class:`InverseConfig`).
        frf_update: re-estimate H1 from the accumulated iteration records (:mod:`.loop`).
        frf_forgetting: weight (0, 1] of earlier spectra at each FRF update.
        acceleration: ``"none"`` -- the classic RPC update; ``"anderson"`` -- multisecant
            (Anderson) acceleration from the measured runs (:mod:`.loop`, step 4a).
        anderson_depth: most earlier runs the Anderson step combines (>= 1).
        divergence_factor: revert when the mean TDDI exceeds this factor times the best (> 1).
        gain_reduction: gain multiplier on a revert (0, 1).
        min_gain: stop as ``stalled`` when the gain falls below this.
        evaluate_in_band: compute TDDI / errors on signals band-limited to ``inverse.band``.
        target_fade: half-cosine taper [s] applied to both ends of the target (0 = none). A
            measured record starts and ends in motion; untapered, the initial drive
            :math:`u_0 = J w` jumps at t = 0 and the start transient (clipped by the actuator
            limits) dominates the pseudo-damage of the response. RPC practice: 1-2 s.
        welch: spectral estimation settings.
        noise: identification noise drive.
    """

    invalid: ClassVar[type[Exception]] = IterationConfigError
    invalid_prefix: ClassVar[str] = "iteration config: "

    n_drives: int
    sample_rate: float
    max_iterations: int = 10
    target_tddi: float = 0.05
    gain: float = 0.8
    drive_gains: tuple[float, ...] | None = None
    response_weights: tuple[float, ...] | None = None
    response_scaling: Literal["unit", "target_rms"] = "unit"
    inverse: InverseConfig = field(default_factory=InverseConfig)
    frf_update: bool = False
    frf_forgetting: float = 1.0
    acceleration: Literal["none", "anderson"] = "none"
    anderson_depth: int = 5
    divergence_factor: float = 1.2
    gain_reduction: float = 0.5
    min_gain: float = 0.02
    evaluate_in_band: bool = True
    target_fade: float = 0.0
    welch: WelchConfig = field(default_factory=WelchConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)

    def validate(self) -> None:
        """Cross-field checks (raise ``ValueError`` naming the key)."""
        if self.n_drives < 1:
            raise ValueError(f"n_drives must be >= 1, got {self.n_drives}")
        if not (self.sample_rate > 0):
            raise ValueError(f"sample_rate must be > 0, got {self.sample_rate}")
        if not (self.target_fade >= 0):
            raise ValueError(f"target_fade must be >= 0, got {self.target_fade}")
        if self.max_iterations < 0:
            raise ValueError(f"max_iterations must be >= 0, got {self.max_iterations}")
        if not (self.target_tddi >= 0):
            raise ValueError(f"target_tddi must be >= 0, got {self.target_tddi}")
        if not (0 < self.gain <= 10):
            raise ValueError(f"gain must be in (0, 10], got {self.gain}")
        if self.drive_gains is not None and (
                len(self.drive_gains) != self.n_drives or any(not (g > 0) for g in
                                                              self.drive_gains)):
            raise ValueError(f"drive_gains must be {self.n_drives} values > 0, "
                             f"got {self.drive_gains}")
        if self.response_weights is not None and (
                any(not (w >= 0) for w in self.response_weights)
                or not any(w > 0 for w in self.response_weights)):
            raise ValueError(f"response_weights must be >= 0 and not all 0, "
                             f"got {self.response_weights}")
        if self.response_scaling not in ("unit", "target_rms"):
            raise ValueError(f"response_scaling must be 'unit' or 'target_rms', "
                             f"got {self.response_scaling!r}")
        if self.acceleration not in ("none", "anderson"):
            raise ValueError(f"acceleration must be 'none' or 'anderson', "
                             f"got {self.acceleration!r}")
        if self.anderson_depth < 1:
            raise ValueError(f"anderson_depth must be >= 1, got {self.anderson_depth}")
        if not (0 < self.frf_forgetting <= 1):
            raise ValueError(f"frf_forgetting must be in (0, 1], got {self.frf_forgetting}")
        if not (self.divergence_factor > 1):
            raise ValueError(f"divergence_factor must be > 1, got {self.divergence_factor}")
        if not (0 < self.gain_reduction < 1):
            raise ValueError(f"gain_reduction must be in (0, 1), got {self.gain_reduction}")
        if not (0 < self.min_gain <= self.gain):
            raise ValueError(f"min_gain must be in (0, gain], got {self.min_gain}")
        if self.inverse.band[1] > self.sample_rate / 2:
            raise ValueError(f"inverse.band {self.inverse.band} exceeds Nyquist "
                             f"{self.sample_rate / 2} Hz")
        lo, hi = self.noise.band
        if self.inverse.band[0] < lo or self.inverse.band[1] > hi:
            raise ValueError(f"inverse.band {self.inverse.band} Hz must lie inside noise.band "
                             f"{self.noise.band} Hz (H is only identified there)")
        if self.noise.duration * self.sample_rate < self.welch.nperseg:
            raise ValueError(f"noise.duration {self.noise.duration} s is shorter than one "
                             f"welch segment ({self.welch.nperseg} samples)")
        if len(self.noise.rms) not in (1, self.n_drives):
            raise ValueError(f"noise.rms has {len(self.noise.rms)} values for "
                             f"{self.n_drives} drives")

    @classmethod
    def from_yaml(cls, path: str | Path | None = None, **overrides: Any) -> IterationConfig:
        """Load the ``iteration`` section of ``path`` (default: bundled ``iteration.yaml``).

        ``overrides`` replace top-level keys before validation (e.g. ``n_drives=11``).
        """
        p = Path(path) if path is not None else config_dir() / "iteration.yaml"
        raw = load_yaml(p)
        if not isinstance(raw, dict) or "iteration" not in raw:
            raise ConfigError(f"{p}: missing top-level key 'iteration'")
        section = dict(raw["iteration"] or {})
        section.update(overrides)
        return build(cls, section, source=str(p), key="iteration")


