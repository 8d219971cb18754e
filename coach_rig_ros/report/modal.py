"""``modal.html``: the operational modal analysis of a bag, and its test-analysis correlation
when a model was given: modes, harmonics, pairing table, the stabilisation diagram and the MAC
matrix, in one self-contained page (figures embedded, also written as PNGs beside it)."""

from __future__ import annotations

import html
import math
from pathlib import Path

import numpy as np

from coach_rig_ros.formats.atomic import atomic_write
from coach_rig_ros.modal.measured import BagModes
from coach_rig_ros.modal.model import ModelModes
from coach_rig_ros.modal.pairing import Pairing
from coach_rig_ros.report import figures
from coach_rig_ros.report.html import _CSS, embedded_figure


def _num(v: float, fmt: str) -> str:
    return "-" if v is None or not math.isfinite(v) else format(v, fmt)


def write_modal_report(bm: BagModes, out_dir: str | Path, model: ModelModes | None = None,
                       pairing: Pairing | None = None) -> Path:
    """Write ``stabilisation.png`` (and ``mac.png`` with a model) and ``modal.html``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    images: list[tuple[str, str, bytes]] = []

    def emit(fig: figures.Figure, file: str, caption: str) -> None:
        data = figures.png_bytes(fig)
        with atomic_write(out / file) as fh:
            fh.write(data)
        images.append((file, caption, data))

    emit(figures.stabilisation_diagram(bm.oma), "stabilisation.png",
         "SSI-cov stabilisation diagram")
    if model is not None and pairing is not None:
        shown = sorted({p.model for p in pairing.pairs} | set(pairing.unseen_model))
        if shown and bm.oma.modes:
            emit(figures.mac_matrix_figure(pairing.mac[:, shown],
                                           [m.frequency_hz for m in bm.oma.modes],
                                           model.frequency_hz[shown].tolist()),
                 "mac.png", "MAC of the test modes with the paired and the unseen model modes")
    esc = html.escape
    o = bm.oma
    parts = ["<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
             "<title>Modal analysis</title>", f"<style>{_CSS}</style></head><body>",
             "<h1>Operational modal analysis</h1><table class='meta'>",
             f"<tr><th>record</th><td>{esc(bm.source)}</td></tr>",
             f"<tr><th>channels</th><td>{len(o.channels)} accelerations</td></tr>",
             f"<tr><th>analysis</th><td>{o.duration_s:.1f} s at {o.analysis_rate_hz:g} Hz, "
             f"{o.block_rows} block rows, orders {o.config.min_order}..{o.config.max_order}"
             f"</td></tr>"]
    if o.road_speed_mps is not None:
        parts.append(f"<tr><th>driven speed</th><td>{3.6 * o.road_speed_mps:.1f} km/h "
                     "(fitted to the road's orders)</td></tr>")
    parts.append("</table><h2>Modes</h2><table><tr><th>f [Hz]</th><th>&plusmn;1&sigma;</th>"
                 "<th>&zeta; [%]</th><th>&plusmn;1&sigma;</th><th>MPC</th><th>orders</th>"
                 "<th>segments</th><th>EFDD f [Hz]</th><th>EFDD &zeta; [%]</th></tr>")
    for m, e in zip(o.modes, bm.efdd, strict=True):
        parts.append(f"<tr><td>{m.frequency_hz:.3f}</td><td>{_num(m.frequency_std_hz, '.3f')}"
                     f"</td><td>{100 * m.damping:.2f}</td>"
                     f"<td>{_num(100 * m.damping_std, '.2f')}</td><td>{m.mpc:.2f}</td>"
                     f"<td>{m.orders}</td><td>{m.segments_found}</td>"
                     f"<td>{'-' if e is None else format(e.frequency_hz, '.3f')}</td>"
                     f"<td>{'-' if e is None else format(100 * e.damping, '.2f')}</td></tr>")
    parts.append("</table>")
    if o.harmonics:
        parts.append("<h2>Excitation harmonics (not modes)</h2><table><tr><th>f [Hz]</th>"
                     "<th>&zeta; [%]</th><th>why</th></tr>")
        parts += [f"<tr><td>{h.frequency_hz:.3f}</td><td>{100 * h.damping:.2f}</td>"
                  f"<td class='name'>{esc(h.harmonic)}</td></tr>" for h in o.harmonics]
        parts.append("</table>")
    if model is not None and pairing is not None:
        parts.append(f"<h2>Test-analysis correlation</h2><p>Pairs: MAC &ge; "
                     f"{pairing.mac_min:g}, frequencies within {100 * pairing.window:g} %, "
                     "one-to-one by MAC.</p><table><tr><th>test f [Hz]</th><th>model f [Hz]"
                     "</th><th>&Delta;f [%]</th><th>&zeta; test [%]</th><th>&zeta; model [%]"
                     "</th><th>MAC</th><th>model mode is mostly</th></tr>")
        for p in pairing.pairs:
            t = o.modes[p.test]
            parts.append(f"<tr><td>{t.frequency_hz:.3f}</td>"
                         f"<td>{model.frequency_hz[p.model]:.3f}</td>"
                         f"<td>{100 * p.frequency_error:+.2f}</td><td>{100 * t.damping:.2f}</td>"
                         f"<td>{100 * model.damping[p.model]:.2f}</td><td>{p.mac:.2f}</td>"
                         f"<td class='name'>{esc(model.dominant_group(p.model))}</td></tr>")
        parts.append("</table>")
        lost = [f"{o.modes[i].frequency_hz:.2f}" for i in pairing.unpaired_test]
        unseen = [f"{model.frequency_hz[j]:.2f}" for j in pairing.unseen_model]
        parts.append(f"<p>Test modes without a model partner: {esc(', '.join(lost) or 'none')}"
                     f" Hz.<br>Model modes carrying &ge; {100 * pairing.seen_share:g} % of the "
                     f"response that the test did not find: {esc(', '.join(unseen) or 'none')}"
                     " Hz.</p>")
        body = model.body_share()
        share = np.mean([body[p.model] for p in pairing.pairs]) if pairing.pairs else math.nan
        parts.append(f"<p>The model has {len(model.frequency_hz)} modes in "
                     f"{o.config.fmin_hz:g}-{o.config.fmax_hz:g} Hz; mean body share of the "
                     f"paired ones' kinetic energy {_num(share, '.2f')}.</p>")
    parts += [embedded_figure(f, c, d) for f, c, d in images]
    parts.append("</body></html>")
    page = out / "modal.html"
    with atomic_write(page, "w", encoding="utf-8") as fh:
        fh.write("\n".join(parts))
    return page


__all__ = ["write_modal_report"]
