r"""Correlation of a simulated against a measured multichannel history (thesis 2.10).

:func:`correlate` conditions both histories identically (:mod:`.conditioning`), then per channel

* TDDI :math:`G` (eq. 55-56, :mod:`.tddi`) and its mean over channels (eq. 57);
* pseudo-damage :math:`D = \sum n_i w(S_i)` of each signal (eq. 58-60; rainflow ASTM E1049-85,
  :mod:`.rainflow`; S-N curve :mod:`.damage`) and :math:`D_{rel} = D_s/D_m` (eq. 61) with the
  0.53-1.8 target band;
* Welch PSD (:mod:`.psd`), band energies and simulated/measured band ratios (:mod:`.bands`);
  optionally (``window_s``) the band energies of every segment of that length on its own
  (:func:`~.psd.segment_psds`: the periodograms Welch would average), for estimators that must
  not follow a few seconds of the record (the diagnosis's window median,
  :mod:`coach_rig_ros.diagnosis.discrepancy`);
* RMS of both conditioned signals, and the cross-correlation time-shift estimate (reported only);
* flags naming what misses a target.

The :class:`CorrelationResult` serialises to JSON (``to_dict``/``to_json``/``from_dict``)
following ``correlation_schema.json`` next to this module (:func:`validate_result_dict`).
Non-finite numbers (a flat measured channel) are written as JSON ``null``.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from importlib import resources
from typing import Any, ClassVar, Literal

import numpy as np

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.jsonio import from_json_value, json_value, schema_errors
from coach_rig_ros.signals.bands import (
    DEFAULT_BANDS,
    Band,
    band_energies,
    band_ratios,
    segment_band_energies,
    validate_bands,
)
from coach_rig_ros.signals.conditioning import (
    ConditioningConfig,
    check_alignment,
    condition,
    estimate_shifts,
)
from coach_rig_ros.signals.damage import DREL_BAND_DEFAULT, SNCurve, in_band
from coach_rig_ros.signals.psd import PSD, PSDConfig, segment_psds, welch_psd
from coach_rig_ros.signals.rainflow import RESIDUE_POLICIES, pseudo_damage
from coach_rig_ros.signals.tddi import TDDI_TARGET, tddi
from coach_rig_ros.timehistory import TimeHistory

SCHEMA_ID = "coach_rig_ros/correlation-result/1"
SCHEMA_FILE = "correlation_schema.json"

FLAG_TDDI = "tddi_above_target"
FLAG_DREL_LOW = "drel_below_band"
FLAG_DREL_HIGH = "drel_above_band"
FLAG_FLAT = "flat_measured"
FLAG_SHIFT = "time_shift"
FLAGS: tuple[str, ...] = (FLAG_TDDI, FLAG_DREL_LOW, FLAG_DREL_HIGH, FLAG_FLAT, FLAG_SHIFT)
"""Per-channel flags: TDDI > target; D_rel below / above the band (or undefined: both flags
absent and ``drel`` null); flat (zero-variance) measured channel; estimated time shift of at
least one sample."""


class CorrelationError(CoachRigError):
    """Invalid correlation config or a result dict that does not follow the schema."""


@dataclass(frozen=True)
class CorrelationConfig(ConfigModel):
    """Everything :func:`correlate` needs, built once from a plain dict (YAML).

    Attributes:
        conditioning: mean removal, low-pass, shift estimate (:class:`ConditioningConfig`).
        psd: Welch parameters (:class:`PSDConfig`).
        bands: frequency bands ``(lo, hi)`` [Hz] for band energies.
        beta: Basquin slope (thesis: 6).
        knee_range: endurance range for every channel (channel unit), ``None`` = no knee.
        knee_ranges: per-channel override of ``knee_range`` {name: range}.
        residue: rainflow residue policy, ``"half"`` (ASTM 5.4.4) or ``"repeat"`` (5.4.5).
        drel_band: target band of D_rel (thesis: 0.53-1.8).
        tddi_target: TDDI target (thesis: 0.3).
        window_s: segment length [s] of the per-segment band energies (``psd``'s window,
            overlap and detrend); None: not computed.
    """

    read_error: ClassVar[type[Exception]] = CorrelationError
    config_key: ClassVar[str] = "correlation"

    conditioning: ConditioningConfig = field(default_factory=ConditioningConfig)
    psd: PSDConfig = field(default_factory=PSDConfig)
    bands: tuple[tuple[float, float], ...] = DEFAULT_BANDS
    beta: float = 6.0
    knee_range: float | None = None
    knee_ranges: dict[str, float] = field(default_factory=dict)
    residue: Literal["half", "repeat"] = "half"
    drel_band: tuple[float, float] = DREL_BAND_DEFAULT
    tddi_target: float = TDDI_TARGET
    window_s: float | None = None

    def __post_init__(self) -> None:
        if self.window_s is not None and not (math.isfinite(self.window_s)
                                              and self.window_s > 0):
            raise CorrelationError(f"correlation.window_s must be > 0 (or null), "
                                   f"got {self.window_s}")
        object.__setattr__(self, "bands", validate_bands(self.bands, "correlation.bands"))
        if self.residue not in RESIDUE_POLICIES:
            raise CorrelationError(f"correlation.residue must be one of {RESIDUE_POLICIES}, "
                                   f"got {self.residue!r}")
        lo, hi = (float(v) for v in self.drel_band)
        if not (0 < lo < hi and math.isfinite(hi)):
            raise CorrelationError(f"correlation.drel_band must satisfy 0 < lo < hi, "
                                   f"got {self.drel_band}")
        object.__setattr__(self, "drel_band", (lo, hi))
        if not (math.isfinite(self.tddi_target) and self.tddi_target > 0):
            raise CorrelationError(f"correlation.tddi_target must be > 0, "
                                   f"got {self.tddi_target}")
        try:
            self.sn_curve()
            for name in self.knee_ranges:
                self.sn_curve(name)
        except CoachRigError as exc:
            raise CorrelationError(f"correlation: {exc}") from None

    def sn_curve(self, channel: str | None = None) -> SNCurve:
        """S-N curve for ``channel`` (its knee override, else the common knee)."""
        knee = self.knee_ranges.get(channel, self.knee_range) if channel else self.knee_range
        return SNCurve(self.beta, knee)


@dataclass(frozen=True)
class ChannelCorrelation:
    """Correlation numbers of one channel (units: the channel's ``unit``).

    ``energy_*`` [unit^2] per band of :attr:`CorrelationResult.bands`; ``band_ratio`` = sim/meas;
    ``d_*`` pseudo-damage [unit^beta]; ``shift_s`` [s] > 0 when the simulation is late;
    ``shift_corr`` the normalised cross-correlation at that shift. ``nan`` = undefined.
    ``window_energy_*`` [unit^2] per band, per segment of ``window_s`` (empty when the config
    has none): the band energies of each segment's periodogram.
    """

    name: str
    unit: str
    tddi: float
    drel: float
    d_meas: float
    d_sim: float
    rms_meas: float
    rms_sim: float
    energy_meas: tuple[float, ...]
    energy_sim: tuple[float, ...]
    band_ratio: tuple[float, ...]
    shift_s: float
    shift_corr: float
    tddi_ok: bool
    drel_in_band: bool
    flags: tuple[str, ...]
    window_energy_meas: tuple[tuple[float, ...], ...] = ()
    window_energy_sim: tuple[tuple[float, ...], ...] = ()


@dataclass(frozen=True)
class CorrelationSummary:
    """Over all channels: mean TDDI (eq. 57), max TDDI, mean D_rel and the targets met.

    Means are over the channels where the value is defined (finite; ``D_rel = 0``, a simulated
    channel without damage, counts); ``mean_abs_log_drel`` is the mean of
    :math:`|\\ln D_{rel}|` over the channels with ``D_rel > 0`` (0 = perfect, symmetric in
    over/under-prediction).
    """

    n_channels: int
    mean_tddi: float
    max_tddi: float
    max_tddi_channel: str
    n_tddi_ok: int
    mean_drel: float
    mean_abs_log_drel: float
    n_drel_in_band: int


@dataclass(frozen=True)
class CorrelationResult:
    """Result of :func:`correlate`: per-channel numbers, summary, and what produced them."""

    channels: tuple[ChannelCorrelation, ...]
    summary: CorrelationSummary
    bands: tuple[Band, ...]
    sample_rate: float
    n_samples: int
    config: CorrelationConfig
    measured_source: str = ""
    simulated_source: str = ""

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.channels)

    def channel(self, name: str) -> ChannelCorrelation:
        for c in self.channels:
            if c.name == name:
                return c
        raise CorrelationError(f"correlation result: no channel {name!r}")

    def column(self, attr: str) -> np.ndarray:
        """One numeric attribute over channels, e.g. ``column("tddi")``."""
        return np.array([getattr(c, attr) for c in self.channels], dtype=np.float64)

    def to_dict(self) -> dict[str, Any]:
        return {
            "schema": SCHEMA_ID,
            "sample_rate": self.sample_rate,
            "n_samples": self.n_samples,
            "duration_s": self.n_samples / self.sample_rate,
            "measured_source": self.measured_source,
            "simulated_source": self.simulated_source,
            "bands": [list(b) for b in self.bands],
            "config": self.config.to_dict(),
            "summary": {k: json_value(v) for k, v in vars(self.summary).items()},
            "channels": [{k: json_value(v) for k, v in vars(c).items()} for c in self.channels],
        }

    def to_json(self, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> CorrelationResult:
        """Inverse of :meth:`to_dict` (validated against the schema first)."""
        validate_result_dict(d)
        chans = tuple(ChannelCorrelation(**{k: from_json_value(v) for k, v in c.items()})
                      for c in d["channels"])
        summ = CorrelationSummary(**{k: from_json_value(v) for k, v in d["summary"].items()})
        return cls(chans, summ, tuple(tuple(b) for b in d["bands"]),  # type: ignore[misc]
                   float(d["sample_rate"]), int(d["n_samples"]),
                   CorrelationConfig.from_dict(d["config"]), d["measured_source"],
                   d["simulated_source"])

    @classmethod
    def from_json(cls, text: str) -> CorrelationResult:
        return cls.from_dict(json.loads(text))


@dataclass(frozen=True, eq=False)  # holds arrays: no elementwise ==
class ConditionedPair:
    """Measured and simulated after :func:`condition`, channels in the same order."""

    names: tuple[str, ...]
    units: tuple[str, ...]
    sample_rate: float
    measured: np.ndarray
    simulated: np.ndarray


def prepare(measured: TimeHistory, simulated: TimeHistory, config: CorrelationConfig,
            channels: list[str] | tuple[str, ...] | None = None) -> ConditionedPair:
    """Alignment check, channel selection and identical conditioning of both histories."""
    names = check_alignment(measured, simulated, channels)
    m, s = measured.select(names), simulated.select(names)
    c = config.conditioning
    return ConditionedPair(
        names, m.units, m.sample_rate,
        condition(m.data, m.sample_rate, c, measured.source or "measured"),
        condition(s.data, s.sample_rate, c, simulated.source or "simulated"))


def pair_psd(pair: ConditionedPair, config: CorrelationConfig) -> tuple[PSD, PSD]:
    """Welch PSDs (measured, simulated) of a conditioned pair."""
    return (welch_psd(pair.measured, pair.sample_rate, config.psd),
            welch_psd(pair.simulated, pair.sample_rate, config.psd))


def correlate(measured: TimeHistory, simulated: TimeHistory,
              config: CorrelationConfig | None = None,
              channels: list[str] | tuple[str, ...] | None = None) -> CorrelationResult:
    """Correlate ``simulated`` against ``measured`` (see the module docstring).

    Args:
        measured: the reference (test data), a in eq. (55).
        simulated: the model response, f in eq. (55); same rate, length, names and units.
        config: defaults to the thesis settings (45 Hz, beta 6, no knee, 0.53-1.8, 0.3).
        channels: subset (and order) of channels; default all (measured order).
    """
    config = config or CorrelationConfig()
    pair = prepare(measured, simulated, config, channels)
    a, f, fs = pair.measured, pair.simulated, pair.sample_rate
    g = tddi(a, f)
    d_m = np.array([pseudo_damage(a[:, j], config.sn_curve(n), config.residue, name=n)
                    for j, n in enumerate(pair.names)])
    d_s = np.array([pseudo_damage(f[:, j], config.sn_curve(n), config.residue, name=n)
                    for j, n in enumerate(pair.names)])
    with np.errstate(divide="ignore", invalid="ignore"):
        drel = d_s / d_m
    ok_d = in_band(drel, config.drel_band)
    p_m, p_s = pair_psd(pair, config)
    e_m, e_s = band_energies(p_m, config.bands), band_energies(p_s, config.bands)
    ratio = band_ratios(e_s, e_m)
    w_m = w_s = None
    if config.window_s is not None:
        seg = dataclasses.replace(config.psd, segment_s=config.window_s)
        w_m, w_s = (segment_band_energies(*segment_psds(x, fs, seg), fs, config.bands)
                    for x in (a, f))
    rms_m = np.sqrt(np.mean(a * a, axis=0))
    rms_s = np.sqrt(np.mean(f * f, axis=0))
    nch = len(pair.names)
    if config.conditioning.estimate_shift:
        sh = estimate_shifts(a, f, fs, config.conditioning.max_shift_s)
        shift, shift_corr = sh.shift_s, sh.correlation
    else:
        shift = shift_corr = np.full(nch, np.nan)

    chans = []
    for j, name in enumerate(pair.names):
        flags = []
        tddi_ok = bool(g[j] <= config.tddi_target)
        if not tddi_ok:
            flags.append(FLAG_TDDI)
        if drel[j] < config.drel_band[0]:
            flags.append(FLAG_DREL_LOW)
        elif drel[j] > config.drel_band[1]:
            flags.append(FLAG_DREL_HIGH)
        if rms_m[j] == 0.0:
            flags.append(FLAG_FLAT)
        if np.isfinite(shift[j]) and abs(shift[j]) * fs >= 1.0:
            flags.append(FLAG_SHIFT)
        chans.append(ChannelCorrelation(
            name=name, unit=pair.units[j], tddi=float(g[j]), drel=float(drel[j]),
            d_meas=float(d_m[j]), d_sim=float(d_s[j]), rms_meas=float(rms_m[j]),
            rms_sim=float(rms_s[j]), energy_meas=tuple(map(float, e_m[:, j])),
            energy_sim=tuple(map(float, e_s[:, j])), band_ratio=tuple(map(float, ratio[:, j])),
            shift_s=float(shift[j]), shift_corr=float(shift_corr[j]), tddi_ok=tddi_ok,
            drel_in_band=bool(ok_d[j]), flags=tuple(flags),
            window_energy_meas=() if w_m is None else _per_band(w_m[:, :, j]),
            window_energy_sim=() if w_s is None else _per_band(w_s[:, :, j])))
    return CorrelationResult(tuple(chans), summarize(g, drel, pair.names, config),
                             config.bands, fs, int(a.shape[0]), config,
                             measured.source, simulated.source)


def _per_band(energies: np.ndarray) -> tuple[tuple[float, ...], ...]:
    """(segments x bands) -> per band the segments' energies."""
    return tuple(tuple(map(float, row)) for row in np.asarray(energies).T)


def summarize(g: np.ndarray, drel: np.ndarray, names: tuple[str, ...],
              config: CorrelationConfig) -> CorrelationSummary:
    """Summary over channels (means over the finite values; eq. 57 for TDDI)."""
    g = np.asarray(g, dtype=np.float64)
    drel = np.asarray(drel, dtype=np.float64)
    fin_g = np.isfinite(g)
    fin_d = np.isfinite(drel)
    pos_d = fin_d & (drel > 0)
    if fin_g.any():
        jmax = int(np.argmax(np.where(fin_g, g, -np.inf)))
        mean_g, max_g, max_name = float(g[fin_g].mean()), float(g[jmax]), names[jmax]
    else:
        mean_g, max_g, max_name = math.nan, math.nan, ""
    return CorrelationSummary(
        n_channels=len(names), mean_tddi=mean_g, max_tddi=max_g, max_tddi_channel=max_name,
        n_tddi_ok=int(np.sum(fin_g & (g <= config.tddi_target))),
        mean_drel=float(drel[fin_d].mean()) if fin_d.any() else math.nan,
        mean_abs_log_drel=float(np.abs(np.log(drel[pos_d])).mean()) if pos_d.any()
        else math.nan,
        n_drel_in_band=int(np.sum(in_band(drel, config.drel_band))))


# --- schema -------------------------------------------------------------------------------

def load_schema() -> dict[str, Any]:
    """The JSON schema of :meth:`CorrelationResult.to_dict` (``correlation_schema.json``)."""
    text = resources.files("coach_rig_ros.signals").joinpath(SCHEMA_FILE).read_text("utf-8")
    return dict(json.loads(text))


def validate_result_dict(d: Any) -> None:
    """Check a ``report.json`` dict against the schema; :class:`CorrelationError` lists faults.

    Uses ``jsonschema`` when it is installed, the built-in interpreter of the schema's subset
    (type, required, properties, additionalProperties, items, min/maxItems, enum, const,
    minimum, $ref) otherwise; then the cross-field rule that every per-band list has one entry
    per band.
    """
    schema = load_schema()
    errors: list[str] = []
    try:
        import jsonschema  # optional dependency
    except ImportError:
        errors = schema_errors(d, schema)
    else:
        validator = jsonschema.Draft202012Validator(schema)
        errors = [f"$.{'.'.join(map(str, e.absolute_path))}: {e.message}"
                  for e in validator.iter_errors(d)]
    if not errors:
        nb = len(d["bands"])
        for i, c in enumerate(d["channels"]):
            for key in ("energy_meas", "energy_sim", "band_ratio"):
                if len(c[key]) != nb:
                    errors.append(f"$.channels[{i}].{key}: {len(c[key])} values for {nb} bands")
            for key in ("window_energy_meas", "window_energy_sim"):
                if len(c.get(key, ())) not in (0, nb):
                    errors.append(f"$.channels[{i}].{key}: {len(c[key])} lists for {nb} bands")
        if d["summary"]["n_channels"] != len(d["channels"]):
            errors.append("$.summary.n_channels does not match the channel list")
    if errors:
        raise CorrelationError("correlation result does not follow the schema: "
                               + "; ".join(errors[:20]))
