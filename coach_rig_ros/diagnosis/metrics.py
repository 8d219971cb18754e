r"""Correlation quality of a run, before and after a model extension (the *gain*).

:class:`Metrics` of a correlation for targets (the recorded accelerations) and non-targets
(strains, damper strokes, spindle forces): mean/max TDDI, mean :math:`D_{rel}`, channels with
:math:`D_{rel}` inside 0.53-1.8, band-energy error (mean :math:`|\rho|` over the unmasked
cells) and the median :math:`|\ln D_{rel}|`; :func:`relative_gain` is
:math:`(m_{before} - m_{after}) / m_{before}` (> 0 = better).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from coach_rig_ros.diagnosis.discrepancy import DiscrepancyPicture
from coach_rig_ros.signals.correlation import CorrelationResult


def _clean(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


@dataclass(frozen=True)
class SetMetrics:
    """Correlation quality of a channel set (module docstring, step 6)."""

    n_channels: int
    mean_tddi: float
    max_tddi: float
    mean_drel: float
    n_drel_in_band: int
    band_energy_error: float
    median_abs_log_drel: float

    def to_dict(self) -> dict[str, Any]:
        return {k: (_clean(v) if isinstance(v, float) else v) for k, v in vars(self).items()}


@dataclass(frozen=True)
class Metrics:
    """Targets and non-targets of one correlation."""

    targets: SetMetrics
    non_targets: SetMetrics

    def to_dict(self) -> dict[str, Any]:
        return {"targets": self.targets.to_dict(), "non_targets": self.non_targets.to_dict()}


def _set_metrics(result: CorrelationResult, rho: np.ndarray, names: Sequence[str]
                 ) -> SetMetrics:
    if not names:
        return SetMetrics(0, math.nan, math.nan, math.nan, 0, math.nan, math.nan)
    idx = [result.names.index(n) for n in names]
    ch = [result.channels[i] for i in idx]
    g = np.array([c.tddi for c in ch])
    d = np.array([c.drel for c in ch])
    r = np.abs(rho[idx]).ravel()
    r = r[np.isfinite(r)]
    dpos = d[np.isfinite(d) & (d > 0)]
    return SetMetrics(len(ch), float(np.nanmean(g)), float(np.nanmax(g)), float(np.nanmean(d)),
                      int(sum(c.drel_in_band for c in ch)),
                      float(r.mean()) if r.size else math.nan,
                      float(np.median(np.abs(np.log(dpos)))) if dpos.size else math.nan)


def metrics(result: CorrelationResult, picture: DiscrepancyPicture,
            non_targets: Sequence[str] | None = None) -> Metrics:
    """:class:`Metrics` of ``result``; targets/non-targets and :math:`\\rho` from its
    ``picture`` (``non_targets``: only these of the picture's non-targets, e.g. the channels a
    rig's boundary does not impose)."""
    t = picture.targets.channels
    nt = picture.non_targets.channels
    if non_targets is not None:
        keep = set(non_targets)
        nt = tuple(n for n in nt if n in keep)
    return Metrics(_set_metrics(result, picture.log_ratio, t),
                   _set_metrics(result, picture.log_ratio, nt))


GAIN_KEYS = ("mean_tddi", "max_tddi", "band_energy_error", "median_abs_log_drel")


def relative_gain(before: Metrics, after: Metrics) -> dict[str, dict[str, float]]:
    """``{set: {metric: (before - after) / before}}`` for :data:`GAIN_KEYS` (> 0 = better)."""
    out: dict[str, dict[str, float]] = {}
    for s in ("targets", "non_targets"):
        b, a = getattr(before, s), getattr(after, s)
        out[s] = {}
        for k in GAIN_KEYS:
            vb, va = getattr(b, k), getattr(a, k)
            out[s][k] = (vb - va) / vb if math.isfinite(vb) and vb > 0 else math.nan
    return out


__all__ = ["GAIN_KEYS", "Metrics", "SetMetrics", "metrics", "relative_gain"]
