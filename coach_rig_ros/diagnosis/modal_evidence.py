r"""Modal evidence in the diagnosis: the measured modes against the model's, road-invariant.

Band energies depend on the road realisation, the speed and the excitation; a mode's
frequency and damping do not. With a record long enough for an operational modal analysis
(``modal.min_duration_s``), the diagnosis identifies the measured body modes
(:func:`~coach_rig_ros.modal.measured.bag_modes`: SSI-cov with the road's harmonics
excluded), pairs them with the nominal model's linearised modes at the accelerometers
(:func:`~coach_rig_ros.modal.pairing.pair_modes`: MAC >= 0.7, frequencies within 15 %) and
forms, per pair :math:`i`, the residuals

.. math::  r_{f,i} = \ln f_i^{test} - \hat\mu_{f,i}, \qquad
           r_{\zeta,i} = \ln \zeta_i^{test} - \hat\mu_{\zeta,i}

against what the nominal model predicts **the identification gives**, not against its
linearised modes: :math:`\hat\mu` is the mean of :math:`\ln f` (:math:`\ln \zeta`) of the
same mode identified by the same OMA on the records of the model-form budget's :math:`K`
nuisance draws (:mod:`.budget`: the nominal model over other road realisations, speeds,
manufacturing scatter, sensor installation and the DAQ; each member's modes paired with the
model's the same way), and the variance is

.. math::  v_i = (1 + 1/K_i)\, s_i^2 + b_i^2,

:math:`s_i^2` the members' sample variance (their spread is the identification's scatter and
the nuisances' together, as the test's is), :math:`K_i` the members that found mode
:math:`i` -- it counts only where :math:`K_i \ge \max(4, K/2)` -- and :math:`b_i` the finer
mesh's bias of the linearised mode (Richardson-extrapolated as the band energies' mesh bias
is). Why not the linearised modes themselves: on the realistic world's roads the identified
first torsion of the small coach sits 1.4-2.2 % below the linearised one while it matches on
the model's own road (amplitude and road colour), and the linearised body bounce (1.36 Hz,
33 % damped: the dampers at their slope at rest) is not the 1.54 Hz, 3.5 % damped mode the
records show; the members reproduce both. Without members (no budget), the prediction is the
linearised mode and :math:`v_i` the identification's own segment-scatter variance inflated by
:math:`\nu/(\nu - 2) = 5/3` (six segments, five degrees of freedom: the square of a Student-t
variable then has mean 1 like a :math:`\chi^2_1` term), damping only for model modes damped
below ``max_model_damping``.

A hypothesis at its fit (an extended model) shifts the prediction by its linearised modes'
change from the nominal model's (:math:`\ln f^{lin}_{H,i} - \ln f^{lin}_{0,i}`, each
nominal mode followed into the extended model by
:func:`~coach_rig_ros.modal.pairing.follow_modes`).

The statistic of a model (nominal or extended) is
:math:`\chi^2 = \sum_i r_{f,i}^2 / v_{f,i} + r_{\zeta,i}^2 / v_{\zeta,i}` over the terms with
a finite variance, on the pairs of the *nominal* model, so every model is judged on the same
test modes with the same degrees of freedom :math:`m`. Under a correct model it is about
:math:`\chi^2_m`.

What the diagnosis does with it (:func:`modal_verdict`, after the band-energy verdict of
:mod:`.verdict`):

* the nominal model's modes are **inconsistent** with the test when
  :math:`P(\chi^2_m > \chi^2_0) < \alpha` (``modal.alpha``);
* a hypothesis at its fit is **contradicted** by the modes when its statistic exceeds the
  nominal one by more than :math:`\chi^2_1(1 - \alpha)` and is itself inconsistent with the
  test; it is **supported** when it lowers the statistic by more than that;
* a named ``cause`` the modes contradict becomes ``unexplained`` (the band energies point at
  it, the road-invariant evidence does not), an ``ambiguous`` answer whose candidates the modes
  separate -- exactly one not contradicted and supported -- names that one, and a ``none``
  whose modes are inconsistent with the nominal model becomes ``unexplained``, with the modes
  that sit furthest off as where;
* with no term -- no paired mode found in enough of the members' records to have a
  model-form variance (:func:`members_needed`) -- the modes cannot tell: every hypothesis is
  ``unjudged`` and the reason says so instead of calling the modes consistent.

The OMA itself has limits, so does this evidence: it sees what moves the body modes that the
sensors observe (body stiffness and joints, mounts, payload, body damping; the modal
signatures of the families are in ``docs/modal.md``), not what hides in the suspension's
heavily damped modes (worn dampers move the body modes' damping by under 5 %).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import threading
import warnings
from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy import stats

from coach_rig_ros.conditions import TestConditions
from coach_rig_ros.config import ConfigModel
from coach_rig_ros.diagnosis.runs import ExtendedRuns
from coach_rig_ros.diagnosis.setup import NuisanceSetup, Setup, setup_conditions
from coach_rig_ros.modal.measured import (
    BagModes,
    acceleration_channels,
    bag_modes,
    load_modal_config,
    model_modes_for,
)
from coach_rig_ros.modal.model import ModelModes
from coach_rig_ros.modal.oma import OMAError
from coach_rig_ros.modal.pairing import Pairing, follow_modes, pair_modes
from coach_rig_ros.signals.quality import faulty_channels
from coach_rig_ros.simulation import ModelSpec
from coach_rig_ros.structure.threads import blas_threads
from coach_rig_ros.timehistory import TimeHistory

if TYPE_CHECKING:
    from coach_rig_ros.diagnosis.config import DiagnosisConfig
    from coach_rig_ros.diagnosis.result import Outcome
    from coach_rig_ros.signals.quality import ChannelFault

T_DOF = 5
"""Degrees of freedom of the segment-scatter standard deviations (six segments)."""

T_INFLATION = T_DOF / (T_DOF - 2.0)
"""Variance of a Student-t variable with :data:`T_DOF` degrees of freedom."""


@dataclass(frozen=True)
class ModalConfig(ConfigModel):
    """Modal evidence in the diagnosis (module docstring).

    Attributes:
        enabled: identify the measured modes when the record is long enough.
        min_duration_s: the shortest record analysed [s] (six segments of a few seconds each,
            several hundred periods of the torsion mode).
        alpha: level of the modal tests (inconsistent nominal modes, contradicted or
            supported hypotheses).
        max_model_damping: without ensemble members (no budget), damping ratios are compared
            only for model modes damped below it.
    """

    enabled: bool = True
    min_duration_s: float = 20.0
    alpha: float = 0.01
    max_model_damping: float = 0.06

    def validate(self) -> None:
        if self.min_duration_s <= 0.0:
            raise ValueError(f"min_duration_s must be > 0, got {self.min_duration_s}")
        if not 0.0 < self.alpha < 0.5:
            raise ValueError(f"alpha must be in (0, 0.5), got {self.alpha}")
        if not 0.0 < self.max_model_damping < 1.0:
            raise ValueError(f"max_model_damping must be in (0, 1), got "
                             f"{self.max_model_damping}")


@dataclass(frozen=True)
class ModeResidual:
    """One paired mode: the test's frequency [Hz] and damping [-], the nominal model's
    prediction of what the identification gives (:func:`modal_evidence`), MAC with the
    model's shape, the log residuals and their standard deviations (NaN: term not used)."""

    test_hz: float
    predicted_hz: float
    mac: float
    group: str
    ln_f: float
    std_ln_f: float
    test_damping: float
    predicted_damping: float
    ln_zeta: float
    std_ln_zeta: float

    @property
    def z_f(self) -> float:
        """Frequency residual over its standard deviation (0 where it is not used)."""
        return self.ln_f / self.std_ln_f if math.isfinite(self.std_ln_f) else 0.0

    def to_dict(self) -> dict[str, Any]:
        def num(v: float) -> float | None:
            return None if not math.isfinite(v) else float(v)
        return {"test_hz": self.test_hz, "predicted_hz": num(self.predicted_hz),
                "mac": self.mac, "group": self.group, "ln_f": num(self.ln_f),
                "std_ln_f": num(self.std_ln_f), "test_damping": self.test_damping,
                "predicted_damping": num(self.predicted_damping), "ln_zeta": num(self.ln_zeta),
                "std_ln_zeta": num(self.std_ln_zeta)}


@dataclass(frozen=True, eq=False)
class ModalEvidence:
    """The measured modes against the nominal model's prediction (module docstring).

    ``keys``: the nominal model mode of each residual; ``pred_f`` / ``pred_zeta``: the
    prediction of the identified frequency [Hz] and damping; ``var_f`` / ``var_zeta``: the
    variances of the log residuals (NaN: term not used); ``chi2`` / ``dof`` / ``p_value``:
    the nominal model's statistic; ``members``: ensemble members behind the prediction (0:
    the linearised modes and the identification variance alone); ``hypotheses``: name -> the
    statistic of that hypothesis at its fit (:func:`hypothesis_statistic`)."""

    bag: BagModes
    model: ModelModes
    pairing: Pairing
    residuals: tuple[ModeResidual, ...]
    keys: tuple[int, ...]
    pred_f: np.ndarray
    pred_zeta: np.ndarray
    var_f: np.ndarray
    var_zeta: np.ndarray
    chi2: float
    dof: int
    p_value: float
    alpha: float
    members: int = 0
    hypotheses: dict[str, float] = field(default_factory=dict)

    @property
    def critical_change(self) -> float:
        """The change of the statistic that one parameter explains at level ``alpha``."""
        return float(stats.chi2.ppf(1.0 - self.alpha, 1))

    @property
    def inconsistent(self) -> bool:
        return self.dof > 0 and self.p_value < self.alpha

    def consistent_at(self, chi2: float) -> bool:
        return self.dof == 0 or float(stats.chi2.sf(chi2, self.dof)) >= self.alpha

    def judgement(self, name: str) -> str:
        """``supported``, ``contradicted`` or ``neutral`` for hypothesis ``name`` (module
        docstring); ``unknown`` if it was not evaluated, ``unjudged`` if the statistic has no
        term (no paired mode has a variance: the modes cannot tell)."""
        if name not in self.hypotheses:
            return "unknown"
        if self.dof == 0:
            return "unjudged"
        c = self.hypotheses[name]
        if c > self.chi2 + self.critical_change and not self.consistent_at(c):
            return "contradicted"
        if c < self.chi2 - self.critical_change:
            return "supported"
        return "neutral"

    def terms(self) -> int:
        """How many residuals the statistic sums (those with a finite variance)."""
        rz = np.array([r.ln_zeta for r in self.residuals])
        return int(np.isfinite(self.var_f).sum()
                   + (np.isfinite(self.var_zeta) & np.isfinite(rz)).sum())

    def statistic(self, frequency_hz: np.ndarray, damping: np.ndarray) -> float:
        r""":math:`\chi^2` of a model whose linearised modes ``keys`` have these frequencies
        and damping ratios: the prediction shifted by their change from the nominal model's
        linearised modes (the nominal model itself: no shift)."""
        f_test = np.array([r.test_hz for r in self.residuals])
        z_test = np.array([r.test_damping for r in self.residuals])
        keys = list(self.keys)
        with np.errstate(divide="ignore", invalid="ignore"):
            rf = np.log(f_test / self.pred_f) - np.log(frequency_hz
                                                       / self.model.frequency_hz[keys])
            rz = np.log(z_test / self.pred_zeta) - np.log(damping / self.model.damping[keys])
        use_f = np.isfinite(self.var_f) & np.isfinite(rf)
        use_z = np.isfinite(self.var_zeta) & np.isfinite(rz)
        return float(np.sum(rf[use_f] ** 2 / self.var_f[use_f])
                     + np.sum(rz[use_z] ** 2 / self.var_zeta[use_z]))

    def worst(self, n: int = 3) -> tuple[str, ...]:
        """The pairs furthest off in frequency, as text."""
        order = sorted(range(len(self.residuals)), key=lambda i: -abs(self.residuals[i].z_f))
        return tuple(
            f"mode {r.test_hz:.2f} Hz ({r.group}): {100 * math.expm1(r.ln_f):+.1f} % against "
            f"the model's {r.predicted_hz:.2f} Hz (z = {r.z_f:+.1f})"
            for r in (self.residuals[i] for i in order[:n]))

    def to_dict(self) -> dict[str, Any]:
        return {"chi2": self.chi2, "dof": self.dof, "p_value": self.p_value,
                "alpha": self.alpha, "inconsistent": self.inconsistent,
                "members": self.members,
                "driven_speed_kmh": (None if self.bag.oma.road_speed_mps is None
                                     else 3.6 * self.bag.oma.road_speed_mps),
                "test_modes_hz": [m.frequency_hz for m in self.bag.oma.modes],
                "pairs": [r.to_dict() for r in self.residuals],
                "unpaired_test_hz": [self.bag.oma.modes[i].frequency_hz
                                     for i in self.pairing.unpaired_test],
                "hypotheses": {n: {"chi2": c, "judgement": self.judgement(n)}
                               for n, c in self.hypotheses.items()}}


def _followed(nominal: ModelModes, keys: Sequence[int], other: ModelModes
              ) -> tuple[np.ndarray, np.ndarray]:
    j = follow_modes(nominal, keys, other)
    return other.frequency_hz[j], other.damping[j]


_MEMBER_MODES: OrderedDict[tuple[Any, ...], BagModes] = OrderedDict()
_MEMBER_LOCK = threading.Lock()
MEMBER_CACHE = 64
"""Identified modes of ensemble members kept per process (a member's record depends on the
model, the test and its nuisance draw, never on the measured bag)."""
MODAL_THREADS = int(os.environ.get("COACH_RIG_MODAL_THREADS", "0")) or len(
    os.sched_getaffinity(0))
"""Threads identifying the ensemble members' modes: ``$COACH_RIG_MODAL_THREADS``, else one per
core this process may run on."""


def member_modes(key: tuple[Any, ...], history: Callable[[], TimeHistory],
                 channels: Sequence[str], conditions: TestConditions) -> BagModes:
    """The OMA of one ensemble member's record (``history()``, simulated or from the cache),
    memoised by ``key`` (the member's model and setup) and the channels."""
    k = (*key, tuple(channels))
    with _MEMBER_LOCK:
        hit = _MEMBER_MODES.get(k)
    if hit is not None:
        return hit
    bm = bag_modes(history(), load_modal_config(), conditions, channels)
    with _MEMBER_LOCK:
        _MEMBER_MODES[k] = bm
        while len(_MEMBER_MODES) > MEMBER_CACHE:
            _MEMBER_MODES.popitem(last=False)
    return bm


def _paired_values(modes: Sequence[BagModes], model: ModelModes) -> tuple[np.ndarray,
                                                                           np.ndarray]:
    """(K, n_model) identified frequency and damping of each member's mode paired with each
    model mode (NaN where none)."""
    f = np.full((len(modes), len(model.frequency_hz)), np.nan)
    z = np.full_like(f, np.nan)
    for k, bm in enumerate(modes):
        for p in pair_modes(bm.oma.modes, model).pairs:
            f[k, p.model] = bm.oma.modes[p.test].frequency_hz
            z[k, p.model] = bm.oma.modes[p.test].damping
    return f, z


def members_needed(members: int) -> int:
    """Ensemble members that must identify a paired mode for its model-form variance (half of
    them, at least 4): a mode fewer members find has no variance and no term."""
    return max(4, (members + 1) // 2)


def modal_evidence(measured: TimeHistory, channels: Sequence[str],
                   conditions: TestConditions, spec: Any, config: ModalConfig,
                   members: Sequence[BagModes] = (), fine: tuple[Any, float] | None = None
                   ) -> ModalEvidence | None:
    """The measured modes of ``channels`` (accelerometers) against the prediction of the
    nominal ``spec`` in the test ``conditions`` (module docstring): the mean of the modes
    identified on the ensemble ``members``' records (:func:`member_modes`), with their
    scatter as the model-form variance, or -- without members -- the linearised modes with
    the identification variance alone; ``fine``: (finer spec, its element factor) for the
    discretisation bias. None when no test mode pairs with a model mode."""
    bm = bag_modes(measured, load_modal_config(), conditions, channels)
    model = model_modes_for(bm, conditions, spec)
    pairing = pair_modes(bm.oma.modes, model)
    if not pairing.pairs:
        return None
    keys = [p.model for p in pairing.pairs]
    f_lin, z_lin = model.frequency_hz[keys], model.damping[keys]
    n_min = members_needed(len(members))
    if members:
        fm, zm = _paired_values(members, model)
        fm, zm = np.log(fm[:, keys]), np.log(zm[:, keys])
        found = np.isfinite(fm).sum(axis=0)
        inflate = 1.0 + 1.0 / np.maximum(found, 1)
        with warnings.catch_warnings():   # a mode no member found: NaN, left out below
            warnings.simplefilter("ignore", RuntimeWarning)
            pred_f, pred_z = np.nanmean(fm, axis=0), np.nanmean(zm, axis=0)
            var_f = np.nanvar(fm, axis=0, ddof=1) * inflate
            var_z = np.nanvar(zm, axis=0, ddof=1) * inflate
        enough = found >= n_min
        var_f[~enough] = np.nan
        var_z[~enough] = np.nan
    else:
        pred_f, pred_z = np.log(f_lin), np.log(z_lin)
        var_f = np.full(len(keys), np.nan)
        var_z = np.full(len(keys), np.nan)
        for i, p in enumerate(pairing.pairs):
            t = bm.oma.modes[p.test]
            var_f[i] = T_INFLATION * (t.frequency_std_hz / t.frequency_hz) ** 2
            if t.damping > 0 and z_lin[i] <= config.max_model_damping:
                var_z[i] = T_INFLATION * (t.damping_std / t.damping) ** 2
    if fine is not None:
        fine_spec, factor = fine
        ff, fz = _followed(model, keys, model_modes_for(bm, conditions, fine_spec))
        corr = 1.0 - factor * factor if factor < 1 else 1.0
        var_f = var_f + (np.log(ff / f_lin) / corr) ** 2
        var_z = var_z + (np.log(fz / z_lin) / corr) ** 2
    residuals = []
    for i, (p, k) in enumerate(zip(pairing.pairs, keys, strict=True)):
        t = bm.oma.modes[p.test]
        residuals.append(ModeResidual(
            t.frequency_hz, float(math.exp(pred_f[i])), p.mac, model.dominant_group(k),
            math.log(t.frequency_hz / math.exp(pred_f[i])), math.sqrt(var_f[i]),
            t.damping, float(math.exp(pred_z[i])),
            math.log(t.damping / math.exp(pred_z[i])) if t.damping > 0 else math.nan,
            math.sqrt(var_z[i])))
    ev = ModalEvidence(bm, model, pairing, tuple(residuals), tuple(keys), np.exp(pred_f),
                       np.exp(pred_z), var_f, var_z, 0.0, 0, 1.0, config.alpha,
                       len(members))
    chi2 = ev.statistic(f_lin, z_lin)
    dof = ev.terms()
    return dataclasses.replace(ev, chi2=chi2, dof=dof,
                               p_value=float(stats.chi2.sf(chi2, dof)) if dof else 1.0)


def identify_modes(measured: TimeHistory, spec: ModelSpec, setup: Setup,
                   config: DiagnosisConfig, ensemble: Sequence[ExtendedRuns],
                   faults: Sequence[ChannelFault] = ()) -> tuple[ModalEvidence | None, str]:
    """The modal evidence (:mod:`.modal_evidence`) of ``measured`` and a note on why there is
    none: the measured body modes (faulty channels left out) against the nominal model's
    prediction -- the modes identified on the records of the budget's nuisance draws in
    ``ensemble`` (simulated here when a worker pool ran them; memoised per process) and the
    finer mesh's bias -- when the record is long enough. A record the OMA cannot analyse
    gives a note, not an error: the band-energy diagnosis stands on its own."""
    cfg = config.modal
    if not cfg.enabled:
        return None, "modal.enabled is false"
    if setup.duration_s < cfg.min_duration_s:
        return None, (f"record of {setup.duration_s:g} s is shorter than "
                      f"modal.min_duration_s = {cfg.min_duration_s:g} s")
    bad = set(faulty_channels(faults))
    channels = [c for c in acceleration_channels(measured) if c not in bad]
    conditions = setup_conditions(setup)
    fine = next(((m.spec, config.budget.refinement[0]) for m in ensemble if m.spec != spec),
                None)
    draws = [m for m in ensemble if isinstance(m.setup, NuisanceSetup)]

    def identified(m: ExtendedRuns) -> BagModes:
        return member_modes((m.spec, m.setup.key()), functools.partial(m.simulate, ()),
                            channels, conditions)

    try:   # one BLAS thread: the same numbers in any process, and no oversubscription of
        # the cores when several diagnoses run side by side (a 2048-row eigh per SSI); held
        # around the threads so that no thread's own limit is undone by another's exit. The
        # members on threads, one per core: the proving-ground loop and LAPACK release the
        # GIL, and each member's modes depend on its record alone (the same in any order)
        with blas_threads():
            threads = ThreadPoolExecutor(max(1, min(len(draws), MODAL_THREADS)))
            try:
                members = list(threads.map(identified, draws))
            finally:   # a failed member: the queued ones are not run for nothing
                threads.shutdown(wait=True, cancel_futures=True)
            evidence = modal_evidence(measured, channels, conditions, spec, cfg, members,
                                      fine)
    except OMAError as exc:
        return None, f"no modal evidence: {exc}"
    return evidence, ("" if evidence is not None
                      else "no identified mode pairs with a mode of the model")


def hypothesis_statistic(evidence: ModalEvidence, conditions: TestConditions, spec: Any,
                         effects: Sequence[Any]) -> float:
    """The statistic of the nominal ``spec`` extended by ``effects`` (a hypothesis at its
    fit): the nominal pairs' modes followed into the extended model."""
    other = model_modes_for(evidence.bag, conditions, spec, effects=effects)
    f, z = _followed(evidence.model, evidence.keys, other)
    return evidence.statistic(f, z)


def evaluate_hypotheses(evidence: ModalEvidence, conditions: TestConditions, spec: Any,
                        fitted: Mapping[str, Sequence[Any]]) -> None:
    """:attr:`ModalEvidence.hypotheses` for each name -> its fitted effects."""
    for name, effects in fitted.items():
        if name not in evidence.hypotheses:
            evidence.hypotheses[name] = hypothesis_statistic(evidence, conditions, spec,
                                                             effects)


def _with_reason(outcome: Outcome, text: str) -> Outcome:
    return dataclasses.replace(outcome, reason=f"{outcome.reason}; {text}")


def modal_verdict(evidence: ModalEvidence, outcome: Outcome) -> Outcome:
    """The band-energy ``outcome`` (:func:`~.verdict.verdict`) judged by the modal evidence
    (module docstring): a contradicted cause becomes ``unexplained``, an ambiguity the modes
    resolve names its one supported candidate, a ``none`` with inconsistent modes becomes
    ``unexplained``; otherwise the outcome stands, its reason saying what the modes said."""
    from coach_rig_ros.diagnosis.result import Outcome  # result -> config -> this module

    stat = (f"modal chi2 {evidence.chi2:.1f} on {evidence.dof} terms, p = "
            f"{evidence.p_value:.2g}")
    cannot = (f"the identified modes cannot tell: {len(evidence.residuals)} of "
              f"{len(evidence.bag.oma.modes)} test modes pair with the model's, none found in "
              f"at least {members_needed(evidence.members)} of the {evidence.members} "
              f"members' records (no model-form variance, no term)"
              if evidence.dof == 0 else "")

    def said(name: str) -> str:
        if cannot:
            return f"{name} not judged by the modes ({cannot})"
        return (f"{name} {evidence.judgement(name)} by the identified modes (chi2 "
                f"{evidence.chi2:.1f} -> {evidence.hypotheses[name]:.1f} on {evidence.dof} "
                f"terms)")

    names = [n for n in outcome.candidates if n in evidence.hypotheses]
    if outcome.kind == "cause" and names:
        name = names[0]
        if evidence.judgement(name) == "contradicted":
            return Outcome("unexplained",
                           f"{name} explains the band energies ({outcome.reason}), but its "
                           f"fit contradicts the identified modes, which do not depend on the "
                           f"road: {said(name)}", None, (name,),
                           (math.nan if outcome.share is None else outcome.share,),
                           evidence.worst())
        return _with_reason(outcome, said(name))
    if outcome.kind == "ambiguous" and names:
        judged = {n: evidence.judgement(n) for n in names}
        keep = [n for n in outcome.candidates if judged.get(n) != "contradicted"]
        if len(keep) == 1 and judged.get(keep[0]) == "supported":
            i = outcome.candidates.index(keep[0])
            others = ", ".join(n for n in outcome.candidates if n != keep[0])
            return Outcome("cause",
                           f"{outcome.reason}; of these the identified modes (road-invariant) "
                           f"support {keep[0]} and contradict {others}: "
                           + "; ".join(said(n) for n in names),
                           outcome.shares[i], (keep[0],), (outcome.shares[i],))
        return _with_reason(outcome, "; ".join(said(n) for n in names))
    if outcome.kind == "none" and evidence.inconsistent:
        return Outcome("unexplained",
                       f"{outcome.reason}; but the identified modes, which do not depend on "
                       f"the road, are not the model's within their identification and "
                       f"model-form uncertainty ({stat} < {evidence.alpha:g})", None, (), (),
                       evidence.worst())
    tail = "; ".join(said(n) for n in names)
    if outcome.kind == "none":
        return _with_reason(outcome, cannot or f"the identified modes agree with the model "
                                               f"({stat})")
    return _with_reason(outcome, tail or cannot or stat)


__all__ = ["T_DOF", "T_INFLATION", "ModalConfig", "ModalEvidence", "ModeResidual",
           "OMAError", "evaluate_hypotheses", "hypothesis_statistic", "identify_modes",
           "member_modes", "members_needed", "modal_evidence", "modal_verdict"]
