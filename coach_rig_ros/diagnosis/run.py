"""The diagnosis's shared state and its first stage.

:class:`DiagnosisRun` is what the stages of :func:`~.pipeline.diagnose` share (settings, the
measured bag's setup and runs, the nominal correlation and picture, the hypotheses tried so
far); :func:`start` makes it (stage 1 of the module docstring of :mod:`.pipeline`: setup,
nominal run, data quality, picture, hypotheses) and :func:`nuisance_budget` adds the model-form
error budget of the measured bag's own setup (:mod:`.budget`).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from coach_rig_ros.channels import ChannelCatalog, load_catalog
from coach_rig_ros.diagnosis.budget import ModelFormBudget, build_budget
from coach_rig_ros.diagnosis.calibration import Evidence
from coach_rig_ros.diagnosis.config import DiagnosisConfig
from coach_rig_ros.diagnosis.discrepancy import DiscrepancyPicture, discrepancy_picture
from coach_rig_ros.diagnosis.explain import Explanation
from coach_rig_ros.diagnosis.hypotheses import (
    extensions,
    screened_families,
    suspect_triads,
)
from coach_rig_ros.diagnosis.modal_evidence import (
    ModalEvidence,
)
from coach_rig_ros.diagnosis.residuals import BandResidualEvaluator
from coach_rig_ros.diagnosis.runs import ExtendedRuns, RemoteFn, SimulationCache
from coach_rig_ros.diagnosis.sensitivity import EvaluatedHypothesis, MapFn, Method
from coach_rig_ros.diagnosis.sensitivity import fit as fit_hypothesis
from coach_rig_ros.diagnosis.setup import (
    NuisanceSetup,
    PipelineError,
    Setup,
    resolve_setup,
)
from coach_rig_ros.families import AnyExtension, Effect, PairedExtension
from coach_rig_ros.signals.correlation import CorrelationConfig, CorrelationResult
from coach_rig_ros.signals.quality import ChannelFault, channel_faults, faulty_channels
from coach_rig_ros.simulation import ModelSpec
from coach_rig_ros.timehistory import TimeHistory


@dataclass
class DiagnosisRun:
    """The state the stages of :func:`diagnose` share: settings, the measured bag's setup and
    runs, the nominal correlation and picture, the hypotheses tried so far."""

    measured_bag: str
    spec: ModelSpec
    config: DiagnosisConfig
    catalog: ChannelCatalog
    setup: Setup
    runs: ExtendedRuns
    nominal: CorrelationResult
    picture: DiscrepancyPicture
    families: tuple[str, ...]
    map_fn: MapFn
    methods: Mapping[str, Method]
    joint_regions: tuple[str, ...]
    budget: ModelFormBudget | None = None
    ensemble: tuple[ExtendedRuns, ...] = ()
    by_name: dict[str, AnyExtension] = field(default_factory=dict)
    tried: list[AnyExtension] = field(default_factory=list)
    evidence: dict[str, Evidence] = field(default_factory=dict)
    own_rss: dict[str, float] = field(default_factory=dict)
    own_budgets: dict[str, ModelFormBudget] = field(default_factory=dict)
    screened: dict[str, Any] = field(default_factory=dict)
    basins: dict[str, tuple[Any, ...]] = field(default_factory=dict)
    data_quality: tuple[ChannelFault, ...] = ()
    measured: TimeHistory | None = None
    modal: ModalEvidence | None = None
    modal_note: str = ""
    started: float = field(default_factory=time.perf_counter)

    @property
    def n_runs(self) -> int:
        return self.runs.n_runs + sum(r.n_runs for r in self.ensemble)

    @property
    def run_seconds(self) -> float:
        return self.runs.run_seconds + sum(r.run_seconds for r in self.ensemble)

    def evaluator(self, simulate: Callable[[Any], CorrelationResult]) -> BandResidualEvaluator:
        """Band residuals of ``simulate``'s correlations on the nominal cells, whitened by the
        budget when there is one."""
        return BandResidualEvaluator(simulate=simulate, reference=self.nominal,
                                     catalog=self.catalog, config=self.config.discrepancy,
                                     budget=self.budget)

    @property
    def mode(self) -> str:
        return self.setup.mode

    def add(self, ext: AnyExtension, tried: bool = True) -> None:
        self.by_name[ext.name] = ext
        if tried:
            self.tried.append(ext)

    def extended(self, ext: AnyExtension, params: Mapping[str, float],
                 fixed: tuple[Effect, ...] = ()) -> CorrelationResult:
        """The correlation of ``ext`` at ``params`` (with the ``fixed`` effects); nested at
        its nominal parameters it is the nominal run (bit-identical, tested)."""
        effs = (*fixed, *ext.effects(params))
        return self.runs.correlation(effs) if effs else self.nominal

    def hypothesis(self, ext: AnyExtension, fixed: tuple[Effect, ...] = (),
                   name: str | None = None) -> EvaluatedHypothesis:
        """``ext`` as a hypothesis whose residuals are band residuals against the nominal
        picture's cells."""
        def extended(params: Mapping[str, float]) -> CorrelationResult:
            return self.extended(ext, params, fixed)

        ev = self.evaluator(extended)
        return EvaluatedHypothesis(name or ext.name, ext.factors, ev, nominal=ext.nominal)

    def adopted(self, explanation: Explanation, name: str
                ) -> tuple[dict[str, float], tuple[Effect, ...], CorrelationResult,
                           DiscrepancyPicture]:
        """Hypothesis ``name`` at its fit: parameters, effects, correlation and picture (on
        the nominal picture's targets, so the sets are the same before and after)."""
        theta, effs = self.fitted_effects(explanation.fit_of(name))
        result = self.runs.correlation(effs) if effs else self.nominal
        same = dataclasses.replace(self.config.discrepancy,
                                   targets=tuple(self.picture.targets.channels))
        return theta, effs, result, discrepancy_picture(result, self.catalog, same)

    def fitted_effects(self, fit: Any) -> tuple[dict[str, float], tuple[Effect, ...]]:
        """``fit``'s physical parameters and its extension's effects at them."""
        theta = dict(zip(fit.parameter_names, map(float, fit.theta), strict=True))
        return theta, self.by_name[fit.name].effects(theta)

    def log_ratios(self) -> BandResidualEvaluator:
        """Residual vectors (log band-energy ratios, not whitened) of any correlation on the
        nominal run's cells."""
        return BandResidualEvaluator(simulate=self.runs.correlation, reference=self.nominal,
                                     catalog=self.catalog, config=self.config.discrepancy)

    def evidence_of(self, name: str) -> Evidence | None:
        """The calibrated evidence (:mod:`.calibration`) behind hypothesis ``name``: its own,
        else (a refinement) its family's, of a pair its first family's; None without any."""
        first = name.split("+")[0]
        ext = self.by_name.get(first)
        return self.evidence.get(first) or (None if ext is None or isinstance(
            ext, PairedExtension) else self.evidence.get(ext.family))

    def fit(self, ext: AnyExtension, route: Method, start: Sequence[float] | None = None
            ) -> Any:
        cfg = self.config
        return fit_hypothesis(self.hypothesis(ext), route, self.map_fn, cfg.lsq, cfg.ccf,
                              start=start, ladder=cfg.ladder)


def diagnosis_correlation(correlation: CorrelationConfig, config: DiagnosisConfig
                          ) -> CorrelationConfig:
    """``correlation`` with what the diagnosis's residual cells need: the band energies per
    segment of ``discrepancy.window_s`` for the window median (:mod:`.discrepancy`)."""
    if config.discrepancy.band_ratio != "window_median":
        return correlation
    return dataclasses.replace(correlation, window_s=config.discrepancy.window_s)


def start(measured_bag: str | Path, spec: ModelSpec, config: DiagnosisConfig,
          families: Sequence[str] | None, map_fn: MapFn, *, mode: str, drive: str | Path | None,
          track: str | None, speed_kmh: float | None, duration_s: float | None,
          test_log: str | Path | None, correlation_config: CorrelationConfig | None,
          methods: Mapping[str, Method] | None,
          joint_regions: Sequence[str], sensor_locations: Sequence[str] | None,
          catalog: ChannelCatalog | None, remote: RemoteFn | None,
          cache: SimulationCache | None,
          progress: Callable[[int, tuple[Effect, ...]], None] | None) -> DiagnosisRun:
    """Stage 1: setup, nominal run, picture, hypotheses (module docstring)."""
    from coach_rig_ros.analysis import load_correlation_config
    from coach_rig_ros.bags import read_bag

    t0 = time.perf_counter()
    cat = catalog or load_catalog()
    measured = read_bag(measured_bag)
    setup = resolve_setup(measured_bag, measured, track, speed_kmh, duration_s, mode, drive,
                          test_log)
    runs = ExtendedRuns(measured, spec, setup,
                        diagnosis_correlation(correlation_config or load_correlation_config(),
                                              config),
                        cache=cache, remote=remote, measured_bag=measured_bag,
                        progress=progress)
    faults = channel_faults(measured, runs.simulate(()), config.data_quality)
    if faults and config.data_quality.exclude:
        runs = runs.without(faulty_channels(faults))
    nominal = runs.correlation(())
    picture = discrepancy_picture(nominal, cat, config.discrepancy)
    fams = (tuple(families) if families is not None else
            screened_families(picture, mode, every=config.budget.members > 0, catalog=cat))
    if mode == "rig" and "tyre_long" in fams:
        raise PipelineError("diagnosis: tyre_long acts on the tyres; a rig drives the spindles "
                            "(proving-ground mode only)")
    run = DiagnosisRun(str(measured_bag), spec, config, cat, setup, runs, nominal, picture,
                       fams, map_fn, dict(methods or {}), tuple(joint_regions), started=t0,
                       data_quality=faults, measured=measured)
    if config.budget.members > 0:
        run.ensemble, run.budget = nuisance_budget(runs, nominal, config, cat, map_fn)
    triads = suspect_triads(picture, cat) if sensor_locations is None else sensor_locations
    for ext in extensions(fams, joint_regions, cb_modes=spec.cb_modes,
                          sensor_locations=triads, mode=mode):
        run.add(ext)
    return run


ENSEMBLE_SEED0 = 7_000_001
"""Seed of the first nuisance draw of the budget's ensemble (draws ``ENSEMBLE_SEED0 + k``): a
fixed stream, so the ensemble of a test is the same in every diagnosis (and cached)."""


def nuisance_budget(runs: ExtendedRuns, nominal: CorrelationResult, config: DiagnosisConfig,
                    catalog: ChannelCatalog, map_fn: MapFn
                    ) -> tuple[tuple[ExtendedRuns, ...], ModelFormBudget]:
    """Stage 1b: the model-form error budget (:mod:`.budget`) -- the nominal model over
    ``budget.members`` nuisance draws of the setup, correlated against the measured bag, and
    the covariance of their residuals on the nominal cells (grouped by quantity and band with
    ``budget.grouped``)."""
    b = config.budget
    if config.discrepancy.weighting != "band_dof":
        raise PipelineError("diagnosis: the model-form budget needs discrepancy.weighting "
                            "band_dof (the noise variances); set budget.members: 0 otherwise")
    base = runs.setup
    if isinstance(base, NuisanceSetup):
        raise PipelineError("diagnosis: the budget's ensemble draws nuisances of the measured "
                            "bag's own setup, not of a nuisance draw")
    members = tuple(runs.in_setup(NuisanceSetup(base, b.world, ENSEMBLE_SEED0 + k))
                    for k in range(b.members))
    fine = None
    if b.refinement != (1.0, 1.0):
        from coach_rig_ros.synth.world import finer_spec

        fine = runs.with_spec(finer_spec(runs.spec, *b.refinement))
    results = list(map_fn(lambda r: r.correlation(()), (*members, *(() if fine is None
                                                                    else (fine,)))))
    ref = BandResidualEvaluator(simulate=runs.correlation, reference=nominal, catalog=catalog,
                                config=config.discrepancy)
    vectors = [ref.residual_vector(res) for res in results]
    nominal_rv = ref.nominal()
    bias = None
    if fine is not None:
        bias = richardson_bias(vectors.pop().log_ratio, nominal_rv.log_ratio, b.refinement[0])
    budget = build_budget(nominal_rv.labels, 1.0 / nominal_rv.weights,
                          np.array([v.log_ratio for v in vectors]), bias=bias,
                          nominal=nominal_rv.log_ratio if b.centre else None,
                          groups=cell_groups(nominal_rv.labels, catalog, b.grouped))
    return (*members, *(() if fine is None else (fine,))), budget


def richardson_bias(fine: np.ndarray, coarse: np.ndarray, element_factor: float) -> np.ndarray:
    """The discretisation bias of ``coarse`` log ratios from one finer run (element length x
    ``element_factor``), extrapolated by Richardson's rule for a second-order discretisation
    (module docstring of :mod:`.budget`)."""
    r = element_factor
    return (fine - coarse) / (1.0 - r * r if r < 1 else 1.0)


def cell_groups(labels: Sequence[tuple[str, str]], catalog: ChannelCatalog, grouped: bool
                 ) -> list[str] | None:
    """Each cell's group for the budget's common levels: quantity x band (None: ungrouped)."""
    quantity = {c.name: c.quantity for c in catalog.channels}
    return [f"{quantity.get(ch, ch)} {band}" for ch, band in labels] if grouped else None
