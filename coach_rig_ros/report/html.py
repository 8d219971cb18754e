"""Correlation report files: ``report.html`` (self-contained), ``report.json`` and the PNGs.

:func:`write_report` re-runs the same conditioning and Welch PSD as
:func:`coach_rig_ros.signals.correlation.correlate` (from the config stored in the result), draws
the figures of :mod:`coach_rig_ros.report.figures` and writes, into ``out_dir``:

* ``report.json`` -- :meth:`CorrelationResult.to_json` (schema ``correlation_schema.json``);
* one PNG per figure: overview bar charts and band-ratio map over all channels, the same per
  channel group (when there is more than one group), and per group the PSD overlays and
  time-history segments, at most 12 channels per page;
* ``report.html`` -- summary, per-channel tables and every PNG embedded as base64, so the one
  file can be mailed or archived; each ``<img>`` names its PNG in ``data-file``.

Every file is written atomically (temporary sibling + ``os.replace``), so an interrupted run
never leaves a half-written report.
"""

from __future__ import annotations

import base64
import html
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.formats.atomic import atomic_write
from coach_rig_ros.report import figures
from coach_rig_ros.signals.bands import band_label
from coach_rig_ros.signals.correlation import (
    ChannelCorrelation,
    CorrelationResult,
    pair_psd,
    prepare,
)
from coach_rig_ros.timehistory import TimeHistory


class ReportError(CoachRigError):
    """Report cannot be written (bad groups, output directory not writable)."""


@dataclass(frozen=True)
class FigureFile:
    """One written figure: PNG file name, caption, group and kind."""

    file: str
    caption: str
    group: str
    kind: str


def embedded_figure(file: str, caption: str, data: bytes, anchor: bool = False) -> str:
    """``<figure>`` with the PNG ``data`` embedded as base64 (``data-file`` names the PNG
    written beside the page; ``anchor`` adds the ``id='fig-<file>'`` link target)."""
    esc = html.escape
    b64 = base64.b64encode(data).decode("ascii")
    ident = f"id='fig-{esc(file)}' " if anchor else ""
    return (f"<figure><img {ident}data-file='{esc(file)}' alt='{esc(caption)}' "
            f"src='data:image/png;base64,{b64}'><figcaption>{esc(caption)} ({esc(file)})"
            f"</figcaption></figure>")


def _slug(text: str) -> str:
    s = re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_").lower()
    return s or "group"


def resolve_groups(names: Sequence[str], groups: Mapping[str, Sequence[str]] | None
                   ) -> dict[str, list[str]]:
    """Groups restricted to the result's channels; unknown names raise, leftovers -> "other"."""
    if not groups:
        return {"All channels": list(names)}
    known = set(names)
    out: dict[str, list[str]] = {}
    placed: set[str] = set()
    for g, members in groups.items():
        unknown = [m for m in members if m not in known]
        if unknown:
            raise ReportError(f"report group {g!r}: channels not in the correlation result: "
                              f"{unknown}")
        keep = [m for m in members if m not in placed]
        placed.update(keep)
        if keep:
            out[str(g)] = keep
    rest = [n for n in names if n not in placed]
    if rest:
        out["other" if "other" not in out else "other channels"] = rest
    return out


def _note(c: ChannelCorrelation) -> str:
    """Panel-title note: TDDI and D_rel of the channel."""
    return f"TDDI {_fmt(c.tddi)}  Drel {_fmt(c.drel)}"


def _fmt(v: float, digits: int = 3) -> str:
    if v is None or not math.isfinite(v):
        return "n/a"
    if v != 0 and (abs(v) >= 1e4 or abs(v) < 1e-3):
        return f"{v:.{digits - 1}e}"
    return f"{v:.{digits}g}" if abs(v) >= 1 else f"{v:.{digits}f}"


def write_report(result: CorrelationResult, measured: TimeHistory, simulated: TimeHistory,
                 out_dir: str | Path, groups: Mapping[str, Sequence[str]] | None = None, *,
                 segment_s: float = 3.0, fmax: float | None = None) -> Path:
    """Write ``report.json``, the PNGs and ``report.html`` into ``out_dir``; return the HTML path.

    Args:
        result: output of ``correlate(measured, simulated, config, channels)``.
        measured, simulated: the same histories that produced ``result``.
        out_dir: created if missing.
        groups: report sections {title: [channel names]} (the channel catalog's groups:
            accelerations by direction and level, damper strokes, spindle forces, strains);
            default one group with every channel. Channels in no group go to "other".
        segment_s: length of the time-history segments [s].
        fmax: upper frequency of the PSD plots [Hz]; default 1.25 x the low-pass cut-off
            (or Nyquist without one).
    """
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ReportError(f"{out}: cannot create report directory ({exc.strerror})") from None
    cfg = result.config
    names = list(result.names)
    grp = resolve_groups(names, groups)
    pair = prepare(measured, simulated, cfg, names)
    p_m, p_s = pair_psd(pair, cfg)
    nyq = 0.5 * pair.sample_rate
    if fmax is None:
        lp = cfg.conditioning.lowpass_hz
        fmax = min(nyq, 1.25 * lp) if lp else nyq
    col = {n: i for i, n in enumerate(names)}
    labels = [band_label(b) for b in result.bands]
    written: list[FigureFile] = []
    images: dict[str, bytes] = {}

    def emit(fig: figures.Figure, file: str, caption: str, group: str, kind: str) -> None:
        data = figures.png_bytes(fig, tight=kind not in ("psd", "time"))
        with atomic_write(out / file, "wb") as fh:
            fh.write(data)
        images[file] = data
        written.append(FigureFile(file, caption, group, kind))

    def bars(sel: list[str], prefix: str, group: str, what: str) -> None:
        chans = [result.channel(n) for n in sel]
        emit(figures.tddi_bars(sel, np.array([c.tddi for c in chans]), cfg.tddi_target,
                               f"TDDI - {what}"),
             f"{prefix}_tddi.png", f"TDDI, {what}", group, "tddi")
        emit(figures.drel_bars(sel, np.array([c.drel for c in chans]), cfg.drel_band,
                               f"Relative pseudo-damage - {what}"),
             f"{prefix}_drel.png", f"Relative pseudo-damage, {what}", group, "drel")
        emit(figures.band_ratio_heatmap(sel, labels, np.array([c.band_ratio for c in chans]),
                                        f"Band energy ratio sim/meas - {what}"),
             f"{prefix}_band_ratio.png", f"Band energy ratios, {what}", group, "band_ratio")

    bars(names, "overview", "", "all channels")
    multi = len(grp) > 1
    for g, sel in grp.items():
        slug = _slug(g)
        if multi:
            bars(sel, slug, g, g)
        idx = [col[n] for n in sel]
        pages = range(0, len(sel), figures.PANELS_PER_PAGE)
        for pg, i0 in enumerate(pages, start=1):
            part = idx[i0:i0 + figures.PANELS_PER_PAGE]
            pn = [names[i] for i in part]
            pu = [pair.units[i] for i in part]
            suffix = f" ({pg}/{len(pages)})" if len(pages) > 1 else ""
            notes = [_note(result.channel(n)) for n in pn]
            emit(figures.psd_overlay(pn, pu, p_m.frequencies, p_m.values[:, part],
                                     p_s.values[:, part], fmax, f"PSD - {g}{suffix}",
                                     cfg.conditioning.lowpass_hz, notes),
                 f"{slug}_psd_{pg}.png", f"PSD, {g}{suffix}", g, "psd")
            emit(figures.time_segments(pn, pu, pair.sample_rate, pair.measured[:, part],
                                       pair.simulated[:, part], segment_s,
                                       f"Time history - {g}{suffix}", notes),
                 f"{slug}_time_{pg}.png", f"Time history segments, {g}{suffix}", g, "time")

    with atomic_write(out / "report.json", "w", encoding="utf-8") as fh:
        fh.write(result.to_json() + "\n")
    page = _html(result, grp, written, images, labels, fmax, segment_s)
    target = out / "report.html"
    with atomic_write(target, "w", encoding="utf-8") as fh:
        fh.write(page)
    return target


_CSS = """
body{font-family:system-ui,Segoe UI,Helvetica,Arial,sans-serif;margin:1.5em 2em;color:#212529}
h1{font-size:1.5em} h2{font-size:1.2em;border-bottom:1px solid #ced4da;padding-bottom:.2em;
margin-top:2em} table{border-collapse:collapse;font-size:.85em;margin:.6em 0}
td,th{border:1px solid #dee2e6;padding:.2em .5em;text-align:right}
th{background:#f1f3f5} td.name{text-align:left;font-family:monospace}
td.ok{background:#d3f9d8} td.bad{background:#ffe3e3} td.na{background:#e9ecef}
td.flags{text-align:left;font-size:.9em;color:#862e9c}
figure{margin:1em 0} figure img{max-width:100%;border:1px solid #e9ecef}
figcaption{font-size:.85em;color:#495057} .meta td{text-align:left}
"""


def _cell(v: float, ok: bool | None, digits: int = 3) -> str:
    cls = "na" if v is None or not math.isfinite(v) else "" if ok is None else \
        "ok" if ok else "bad"
    return f'<td class="{cls}">{_fmt(v, digits)}</td>'


def _ratio_ok(r: float) -> bool:
    return 0.5 <= r <= 2.0


def _html(result: CorrelationResult, groups: dict[str, list[str]], figs: list[FigureFile],
          images: dict[str, bytes], labels: list[str], fmax: float, segment_s: float) -> str:
    cfg = result.config
    s = result.summary
    esc = html.escape
    lo, hi = cfg.drel_band
    cond = cfg.conditioning
    lp = f"{cond.lowpass_hz:g} Hz (Butterworth order {cond.filter_order}, zero-phase)" \
        if cond.lowpass_hz else "none"
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        "<title>Correlation report</title>", f"<style>{_CSS}</style></head><body>",
        "<h1>Correlation report: simulated vs measured</h1>",
        "<table class='meta'>",
        f"<tr><th>measured</th><td>{esc(result.measured_source or '-')}</td></tr>",
        f"<tr><th>simulated</th><td>{esc(result.simulated_source or '-')}</td></tr>",
        f"<tr><th>record</th><td>{result.n_samples} samples at {result.sample_rate:g} Hz "
        f"({result.n_samples / result.sample_rate:.1f} s)</td></tr>",
        f"<tr><th>conditioning</th><td>mean removal {'on' if cond.remove_mean else 'off'}; "
        f"low-pass {esc(lp)}</td></tr>",
        f"<tr><th>PSD</th><td>Welch, {cfg.psd.segment_s:g} s segments, "
        f"{cfg.psd.overlap:.0%} overlap, {esc(cfg.psd.window)} window; plots to "
        f"{fmax:g} Hz</td></tr>",
        f"<tr><th>pseudo-damage</th><td>rainflow ASTM E1049-85, residue "
        f"'{esc(cfg.residue)}'; Basquin slope {cfg.beta:g}, "
        + (f"knee {cfg.knee_range:g} (Haibach {2 * cfg.beta - 1:g} below)"
           if cfg.knee_range else "no knee")
        + (f", per-channel knees {esc(str(cfg.knee_ranges))}" if cfg.knee_ranges else "")
        + "</td></tr>",
        f"<tr><th>targets</th><td>TDDI &le; {cfg.tddi_target:g}; D<sub>rel</sub> in "
        f"{lo:g}-{hi:g}</td></tr></table>",
        "<h2>Summary</h2><table>",
        "<tr><th>channels</th><th>mean TDDI</th><th>max TDDI</th><th>TDDI &le; target</th>"
        "<th>mean D<sub>rel</sub></th><th>mean |ln D<sub>rel</sub>|</th>"
        "<th>D<sub>rel</sub> in band</th></tr>",
        f"<tr><td>{s.n_channels}</td>{_cell(s.mean_tddi, s.mean_tddi <= cfg.tddi_target)}"
        f"<td>{_fmt(s.max_tddi)} ({esc(s.max_tddi_channel)})</td>"
        f"<td>{s.n_tddi_ok}/{s.n_channels}</td>"
        f"{_cell(s.mean_drel, lo <= s.mean_drel <= hi)}<td>{_fmt(s.mean_abs_log_drel)}</td>"
        f"<td>{s.n_drel_in_band}/{s.n_channels}</td></tr></table>",
    ]

    def fig_html(f: FigureFile) -> str:
        return embedded_figure(f.file, f.caption, images[f.file], anchor=True)

    parts += [fig_html(f) for f in figs if f.group == ""]
    head = ("<tr><th>channel</th><th>unit</th><th>TDDI</th><th>D<sub>rel</sub></th>"
            "<th>D meas</th><th>D sim</th><th>RMS meas</th><th>RMS sim</th>"
            "<th>shift [ms]</th>" + "".join(f"<th>{esc(b)}</th>" for b in labels)
            + "<th>flags</th></tr>")
    for g, sel in groups.items():
        parts.append(f"<h2>{esc(g)}</h2><table>{head}")
        for n in sel:
            c = result.channel(n)
            parts.append(
                f"<tr><td class='name'>{esc(c.name)}</td><td>{esc(c.unit)}</td>"
                f"{_cell(c.tddi, c.tddi_ok)}{_cell(c.drel, c.drel_in_band)}"
                f"<td>{_fmt(c.d_meas)}</td><td>{_fmt(c.d_sim)}</td>"
                f"<td>{_fmt(c.rms_meas)}</td><td>{_fmt(c.rms_sim)}</td>"
                f"<td>{_fmt(c.shift_s * 1e3) if math.isfinite(c.shift_s) else 'n/a'}</td>"
                + "".join(_cell(r, _ratio_ok(r)) for r in c.band_ratio)
                + f"<td class='flags'>{esc(', '.join(c.flags))}</td></tr>")
        parts.append("</table>")
        parts.append(f"<p>Band columns: energy ratio sim/meas (green 0.5-2). Time segments: "
                     f"{segment_s:g} s around each channel's largest measured value.</p>")
        parts += [fig_html(f) for f in figs if f.group == g]
    parts.append("</body></html>\n")
    return "\n".join(parts)
