"""Modal damping laws of the flexible body (thesis section 3.4), as validated config.

Adams expresses the modal damping ratio ``CRATIO`` of a flex-body mode as a function of the mode
frequency ``FXFREQ`` [Hz] and number ``FXMODE`` (1-based). ``IF(e: a, b, c)`` returns ``a`` for
``e < 0``, ``b`` for ``e = 0`` and ``c`` for ``e > 0``. The laws here:

* ``adams_default`` — ``IF(FXFREQ-100: 0.01, 0.1, IF(FXFREQ-1000: 0.1, 1.0, 1.0))``: 1 % below
  100 Hz, 10 % from 100 Hz to below 1 kHz, 100 % from 1 kHz.
* ``constant`` — ``ratio`` for every flexible mode.
* ``step`` — ``STEP(FXFREQ, f0, ratio, range_hz, ratio1)`` with Adams's cubic STEP
  ``h0 + (h1 - h0) Δ² (3 - 2Δ)``, ``Δ = (f - f0)/(range - f0)`` clamped to [0, 1]
  (thesis damping expression #1: ``STEP(FXFREQ, 0, DAMP_RATIO, DAMP_RANGE, 1)``, optimum
  DAMP_RATIO = 11.6 %, DAMP_RANGE = 128 Hz, table 3).
* ``banded`` — nested IF over ascending ``band_edges_hz`` (thesis damping expression #2:
  ``IF(FXFREQ-10: R1, R1, IF(FXFREQ-20: R2, R2, IF(FXFREQ-40: R3, R3, IF(FXFREQ-200: R4, R4,
  1.0))))``, i.e. a mode exactly on an edge takes the lower band's ratio; optimum R1..R4 = 3.4,
  9.2, 27.0, 21.1 %, table 4); ``above_ratio`` beyond the last edge.

``overrides`` (``{mode number: ratio}``, 1-based like FXMODE, counting rigid-body modes) replace
the law for single modes. Rigid-body modes (the first ``n_rigid`` modes, or |f| below
``rigid_tol_hz``) always get zero damping — they carry no structural strain.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from coach_rig_ros import config as cfgmod
from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError


class DampingError(CoachRigError):
    """Invalid damping law or a law that does not fit the mode set."""


@dataclass(frozen=True)
class DampingLaw(ConfigModel):
    """Modal damping law (see module docstring). Ratios are fractions of critical (0.01 = 1 %)."""

    kind: Literal["adams_default", "constant", "step", "banded"] = "adams_default"
    ratio: float = 0.01
    step_f0_hz: float = 0.0
    step_range_hz: float = 100.0
    step_ratio1: float = 1.0
    band_edges_hz: tuple[float, ...] = (10.0, 20.0, 40.0, 200.0)
    band_ratios: tuple[float, ...] = (0.034, 0.092, 0.27, 0.211)
    above_ratio: float = 1.0
    overrides: dict[int, float] = field(default_factory=dict)
    rigid_tol_hz: float = 0.1

    def validate(self) -> None:
        ratios = [self.ratio, self.step_ratio1, self.above_ratio, *self.band_ratios,
                  *self.overrides.values()]
        if any(not (np.isfinite(r) and r >= 0) for r in ratios):
            raise ValueError(f"damping ratios must be finite and >= 0, got {ratios}")
        if self.kind == "step" and not self.step_range_hz > self.step_f0_hz:
            raise ValueError(f"step_range_hz ({self.step_range_hz}) must exceed step_f0_hz "
                             f"({self.step_f0_hz})")
        if self.kind == "banded":
            e = np.asarray(self.band_edges_hz)
            if len(self.band_ratios) != len(e) or e.size == 0:
                raise ValueError(f"band_ratios needs one ratio per band edge "
                                 f"({len(e)} edges, {len(self.band_ratios)} ratios)")
            if np.any(np.diff(e) <= 0):
                raise ValueError(f"band_edges_hz must increase, got {list(e)}")
        bad = [m for m in self.overrides if m < 1]
        if bad:
            raise ValueError(f"overrides: mode numbers are 1-based, got {bad[0]}")


PRESETS: dict[str, DampingLaw] = {
    "adams_default": DampingLaw(kind="adams_default"),
    "thesis_step": DampingLaw(kind="step", ratio=0.116, step_range_hz=128.0, step_ratio1=1.0),
    "thesis_nested_if": DampingLaw(kind="banded", band_edges_hz=(10.0, 20.0, 40.0, 200.0),
                                   band_ratios=(0.034, 0.092, 0.27, 0.211), above_ratio=1.0),
}


def damping_law(spec: str | dict[str, Any] | DampingLaw, source: str = "<damping>") -> DampingLaw:
    """A law from a preset name (:data:`PRESETS`), a plain mapping (YAML) or a law."""
    if isinstance(spec, DampingLaw):
        return spec
    if isinstance(spec, str):
        try:
            return PRESETS[spec]
        except KeyError:
            raise DampingError(f"{source}: unknown damping preset {spec!r}; presets: "
                               f"{', '.join(PRESETS)}") from None
    return cfgmod.build(DampingLaw, spec, source=source)


def adams_step(x: np.ndarray, x0: float, h0: float, x1: float, h1: float) -> np.ndarray:
    """Adams ``STEP(x, x0, h0, x1, h1)``: cubic ``h0 + (h1-h0) Δ² (3-2Δ)``, clamped."""
    d = np.clip((np.asarray(x, dtype=float) - x0) / (x1 - x0), 0.0, 1.0)
    return h0 + (h1 - h0) * d * d * (3.0 - 2.0 * d)


def modal_damping_ratios(freqs_hz: np.ndarray, law: DampingLaw | str | dict[str, Any],
                         n_rigid: int | None = None) -> np.ndarray:
    """Damping ratio ζ per mode (fraction of critical) for mode frequencies ``freqs_hz``.

    Rigid-body modes (first ``n_rigid`` if given, else |f| < ``law.rigid_tol_hz``) get 0.
    """
    lw = damping_law(law)
    f = np.asarray(freqs_hz, dtype=float)
    if lw.kind == "adams_default":
        z = np.where(f < 100.0, 0.01, np.where(f < 1000.0, 0.1, 1.0))
    elif lw.kind == "constant":
        z = np.full(f.shape, lw.ratio)
    elif lw.kind == "step":
        z = adams_step(f, lw.step_f0_hz, lw.ratio, lw.step_range_hz, lw.step_ratio1)
    else:
        edges = np.asarray(lw.band_edges_hz)
        vals = np.append(np.asarray(lw.band_ratios), lw.above_ratio)
        z = vals[np.searchsorted(edges, f, side="left")]
    z = np.array(z, dtype=float)
    for mode, r in lw.overrides.items():
        if mode > f.size:
            raise DampingError(f"damping override for mode {mode}, but the body has only "
                               f"{f.size} modes")
        z[mode - 1] = r
    rigid = np.zeros(f.shape, bool)
    if n_rigid is not None:
        rigid[:n_rigid] = True
    else:
        rigid = np.abs(f) < lw.rigid_tol_hz
    z[rigid] = 0.0
    return z
