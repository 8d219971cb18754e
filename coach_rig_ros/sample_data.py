"""Seeded band-limited random channel data in catalog units (demo and test input).

Not a vehicle simulation: each channel is independent Gaussian noise shaped by a zero-phase
Butterworth band-pass, scaled to a quantity-typical rms (0.05 g, 5 mm, 2 kN, 30 um/m). It stands
in for measured data wherever only the data path (bags, topics, replay) is exercised.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from coach_rig_ros.channels import ChannelCatalog, load_catalog
from coach_rig_ros.timehistory import TimeHistory

TYPICAL_RMS = {"acceleration": 0.05, "stroke": 5.0, "force": 2000.0, "strain": 30.0}


def random_channels(duration_s: float, sample_rate: float = 512.0,
                    names: tuple[str, ...] | None = None, seed: int = 0,
                    band_hz: tuple[float, float] = (0.5, 45.0),
                    catalog: ChannelCatalog | None = None,
                    start_time_ns: int = 1_700_000_000_000_000_000) -> TimeHistory:
    """``duration_s`` seconds of band-limited noise for ``names`` (default: all 58 channels)."""
    cat = catalog or load_catalog()
    names = cat.names if names is None else tuple(names)
    n = round(duration_s * sample_rate)
    rng = np.random.default_rng(seed)
    raw = rng.standard_normal((n, len(names)))
    sos = signal.butter(4, band_hz, btype="bandpass", fs=sample_rate, output="sos")
    shaped = signal.sosfiltfilt(sos, raw, axis=0) if n > 30 else raw
    shaped /= np.maximum(shaped.std(axis=0), 1e-300)
    scale = np.array([TYPICAL_RMS[cat[c].quantity] for c in names])
    return TimeHistory(names, cat.units_of(names), sample_rate, shaped * scale, start_time_ns,
                       source=f"random_channels(seed={seed})")
