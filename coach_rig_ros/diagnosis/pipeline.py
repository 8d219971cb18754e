r"""Diagnose a measured bag: what is wrong, which extension explains it, the gain.

:func:`diagnose` is the whole automatic loop (pure core: no rclpy, no CLI), for a measurement
on the proving ground (``mode="vpg"``) or on the rig (``mode="rig"``). It reads as its stages
over one :class:`~.run.DiagnosisRun` (:mod:`.run`):

1. :func:`~.run.start` -- *setup* (:mod:`.setup`: what the measured bag was driven on --
   track, speed and duration on the proving ground, or the rig drive -- from the test
   conditions that travel with the measurement, :mod:`coach_rig_ros.conditions`; never from
   a synthesizer's truth file, which holds the answer), the **nominal run** (:mod:`.runs`:
   simulated in that setup, cached, correlated against the measured bag with
   ``config/correlation.yaml``; channels with an instrument fault -- clipped, stuck, flat,
   non-finite, :mod:`coach_rig_ros.signals.quality`, found against that run -- are reported
   and left out), its :func:`~.discrepancy.discrepancy_picture`, and the
   **hypotheses** (:mod:`.hypotheses`): every family of :mod:`coach_rig_ros.families` (with
   the model-form budget; without it the ones plausible for the picture; or the ``families``
   asked for) as parameterised model extensions. A hypothesis's residuals :math:`r(\theta)` are
   :func:`~.residuals.band_residuals` (weighted log band-energy ratios on the nominal run's
   cells) of the extended model run in the same setup.
   Then :func:`measured_modes`: on a record long enough, the measured body modes against
   the nominal model's prediction (:mod:`.modal_evidence`), evidence that does not depend on
   the road.
2. :func:`screen_singles` -- every hypothesis is screened and the kept ones fitted
   (:func:`~.explain.explain`; LM by default, per-family routes via ``methods``:
   ``{"damping": "ccf"}`` for the thesis route, ``{"modes": "ladder"}`` for the integer mode
   count); the cause is named by AICc with the significance guard (``"none"`` below it).
   With the model-form budget the screening always runs (its design points are the same
   runs for every bag), and gives each hypothesis its **calibrated evidence**
   (:mod:`.calibration`: its drop in whitened RSS against the drop the ensemble's own draws
   show); the omnibus test alone would hide an effect confined to a few dozen cells. When
   the nominal model is within the budget and no hypothesis has significant evidence,
   nothing is fitted and the answer is ``none``.
3. :func:`refine_lack_of_fit` -- when the named cause's weighted RSS per residual stays above
   ``lack_of_fit`` (noise alone leaves about 0.02-0.3 on these residuals; the thesis's banded
   law fitted by one damping level leaves 21 on the default coach) and its family has a
   refinement (:func:`~.hypotheses.refinement`: damping -> the four-ratio banded law, fitted
   by CCF), the refinement joins the selection: AICc decides.
4. :func:`try_pairs` -- when the discrepancy left by the named single cause still shows a
   finding or a suspect triad (:func:`~.hypotheses.pair_partners`), the families plausible for
   that residual are screened *with the cause fixed at its fit* (:mod:`.screening`); a partner
   whose screening already beats the single by the selection margin is fitted jointly
   (:class:`~coach_rig_ros.families.PairedExtension`), and
   :func:`~.selection.select_combination` names the pair only if it passes the guard against
   the nominal model and beats the single by the same guard (margin + nested F-test).
5. :func:`own_budget` -- a significant candidate whose fit still leaves more than the
   budget allows is judged against its own model-form budget (the ensemble's nuisance
   draws re-run with the fitted extension), then :func:`~.verdict.verdict` names the outcome
   and :func:`modal_check` judges it by the modal evidence (a cause the modes contradict is
   ``unexplained``; :func:`~.modal_evidence.modal_verdict`). A named cause's parameters are
   then refined on the extended model's ensemble-mean prediction (:func:`refit_to_mean`,
   :mod:`.mean_fit`): the fits use the nominal draw shifted by the nominal model's offset,
   which is that mean only if the extension moves every draw alike. Before that its LM fit is
   restarted outside its basin (:func:`search_basins`, :mod:`.basins`): another minimum as
   good within the joint confidence region's margin widens the intervals.
6. :func:`adopt` -- the cause's fit is re-run (memoised: the fit's last evaluation), correlated
   again, and :mod:`.metrics` before -> after reported for targets and non-targets
   (:class:`~.result.Diagnosis`); its parameters' intervals are taken under the extended
   model's own budget at the refined point and its mesh bias (:func:`parameter_intervals`,
   :mod:`.intervals`).

Runs are independent simulations: ``map_fn`` (builtin ``map`` by default; a thread or DDS pool
plugs in) evaluates the Jacobian columns / design points of each fit, results in order, so
parallel and serial give the same numbers.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy.linalg import solve_triangular

from coach_rig_ros.channels import ChannelCatalog
from coach_rig_ros.diagnosis.basins import (
    distinct,
    restart_points,
    widened_std,
    within_margin,
)
from coach_rig_ros.diagnosis.budget import ModelFormBudget, build_budget
from coach_rig_ros.diagnosis.calibration import Design, calibrated_evidence
from coach_rig_ros.diagnosis.config import DiagnosisConfig, load_diagnosis_config
from coach_rig_ros.diagnosis.doe import to_coded, to_physical
from coach_rig_ros.diagnosis.explain import Explanation, explain
from coach_rig_ros.diagnosis.hypotheses import (
    DEFAULT_JOINT_REGIONS,
    EXTENSION_FAMILIES,
    pair_partners,
    refinement,
)
from coach_rig_ros.diagnosis.intervals import interval_variance, physical_std
from coach_rig_ros.diagnosis.mean_fit import mean_fit
from coach_rig_ros.diagnosis.metrics import metrics, relative_gain
from coach_rig_ros.diagnosis.modal_evidence import (
    evaluate_hypotheses,
    identify_modes,
    modal_verdict,
)
from coach_rig_ros.diagnosis.result import (
    Diagnosis,
    FittedParameter,
    Outcome,
    before_after_table,
    validate_diagnosis_dict,
)
from coach_rig_ros.diagnosis.run import DiagnosisRun, cell_groups, richardson_bias, start
from coach_rig_ros.diagnosis.runs import SIMULATION_CACHE, ExtendedRuns, RemoteFn, SimulationCache
from coach_rig_ros.diagnosis.screening import kept, screen, screened_fit
from coach_rig_ros.diagnosis.selection import (
    NONE,
    Candidate,
    score,
    select,
    select_combination,
)
from coach_rig_ros.diagnosis.sensitivity import (
    MapFn,
    Method,
    at_bounds,
    gauss_newton_cov,
    physical_derivative,
)
from coach_rig_ros.diagnosis.setup import (
    MODES,
    PipelineError,
    setup_conditions,
)
from coach_rig_ros.diagnosis.verdict import significant, verdict, within_budget
from coach_rig_ros.families import Effect, PairedExtension
from coach_rig_ros.signals.correlation import CorrelationConfig, CorrelationResult
from coach_rig_ros.simulation import ModelSpec


def measured_modes(run: DiagnosisRun) -> None:
    """Stage 1c: the modal evidence of the run (:func:`identify_modes`)."""
    if run.measured is not None:
        run.modal, run.modal_note = identify_modes(run.measured, run.spec, run.setup,
                                                   run.config, run.ensemble, run.data_quality)


def screen_singles(run: DiagnosisRun) -> Explanation:
    """Stage 2: screen and fit every single hypothesis, select the cause. With a budget that
    has leave-one-out members, the screening's design points also give each hypothesis its
    calibrated evidence (``run.evidence``); when the nominal model is then
    :func:`within_budget`, nothing is fitted (the screened fits stand)."""
    cfg = run.config
    r0 = run.evaluator(run.runs.correlation).nominal().values
    hyps = [run.hypothesis(e) for e in run.tried]
    if run.budget is None or run.budget.loo_offsets is None or not hyps:
        return explain(r0, hyps, config=cfg, methods=run.methods, map_fn=run.map_fn)
    screened = screen(hyps, cfg.screen, run.map_fn)
    run.screened = {h.name: sc for h, sc in zip(hyps, screened, strict=True)}
    designs = [Design(h.name, s.points[:-1], np.vstack(s.residuals[:-1]),
                      None if h.nominal is None else
                      to_coded(tuple(h.factors), np.asarray(h.nominal, dtype=np.float64)),
                      s.slope)
               for h, s in zip(hyps, screened, strict=True)]   # the last point: confirming run
    run.evidence = {e.name: e for e in calibrated_evidence(run.budget, r0, designs,
                                                           cfg.selection.alpha)}
    nominal = Candidate(NONE, 0, int(r0.size), float(r0 @ r0))
    if within_budget(run, nominal):
        fits = tuple(screened_fit(s, h) for h, s in zip(hyps, screened, strict=True))
        return Explanation(nominal, fits, select(nominal, [f.candidate() for f in fits],
                                                 cfg.selection))
    return explain(r0, hyps, config=cfg, methods=run.methods, map_fn=run.map_fn,
                   screened=screened)


def _lacks_fit(explanation: Explanation, threshold: float) -> bool:
    """The named cause has a refinement (:func:`~.hypotheses.refinement`) and its weighted RSS
    per residual stays above ``threshold`` (stage 3)."""
    f = explanation.cause_fit
    return (f is not None and refinement(f.name) is not None and threshold > 0
            and f.rss / f.n > threshold)


def refine_lack_of_fit(run: DiagnosisRun, explanation: Explanation) -> Explanation:
    """Stage 3: fit the cause's refinement when the cause lacks fit (RSS per residual above
    ``lack_of_fit``, or above ``budget.consistency`` with the model-form budget); reselect."""
    limit = run.config.lack_of_fit if run.budget is None else run.config.budget.consistency
    if not _lacks_fit(explanation, limit):
        return explanation
    ext = refinement(explanation.cause)
    assert ext is not None   # _lacks_fit checked it
    run.add(ext)
    route = {ext.name: "ccf", **run.config.methods, **run.methods}[ext.name]
    fits = (*explanation.fits, run.fit(ext, route))
    return Explanation(explanation.nominal, fits, select(
        explanation.nominal, [f.candidate() for f in fits], run.config.selection))


def _with_pair(explanation: Explanation, pair_fit: Any, cfg: DiagnosisConfig) -> Explanation:
    """The explanation with a two-family fit added and the selection redone
    (:func:`~.selection.select_combination`)."""
    singles = [f for f in explanation.fits if "+" not in f.name]
    doubles = [f for f in explanation.fits if "+" in f.name] + [pair_fit]
    sel = select_combination(explanation.nominal, [f.candidate() for f in singles],
                             [f.candidate() for f in doubles], cfg.selection)
    return Explanation(explanation.nominal, (*singles, *doubles), sel)


def try_pairs(run: DiagnosisRun, explanation: Explanation) -> Explanation:
    """Stage 4: a second family for what the named single leaves (module docstring)."""
    cfg = run.config
    if explanation.cause == NONE or cfg.pair_partners <= 0:
        return explanation
    first = run.by_name[explanation.cause]
    theta, effs, _, residual = run.adopted(explanation, explanation.cause)
    partners = pair_partners(residual, first, run.mode, run.joint_regions, run.spec.cb_modes,
                             run.catalog)
    if not partners:
        return explanation
    conditional = [run.hypothesis(q, effs, f"{first.name}+{q.name}") for q in partners]
    screened = screen(conditional, cfg.screen, run.map_fn)
    single = score(explanation.fit_of(first.name).candidate(), cfg.selection.criterion)
    for name in kept(screened, conditional, cfg.pair_partners, cfg.selection.criterion):
        i = [h.name for h in conditional].index(name)
        k = len(first.factors) + len(partners[i].factors)
        if not screened[i].score(k, cfg.selection.criterion) < \
                single - cfg.selection.delta_min:
            continue   # the partner's screening does not beat the single by the margin
        pair = PairedExtension(first, partners[i])  # type: ignore[arg-type]
        run.add(partners[i])
        run.add(pair, tried=False)
        start_point = [*(theta[n] for n in first.parameter_names),
                       *to_physical(partners[i].factors, screened[i].points[screened[i].best])]
        explanation = _with_pair(explanation, run.fit(pair, "lsq", start_point), cfg)
    return explanation


def draws_log_ratios(run: DiagnosisRun, effects: tuple[Effect, ...]) -> np.ndarray:
    """``(K, n)`` log band-energy ratios of the budget's ``K`` nuisance draws run with
    ``effects``, on the nominal run's cells (``K`` runs, through ``run.map_fn``)."""
    b = run.budget
    if b is None or b.offset is None:
        raise PipelineError("diagnosis: the nuisance draws of an extension need the nominal "
                            "model's centred budget")
    ref = run.log_ratios()

    def with_extension(member: ExtendedRuns) -> CorrelationResult:
        return member.correlation(effects)

    results = list(run.map_fn(with_extension, run.ensemble[:b.members]))
    return np.array([ref.residual_vector(r).log_ratio for r in results])


def _keep_own_budget(run: DiagnosisRun, name: str, effects: tuple[Effect, ...],
                     draws: np.ndarray) -> ModelFormBudget:
    """The budget of ``draws`` (:func:`draws_log_ratios` of ``effects``) made the same way as
    the nominal model's, predicting with their mean; kept as hypothesis ``name``'s own budget
    with the extension's single run whitened by it (``run.own_rss``)."""
    b = run.budget
    assert b is not None
    ref = run.log_ratios()
    fitted = ref.residual_vector(run.runs.correlation(effects))
    budget = build_budget(fitted.labels, b.noise_var, draws, bias=b.bias,
                          nominal=fitted.log_ratio,
                          groups=cell_groups(fitted.labels, run.catalog,
                                             run.config.budget.grouped))
    w = budget.whiten(fitted.log_ratio)
    run.own_budgets[name] = budget
    run.own_rss = {**run.own_rss, name: float(w @ w)}
    return budget


def fitted_budget(run: DiagnosisRun, fit: Any) -> ModelFormBudget:
    r"""The model-form budget of ``fit``'s extension at its fitted parameters: the ensemble's
    nuisance draws re-run with it, their residuals made into a budget the same way as the
    nominal model's (same cells, noise, groups and discretisation bias), predicting with
    their mean. Kept in ``run.own_budgets`` with the fit's residual whitened by it in
    ``run.own_rss``; costs ``budget.members`` runs the first time."""
    if fit.name in run.own_budgets:
        return run.own_budgets[fit.name]
    _, effs = run.fitted_effects(fit)
    return _keep_own_budget(run, fit.name, effs, draws_log_ratios(run, effs))


def own_budget(run: DiagnosisRun, explanation: Explanation, n_best: int = 2) -> None:
    r"""Stage 5a: the model-form budget of a fitted extension itself (:func:`fitted_budget`),
    for the ``n_best`` best-ranked significant candidates whose fit leaves more than
    ``budget.consistency`` against the nominal model's budget (``run.own_rss``).

    The budget was estimated with the nominal model; a coach whose rear overhang is 60 %
    softer responds to another road realisation differently (a joint mode that moved into a
    band scatters with the road there), so what a correct *extended* model leaves is judged
    against that model's own scatter: the fit's residual whitened by the extended model's
    budget -- the ensemble-mean prediction of the extended model against the measurement."""
    b = run.budget
    if b is None or b.offset is None:
        return
    sel = explanation.selection
    scores = {s.name: s for s in sel.scores}
    limit = run.config.budget.consistency
    n = explanation.nominal.n
    over = [f for f in sorted(explanation.fits, key=lambda f: scores[f.name].criterion)
            if significant(run, sel, f.name) and f.rss / max(n - f.k, 1) > limit]
    for f in over[:n_best]:
        fitted_budget(run, f)


def fitted_bias(run: DiagnosisRun, fit: Any) -> np.ndarray | None:
    """The discretisation bias of ``fit``'s extended model at its fitted parameters: the
    extension run once on the budget's finer mesh (``budget.refinement``), Richardson-
    extrapolated like the nominal model's (None: no refinement). A stiffer mount or a softer
    joint leans on the body's local stiffness, which the mesh sets, more than the nominal
    model does. Costs one run (and the finer body's reduction when the extension changes
    the body)."""
    el, md = run.config.budget.refinement
    if (el, md) == (1.0, 1.0) or run.budget is None or run.budget.bias is None:
        return None
    from coach_rig_ros.synth.world import finer_spec

    _, effs = run.fitted_effects(fit)
    fine = run.runs.with_spec(finer_spec(run.runs.spec, el, md))
    ref = run.log_ratios()
    coarse_rv = ref.residual_vector(run.runs.correlation(effs))
    fine_rv = ref.residual_vector(fine.correlation(effs))
    run.ensemble = (*run.ensemble, fine)     # its runs count in the diagnosis's cost
    return richardson_bias(fine_rv.log_ratio, coarse_rv.log_ratio, el)


def parameter_intervals(run: DiagnosisRun, fit: Any) -> tuple[np.ndarray, str]:
    """Physical standard deviations of the named cause's parameters and how they were made:
    ``"model-form"`` -- the sandwich covariance under the extended model's own budget with
    its own discretisation bias (:mod:`.intervals`, :func:`fitted_budget`,
    :func:`fitted_bias`; costs the budget's runs if :func:`own_budget` did not make it, and
    one run on the finer mesh); ``"model-form (members)"`` -- the same, where for at least one
    parameter the members' own scatter exceeded the factor model's
    (:func:`~.intervals.interval_variance`); ``"first-order"`` -- the fit's Gauss-Newton
    covariance (no model-form budget, or the ladder route, which has no Jacobian)."""
    b = run.budget
    if b is None or b.offset is None or fit.jacobian is None:
        return np.asarray(fit.uncertainty, dtype=np.float64), "first-order"
    own = fitted_budget(run, fit)
    bias = fitted_bias(run, fit)
    if bias is not None:
        own = own.with_bias(bias)
    var, by_members = interval_variance(fit.jacobian, b, own, run.own_rss[fit.name])
    std = physical_std(np.diag(var), fit.dxdc)
    return std, "model-form (members)" if by_members.any() else "model-form"


def search_basins(run: DiagnosisRun, explanation: Explanation, outcome: Outcome
                  ) -> Explanation:
    """Stage 5c: the named cause's LM fit restarted from the best screening points outside
    its basin (:mod:`.basins`; ``basins`` of the config). The lowest minimum becomes the
    cause's fit; the other distinct minima within the joint confidence region's margin are
    kept in ``run.basins`` and widen the parameters' intervals (:func:`adopt`). Nothing
    changes without a cause, its screening, or for the CCF and ladder routes."""
    cfg = run.config.basins
    if outcome.kind != "cause" or cfg.starts == 0:
        return explanation
    fit = explanation.fit_of(outcome.candidates[0])
    screened = run.screened.get(fit.name)
    if fit.method != "lsq" or fit.jacobian is None or screened is None:
        return explanation
    ext = run.by_name[fit.name]
    points = restart_points(screened.points, screened.rss, fit.coded, cfg.starts,
                            cfg.separation)
    fits = [fit]
    for p in points:
        f = run.fit(ext, "lsq", [float(v) for v in to_physical(ext.factors, p)])
        if all(distinct(f.coded, g.coded, cfg.separation) for g in fits):
            fits.append(f)
    best = min(fits, key=lambda f: f.rss)
    keep = within_margin(best.rss, [f.rss for f in fits], best.n, best.k, cfg.level)
    run.basins[fit.name] = tuple(f for f, ok in zip(fits, keep, strict=True)
                                 if ok and f is not best)
    if best is fit:
        return explanation
    return dataclasses.replace(
        explanation, fits=tuple(best if f.name == fit.name else f for f in explanation.fits))


def refit_to_mean(run: DiagnosisRun, explanation: Explanation, outcome: Outcome
                  ) -> Explanation:
    r"""Stage 5d: the named cause's parameters refined on the extended model's ensemble-mean
    prediction (:mod:`.mean_fit`; ``mean_fit`` of the config): the fits minimise the single
    nominal draw shifted by the nominal model's offset, which is the mean prediction only if
    the extension moves every draw alike. The refined fit replaces the cause's in the
    explanation (its ``rss`` / ``residuals`` / ``jacobian`` those of the mean; the single-draw
    fit in ``details["mean_fit"]``), and the draws at the refined point become its own budget
    (:func:`parameter_intervals`). Nothing changes without a cause, a centred budget or a
    Jacobian (the ladder route). Costs ``budget.members x (k + 1)`` runs per step."""
    cfg = run.config.mean_fit
    b = run.budget
    if outcome.kind != "cause" or cfg.steps == 0 or b is None or b.offset is None:
        return explanation
    fit = explanation.fit_of(outcome.candidates[0])
    if fit.jacobian is None:
        return explanation
    ext = run.by_name[fit.name]

    def effects(theta: np.ndarray) -> tuple[Effect, ...]:
        return ext.effects(dict(zip(fit.parameter_names, map(float, theta), strict=True)))

    def evaluate(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        draws = draws_log_ratios(run, effects(theta))
        return solve_triangular(b.chol, draws.mean(axis=0), lower=True), draws

    res = mean_fit(lambda c: evaluate(to_physical(ext.factors, c)), fit.coded, cfg,
                   start=evaluate(np.asarray(fit.theta, dtype=np.float64)))
    theta = (np.asarray(fit.theta, dtype=np.float64) if res.steps == 0
             else to_physical(ext.factors, res.coded))
    _keep_own_budget(run, fit.name, effects(theta), res.kept)
    dxdc = physical_derivative(ext.factors, res.coded)
    cov = gauss_newton_cov(res.jacobian, res.rss)
    details = {**fit.details, "mean_fit": {
        "single_draw": {"theta": [float(v) for v in fit.theta], "rss": float(fit.rss)},
        "start_rss": res.start_rss, "rss": res.rss, "steps": res.steps,
        "message": res.message, "ensembles": res.evaluations}}
    refined = dataclasses.replace(
        fit, theta=theta, coded=res.coded, uncertainty=physical_std(cov, dxdc),
        cov_coded=cov, at_bound=at_bounds(res.coded),
        rss=res.rss, residuals=res.residuals, jacobian=res.jacobian, dxdc=dxdc,
        evaluations=fit.evaluations + res.evaluations * b.members, details=details)
    return dataclasses.replace(
        explanation, fits=tuple(refined if f.name == fit.name else f for f in explanation.fits))


def modal_check(run: DiagnosisRun, explanation: Explanation, outcome: Outcome) -> Outcome:
    """Stage 5b: the band-energy verdict against the modal evidence
    (:func:`~.modal_evidence.modal_verdict`), every candidate it names evaluated at its fit
    (one linearisation each)."""
    if run.modal is None:
        return outcome
    fitted = {f.name: run.fitted_effects(f)[1] for f in explanation.fits
              if f.name in outcome.candidates}
    evaluate_hypotheses(run.modal, setup_conditions(run.setup), run.spec, fitted)
    return modal_verdict(run.modal, outcome)


def adopt(run: DiagnosisRun, explanation: Explanation, outcome: Outcome | None = None
          ) -> Diagnosis:
    """Stage 6: the cause's extension re-run, metrics before -> after (nothing is adopted
    unless the outcome names a cause)."""
    outcome = outcome or verdict(run, explanation)
    cause = outcome.candidates[0] if outcome.kind == "cause" else outcome.kind
    before = metrics(run.nominal, run.picture)
    if outcome.kind != "cause":
        params: tuple[FittedParameter, ...] = ()
        effects: tuple[Effect, ...] = ()
        after_result, picture_after = run.nominal, run.picture
    else:
        fit = explanation.fit_of(cause)
        _, effects, after_result, picture_after = run.adopted(explanation, cause)
        std, interval = parameter_intervals(run, fit)
        refined = fit.details.get("mean_fit", {}).get("single_draw", {}).get("theta")
        single = np.asarray(fit.theta if refined is None else refined, dtype=np.float64)
        others = [np.asarray(b.theta, dtype=np.float64) for b in run.basins.get(fit.name, ())]
        if others:
            std, interval = widened_std(std, single, others), "basins"
        params = tuple(
            FittedParameter(n, float(v), float(u), bool(b), float(u1), interval,
                            float(v1) if refined is not None else float("nan"),
                            tuple(float(o[i]) for o in others))
            for i, (n, v, u, b, u1, v1) in enumerate(zip(
                fit.parameter_names, fit.theta, std, fit.at_bound, fit.uncertainty, single,
                strict=True)))
    after = metrics(after_result, picture_after)
    return Diagnosis(run.measured_bag, run.setup, run.families,
                     tuple(e.name for e in run.tried), run.picture, picture_after,
                     explanation, cause, params, effects, before, after,
                     relative_gain(before, after), run.n_runs,
                     time.perf_counter() - run.started, run.run_seconds, run.budget, outcome,
                     tuple(run.evidence.values()), run.data_quality,
                     run.config.data_quality.exclude, run.modal, run.modal_note)


def diagnose(measured_bag: str | Path, spec: ModelSpec | None = None,
             config: DiagnosisConfig | None = None, families: Sequence[str] | None = None,
             map_fn: MapFn = map, *, mode: str = "vpg", drive: str | Path | None = None,
             track: str | None = None, speed_kmh: float | None = None,
             duration_s: float | None = None, test_log: str | Path | None = None,
             correlation_config: CorrelationConfig | None = None,
             methods: Mapping[str, Method] | None = None,
             joint_regions: Sequence[str] = DEFAULT_JOINT_REGIONS,
             sensor_locations: Sequence[str] | None = None,
             catalog: ChannelCatalog | None = None, remote: RemoteFn | None = None,
             cache: SimulationCache | None = SIMULATION_CACHE,
             progress: Callable[[int, tuple[Effect, ...]], None] | None = None) -> Diagnosis:
    """Diagnose ``measured_bag`` against the nominal ``spec`` (module docstring).

    Args:
        measured_bag: a bag with the measured ChannelBlock topic (e.g. from ``synthesize``).
        spec: the nominal model (default :class:`ModelSpec()`).
        config: diagnosis settings (default ``config/diagnosis.yaml``).
        families: families to try (default :func:`~.hypotheses.screened_families`).
        map_fn: ``map``-like evaluator of independent runs inside each fit.
        mode: ``vpg`` (measured on the proving ground) or ``rig`` (measured on the rig playing
            a known drive: :class:`~.setup.RigSetup`).
        drive: the rig drive bag (rig mode, when the bag's metadata does not name it).
        track, speed_kmh, duration_s: the proving-ground conditions (override the bag's
            metadata or the test log; :mod:`coach_rig_ros.conditions`).
        test_log: a lab's test-log file with the conditions (instead of the bag metadata).
        correlation_config: default ``config/correlation.yaml``.
        methods: per-hypothesis fitting route, e.g. ``{"damping": "ccf"}``.
        joint_regions: regions of the ``joint`` family.
        sensor_locations: triads of the ``sensor`` family (default
            :func:`~coach_rig_ros.families.sensor.suspect_triads` of the picture).
        remote: run the simulations + correlations as tasks elsewhere (a DDS worker pool;
            :class:`~.runs.ExtendedRuns`); use with a concurrent ``map_fn`` (a thread pool as
            wide as the pool) so that independent runs overlap.
        cache: the simulation cache (None: none).
        progress: called after every new run with (runs so far, its effects).
    """
    run = start(measured_bag, spec or ModelSpec(), config or load_diagnosis_config(),
                families, map_fn, mode=mode, drive=drive, track=track, speed_kmh=speed_kmh,
                duration_s=duration_s, test_log=test_log,
                correlation_config=correlation_config, methods=methods,
                joint_regions=joint_regions, sensor_locations=sensor_locations,
                catalog=catalog, remote=remote, cache=cache, progress=progress)
    measured_modes(run)
    explanation = screen_singles(run)
    if not within_budget(run, explanation.nominal):  # else nothing to refine: none
        explanation = refine_lack_of_fit(run, explanation)
        explanation = try_pairs(run, explanation)
        own_budget(run, explanation)
    outcome = modal_check(run, explanation, verdict(run, explanation))
    explanation = refit_to_mean(run, search_basins(run, explanation, outcome), outcome)
    return adopt(run, explanation, outcome)


__all__ = ["DEFAULT_JOINT_REGIONS", "EXTENSION_FAMILIES", "MODES", "SIMULATION_CACHE",
           "Diagnosis", "DiagnosisRun", "ExtendedRuns", "PipelineError", "adopt",
           "before_after_table", "diagnose", "draws_log_ratios", "refine_lack_of_fit",
           "refit_to_mean", "screen_singles", "search_basins", "start", "try_pairs",
           "validate_diagnosis_dict"]
