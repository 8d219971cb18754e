"""Report files: report.json (schema), PNGs, self-contained report.html; figure functions."""

from __future__ import annotations

import base64
import json
import re
from pathlib import Path

import numpy as np
import pytest
import scipy.signal as ss

from coach_rig_ros.report import figures
from coach_rig_ros.report.html import ReportError, resolve_groups, write_report
from coach_rig_ros.signals.correlation import (
    CorrelationResult,
    correlate,
    validate_result_dict,
)
from coach_rig_ros.timehistory import TimeHistory

FS = 512.0
NAMES = ("ACFNHZ", "ACDNHZ", "DFAHZ", "TCX03_HB", "FFAHZ")
UNITS = ("g", "g", "mm", "um/m", "N")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def pair() -> tuple[TimeHistory, TimeHistory]:
    rng = np.random.default_rng(11)
    n = int(20 * FS)
    sos = ss.butter(4, [0.5, 30.0], btype="bandpass", fs=FS, output="sos")
    x = ss.sosfilt(sos, rng.standard_normal((n + 2048, len(NAMES))), axis=0)[2048:]
    x *= np.array([0.2, 0.3, 8.0, 50.0, 3000.0])
    y = x * np.array([1.0, 1.3, 0.8, 1.05, 1.0]) + 0.1 * x.std(0) * rng.standard_normal(x.shape)
    y[:, 4] = 0.0  # a dead simulated channel: D_rel = 0, ratios 0
    return (TimeHistory(NAMES, UNITS, FS, x, source="meas.mcap"),
            TimeHistory(NAMES, UNITS, FS, y, source="sim.mcap"))


@pytest.fixture(scope="module")
def written(pair: tuple[TimeHistory, TimeHistory], tmp_path_factory: pytest.TempPathFactory
            ) -> tuple[Path, CorrelationResult]:
    m, s = pair
    r = correlate(m, s)
    out = tmp_path_factory.mktemp("report") / "nested" / "out"
    groups = {"accelerations Z lower": ["ACFNHZ", "ACDNHZ"], "damper strokes": ["DFAHZ"],
              "strains": ["TCX03_HB"]}
    html_path = write_report(r, m, s, out, groups)
    return html_path, r


def test_all_files_written_and_json_follows_schema(written: tuple[Path, CorrelationResult]
                                                   ) -> None:
    html_path, r = written
    out = html_path.parent
    assert html_path.name == "report.html"
    d = json.loads((out / "report.json").read_text(encoding="utf-8"))
    validate_result_dict(d)
    assert CorrelationResult.from_dict(d).to_dict() == r.to_dict()
    pngs = sorted(p.name for p in out.glob("*.png"))
    # overview + 4 groups (3 given + "other" for FFAHZ): bars per group, PSD and time pages
    assert {"overview_tddi.png", "overview_drel.png", "overview_band_ratio.png",
            "other_psd_1.png", "strains_time_1.png",
            "accelerations_z_lower_tddi.png"} <= set(pngs)
    assert len(pngs) == 3 + 4 * 5
    for p in pngs:
        assert (out / p).read_bytes()[:8] == PNG_MAGIC
    assert not list(out.glob(".*.tmp"))  # atomic writes left no temporaries


def test_html_embeds_every_figure(written: tuple[Path, CorrelationResult]) -> None:
    html_path, r = written
    out = html_path.parent
    page = html_path.read_text(encoding="utf-8")
    embedded = dict(re.findall(r"data-file='([^']+)'[^>]*src='data:image/png;base64,([^']+)'",
                               page))
    files = {p.name for p in out.glob("*.png")}
    assert set(embedded) == files
    for name, b64 in embedded.items():
        assert base64.b64decode(b64) == (out / name).read_bytes()
    assert "src='http" not in page
    assert 'src="http' not in page
    for c in r.channels:
        assert f">{c.name}<" in page
    assert "meas.mcap" in page
    assert "drel_below_band" in page  # the dead FFAHZ channel is flagged
    # D_rel = 0 counts in the mean, not in the mean |ln D_rel|
    drel = r.column("drel")
    assert drel[4] == 0.0
    assert r.summary.mean_drel == pytest.approx(drel.mean())
    assert r.summary.mean_abs_log_drel == pytest.approx(np.abs(np.log(drel[:4])).mean())


def test_groups_are_validated_and_completed() -> None:
    names = ["A", "B", "C"]
    assert resolve_groups(names, None) == {"All channels": names}
    assert resolve_groups(names, {"g": ["B"]}) == {"g": ["B"], "other": ["A", "C"]}
    with pytest.raises(ReportError, match=r"group 'g'.*\['X'\]"):
        resolve_groups(names, {"g": ["A", "X"]})


def test_default_single_group(pair: tuple[TimeHistory, TimeHistory], tmp_path: Path) -> None:
    m, s = pair
    sub = ["ACFNHZ", "DFAHZ"]
    r = correlate(m, s, channels=sub)
    write_report(r, m, s, tmp_path)
    assert sorted(p.name for p in tmp_path.glob("*.png")) == [
        "all_channels_psd_1.png", "all_channels_time_1.png", "overview_band_ratio.png",
        "overview_drel.png", "overview_tddi.png"]


def test_bar_charts_scale_with_channel_count_and_mark_undefined() -> None:
    names = [f"CH{i:02d}" for i in range(54)]
    g = np.linspace(0.05, 0.6, 54)
    g[3] = np.nan
    fig = figures.tddi_bars(names, g)
    assert fig.get_figwidth() >= 0.28 * 54
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == names
    assert any(t.get_text() == "n/a" for t in ax.texts)
    assert figures.png_bytes(fig)[:8] == PNG_MAGIC
    d = np.exp(np.linspace(-2, 2, 54))
    fig = figures.drel_bars(names, d)
    assert fig.axes[0].get_yscale() == "log"
    lo, hi = fig.axes[0].get_ylim()
    assert lo < d.min() < d.max() < hi
    hm = figures.band_ratio_heatmap(names, ["0-3 Hz", "3-8 Hz"], np.ones((54, 2)))
    assert hm.get_figheight() >= 0.26 * 54
    with pytest.raises(figures.FigureError, match="54 channel names but 53 values"):
        figures.tddi_bars(names, g[:-1])
    with pytest.raises(figures.FigureError, match="shape"):
        figures.band_ratio_heatmap(names, ["a"], np.ones((54, 2)))


def test_panel_notes_carry_the_channel_numbers() -> None:
    fr = np.linspace(0, 256, 257)
    p = np.ones((257, 2))
    fig = figures.psd_overlay(["A", "B"], ["g", "mm"], fr, p, p, notes=["TDDI 0.1", ""])
    assert [ax.get_title() for ax in fig.axes] == ["A   TDDI 0.1", "B"]
    assert fig.axes[1].get_ylabel() == "PSD [mm²/Hz]"
    with pytest.raises(figures.FigureError, match="no note for panel 1"):
        figures.time_segments(["A", "B"], ["g", "g"], FS, np.zeros((100, 2)),
                              np.zeros((100, 2)), notes=["x"])
