"""Mode-truncation study (thesis 3.3, figures 20-23): how many body modes does the coach need?

The same coloured-noise drive (pink spindle displacement noise 0.5-50 Hz through the 10-channel
rig, displacement control) excites coaches whose Craig-Bampton bodies keep different numbers of
fixed-interface normal modes (thesis: 100 / 170 / 290 modes = 23 / 31 / 42 Hz). For every
channel the response PSDs are compared with the richest model in the evaluation band: the
channels whose band energy changes most with truncation are plotted (PSD overlays, log y, as in
the thesis) and every channel's energy ratio per band is written to ``modes_study.json``.

Energy ratio of model m, channel c, band b: ``E_m(c, b) / E_ref(c, b)`` with E the PSD integrated
over the band (:mod:`coach_rig_ros.signals.bands`); "differs most" ranks channels by the largest
``|log10 ratio|`` over bands and models.

One eigen-solution serves every count: the bodies are cut from the reduction of the largest
(``reduce_modes``, the mode ladder of :mod:`coach_rig_ros.structure.craig_bampton`).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.formats.atomic import atomic_write
from coach_rig_ros.iteration.noise import NoiseConfig, noise_drive
from coach_rig_ros.rig.chain import ActuatorChain
from coach_rig_ros.rig.layout import load_layout
from coach_rig_ros.signals.bands import DEFAULT_BANDS, band_energies
from coach_rig_ros.signals.psd import PSDConfig, welch_psd
from coach_rig_ros.simulation import ModelSpec, accelerometer_points, simulate
from coach_rig_ros.timehistory import TimeHistory


class StudyError(CoachRigError):
    """Invalid study settings."""


@dataclass(frozen=True)
class ModeVariant:
    """One truncation: fixed-interface modes kept, highest fixed-interface frequency [Hz],
    orthonormalised modes in the flex body, and its responses."""

    n_fixed_modes: int
    cutoff_hz: float
    n_body_modes: int
    response: TimeHistory


@dataclass(frozen=True)
class ModesStudy:
    variants: tuple[ModeVariant, ...]
    frequencies: np.ndarray
    psd: np.ndarray  # (variants, frequencies, channels)
    energy_ratio: np.ndarray  # (variants, bands, channels) vs the richest variant
    ranked: tuple[str, ...]  # channels by largest |log10 ratio|, most affected first

    @property
    def names(self) -> tuple[str, ...]:
        return self.variants[0].response.names


def run_modes_study(mode_counts: Sequence[int], spec: ModelSpec, duration_s: float = 60.0,
                    rms_m: float = 0.002, seed: int = 0,
                    bands: tuple[tuple[float, float], ...] = DEFAULT_BANDS) -> ModesStudy:
    """Simulate the same drive on every truncation (see module docstring)."""
    from coach_rig_ros.structure.bodyinwhite import build_body, load_body_config
    from coach_rig_ros.structure.craig_bampton import CBOptions, build_flex_body
    from coach_rig_ros.vehicle.coach import coach_simulator

    counts = sorted({int(n) for n in mode_counts})
    if len(counts) < 2 or counts[0] < 1:
        raise StudyError(f"need at least two positive mode counts, got {list(mode_counts)}")
    layout = load_layout("10ch")
    fs = 512.0
    noise = NoiseConfig(duration=duration_s, band=(0.5, 50.0), spectrum="pink", rms=(rms_m,),
                        seed=seed, fade=min(2.0, duration_s / 10))
    drive = noise_drive(noise, layout.n_channels, fs)
    actuated, _report = ActuatorChain(layout, "displacement", fs).actuated(drive)
    spindle = TimeHistory(layout.names, ("m",) * layout.n_channels, fs, actuated)
    overrides = {} if spec.element_length is None else {"element_length": spec.element_length}
    model = build_body(load_body_config(spec.body_config, **overrides))
    variants = []
    for n in counts:
        fb = build_flex_body(model, CBOptions(n_modes=n), sensor_points=accelerometer_points(),
                             cache_dir=spec.cache_dir, reduce_modes=counts[-1])
        sim = coach_simulator(fb.flex, spec.vehicle_config, damping=spec.damping)
        variants.append(ModeVariant(n, float(np.max(fb.fixed_interface_hz)),
                                    fb.flex.n_modes, simulate(sim, spindle)))
    psd_cfg = PSDConfig(segment_s=min(8.0, duration_s / 4))
    psds = [welch_psd(v.response.data, fs, psd_cfg) for v in variants]
    energies = np.stack([band_energies(p, bands) for p in psds])  # (v, bands, ch)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = energies / energies[-1]
        log_ratio = np.abs(np.log10(np.where(ratio > 0, ratio, 1.0)))  # undefined -> 0
    score = np.max(np.where(np.isfinite(log_ratio), log_ratio, 0.0), axis=(0, 1))
    names = variants[0].response.names
    ranked = tuple(names[i] for i in np.argsort(-score, kind="stable"))
    return ModesStudy(tuple(variants), psds[0].frequencies,
                      np.stack([p.values for p in psds]), ratio, ranked)


def write_modes_study(study: ModesStudy, out_dir: str | Path, n_plot: int = 4,
                      bands: tuple[tuple[float, float], ...] = DEFAULT_BANDS,
                      fmax: float = 50.0) -> Path:
    """``modes_study.json`` + ``modes_study.png`` (PSD overlays of the most affected channels)."""
    from matplotlib.figure import Figure

    from coach_rig_ros.channels import load_catalog

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = study.names
    cat = load_catalog()
    doc = {
        "variants": [{"n_fixed_modes": v.n_fixed_modes, "cutoff_hz": v.cutoff_hz,
                      "n_body_modes": v.n_body_modes} for v in study.variants],
        "bands": [list(b) for b in bands],
        "reference": study.variants[-1].n_fixed_modes,
        "most_affected": list(study.ranked[:10]),
        "energy_ratio": {n: [[None if not np.isfinite(x) else float(x)
                              for x in study.energy_ratio[v, :, j]]
                             for v in range(len(study.variants))]
                         for j, n in enumerate(names)},
    }
    with atomic_write(out / "modes_study.json", "w", encoding="utf-8") as f:
        f.write(json.dumps(doc, indent=1))
    show = study.ranked[:n_plot]
    fig = Figure(figsize=(11, 2.6 * ((len(show) + 1) // 2)), dpi=110)
    keep = study.frequencies <= fmax
    for k, name in enumerate(show):
        ax = fig.add_subplot((len(show) + 1) // 2, 2, k + 1)
        j = names.index(name)
        for v, var in enumerate(study.variants):
            ax.semilogy(study.frequencies[keep], study.psd[v, keep, j], lw=1,
                        label=f"{var.n_body_modes} modes ({var.n_fixed_modes} fixed-interface, "
                              f"to {var.cutoff_hz:.0f} Hz)")
        unit = cat[name].unit if name in cat else ""
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel(f"PSD [({unit})²/Hz]" if "/" in unit else f"PSD [{unit}²/Hz]")
        ax.grid(True, which="both", alpha=0.3)
        if k == 0:
            ax.legend(fontsize=7)
    fig.suptitle("Mode truncation: responses that differ most (pink spindle noise, 10-ch rig)")
    fig.tight_layout()
    with atomic_write(out / "modes_study.png", "wb") as f:
        fig.savefig(f, format="png")
    return out / "modes_study.png"
