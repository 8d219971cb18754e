"""Correlation figures (matplotlib, Agg canvas), one function per figure type.

Figures are plain :class:`~matplotlib.figure.Figure` objects rendered by the Agg canvas: no
pyplot, no GUI, no global backend switch (safe in nodes, threads and notebooks alike).

Conventions of the thesis (chapter 4): PSD on a logarithmic y axis, measured vs simulated
overlaid; TDDI bars with the 0.3 target line; relative pseudo-damage bars on a log axis with the
0.53-1.8 target band; band-energy ratios sim/meas as a channels x bands map. Every axis carries
its unit. Bar charts and the heat map grow with the number of channels so that 54 labels stay
legible. Each function returns a :class:`matplotlib.figure.Figure`; :func:`png_bytes` renders it
(and closes it).
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from typing import Any

import matplotlib as mpl
import matplotlib.colors as mcolors
import matplotlib.ticker as mticker
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from coach_rig_ros.errors import CoachRigError

MEAS_STYLE: dict[str, Any] = {"color": "#1f3b73", "lw": 1.0, "label": "measured"}
SIM_STYLE: dict[str, Any] = {"color": "#d9480f", "lw": 1.0, "label": "simulated", "alpha": 0.85}
AFTER_STYLE = {"color": "#2b8a3e", "lw": 1.0, "label": "after", "alpha": 0.9}
OK_COLOR = "#2b8a3e"
BAD_COLOR = "#c92a2a"
NA_COLOR = "#adb5bd"
DPI = 110
PANELS_PER_PAGE = 12  # PSD / time grids: at most 4 rows x 3 columns per figure


class FigureError(CoachRigError):
    """Inconsistent figure input (lengths of names and values differ, empty data)."""


def png_bytes(fig: Figure, tight: bool = True) -> bytes:
    """Render ``fig`` to PNG bytes and release it.

    ``tight`` crops to the drawn artists (one extra layout pass); the panel grids are laid out
    with fixed margins instead, which is several times faster for many log axes.
    """
    buf = io.BytesIO()
    FigureCanvasAgg(fig)
    fig.savefig(buf, format="png", dpi=DPI, bbox_inches="tight" if tight else None)
    fig.clf()
    return buf.getvalue()


def _check_len(names: Sequence[str], *arrays: np.ndarray) -> None:
    if not names:
        raise FigureError("figure: no channels")
    for a in arrays:
        if len(a) != len(names):
            raise FigureError(f"figure: {len(names)} channel names but {len(a)} values")


def _bar_width_in(n: int) -> float:
    return max(6.0, 1.2 + 0.28 * n)


def _grid(n: int) -> tuple[int, int]:
    cols = 1 if n == 1 else 2 if n <= 4 else 3
    return math.ceil(n / cols), cols


def _panel_figure(n: int, panel_h: float) -> tuple[Figure, int, int]:
    """Figure for ``n`` panels with fixed margins in inches (so any grid size reads alike)."""
    rows, cols = _grid(n)
    w, h = 4.6 * cols, panel_h * rows + 0.45
    left, right, bottom, top, gap_x, gap_y = 0.8, 0.2, 0.5, 0.55, 0.95, 0.8
    ax_w = (w - left - right - (cols - 1) * gap_x) / cols
    ax_h = (h - bottom - top - (rows - 1) * gap_y) / rows
    fig = Figure(figsize=(w, h))
    fig.subplots_adjust(left=left / w, right=1 - right / w, bottom=bottom / h, top=1 - top / h,
                        wspace=gap_x / ax_w, hspace=gap_y / ax_h)
    return fig, rows, cols


def _panel_title(name: str, notes: Sequence[str] | None, k: int) -> str:
    if notes is None:
        return name
    if len(notes) <= k:
        raise FigureError(f"figure: no note for panel {k} ({name})")
    return f"{name}   {notes[k]}" if notes[k] else name


def _label_bars(ax: object, names: Sequence[str]) -> None:
    ax.set_xticks(np.arange(len(names)))  # type: ignore[attr-defined]
    ax.set_xticklabels(names, rotation=90, fontsize=8, family="monospace")  # type: ignore[attr-defined]
    ax.set_xlim(-0.6, len(names) - 0.4)  # type: ignore[attr-defined]


def tddi_bars(names: Sequence[str], tddi: np.ndarray, target: float = 0.3,
              title: str = "TDDI") -> Figure:
    """TDDI per channel (thesis eq. 55) as bars, target line at ``target`` (0.3).

    Bars at or below the target are green, above red; undefined values (flat measured channel)
    are marked "n/a". Bars above the axis limit (3, or the largest value) are clipped with the
    value written on top.
    """
    g = np.asarray(tddi, dtype=np.float64)
    _check_len(names, g)
    fig = Figure(figsize=(_bar_width_in(len(names)), 4.2))
    ax = fig.add_subplot()
    fin = np.isfinite(g)
    top = float(min(max(np.max(g[fin]) * 1.15 if fin.any() else 1.0, target * 1.5), 3.0))
    shown = np.where(fin, np.minimum(g, top), 0.0)
    colors = [NA_COLOR if not f else OK_COLOR if v <= target else BAD_COLOR
              for v, f in zip(g, fin, strict=True)]
    x = np.arange(len(names))
    ax.bar(x, shown, color=colors, width=0.75, edgecolor="none")
    ax.axhline(target, color="k", ls="--", lw=1.2, label=f"target {target:g}")
    for i, (v, f) in enumerate(zip(g, fin, strict=True)):
        if not f:
            ax.text(i, top * 0.02, "n/a", rotation=90, ha="center", va="bottom", fontsize=7)
        elif v > top:
            ax.text(i, top, f"{v:.2g}", ha="center", va="bottom", fontsize=7, rotation=90)
    ax.set_ylim(0, top * 1.08)
    ax.set_ylabel("TDDI G [-]")
    ax.set_title(f"{title}   (mean {np.mean(g[fin]) if fin.any() else float('nan'):.3f}, "
                 f"{int(np.sum(g[fin] <= target))}/{len(g)} at or below {target:g})")
    _label_bars(ax, names)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    return fig


def drel_bars(names: Sequence[str], drel: np.ndarray, band: tuple[float, float] = (0.53, 1.8),
              title: str = "Relative pseudo-damage") -> Figure:
    """:math:`D_{rel} = D_{sim}/D_{meas}` per channel (thesis eq. 61) on a log axis.

    Bars start at 1 (identical damage) and go up or down; the target band ``band`` is shaded.
    Bars inside the band are green, outside red; ``D_rel = 0`` (no simulated damage) reaches
    the bottom of the axis and is labelled "0"; undefined values are marked "n/a".
    """
    d = np.asarray(drel, dtype=np.float64)
    _check_len(names, d)
    fin = np.isfinite(d) & (d > 0)
    fig = Figure(figsize=(_bar_width_in(len(names)), 4.2))
    ax = fig.add_subplot()
    lo_v = min(float(np.min(d[fin])) if fin.any() else 1.0, band[0])
    hi_v = max(float(np.max(d[fin])) if fin.any() else 1.0, band[1])
    lo_lim, hi_lim = max(lo_v / 1.6, 1e-6), min(hi_v * 1.6, 1e6)
    x = np.arange(len(names))
    zero = d == 0.0
    val = np.where(fin, np.clip(d, lo_lim, hi_lim), np.where(zero, lo_lim, 1.0))
    colors = [BAD_COLOR if z else NA_COLOR if not f else
              OK_COLOR if band[0] <= v <= band[1] else BAD_COLOR
              for v, f, z in zip(d, fin, zero, strict=True)]
    ax.set_yscale("log")
    ax.axhspan(band[0], band[1], color=OK_COLOR, alpha=0.10, lw=0,
               label=f"target {band[0]:g}-{band[1]:g}")
    ax.axhline(band[0], color=OK_COLOR, ls="--", lw=1.0)
    ax.axhline(band[1], color=OK_COLOR, ls="--", lw=1.0)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.bar(x, val - 1.0, bottom=1.0, color=colors, width=0.75, edgecolor="none")
    ax.plot(x[fin], val[fin], "_", color="k", ms=7, mew=1.2)
    for i, (f, z) in enumerate(zip(fin, zero, strict=True)):
        if z:
            ax.text(i, 1.0, "0", ha="center", va="bottom", fontsize=7)
        elif not f:
            ax.text(i, 1.0, "n/a", rotation=90, ha="center", va="bottom", fontsize=7)
    ax.set_ylim(lo_lim, hi_lim)
    ax.yaxis.set_major_locator(mticker.LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_minor_locator(mticker.NullLocator())
    ax.yaxis.set_major_formatter(mticker.FuncFormatter(lambda v, _pos: f"{v:g}"))
    ax.set_ylabel("D_rel = D_sim / D_meas [-]")
    n_in = int(np.sum(fin & (d >= band[0]) & (d <= band[1])))
    defined = np.isfinite(d)
    mean = float(np.mean(d[defined])) if defined.any() else float("nan")
    ax.set_title(f"{title}   (mean {mean:.3f}, "
                 f"{n_in}/{len(d)} in {band[0]:g}-{band[1]:g})")
    _label_bars(ax, names)
    ax.grid(axis="y", alpha=0.25)
    ax.legend(loc="upper right", fontsize=8)
    return fig


def band_ratio_heatmap(names: Sequence[str], band_labels: Sequence[str], ratios: np.ndarray,
                       title: str = "Band energy ratio sim/meas") -> Figure:
    """Channels x bands map of :math:`E_{sim}/E_{meas}` per band, diverging log colour scale.

    ``ratios``: (channels x bands). White = 1 (same energy); red = simulation has more energy,
    blue = less; the scale spans 1/8 .. 8 (values beyond saturate). Each cell shows its value;
    undefined cells are grey "n/a".
    """
    r = np.asarray(ratios, dtype=np.float64)
    _check_len(names, r)
    if r.ndim != 2 or r.shape[1] != len(band_labels):
        raise FigureError(f"band_ratio_heatmap: ratios shape {r.shape} does not match "
                          f"{len(names)} channels x {len(band_labels)} bands")
    n, nb = r.shape
    fig = Figure(figsize=(2.2 + 1.25 * nb, 1.3 + 0.26 * n))
    ax = fig.add_subplot()
    fin = np.isfinite(r) & (r > 0)
    logr = np.where(fin, np.log2(np.where(fin, r, 1.0)), np.nan)
    zero = r == 0.0  # no simulated energy: saturate at the low end instead of "n/a"
    logr = np.where(zero, -3.0, logr)
    cmap = mpl.colormaps["RdBu_r"].with_extremes(bad=NA_COLOR)
    im = ax.imshow(np.ma.masked_invalid(logr), cmap=cmap, norm=mcolors.Normalize(-3, 3),
                   aspect="auto", interpolation="nearest")
    for i in range(n):
        for j in range(nb):
            if fin[i, j] or zero[i, j]:
                txt = f"{r[i, j]:.2f}" if r[i, j] < 100 else f"{r[i, j]:.0f}"
                dark = abs(logr[i, j]) > 1.8
            else:
                txt, dark = "n/a", False
            ax.text(j, i, txt, ha="center", va="center", fontsize=7,
                    color="white" if dark else "black")
    ax.set_xticks(np.arange(nb))
    ax.set_xticklabels(band_labels, fontsize=8)
    ax.set_yticks(np.arange(n))
    ax.set_yticklabels(names, fontsize=8, family="monospace")
    ax.xaxis.tick_top()
    ax.set_title(title, fontsize=10, pad=22)
    cb = fig.colorbar(im, ax=ax, fraction=0.05, pad=0.02, aspect=max(10, n // 2))
    ticks = np.arange(-3, 4)
    cb.set_ticks(ticks.tolist())
    cb.set_ticklabels([f"{2.0 ** t:g}" for t in ticks])
    cb.set_label("E_sim / E_meas [-] (log scale)")
    return fig


def psd_overlay(names: Sequence[str], units: Sequence[str], frequencies: np.ndarray,
                psd_meas: np.ndarray, psd_sim: np.ndarray, fmax: float | None = 56.25,
                title: str = "PSD", cutoff: float | None = 45.0,
                notes: Sequence[str] | None = None, psd_after: np.ndarray | None = None
                ) -> Figure:
    """Measured vs simulated Welch PSD per channel, log y, one panel per channel.

    ``psd_*``: (frequencies x channels) in unit^2/Hz. At most :data:`PANELS_PER_PAGE` panels;
    the caller pages larger groups. ``fmax`` limits the frequency axis [Hz]; ``cutoff`` (the
    evaluation low-pass) is drawn as a dotted line; ``notes`` (one per channel, e.g.
    "TDDI 0.12  Drel 0.94") are appended to the panel titles. With ``psd_after`` (a second
    simulation, e.g. the extended model) ``psd_sim`` is labelled "before" and ``psd_after``
    "after".
    """
    pm = np.asarray(psd_meas, dtype=np.float64)
    ps = np.asarray(psd_sim, dtype=np.float64)
    _check_len(names, pm.T, ps.T)
    curves = [(pm, MEAS_STYLE), (ps, SIM_STYLE)]
    if psd_after is not None:
        pa = np.asarray(psd_after, dtype=np.float64)
        _check_len(names, pa.T)
        curves = [(pm, MEAS_STYLE), (ps, {**SIM_STYLE, "label": "before"}),
                  (pa, AFTER_STYLE)]
    fig, rows, cols = _panel_figure(len(names), 2.9)
    f = np.asarray(frequencies)
    sel = f <= (fmax if fmax is not None else f[-1])
    sel[0] = False  # log axis: drop DC
    for k, (name, unit) in enumerate(zip(names, units, strict=True)):
        ax = fig.add_subplot(rows, cols, k + 1)
        for arr, style in curves:
            p = arr[:, k]
            ax.semilogy(f[sel], np.where(p[sel] > 0, p[sel], np.nan), **style)
        pos = np.concatenate([arr[sel, k] for arr, _ in curves])
        pos = pos[pos > 0]
        if pos.size:
            peak = float(pos.max())
            ax.set_ylim(max(float(pos.min()), peak * 1e-7), peak * 3)
        ax.set_title(_panel_title(name, notes, k), fontsize=9, family="monospace")
        ax.set_xlabel("frequency [Hz]", fontsize=8)
        ax.set_ylabel(f"PSD [{unit}²/Hz]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.yaxis.set_minor_locator(mticker.NullLocator())  # 10x faster with many log axes
        ax.grid(which="major", alpha=0.3)
        if cutoff is not None:
            ax.axvline(cutoff, color="0.4", ls=":", lw=1.0)
        if k == 0:
            ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(title, fontsize=10, y=1 - 0.12 / fig.get_figheight())
    return fig


def candidate_ranking(names: Sequence[str], deltas: np.ndarray, cause: str,
                      margin: float, criterion: str = "AICc") -> Figure:
    r"""Horizontal bars of each candidate's criterion improvement over the nominal model
    (:math:`\Delta = \mathrm{crit}_{none} - \mathrm{crit}`, > 0 = better), best on top; the
    named cause in green, the significance margin ``margin`` as a dashed line."""
    d = np.asarray(deltas, dtype=np.float64)
    _check_len(names, d)
    order = np.argsort(-np.nan_to_num(d, nan=-np.inf), kind="stable")
    fig = Figure(figsize=(7.0, 1.0 + 0.32 * len(names)))
    ax = fig.add_subplot()
    y = np.arange(len(names))
    vals = d[order]
    colors = [OK_COLOR if names[i] == cause else NA_COLOR for i in order]
    ax.barh(y, np.nan_to_num(vals), color=colors)
    ax.set_yticks(y)
    ax.set_yticklabels([names[i] for i in order], fontsize=8, family="monospace")
    ax.invert_yaxis()
    ax.axvline(margin, color=BAD_COLOR, ls="--", lw=1.0, label=f"margin {margin:g}")
    ax.axvline(0.0, color="0.3", lw=0.8)
    for yi, v in zip(y, vals, strict=True):
        if math.isfinite(v):
            ax.text(v, float(yi), f" {v:.1f}", va="center", ha="left" if v >= 0 else "right",
                    fontsize=7)
    ax.set_xlabel(f"{criterion} improvement over the nominal model [-]")
    ax.set_title("Candidate ranking", fontsize=10)
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(axis="x", alpha=0.3)
    return fig


def time_segments(names: Sequence[str], units: Sequence[str], sample_rate: float,
                  measured: np.ndarray, simulated: np.ndarray, segment_s: float = 3.0,
                  title: str = "Time history", notes: Sequence[str] | None = None) -> Figure:
    """Measured vs simulated time-history segments, one panel per channel.

    Each panel shows ``segment_s`` seconds centred on the channel's largest measured
    magnitude (the most damaging event), clipped to the record. ``measured``/``simulated``:
    (samples x channels), conditioned. At most :data:`PANELS_PER_PAGE` panels; ``notes`` as
    in :func:`psd_overlay`.
    """
    a = np.asarray(measured, dtype=np.float64)
    s = np.asarray(simulated, dtype=np.float64)
    _check_len(names, a.T, s.T)
    n = a.shape[0]
    w = max(2, min(n, round(segment_s * sample_rate)))
    fig, rows, cols = _panel_figure(len(names), 2.6)
    for k, (name, unit) in enumerate(zip(names, units, strict=True)):
        c = int(np.argmax(np.abs(a[:, k])))
        i0 = int(min(max(c - w // 2, 0), n - w))
        t = (i0 + np.arange(w)) / sample_rate
        ax = fig.add_subplot(rows, cols, k + 1)
        ax.plot(t, a[i0:i0 + w, k], **MEAS_STYLE)
        ax.plot(t, s[i0:i0 + w, k], **SIM_STYLE)
        ax.set_title(_panel_title(name, notes, k), fontsize=9, family="monospace")
        ax.set_xlabel("time [s]", fontsize=8)
        ax.set_ylabel(f"{name} [{unit}]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.25)
        if k == 0:
            ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(title, fontsize=10, y=1 - 0.12 / fig.get_figheight())
    return fig


def stabilisation_diagram(result: Any) -> Figure:
    """Stabilisation diagram of an OMA result (:class:`~coach_rig_ros.modal.oma.OMAResult`):
    every pole at its model order over frequency (grey: unstable, light: stable in frequency
    only, dark: stable in frequency, damping and shape), the selected modes as vertical lines
    and the excitation harmonics dashed."""
    p = result.poles
    cfg = result.config
    fig = Figure(figsize=(9.0, 5.0), dpi=DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    band = (p.frequency_hz >= cfg.fmin_hz) & (p.frequency_hz <= cfg.fmax_hz)
    groups = ((~p.stable_frequency, NA_COLOR, "new or unstable pole", 6),
              (p.stable_frequency & ~p.stable, "#74c0fc", "stable frequency", 8),
              (p.stable, MEAS_STYLE["color"], "stable f, zeta, shape", 10))
    for mask, color, label, size in groups:
        m = band & mask
        ax.scatter(p.frequency_hz[m], p.order[m], s=size, color=color, label=label,
                   linewidths=0)
    for k, mode in enumerate(result.modes):
        ax.axvline(mode.frequency_hz, color=OK_COLOR, lw=1.0,
                   label="identified mode" if k == 0 else None)
    for k, h in enumerate(result.harmonics):
        ax.axvline(h.frequency_hz, color=BAD_COLOR, lw=1.0, ls="--",
                   label="excitation harmonic" if k == 0 else None)
    ax.set_xlim(cfg.fmin_hz, cfg.fmax_hz)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("model order")
    ax.set_title(f"SSI-cov stabilisation diagram ({len(result.channels)} channels, "
                 f"{result.duration_s:.0f} s)")
    ax.legend(loc="upper right", fontsize=8)
    return fig



def mac_matrix_figure(mac: np.ndarray, test_hz: Sequence[float], model_hz: Sequence[float],
                      title: str = "MAC: test modes x model modes") -> Figure:
    """Test x model MAC matrix (0 white .. 1 dark), each axis labelled with the modes'
    frequencies [Hz]; values of at least 0.5 are written in their cells."""
    m = np.asarray(mac, dtype=np.float64)
    if m.shape != (len(test_hz), len(model_hz)):
        raise FigureError(f"mac_matrix_figure: MAC shape {m.shape} does not match "
                          f"{len(test_hz)} test x {len(model_hz)} model modes")
    nt, nm = m.shape
    fig = Figure(figsize=(2.0 + 0.32 * max(nm, 4), 1.6 + 0.3 * max(nt, 4)), dpi=DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    im = ax.imshow(m, cmap="Blues", vmin=0.0, vmax=1.0, aspect="auto",
                   interpolation="nearest")
    for i in range(nt):
        for j in range(nm):
            if m[i, j] >= 0.5:
                ax.text(j, i, f"{m[i, j]:.2f}", ha="center", va="center", fontsize=6,
                        color="white" if m[i, j] > 0.8 else "black")
    ax.set_xticks(np.arange(nm))
    ax.set_xticklabels([f"{f:.1f}" for f in model_hz], fontsize=7, rotation=90)
    ax.set_yticks(np.arange(nt))
    ax.set_yticklabels([f"{f:.2f}" for f in test_hz], fontsize=7)
    ax.set_xlabel("model mode [Hz]")
    ax.set_ylabel("test mode [Hz]")
    ax.set_title(title, fontsize=10)
    fig.colorbar(im, ax=ax, fraction=0.05, pad=0.02, label="MAC")
    return fig
