r"""Data quality of a measured channel: faults of the instrument, not of the coach.

A durability engineer screens every channel of a measurement before analysing it: an amplifier
range set too small clips the peaks, a loose connector drops out or holds the last value, a
dead channel records nothing. Such a channel differs from any model in ways no extension of the
model names, and left in the evidence it either looks like a model error (where it is large) or
hides one (where it is not). :func:`channel_faults` finds these faults by comparing every
measured channel with the same channel of a reference simulation of the same test (the nominal
model's run): a physical saturation the model also has -- a bump stop limiting a suspension
stroke, a tyre leaving the road so its vertical force sits at zero -- is physics, not a fault.

Faults (:class:`ChannelFault` ``kind``):

* ``non-finite`` -- NaN or infinite samples (a transmission or conversion error).
* ``flat`` -- the channel does not vary at all (std 0: a dead channel or a broken cable) while
  the model's does.
* ``stuck`` -- a run of identical consecutive samples at least ``stuck_s`` long (a dropout, a
  sample-and-hold after a lost connection; a live analogue channel digitised with sensor noise
  never repeats its value for that long) that the model's channel does not have.
* ``clipped`` -- a pile-up of samples at an extreme of the range. Let :math:`x_{\max}`,
  :math:`x_{\min}` be the channel's extremes and :math:`b` = ``clip_band``; the *pile-up*
  of the upper side is the share of samples with :math:`x \ge x_{\max} - b (x_{\max} -
  x_{\min})` (the lower side likewise). A random vibration response has a tail that thins out
  towards its extreme: only the few samples of the largest peaks are in that band (median share
  0.1 % over the channels of the suite's 30 s bags, at most 2 % -- the strokes at their bump
  stops). A signal clipped at :math:`\pm c` piles every sample beyond :math:`c` into it (a
  Gaussian clipped at 1.5 x rms: 6.7 % per side, spread over the band by the sensor noise and
  the DAQ's anti-alias filter, which act after the clip). The side is clipped when its pile-up is at
  least ``clip_fraction`` *and* ``clip_ratio`` times the model's pile-up on the same side
  (counted at least one sample), so a saturation the model reproduces is not a fault; and
  only where the model's response goes beyond the pile-up's level by more than the band's
  width: a physical bound stops the model there too (a tyre lifting off more often on
  another road piles the measured wheel force up at zero, 3.7 % of the samples against the
  model's 0.18 % on one no-effect bag of the suite, but the model's force never goes below
  zero either), an amplifier's range does not.
  Measured on the realistic suite (30 s bags, 54 channels, both sides, 12 worlds): the
  largest measured/model ratio of an unclipped channel 20.4 at a pile-up of 3.7 % (the tyre
  lifting off above, at the model's own bound); the channel clipped at 1.5 x rms: 8.2 % and
  252 x, at 0.62 g where the model reaches 1.25 g.

What is not detected here: spikes, offsets and drifts, a wrong calibration factor or sign --
those are within the signal's range and the model's band energies see them as a model error of
one channel (a gain error is a rotated or mis-scaled sensor to the diagnosis).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.timehistory import TimeHistory

FaultKind = Literal["non-finite", "flat", "stuck", "clipped"]


@dataclass(frozen=True)
class QualityConfig(ConfigModel):
    """Data-quality screening of the measured channels (module docstring).

    Attributes:
        exclude: leave faulty channels out of the evidence (they are reported either way).
        clip_band: width of the extreme band, fraction of the channel's range (min to max).
        clip_fraction: share of the samples in that band from which a side is a pile-up.
        clip_ratio: and at least this many times the model's share on the same side.
        stuck_s: length [s] of a run of identical samples that is a dropout or hold.
    """

    exclude: bool = True
    clip_band: float = 0.05
    clip_fraction: float = 0.01
    clip_ratio: float = 20.0
    stuck_s: float = 0.1

    def validate(self) -> None:
        if not 0.0 < self.clip_band < 0.5:
            raise ValueError("clip_band must be in (0, 0.5)")
        if not 0.0 < self.clip_fraction < 1.0:
            raise ValueError("clip_fraction must be in (0, 1)")
        if self.clip_ratio < 1.0:
            raise ValueError("clip_ratio must be >= 1")
        if self.stuck_s <= 0.0:
            raise ValueError("stuck_s must be > 0")


@dataclass(frozen=True)
class ChannelFault:
    """A fault of one measured channel: ``kind``, the share of its samples affected, a
    readable ``detail`` (level, side, how it compares with the model)."""

    channel: str
    kind: FaultKind
    fraction: float
    detail: str

    def to_dict(self) -> dict[str, Any]:
        return {"channel": self.channel, "kind": self.kind, "fraction": self.fraction,
                "detail": self.detail}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ChannelFault:
        return cls(str(d["channel"]), d["kind"], float(d["fraction"]), str(d["detail"]))


def pile_up(x: np.ndarray, band: float) -> tuple[float, float]:
    """Share of the samples of ``x`` within ``band`` x its range of its maximum and of its
    minimum (upper, lower); (0, 0) for a constant signal."""
    hi, lo = float(np.max(x)), float(np.min(x))
    span = hi - lo
    if span <= 0.0:
        return 0.0, 0.0
    n = x.size
    return (np.count_nonzero(x >= hi - band * span) / n,
            np.count_nonzero(x <= lo + band * span) / n)


def constant_runs(x: np.ndarray, min_length: int) -> tuple[int, int]:
    """(longest run of identical consecutive samples, samples in runs of at least
    ``min_length``) of ``x``."""
    if x.size == 0:
        return 0, 0
    change = np.flatnonzero(np.diff(x) != 0.0)
    bounds = np.concatenate(([0], change + 1, [x.size]))
    lengths = np.diff(bounds)
    return int(lengths.max()), int(lengths[lengths >= min_length].sum())


def _clip_faults(name: str, x: np.ndarray, ref: np.ndarray | None, unit: str,
                 config: QualityConfig) -> list[ChannelFault]:
    m = pile_up(x, config.clip_band)
    s = pile_up(ref, config.clip_band) if ref is not None else (0.0, 0.0)
    floor = 1.0 / x.size
    faults = []
    rms = float(np.sqrt(np.mean(x * x)))
    width = config.clip_band * float(np.ptp(x))
    for side, (pm, ps), sign in (("upper", (m[0], s[0]), 1.0), ("lower", (m[1], s[1]), -1.0)):
        if pm >= config.clip_fraction and pm >= config.clip_ratio * max(ps, floor):
            y = sign * x
            level = sign * float(np.median(y[y >= float(np.max(y)) - width]))
            if ref is not None and float(np.max(sign * ref)) - sign * level <= width:
                continue   # the model reaches that level and no further: a physical bound
            faults.append(ChannelFault(
                name, "clipped", pm,
                f"{side} side clipped at {level:.4g} {unit} ({abs(level) / rms:.2g} x rms): "
                f"{pm:.1%} of the samples within {config.clip_band:.0%} of the range of the "
                f"extreme, the model {ps:.2%}"))
    return faults


def channel_faults(measured: TimeHistory, reference: TimeHistory | None = None,
                   config: QualityConfig | None = None) -> tuple[ChannelFault, ...]:
    """The faults of every channel of ``measured`` (module docstring), compared with the same
    channel of ``reference`` (the model's run of the same test; without one, or for a channel
    it lacks, every saturation counts as a fault). In the measured channel order."""
    cfg = config or QualityConfig()
    ref_names = {} if reference is None else {n: j for j, n in enumerate(reference.names)}
    stuck_n = max(2, round(cfg.stuck_s * measured.sample_rate))
    faults: list[ChannelFault] = []
    for j, name in enumerate(measured.names):
        x = np.asarray(measured.data[:, j], dtype=np.float64)
        ref = None if name not in ref_names else np.asarray(
            reference.data[:, ref_names[name]], dtype=np.float64)   # type: ignore[union-attr]
        unit = measured.units[j] if measured.units else ""
        bad = ~np.isfinite(x)
        if bad.any():
            faults.append(ChannelFault(name, "non-finite", float(bad.mean()),
                                       f"{int(bad.sum())} NaN or infinite samples"))
            continue
        if float(np.ptp(x)) == 0.0:
            if ref is None or float(np.ptp(ref)) > 0.0:
                faults.append(ChannelFault(name, "flat", 1.0,
                                           f"constant {x[0]:.4g} {unit} over the record"))
            continue
        longest, held = constant_runs(x, stuck_n)
        if longest >= stuck_n and (ref is None or constant_runs(ref, stuck_n)[0] < stuck_n):
            faults.append(ChannelFault(
                name, "stuck", held / x.size,
                f"holds one value for up to {longest / measured.sample_rate:.3g} s "
                f"({held / x.size:.1%} of the samples in runs >= {cfg.stuck_s:g} s)"))
        faults.extend(_clip_faults(name, x, ref, unit, cfg))
    return tuple(faults)


def faulty_channels(faults: Sequence[ChannelFault]) -> tuple[str, ...]:
    """The channels named by ``faults``, once each, in their order."""
    return tuple(dict.fromkeys(f.channel for f in faults))


__all__ = ["ChannelFault", "FaultKind", "QualityConfig", "channel_faults", "constant_runs",
           "faulty_channels", "pile_up"]
