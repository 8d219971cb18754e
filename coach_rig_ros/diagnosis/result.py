r"""The outcome of a diagnosis: cause, fitted parameters, before -> after, and its JSON form.

:class:`Diagnosis` is what :func:`~coach_rig_ros.diagnosis.pipeline.diagnose` returns;
:meth:`Diagnosis.to_dict` is ``diagnosis.json`` (``diagnosis_schema.json``,
:func:`validate_diagnosis_dict`); :func:`before_after_table` renders the before -> after table
of such a dict as plain text (CLI, HTML report) or Markdown (demo, README) -- one renderer, so
every number printed is the file's.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from coach_rig_ros.diagnosis.discrepancy import DiscrepancyPicture
from coach_rig_ros.diagnosis.explain import Explanation
from coach_rig_ros.diagnosis.metrics import Metrics
from coach_rig_ros.diagnosis.selection import NONE
from coach_rig_ros.diagnosis.setup import PipelineError, Setup
from coach_rig_ros.families import Effect
from coach_rig_ros.jsonio import from_json_float, json_float, schema_errors
from coach_rig_ros.signals.quality import ChannelFault

SCHEMA_ID = "coach_rig_ros/diagnosis/1"
SCHEMA_PATH = Path(__file__).with_name("diagnosis_schema.json")

TABLE_ROWS = (("mean_tddi", "mean TDDI"), ("max_tddi", "max TDDI"), ("mean_drel", "mean Drel"),
              ("n_drel_in_band", "Drel in 0.53-1.8"),
              ("band_energy_error", "mean |ln E ratio|"),
              ("median_abs_log_drel", "median |ln Drel|"))
"""Rows of :func:`before_after_table`: metric key and label."""


def _share_text(share: float | None) -> str:
    return "share n/a" if share is None else f"explains {100 * share:.0f} %"


def _std_text(std: float | None) -> str:
    return "nan" if std is None else f"{std:.2g}"


def data_quality_text(doc: dict[str, Any]) -> str:
    """One line on the measured channels' faults of a ``diagnosis.json`` dict (empty when
    there are none)."""
    dq = doc.get("data_quality") or {"faults": []}
    if not dq["faults"]:
        return ""
    what = "; ".join(f"{f['channel']} {f['kind']} ({f['detail']})" for f in dq["faults"])
    left = "left out of the evidence" if dq["excluded"] else "kept in the evidence"
    return f"data quality: {len(dq['faults'])} channel fault(s), {left}: {what}"


def modal_text(doc: dict[str, Any]) -> str:
    """One line on the modal evidence of a ``diagnosis.json`` dict (empty without it)."""
    m = doc.get("modal")
    if not m:
        return ""
    state = "inconsistent with" if m["inconsistent"] else "consistent with"
    return (f"modes: {len(m['pairs'])} of {len(m['test_modes_hz'])} identified modes paired, "
            f"{state} the nominal model (chi2 {m['chi2']:.1f} on {m['dof']} terms, "
            f"p = {m['p_value']:.2g})")


def before_after_table(doc: dict[str, Any], markdown: bool = True) -> str:
    """The before -> after table of a ``diagnosis.json`` dict ``doc``: the cause with its
    parameters, then per set (targets, non-targets) and metric (:data:`TABLE_ROWS`) the value
    before, after and the relative gain. ``markdown``: a Markdown table (pipes inside labels
    escaped) so the README can carry it verbatim; else aligned plain text."""
    outcome = doc.get("outcome") or {"kind": "cause"}
    if outcome["kind"] in ("unexplained", "ambiguous"):
        names = ", ".join(f"{c['name']} ({_share_text(c['share'])})"
                          for c in outcome["candidates"])
        head = f"outcome: {outcome['kind']} ({outcome['reason']}); candidates: {names or '-'}"
        if outcome.get("where"):
            head += "\nwhere it sits: " + "; ".join(outcome["where"])
    elif doc["cause"] == NONE:   # why the verdict says none (the selection's may disagree)
        head = f"cause: none ({outcome.get('reason') or doc['reason']})"
    else:
        ps = ", ".join(f"{k} = {v['value']:.4g} +- {_std_text(v['std'])}"
                       for k, v in doc["parameters"].items())
        head = f"cause: {doc['cause']} ({ps})"
        if doc.get("budget") and outcome.get("share") is not None:
            head += f" -- {_share_text(outcome['share'])} of the excess misfit"
    for extra in (data_quality_text(doc), modal_text(doc)):
        if extra:
            head += "\n" + extra
    if markdown:
        lines = [head, "", "| set | metric | before | after | gain |",
                 "|---|---|---:|---:|---:|"]
    else:
        lines = [head, f"  {'set':12s} {'metric':22s} {'before':>9s} {'after':>9s} "
                       f"{'gain':>7s}"]
    for s, label in (("targets", "targets"), ("non_targets", "non-targets")):
        b, a, g = doc["before"][s], doc["after"][s], doc["gain"][s]
        for key, name in TABLE_ROWS:
            gain = g.get(key)
            ok = gain is not None and math.isfinite(gain)
            if markdown:
                if key == "n_drel_in_band":
                    vals = f"{b[key]}/{b['n_channels']} | {a[key]}/{a['n_channels']}"
                else:
                    vals = f"{from_json_float(b[key]):.3f} | {from_json_float(a[key]):.3f}"
                gs = f"{100 * gain:.0f} %" if ok else ""
                lines.append(f"| {label} | {name.replace('|', chr(92) + '|')} | {vals} | {gs} |")
            else:
                if key == "n_drel_in_band":
                    vals = (f"{b[key]:>6d}/{b['n_channels']:<2d} "
                            f"{a[key]:>6d}/{a['n_channels']:<2d}")
                else:
                    vals = f"{from_json_float(b[key]):9.3f} {from_json_float(a[key]):9.3f}"
                gs = f"{100 * gain:6.0f}%" if ok else ""
                lines.append(f"  {s:12s} {name:22s} {vals} {gs}")
    return "\n".join(lines)


OUTCOMES = ("cause", "none", "unexplained", "ambiguous")


@dataclass(frozen=True)
class Outcome:
    """Which answer the diagnosis reached, and why (:func:`~.verdict.verdict`).

    Attributes:
        kind: ``cause`` (a named cause that explains the discrepancy within the budget),
            ``none`` (nothing beyond the budget, or no significant improvement),
            ``unexplained`` (beyond the budget, and no extension explains it within it) or
            ``ambiguous`` (several explain it within the budget equally well).
        reason: one sentence.
        share: share of the nominal model's excess misfit (whitened RSS above its expected
            value) the named cause explains (None when nothing is named).
        candidates: the names: the cause; the equally good ones; the closest ones.
        shares: each candidate's share.
        where: where the unexplained discrepancy sits (findings: group, band, over/under,
            ratio).
    """

    kind: str
    reason: str
    share: float | None = None
    candidates: tuple[str, ...] = ()
    shares: tuple[float, ...] = ()
    where: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "reason": self.reason,
                "share": None if self.share is None else json_float(self.share),
                "candidates": [{"name": n, "share": json_float(s)}
                               for n, s in zip(self.candidates, self.shares, strict=True)],
                "where": list(self.where)}


@dataclass(frozen=True)
class FittedParameter:
    """A fitted parameter of the cause: physical value, its standard deviation ``std`` (what
    the 95 % interval +- 1.96 std is made of), on a bound, the fit's first-order (Gauss-Newton)
    std, and how ``std`` was made: ``"model-form"`` (under the extended model's own budget,
    :mod:`.intervals`), ``"model-form (members)"`` (the same, a parameter's variance taken from
    the members' own scatter where the budget understated it) or ``"first-order"`` (the
    Gauss-Newton one); ``single_draw``: the single-draw fit's value before the refinement on
    the extended model's ensemble mean (:mod:`.mean_fit`; nan: not refined); ``basins``: the
    parameter's value at the fit's other minima within the confidence region's margin
    (:mod:`.basins`), by which ``std`` is widened (``interval`` then ``"basins"``)."""

    name: str
    value: float
    std: float
    at_bound: bool
    std_first_order: float = math.nan
    interval: str = "first-order"
    single_draw: float = math.nan
    basins: tuple[float, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"value": self.value, "std": json_float(self.std), "at_bound": self.at_bound,
                "std_first_order": json_float(self.std_first_order),
                "interval": self.interval, "single_draw": json_float(self.single_draw),
                "basins": list(self.basins)}


@dataclass(frozen=True, eq=False)  # holds arrays (pictures, explanation)
class Diagnosis:
    """Outcome of :func:`diagnose` (module docstring).

    Attributes:
        measured: the measured bag; setup: what it was driven on.
        families: families tried; hypotheses: their hypothesis names.
        picture, picture_after: discrepancy pictures of the nominal / adopted model.
        explanation: fits and selection; cause: family (hypothesis name) or ``"none"``.
        parameters: fitted parameters of the cause (empty for ``none``).
        effects: the adopted extension as synthesizer effects (one; two for a two-family
            cause; none for ``none``).
        before, after: :class:`Metrics`; gain: :func:`relative_gain`.
        n_runs: proving-ground simulations; seconds: wall time of :func:`diagnose`.
        calibrated: each screened hypothesis's ensemble-calibrated evidence
            (:class:`~.calibration.Evidence`; empty without a budget).
        data_quality: faults of the measured channels
            (:class:`~coach_rig_ros.signals.quality.ChannelFault`); ``excluded``: whether
            those channels were left out of the evidence.
        modal: the modal evidence (:class:`~.modal_evidence.ModalEvidence`; None when the
            record was too short or the OMA found no pair, ``modal_note`` says which).
    """

    measured: str
    setup: Setup
    families: tuple[str, ...]
    hypotheses: tuple[str, ...]
    picture: DiscrepancyPicture
    picture_after: DiscrepancyPicture
    explanation: Explanation
    cause: str
    parameters: tuple[FittedParameter, ...]
    effects: tuple[Effect, ...]
    before: Metrics
    after: Metrics
    gain: dict[str, dict[str, float]]
    n_runs: int
    seconds: float
    run_seconds: float = field(default=0.0)
    budget: Any = None
    outcome: Outcome | None = None
    calibrated: tuple[Any, ...] = ()
    data_quality: tuple[ChannelFault, ...] = ()
    excluded: bool = True
    modal: Any = None
    modal_note: str = ""

    @property
    def effect(self) -> Effect | None:
        """The adopted single-family effect (None for ``none`` and for two families)."""
        return self.effects[0] if len(self.effects) == 1 else None

    def parameter(self, name: str) -> FittedParameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise PipelineError(f"diagnosis: cause {self.cause!r} has no parameter {name!r}")

    def table_text(self) -> str:
        """Before -> after table of targets and non-targets, with the cause and parameters
        (:func:`before_after_table` of :meth:`to_dict`, plain text)."""
        return before_after_table(self.to_dict(), markdown=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON form following ``diagnosis_schema.json`` (:data:`SCHEMA_PATH`)."""
        sel = self.explanation.selection
        fits = {f.name: f for f in self.explanation.fits}
        cands = []
        for s in sel.scores:
            f = fits.get(s.name)
            cands.append({
                "name": s.name, "k": s.k, "n": s.n, "rss": json_float(s.rss),
                "criterion": json_float(s.criterion),
                "delta_vs_nominal": json_float(s.delta_vs_null),
                "weight": json_float(s.weight), "p_value": json_float(s.p_value),
                "significant": bool(s.significant),
                "parameters": ({} if f is None else
                               {n: {"value": float(v), "std": json_float(float(u))}
                                for n, v, u in zip(f.parameter_names, f.theta, f.uncertainty,
                                                   strict=True)}),
                "evaluations": 0 if f is None else int(f.evaluations),
                "method": None if f is None else f.method})
        return {
            "schema": SCHEMA_ID,
            "measured": self.measured,
            "setup": self.setup.to_dict(),
            "cause": self.cause,
            "reason": sel.reason,
            "criterion": sel.criterion,
            "effect": None if self.effect is None else self.effect.as_dict(),
            "effects": [e.as_dict() for e in self.effects],
            "parameters": {p.name: p.to_dict() for p in self.parameters},
            "evidence": {"findings": [c.to_dict() for c in self.picture.findings],
                         "worst_channels": [w.to_dict() for w in self.picture.worst],
                         "families_tried": list(self.families),
                         "summary": self.picture.summary_text()},
            "candidates": cands,
            "before": self.before.to_dict(),
            "after": self.after.to_dict(),
            "gain": {s: {k: json_float(v) for k, v in d.items()} for s, d in self.gain.items()},
            "cost": {"simulations": self.n_runs, "seconds": self.seconds,
                     "simulation_seconds": self.run_seconds},
            "budget": None if self.budget is None else {
                **self.budget.to_dict(), "evidence": [e.to_dict() for e in self.calibrated]},
            "outcome": (Outcome("cause" if self.cause != NONE else "none",
                                sel.reason) if self.outcome is None else self.outcome
                        ).to_dict(),
            "data_quality": {"excluded": self.excluded,
                             "faults": [f.to_dict() for f in self.data_quality]},
            "modal": (None if self.modal is None else self.modal.to_dict()),
            "modal_note": self.modal_note,
        }


def load_diagnosis_schema() -> dict[str, Any]:
    """The JSON schema of :meth:`Diagnosis.to_dict` (``diagnosis_schema.json``)."""
    return dict(json.loads(SCHEMA_PATH.read_text("utf-8")))


def validate_diagnosis_dict(d: Any) -> None:
    """Check a ``diagnosis.json`` dict against the schema
    (:func:`~coach_rig_ros.jsonio.schema_errors`); :class:`PipelineError` lists every fault."""
    errors = schema_errors(d, load_diagnosis_schema(), "diagnosis")
    if errors:
        raise PipelineError("diagnosis.json does not follow the schema: " + "; ".join(errors))

__all__ = ["SCHEMA_ID", "SCHEMA_PATH", "TABLE_ROWS", "Diagnosis", "FittedParameter",
           "before_after_table", "data_quality_text", "load_diagnosis_schema", "modal_text",
           "validate_diagnosis_dict"]
