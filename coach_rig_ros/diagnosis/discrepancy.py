r"""What the simulation gets wrong: a structured discrepancy picture from a correlation result.

Input: a :class:`~coach_rig_ros.signals.correlation.CorrelationResult` (per channel and band the
measured and simulated band energies :math:`E_m, E_s` [unit^2]) and the channel catalog.

**Log band-energy ratio** per channel :math:`c` and band :math:`b` (0 = same energy, +ln 2 =
simulation has twice the measured energy; symmetric in over/under-prediction):

.. math:: \rho_{cb} = \ln\frac{E_{s,cb} + E_{n,cb} + \varepsilon_c}{E_{m,cb} + \varepsilon_c},
          \qquad \varepsilon_c = f_{floor} \sum_b E_{m,cb}

with :math:`E_{n,cb}` the band energy of the transducer's noise floor (below): the recorded
signal is the response *plus* the instrument's noise, so the simulated side carries the
expected noise energy too -- otherwise every weak cell reads "under" by the noise's share and
an extension that adds energy there fits the noise.

**Window median** (``band_ratio: window_median``): the same ratio in each segment :math:`s`
of ``window_s`` seconds (the band energies of each segment's own periodogram, Hann, 50 %
overlap: the segments Welch would average, ``CorrelationResult``'s ``window_energy_*``), and
the cell's :math:`\rho` their median,

.. math:: \rho_{cb} = \operatorname{median}_s \ln\frac{E_{s,cbs} + E_{n,cb} + \varepsilon_c}
          {E_{m,cbs} + \varepsilon_c}

The segments of both records are taken at the same times, so each compares the same stretch
of road. A record's band energy over the whole record follows its loudest few seconds: a
wheel lifting off on a washboard near its hop frequency, or a suspension reaching its end
stops on one obstacle, multiplies the 12-45 Hz energy of the whole 30 s record several times
(measured in ``docs/budget.md``). Whether and where such an event happens depends on the
speed, the obstacle's position and the suspension's tolerances to a few per cent -- what a
model cannot follow -- so it is the heaviest tail of the model-form scatter, and it projects
on the dampers' and the payload's directions. The median over the segments does not follow
an event shorter than about half the record, and still follows what changes everywhere (a
softer mount, a heavier payload). Its variance for Gaussian segment ratios is about
:math:`\pi/2` that of the mean's, so the ``band_dof`` weights are divided by :math:`\pi/2`
(:mod:`.residuals`). The window median is the default; ``record`` is the whole record's ratio
(what a correlation without segment energies -- the analyzer's -- allows:
:data:`RECORD`).

Cells whose measured energy is below :math:`f_{floor}` of the channel's total (empty bands)
or not finite are left out; :math:`\varepsilon_c` keeps :math:`\rho` finite when a simulated
band is empty. So are cells at the **transducer noise floor**: with white noise of rms
:math:`\sigma_q` (per quantity, ``noise_floor``; 0 - fs/2) the noise energy of band
:math:`[f_l, f_h]` is :math:`E_{n,b} = \sigma_q^2 (f_h - f_l) / (f_s/2)`, and a cell with
:math:`E_{m,cb} < k\,E_{n,b}` (``noise_margin`` :math:`k`, default 10: under 10 dB signal to
noise) measures the instrument, not the coach -- e.g. the lateral spindle force of a wheel
without a lateral actuator on the rig. The mask depends on measured data only, so a hypothesis
fit sees the same residual cells at every evaluation.

**Groups** (:func:`channel_groups`, from the catalog and the thesis's accelerometer labels
``AC{F,D,B}{N,O}{H,V}{X,Y,Z}``): accelerations by direction (``acc Z``), level (``acc upper``),
section (``acc F`` front axle, ``acc D`` drive axle, ``acc B`` back section), direction x level
(``acc Z upper``), direction x level x section (``acc Z upper F``); all accelerations; damper
strokes; spindle forces, also by direction (``forces Z``); strains. Groups overlap; each has a
``facet`` saying which partition it belongs to.

**Bands**: a band whose upper edge is at most ``rigid_body_hz`` (3 Hz) is the *rigid-body* band,
the others *structural* (docs/architecture.md §5: 0-3 rigid body, 3-8, 8-12, 12-20, 20-45).

**Cell statistics** per group and band: number of channels, mean and spread (sample std) of
:math:`\rho`, min/max, fraction of channels with the sign of the mean. Verdict ``over``
(``under``) when :math:`|\bar\rho| \ge \ln(\text{ratio\_threshold})` with the sign of the mean
and at least ``consistency`` of the channels sharing that sign; else ``ok``.

**Findings**: over/under cells, most explanatory first (largest :math:`|\bar\rho|`), with the
cells that a broader group already explains (same band, same verdict, superset of channels)
dropped -- so "vertical accelerations, 8-12 Hz, 2x" is reported once, not once per sub-group.

**Targets vs non-targets**: iteration targets (default the recorded accelerations, the thesis's
32) and the others (strains, damper strokes, spindle forces): per band mean :math:`\rho` and mean
:math:`|\rho|`, mean TDDI and median :math:`|\ln D_{rel}|`.

The **residual vector** a fit minimises is built on the same cells: :mod:`.residuals`.
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np

from coach_rig_ros.channels import Channel, ChannelCatalog, load_catalog
from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.jsonio import json_value
from coach_rig_ros.signals.bands import band_label
from coach_rig_ros.signals.correlation import CorrelationResult

Verdict = Literal["over", "under", "ok"]
Weighting = Literal["band_dof", "quantity", "equal"]
BandRatio = Literal["record", "window_median"]
_ACC = re.compile(r"^AC([FDB])([NO])([HV])([XYZ])$")
FACETS = ("accelerations", "acc_direction", "acc_level", "acc_section", "acc_direction_level",
          "acc_direction_level_section", "strokes", "forces", "forces_direction", "strains")
"""Group facets, broadest first (order of groups in the picture; among groups with the same
channels the broader facet explains the narrower)."""
LEVELS = {"N": "lower", "O": "upper"}


class DiscrepancyError(CoachRigError, ValueError):
    """Channels missing from the catalog, bad config, empty residual vector."""


@dataclass(frozen=True)
class DiscrepancyConfig(ConfigModel):
    """Settings (``discrepancy`` section of ``config/diagnosis.yaml``).

    Attributes:
        ratio_threshold: energy ratio (> 1) beyond which a cell is over (its inverse: under).
        consistency: fraction of a group's channels that must share the sign of the mean.
        energy_floor: cells with measured energy below this fraction of the channel total are
            left out; also the :math:`\\varepsilon` regulariser.
        rigid_body_hz: bands ending at or below this frequency [Hz] are the rigid-body band.
        n_worst: number of worst channels listed.
        weighting: residual weights ``band_dof`` | ``quantity`` | ``equal`` (module docstring).
        targets: iteration-target channels; empty = the recorded accelerations.
        noise_floor: white measurement-noise rms per quantity (channel units, 0 - fs/2):
            accelerometer ~1 mg, LVDT ~0.05 mm, wheel-force transducer ~20 N, strain bridge
            ~0.5 um/m (module docstring); quantities not listed have none.
        noise_margin: cells whose measured band energy is below this multiple of the noise
            band energy are left out (0: no noise mask).
        band_ratio: ``record`` (the whole record's band energies) | ``window_median`` (the
            median over segments of ``window_s`` seconds; module docstring).
        window_s: the segments' length [s] for ``window_median``.
    """

    invalid: ClassVar[type[Exception]] = DiscrepancyError

    ratio_threshold: float = 1.5
    consistency: float = 0.75
    energy_floor: float = 1e-6
    rigid_body_hz: float = 3.0
    n_worst: int = 5
    weighting: Weighting = "band_dof"
    targets: tuple[str, ...] = ()
    noise_floor: dict[str, float] = field(default_factory=lambda: {
        "acceleration": 0.001, "stroke": 0.05, "force": 20.0, "strain": 0.5})
    noise_margin: float = 10.0
    band_ratio: BandRatio = "window_median"
    window_s: float = 4.0

    def validate(self) -> None:
        if not (math.isfinite(self.ratio_threshold) and self.ratio_threshold > 1.0):
            raise ValueError(f"discrepancy.ratio_threshold must be > 1, "
                             f"got {self.ratio_threshold}")
        if not 0.5 <= self.consistency <= 1.0:
            raise ValueError(f"discrepancy.consistency must be in [0.5, 1], "
                             f"got {self.consistency}")
        if not 0.0 < self.energy_floor < 1.0:
            raise ValueError(f"discrepancy.energy_floor must be in (0, 1), "
                             f"got {self.energy_floor}")
        if not self.rigid_body_hz >= 0.0:
            raise ValueError(f"discrepancy.rigid_body_hz must be >= 0, got {self.rigid_body_hz}")
        if self.n_worst < 1:
            raise ValueError(f"discrepancy.n_worst must be >= 1, got {self.n_worst}")
        bad = {q: v for q, v in self.noise_floor.items() if not (math.isfinite(v) and v >= 0)}
        if bad:
            raise ValueError(f"discrepancy.noise_floor must be finite rms >= 0, got {bad}")
        if not (math.isfinite(self.noise_margin) and self.noise_margin >= 0):
            raise ValueError(f"discrepancy.noise_margin must be >= 0, got {self.noise_margin}")
        if self.band_ratio not in ("record", "window_median"):
            raise ValueError(f"discrepancy.band_ratio must be record or window_median, "
                             f"got {self.band_ratio!r}")
        if not (math.isfinite(self.window_s) and self.window_s > 0):
            raise ValueError(f"discrepancy.window_s must be > 0, got {self.window_s}")
        if self.weighting not in ("band_dof", "quantity", "equal"):
            raise ValueError(f"discrepancy.weighting must be band_dof, quantity or equal, "
                             f"got {self.weighting!r}")

    def __post_init__(self) -> None:
        object.__setattr__(self, "targets", tuple(self.targets))
        super().__post_init__()


RECORD = DiscrepancyConfig(band_ratio="record")
"""The defaults with the whole record's ratio: the picture of a correlation that has no band
energies per segment (the analyzer's)."""


@dataclass(frozen=True)
class Group:
    """A channel group: ``name`` (``acc Z upper``), ``facet`` (``acc_direction_level``) and its
    channels (result order)."""

    name: str
    facet: str
    channels: tuple[str, ...]


def _acc_parts(ch: Channel) -> tuple[str, str, str] | None:
    """(direction X/Y/Z, level lower/upper, section F/D/B) of a thesis-labelled accelerometer."""
    m = _ACC.match(ch.name)
    if ch.quantity != "acceleration" or m is None:
        return None
    return ch.direction.upper(), LEVELS[m.group(2)], m.group(1)


def channel_groups(names: Sequence[str], catalog: ChannelCatalog | None = None
                   ) -> tuple[Group, ...]:
    """The report groups (module docstring) of ``names``; empty groups are omitted.

    Raises :class:`DiscrepancyError` naming every channel missing from the catalog.
    """
    cat = catalog or load_catalog()
    missing = [n for n in names if n not in cat]
    if missing:
        raise DiscrepancyError(f"discrepancy: channels {missing} are not in the catalog "
                               f"{cat.source or ''}".rstrip())
    groups: dict[tuple[str, str], list[str]] = {}

    def add(facet: str, name: str, ch: str) -> None:
        groups.setdefault((facet, name), []).append(ch)

    for n in names:
        ch = cat[n]
        if ch.quantity == "acceleration":
            add("accelerations", "accelerations", n)
            parts = _acc_parts(ch)
            d = ch.direction.upper()
            add("acc_direction", f"acc {d}", n)
            if parts is not None:
                _, level, sec = parts
                add("acc_level", f"acc {level}", n)
                add("acc_section", f"acc {sec}", n)
                add("acc_direction_level", f"acc {d} {level}", n)
                add("acc_direction_level_section", f"acc {d} {level} {sec}", n)
        elif ch.quantity == "stroke":
            add("strokes", "damper strokes", n)
        elif ch.quantity == "force":
            add("forces", "spindle forces", n)
            add("forces_direction", f"forces {ch.direction.upper()}", n)
        elif ch.quantity == "strain":
            add("strains", "strains", n)
    order = sorted(groups, key=lambda fk: FACETS.index(fk[0]))   # stable: first-seen within
    return tuple(Group(name, facet, tuple(groups[(facet, name)])) for facet, name in order)


@dataclass(frozen=True)
class Cell:
    """Statistics of :math:`\\rho` of one group in one band (module docstring)."""

    group: str
    facet: str
    band: str
    band_kind: Literal["rigid", "structural"]
    n: int
    mean: float
    spread: float
    min: float
    max: float
    sign_fraction: float
    verdict: Verdict

    @property
    def ratio(self) -> float:
        """Geometric-mean energy ratio :math:`e^{\\bar\\rho}` (sim/meas)."""
        return math.exp(self.mean) if math.isfinite(self.mean) else math.nan

    def to_dict(self) -> dict[str, Any]:
        d = {k: json_value(v) for k, v in vars(self).items()}
        d["ratio"] = json_value(self.ratio)
        return d


@dataclass(frozen=True)
class WorstChannel:
    """A channel's largest :math:`|\\rho|`: band, ratio, and its TDDI / D_rel."""

    name: str
    group: str
    band: str
    log_ratio: float
    tddi: float
    drel: float
    target: bool

    def to_dict(self) -> dict[str, Any]:
        d = {k: json_value(v) for k, v in vars(self).items()}
        d["ratio"] = json_value(math.exp(self.log_ratio))
        return d


@dataclass(frozen=True)
class SetSummary:
    """Targets or non-targets: per band mean :math:`\\rho` and mean :math:`|\\rho|`, mean TDDI,
    median :math:`|\\ln D_{rel}|` (over channels with :math:`D_{rel} > 0`)."""

    channels: tuple[str, ...]
    mean_log_ratio: tuple[float, ...]
    mean_abs_log_ratio: tuple[float, ...]
    mean_tddi: float
    median_abs_log_drel: float

    def to_dict(self) -> dict[str, Any]:
        return {"n_channels": len(self.channels), "channels": list(self.channels),
                "mean_log_ratio": [json_value(v) for v in self.mean_log_ratio],
                "mean_abs_log_ratio": [json_value(v) for v in self.mean_abs_log_ratio],
                "mean_tddi": json_value(self.mean_tddi),
                "median_abs_log_drel": json_value(self.median_abs_log_drel)}


@dataclass(frozen=True, eq=False)  # holds arrays: no elementwise ==
class DiscrepancyPicture:
    """The structured discrepancy summary (module docstring).

    Attributes:
        channels: channel names (result order); bands: band labels.
        band_kinds: rigid | structural per band.
        log_ratio: ``(n_channels, n_bands)`` :math:`\\rho` (``nan`` = masked cell).
        groups: the groups; cells: one per group and band (group-major).
        findings: over/under cells not explained by a broader finding, largest first.
        targets, non_targets: :class:`SetSummary` of each set.
        worst: the worst channels.
        kind_mean_abs: mean :math:`|\\rho|` per band kind over all channels.
        threshold: ``ratio_threshold`` used.
    """

    channels: tuple[str, ...]
    bands: tuple[str, ...]
    band_kinds: tuple[Literal["rigid", "structural"], ...]
    log_ratio: np.ndarray
    groups: tuple[Group, ...]
    cells: tuple[Cell, ...]
    findings: tuple[Cell, ...]
    targets: SetSummary
    non_targets: SetSummary
    worst: tuple[WorstChannel, ...]
    kind_mean_abs: dict[str, float]
    threshold: float

    def cell(self, group: str, band: str) -> Cell:
        """The cell of ``group`` in ``band`` (label such as ``"8-12 Hz"``)."""
        for c in self.cells:
            if c.group == group and c.band == band:
                return c
        raise DiscrepancyError(f"discrepancy: no cell for group {group!r}, band {band!r}")

    @property
    def dominant(self) -> Cell | None:
        """The first finding, or None when nothing is over/under."""
        return self.findings[0] if self.findings else None

    def to_dict(self) -> dict[str, Any]:
        return {
            "threshold_ratio": self.threshold,
            "bands": list(self.bands), "band_kinds": list(self.band_kinds),
            "channels": list(self.channels),
            "log_ratio": [[json_value(float(v)) for v in row] for row in self.log_ratio],
            "groups": [{"name": g.name, "facet": g.facet, "channels": list(g.channels)}
                       for g in self.groups],
            "cells": [c.to_dict() for c in self.cells],
            "findings": [c.to_dict() for c in self.findings],
            "targets": self.targets.to_dict(), "non_targets": self.non_targets.to_dict(),
            "worst_channels": [w.to_dict() for w in self.worst],
            "band_kind_mean_abs_log_ratio": {k: json_value(v)
                                             for k, v in self.kind_mean_abs.items()},
        }

    def summary_text(self, max_findings: int = 5) -> str:
        """A few lines for a human: findings, rigid vs structural, targets vs non-targets,
        worst channels."""
        lines = [f"Band-energy discrepancy (sim/meas, threshold {self.threshold:g}x):"]
        if not self.findings:
            lines.append("  no channel group is over or under in any band")
        for c in self.findings[:max_findings]:
            lines.append(f"  {c.group}, {c.band} ({c.band_kind}): {c.verdict} "
                         f"{c.ratio:.2f}x (n={c.n}, spread {c.spread:.2f} in ln, "
                         f"{100 * c.sign_fraction:.0f}% same sign)")
        if len(self.findings) > max_findings:
            lines.append(f"  ... {len(self.findings) - max_findings} more")
        kinds = ", ".join(f"{k} {v:.2f}" for k, v in self.kind_mean_abs.items())
        lines.append(f"  mean |ln ratio| by band kind: {kinds}")
        for label, s in (("targets", self.targets), ("non-targets", self.non_targets)):
            if s.channels:
                m = np.nanmean(np.asarray(s.mean_abs_log_ratio, dtype=np.float64))
                lines.append(f"  {label} ({len(s.channels)}): mean |ln ratio| {m:.2f}, "
                             f"mean TDDI {s.mean_tddi:.2f}, "
                             f"median |ln Drel| {s.median_abs_log_drel:.2f}")
        if self.worst:
            w = ", ".join(f"{x.name} {x.band} {math.exp(x.log_ratio):.2f}x" for x in self.worst)
            lines.append(f"  worst channels: {w}")
        return "\n".join(lines)


def noise_energy(result: CorrelationResult, cfg: DiscrepancyConfig, catalog: ChannelCatalog
                 ) -> np.ndarray:
    """``(n_channels, n_bands)`` band energy of the transducer noise floor (module
    docstring); 0 for quantities without a floor."""
    half = 0.5 * result.sample_rate
    width = np.array([max(0.0, min(hi, half) - lo) for lo, hi in result.bands]) / half
    var = np.array([cfg.noise_floor.get(catalog[n].quantity if n in catalog else "", 0.0) ** 2
                    for n in result.names])
    return var[:, None] * width[None, :]


def cell_log_ratios(result: CorrelationResult, cfg: DiscrepancyConfig,
                    catalog: ChannelCatalog) -> np.ndarray:
    """:math:`\\rho` ``(n_channels, n_bands)`` with masked cells ``nan`` (the whole record's
    ratio, or the median over the segments with ``band_ratio: window_median``)."""
    em = np.array([c.energy_meas for c in result.channels], dtype=np.float64)
    es = np.array([c.energy_sim for c in result.channels], dtype=np.float64)
    en = noise_energy(result, cfg, catalog)
    with np.errstate(invalid="ignore"):
        tot = np.nansum(np.where(np.isfinite(em), em, 0.0), axis=1, keepdims=True)
        eps = cfg.energy_floor * tot
        ok = np.isfinite(em) & np.isfinite(es) & (em > eps) & (es >= 0) & (tot > 0) & \
            ~(em < cfg.noise_margin * en)
    if cfg.band_ratio == "window_median":
        wm, ws = window_energies(result, cfg)
        with np.errstate(divide="ignore", invalid="ignore"):
            rho_s = np.log((ws + (en + eps)[..., None]) / (wm + eps[..., None]))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            rho = np.nanmedian(np.where(np.isfinite(rho_s), rho_s, np.nan), axis=2)
        return np.where(ok & np.isfinite(rho), rho, np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = np.log((es + en + eps) / (em + eps))
    return np.where(ok, rho, np.nan)


def window_energies(result: CorrelationResult, cfg: DiscrepancyConfig
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The measured and simulated band energies per segment, ``(n_channels, n_bands, S)``
    each; :class:`DiscrepancyError` when ``result`` was correlated without them or with
    another segment length than ``cfg.window_s``."""
    have = result.config.window_s
    if have is None or not math.isclose(have, cfg.window_s):
        raise DiscrepancyError(
            f"discrepancy: band_ratio window_median needs the correlation's band energies per "
            f"segment of {cfg.window_s:g} s (correlation.window_s), the result of "
            f"{result.simulated_source or 'the simulation'} has "
            f"{'none' if have is None else f'{have:g} s'}")
    wm = np.array([c.window_energy_meas for c in result.channels], dtype=np.float64)
    ws = np.array([c.window_energy_sim for c in result.channels], dtype=np.float64)
    return wm, ws


def _band_kinds(result: CorrelationResult, rigid_hz: float
                ) -> tuple[Literal["rigid", "structural"], ...]:
    return tuple("rigid" if b[1] <= rigid_hz else "structural" for b in result.bands)


def _cell(g: Group, rows: np.ndarray, band: str, kind: Literal["rigid", "structural"],
          cfg: DiscrepancyConfig) -> Cell:
    v = rows[np.isfinite(rows)]
    if v.size == 0:
        return Cell(g.name, g.facet, band, kind, 0, math.nan, math.nan, math.nan, math.nan,
                    math.nan, "ok")
    mean = float(v.mean())
    spread = float(v.std(ddof=1)) if v.size > 1 else 0.0
    sign = 1.0 if mean >= 0 else -1.0
    frac = float(np.mean(np.sign(v) == sign)) if mean != 0 else 0.0
    thr = math.log(cfg.ratio_threshold)
    verdict: Verdict = "ok"
    if abs(mean) >= thr and frac >= cfg.consistency:
        verdict = "over" if mean > 0 else "under"
    return Cell(g.name, g.facet, band, kind, int(v.size), mean, spread, float(v.min()),
                float(v.max()), frac, verdict)


def _set_summary(names: list[str], result: CorrelationResult, rho: np.ndarray) -> SetSummary:
    idx = [result.names.index(n) for n in names]
    sub = rho[idx] if idx else np.full((0, rho.shape[1]), np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        mean = tuple(float(np.nanmean(sub[:, b])) if np.isfinite(sub[:, b]).any() else math.nan
                     for b in range(rho.shape[1]))
        mabs = tuple(float(np.nanmean(np.abs(sub[:, b]))) if np.isfinite(sub[:, b]).any()
                     else math.nan for b in range(rho.shape[1]))
    tddi = np.array([result.channel(n).tddi for n in names], dtype=np.float64)
    drel = np.array([result.channel(n).drel for n in names], dtype=np.float64)
    pos = drel[np.isfinite(drel) & (drel > 0)]
    return SetSummary(tuple(names), mean, mabs,
                      float(np.mean(tddi[np.isfinite(tddi)])) if np.isfinite(tddi).any()
                      else math.nan,
                      float(np.median(np.abs(np.log(pos)))) if pos.size else math.nan)


def default_targets(names: Sequence[str], catalog: ChannelCatalog) -> tuple[str, ...]:
    """Recorded accelerations among ``names`` (the thesis's iteration targets)."""
    return tuple(n for n in names if n in catalog and catalog[n].quantity == "acceleration"
                 and catalog[n].recorded)


def discrepancy_picture(result: CorrelationResult, catalog: ChannelCatalog | None = None,
                        config: DiscrepancyConfig | None = None) -> DiscrepancyPicture:
    """Build the :class:`DiscrepancyPicture` of ``result`` (module docstring)."""
    cfg = config or DiscrepancyConfig()
    cat = catalog or load_catalog()
    names = result.names
    groups = channel_groups(names, cat)
    rho = cell_log_ratios(result, cfg, cat)
    labels = tuple(band_label(b) for b in result.bands)
    kinds = _band_kinds(result, cfg.rigid_body_hz)
    pos = {n: i for i, n in enumerate(names)}
    cells: list[Cell] = []
    for g in groups:
        rows = rho[[pos[n] for n in g.channels]]
        cells.extend(_cell(g, rows[:, b], labels[b], kinds[b], cfg) for b in range(len(labels)))
    findings = _findings(cells, {g.name: set(g.channels) for g in groups})
    targets = list(cfg.targets) if cfg.targets else list(default_targets(names, cat))
    unknown = [t for t in targets if t not in pos]
    if unknown and cfg.targets:
        raise DiscrepancyError(f"discrepancy.targets: channels {unknown} are not in the "
                               "correlation result")
    tset = set(targets)
    non = [n for n in names if n not in tset]
    group_of = {n: cat[n].group for n in names}
    worst = []
    for i, n in enumerate(names):
        row = rho[i]
        if not np.isfinite(row).any():
            continue
        b = int(np.nanargmax(np.abs(row)))
        c = result.channel(n)
        worst.append(WorstChannel(n, group_of[n], labels[b], float(row[b]), c.tddi, c.drel,
                                  n in tset))
    worst.sort(key=lambda w: -abs(w.log_ratio))
    kind_mean: dict[str, float] = {}
    for kind in ("rigid", "structural"):
        cols = [b for b, k in enumerate(kinds) if k == kind]
        vals = np.abs(rho[:, cols]).ravel() if cols else np.array([])
        vals = vals[np.isfinite(vals)]
        if vals.size:
            kind_mean[kind] = float(vals.mean())
    return DiscrepancyPicture(names, labels, kinds, rho, groups, tuple(cells), findings,
                              _set_summary([n for n in names if n in tset], result, rho),
                              _set_summary(non, result, rho), tuple(worst[:cfg.n_worst]),
                              kind_mean, cfg.ratio_threshold)


def _findings(cells: list[Cell], members: Mapping[str, set[str]]) -> tuple[Cell, ...]:
    """Over/under cells, minus those a broader finding (same band, same verdict, a strict
    superset of channels, or the same channels in a broader facet) explains; sorted by
    :math:`|\\bar\\rho|` descending, then by group size descending."""
    hits = [c for c in cells if c.verdict != "ok"]

    def broader(o: Cell, c: Cell) -> bool:
        mo, mc = members[o.group], members[c.group]
        return mo > mc or (mo == mc and FACETS.index(o.facet) < FACETS.index(c.facet))

    kept = [c for c in hits
            if not any(o is not c and o.band == c.band and o.verdict == c.verdict
                       and broader(o, c) for o in hits)]
    kept.sort(key=lambda c: (-abs(c.mean), -c.n, c.group))
    return tuple(kept)
