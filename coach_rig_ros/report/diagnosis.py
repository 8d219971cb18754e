"""The diagnosis section of the report: ``diagnosis.html`` (self-contained) and its PNGs.

:func:`write_diagnosis_report` turns a :class:`~coach_rig_ros.diagnosis.pipeline.Diagnosis`
into what a durability engineer reads first:

* the verdict -- cause (or "no significant model error") with the selection's reason, the
  fitted parameters with their first-order standard deviations;
* the before -> after table of targets and non-targets (the same numbers as
  ``diagnosis.json``);
* the discrepancy heat map: geometric-mean band-energy ratio sim/meas per channel group and
  band, for the nominal model and for the extended one;
* the candidate ranking: criterion improvement of every hypothesis over the nominal model,
  with the significance margin;
* before/after PSD overlays (measured, nominal, extended) of the channels whose band-energy
  error changed most.

When ``report.html`` of the correlation analyzer sits in the same directory, a link to the
diagnosis section is added to it (:func:`link_from_report`). Files are written atomically.
"""

from __future__ import annotations

import html
import math
from pathlib import Path
from typing import Any

import numpy as np

from coach_rig_ros.diagnosis.discrepancy import DiscrepancyPicture
from coach_rig_ros.formats.atomic import atomic_write
from coach_rig_ros.report import figures
from coach_rig_ros.report.html import _CSS, embedded_figure
from coach_rig_ros.signals.correlation import CorrelationConfig, pair_psd, prepare
from coach_rig_ros.timehistory import TimeHistory

LINK_MARKER = "<!-- diagnosis-link -->"


def _group_ratios(picture: DiscrepancyPicture) -> tuple[list[str], np.ndarray]:
    groups = list(dict.fromkeys(c.group for c in picture.cells))
    r = np.full((len(groups), len(picture.bands)), np.nan)
    for c in picture.cells:
        r[groups.index(c.group), picture.bands.index(c.band)] = c.ratio
    return groups, r


def most_changed(before: DiscrepancyPicture, after: DiscrepancyPicture, n: int = 6
                 ) -> list[str]:
    """The ``n`` channels whose mean :math:`|\\rho|` over the bands dropped (or rose) most."""
    b = np.nanmean(np.abs(before.log_ratio), axis=1)
    a = np.nanmean(np.abs(after.log_ratio), axis=1)
    change = np.nan_to_num(np.abs(b - a), nan=-1.0)
    order = np.argsort(-change, kind="stable")[:n]
    return [before.channels[i] for i in order]


def write_diagnosis_report(diagnosis: Any, measured: TimeHistory, before: TimeHistory,
                           after: TimeHistory | None, config: CorrelationConfig,
                           out_dir: str | Path, margin: float = 6.0, n_psd: int = 6) -> Path:
    """Write ``diagnosis.html`` and its PNGs into ``out_dir`` (module docstring).

    Args:
        diagnosis: the :class:`~coach_rig_ros.diagnosis.pipeline.Diagnosis`.
        measured: the measured history; before/after: the nominal and the extended model's
            simulated histories (``after`` None when the cause is ``none``).
        config: the correlation config (conditioning and Welch settings of the PSDs).
        margin: the selection's significance margin (``selection.delta_min``).
        n_psd: channels in the PSD overlays.
    """
    d = diagnosis
    doc = d.to_dict()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    images: list[tuple[str, str, bytes]] = []

    def emit(fig: figures.Figure, file: str, caption: str, tight: bool = True) -> None:
        data = figures.png_bytes(fig, tight=tight)
        with atomic_write(out / file, "wb") as fh:
            fh.write(data)
        images.append((file, caption, data))

    groups, rb = _group_ratios(d.picture)
    emit(figures.band_ratio_heatmap(groups, list(d.picture.bands), rb,
                                    "Band energy ratio sim/meas per group - nominal model"),
         "diagnosis_heatmap_before.png", "Discrepancy heat map, nominal model")
    if d.effects:
        ga, ra = _group_ratios(d.picture_after)
        emit(figures.band_ratio_heatmap(ga, list(d.picture_after.bands), ra,
                                        "Band energy ratio sim/meas per group - extended"),
             "diagnosis_heatmap_after.png", "Discrepancy heat map, extended model")
    cands = [c for c in doc["candidates"] if c["name"] != "none"]
    if cands:
        emit(figures.candidate_ranking(
            [c["name"] for c in cands],
            np.array([math.nan if c["delta_vs_nominal"] is None else c["delta_vs_nominal"]
                      for c in cands]), d.cause, margin, doc["criterion"].upper()),
             "diagnosis_candidates.png", "Candidate ranking")
    chans = most_changed(d.picture, d.picture_after, n_psd) if d.effects else \
        list(dict.fromkeys(w.name for w in d.picture.worst))[:n_psd]
    chans = [c for c in chans if c in measured.names and c in before.names]
    if chans:
        pb = prepare(measured, before, config, chans)
        p_m, p_b = pair_psd(pb, config)
        p_a = pair_psd(prepare(measured, after, config, chans), config)[1] \
            if after is not None else None
        lp = config.conditioning.lowpass_hz
        fmax = min(0.5 * pb.sample_rate, 1.25 * lp) if lp else 0.5 * pb.sample_rate
        emit(figures.psd_overlay(chans, list(pb.units), p_m.frequencies, p_m.values,
                                 p_b.values, fmax,
                                 "PSD before/after the extension - most changed channels"
                                 if after is not None else "PSD - worst channels", lp,
                                 psd_after=None if p_a is None else p_a.values),
             "diagnosis_psd.png", "PSD overlays, measured / nominal / extended", tight=False)
    if d.modal is not None:   # the measured modes' own page, linked from the section
        from coach_rig_ros.report.modal import write_modal_report

        d.modal.bag.write(out, d.modal.model, d.modal.pairing)
        write_modal_report(d.modal.bag, out, d.modal.model, d.modal.pairing)
    page = _html(d, doc, images)
    target = out / "diagnosis.html"
    with atomic_write(target, "w", encoding="utf-8") as fh:
        fh.write(page)
    link_from_report(out / "report.html", target)
    return target


def _budget_text(b: dict[str, Any]) -> str:
    centre = "ensemble-mean prediction, " if b.get("centred") else ""
    return (f"{b['members']} nuisance draws, {b['factors']} common factor(s), {centre}"
            f"inflation {b['inflation']:.3g}{_loo_text(b)}; median std of ln E ratio: model-form "
            f"{b['median_model_std']:.3f}, estimation noise {b['median_noise_std']:.3f}")


def _loo_text(b: dict[str, Any]) -> str:
    loo = b.get("loo_rss_per_cell")
    return ("" if not loo else f"; the ensemble's own draws left out in turn: whitened RSS/n "
            f"median {loo[0]:.2f}, max {loo[1]:.2f}")


def _percent(share: float | None) -> str:
    return "-" if share is None else f"{100 * share:.0f} %"


def _outcome_rows(o: dict[str, Any]) -> list[str]:
    esc = html.escape
    rows = []
    if o["candidates"] and o["kind"] != "cause":
        label = "equally good" if o["kind"] == "ambiguous" else "closest candidates"
        text = ", ".join(f"{c['name']} (explains {_percent(c['share'])})"
                         for c in o["candidates"])
        rows.append(f"<tr><th>{label}</th><td>{esc(text)}</td></tr>")
    if o["where"]:
        rows.append("<tr><th>where it sits</th><td>" + "<br>".join(esc(w) for w in o["where"])
                    + "</td></tr>")
    return rows


def _quality_rows(dq: dict[str, Any]) -> list[str]:
    """The measured channels' instrument faults (clipped, stuck, flat, non-finite)."""
    if not dq["faults"]:
        return []
    head = ("data quality (left out of the evidence)" if dq["excluded"]
            else "data quality (kept in the evidence)")
    return [f"<tr><th>{head}</th><td>" + "<br>".join(
        f"<b>{html.escape(f['channel'])}</b> {html.escape(f['kind'])}: "
        f"{html.escape(f['detail'])}" for f in dq["faults"]) + "</td></tr>"]


def _modal_rows(doc: dict[str, Any]) -> list[str]:
    """The modal evidence: the paired modes against the model's prediction, the statistic
    and each evaluated hypothesis's judgement, with a link to ``modal.html``."""
    esc = html.escape
    m = doc.get("modal")
    if not m:
        note = doc.get("modal_note") or ""
        return [f"<h2>Modal evidence</h2><p>None: {esc(note)}.</p>"] if note else []

    def num(v: float | None, scale: float = 1.0, fmt: str = ".3g") -> str:
        return "-" if v is None else format(scale * v, fmt)

    rows = ["<h2>Modal evidence (road-invariant)</h2>",
            f"<p>{len(m['pairs'])} of {len(m['test_modes_hz'])} identified modes paired with "
            f"the model's; prediction from {m['members']} nuisance draws' records; "
            f"&chi;<sup>2</sup> = {m['chi2']:.1f} on {m['dof']} terms, p = "
            f"{m['p_value']:.2g} ({'inconsistent' if m['inconsistent'] else 'consistent'} at "
            f"&alpha; = {m['alpha']:g}). Stabilisation diagram, MAC matrix and every "
            f"identified mode: <a href='modal.html'>modal.html</a>.</p>",
            "<table><tr><th>test f [Hz]</th><th>predicted f [Hz]</th><th>&Delta;f [%]</th>"
            "<th>&sigma; [%]</th><th>&zeta; test [%]</th><th>&zeta; predicted [%]</th>"
            "<th>MAC</th><th>model mode is mostly</th></tr>"]
    for r in m["pairs"]:
        df = None if r["ln_f"] is None else 100 * math.expm1(r["ln_f"])
        rows.append(f"<tr><td>{r['test_hz']:.3f}</td><td>{num(r['predicted_hz'], 1, '.3f')}"
                    f"</td><td>{num(df, 1, '+.2f')}</td><td>{num(r['std_ln_f'], 100, '.2f')}"
                    f"</td><td>{100 * r['test_damping']:.2f}</td>"
                    f"<td>{num(r['predicted_damping'], 100, '.2f')}</td><td>{r['mac']:.2f}</td>"
                    f"<td class='name'>{esc(r['group'])}</td></tr>")
    rows.append("</table>")
    if m["hypotheses"]:
        rows.append("<table><tr><th>hypothesis at its fit</th><th>&chi;<sup>2</sup></th>"
                    "<th>the modes</th></tr>")
        for n, h in m["hypotheses"].items():
            rows.append(f"<tr><td class='name'>{esc(n)}</td><td>{h['chi2']:.1f}</td>"
                        f"<td>{esc(h['judgement'])}</td></tr>")
        rows.append("</table>")
    return rows


def _calibrated_rows(evidence: list[dict[str, Any]]) -> list[str]:
    """The ensemble-calibrated evidence per screened hypothesis, strongest first."""
    if not evidence:
        return []
    rows = ["<h2>Calibrated evidence</h2><p>Drop in whitened RSS from the nominal model to "
            "the hypothesis's best screening point, against the same drop on each nuisance "
            "draw playing the measurement (scale c); significant above c &times; "
            "&chi;<sup>2</sup><sub>k</sub>(1 &minus; &alpha;/m).</p><table><tr>"
            "<th>hypothesis</th><th>k</th><th>drop</th><th>scale c</th><th>draws: mean / max"
            "</th><th>threshold</th><th>p</th><th>significant</th></tr>"]
    for e in sorted(evidence, key=lambda e: -e["statistic"] / e["threshold"]):
        rows.append(f"<tr><td class='name'>{html.escape(e['name'])}</td><td>{e['k']}</td>"
                    f"<td>{e['statistic']:.1f}</td><td>{e['scale']:.2f}</td>"
                    f"<td>{e['null_mean']:.1f} / {e['null_max']:.1f}</td>"
                    f"<td>{e['threshold']:.1f}</td><td>{e['p_value']:.2g}</td>"
                    f"<td>{'yes' if e['significant'] else 'no'}</td></tr>")
    rows.append("</table>")
    return rows


def _html(d: Any, doc: dict[str, Any], images: list[tuple[str, str, bytes]]) -> str:
    esc = html.escape
    parts = ["<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
             "<title>Diagnosis</title>", f"<style>{_CSS}</style></head><body>",
             "<h1>Diagnosis: what the simulation gets wrong, why, and the gain</h1>",
             "<table class='meta'>",
             f"<tr><th>measured</th><td>{esc(doc['measured'])}</td></tr>",
             f"<tr><th>setup</th><td>{esc(str(doc['setup']))}</td></tr>",
             f"<tr><th>outcome</th><td><b>{esc(doc['outcome']['kind'])}</b>: "
             f"{esc(doc['outcome']['reason'])}</td></tr>",
             f"<tr><th>cause</th><td><b>{esc(doc['cause'])}</b></td></tr>",
             f"<tr><th>selection</th><td>{esc(doc['reason'])}</td></tr>",
             *_outcome_rows(doc["outcome"]),
             *_quality_rows(doc["data_quality"]),
             *([f"<tr><th>model-form budget</th><td>{esc(_budget_text(doc['budget']))}"
                f"</td></tr>"] if doc.get("budget") else []),
             f"<tr><th>families tried</th><td>"
             f"{esc(', '.join(doc['evidence']['families_tried']))}</td></tr>",
             f"<tr><th>cost</th><td>{doc['cost']['simulations']} simulations, "
             f"{doc['cost']['seconds']:.0f} s</td></tr></table>"]
    if doc["parameters"]:
        parts.append("<h2>Fitted parameters</h2><table><tr><th>parameter</th><th>value</th>"
                     "<th>std</th><th>interval from</th><th>first-order std</th>"
                     "<th>single-draw fit</th><th>on bound</th></tr>")

        def num(v: float | None) -> str:
            return "-" if v is None else f"{v:.3g}"

        for n, p in doc["parameters"].items():
            parts.append(f"<tr><td class='name'>{esc(n)}</td><td>{p['value']:.4g}</td>"
                         f"<td>{num(p['std'])}</td><td>{esc(p['interval'])}</td>"
                         f"<td>{num(p['std_first_order'])}</td>"
                         f"<td>{num(p.get('single_draw'))}</td>"
                         f"<td>{'yes' if p['at_bound'] else 'no'}</td></tr>")
        parts.append("</table>")
    parts.append("<h2>Before &rarr; after</h2><pre>" + esc(d.table_text()) + "</pre>")
    parts.append("<h2>Candidates</h2><table><tr><th>candidate</th><th>k</th><th>RSS</th>"
                 "<th>criterion</th><th>&Delta; vs nominal</th><th>p</th><th>route</th>"
                 "<th>significant</th></tr>")
    for c in doc["candidates"]:
        def f(v: Any, fmt: str = ".1f") -> str:
            return "-" if v is None else format(v, fmt)
        parts.append(f"<tr><td class='name'>{esc(c['name'])}</td><td>{c['k']}</td>"
                     f"<td>{f(c['rss'])}</td><td>{f(c['criterion'])}</td>"
                     f"<td>{f(c['delta_vs_nominal'])}</td><td>{f(c['p_value'], '.2g')}</td>"
                     f"<td>{esc(str(c['method'] or '-'))}</td>"
                     f"<td>{'yes' if c['significant'] else 'no'}</td></tr>")
    parts.append("</table>")
    parts.extend(_calibrated_rows((doc.get("budget") or {}).get("evidence") or []))
    parts.extend(_modal_rows(doc))
    parts.append("<h2>Evidence</h2><pre>" + esc(doc["evidence"]["summary"]) + "</pre>")
    parts.extend(embedded_figure(file, caption, data) for file, caption, data in images)
    parts.append("</body></html>")
    return "\n".join(parts)


def link_from_report(report_html: Path, diagnosis_html: Path) -> bool:
    """Add a link to ``diagnosis_html`` under the title of ``report_html`` (once); False when
    there is no report."""
    if not report_html.is_file():
        return False
    text = report_html.read_text("utf-8")
    if LINK_MARKER in text:
        return True
    link = (f"{LINK_MARKER}<p><b>Diagnosis:</b> <a href='{html.escape(diagnosis_html.name)}'>"
            "what the simulation gets wrong, the fitted extension and its gain</a></p>")
    i = text.find("</h1>")
    text = text[:i + 5] + link + text[i + 5:] if i >= 0 else text + link
    with atomic_write(report_html, "w", encoding="utf-8") as fh:
        fh.write(text)
    return True


__all__ = ["link_from_report", "most_changed", "write_diagnosis_report"]
