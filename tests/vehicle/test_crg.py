"""OpenCRG ASCII reader/writer: exact round trip, format details, conversion, errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.vehicle import crg, road


def _grid(curved: bool = False) -> road.RoadGrid:
    cfg = road.TrackConfig(name="rt", sections=(road.Section(length=12.0, iso_class="D",
                                                              obstacles=(road.Bump(at=3.0),)),),
                           ds=0.02, dy=0.1, width=1.6, seed=4)
    g = road.build_track(cfg).grid
    if not curved:
        return g
    curv = 0.01 * np.sin(g.s / 3.0)
    return road.RoadGrid(z=g.z, s0=g.s0, ds=g.ds, y0=g.y0, dy=g.dy, curvature=curv, name="c")


@pytest.mark.parametrize("fmt", ["LRFI", "LDFI"])
def test_round_trip_exact_for_written_precision(tmp_path: Path, fmt: crg.CrgFormat) -> None:
    g = _grid()
    a = crg.write_crg(tmp_path / "a.crg", crg.road_to_crg(g, fmt=fmt))
    data = crg.read_crg(a)
    assert data.fmt == fmt
    back = crg.crg_to_road(data)
    np.testing.assert_array_equal(back.z, crg.quantize(g.z, fmt))
    tol = 5e-8 if fmt == "LRFI" else 1e-15
    assert np.abs(back.z - g.z).max() <= tol
    assert back.s0 == g.s0
    assert back.ds == g.ds
    assert back.y0 == g.y0
    assert back.dy == g.dy
    assert back.z.shape == g.z.shape
    b = crg.write_crg(tmp_path / "b.crg", data)
    assert a.read_bytes() == b.read_bytes()


def test_curved_reference_line_round_trip(tmp_path: Path) -> None:
    g = _grid(curved=True)
    data = crg.read_crg(crg.write_crg(tmp_path / "c.crg", crg.road_to_crg(g, fmt="LDFI")))
    assert data.phi is not None
    back = crg.crg_to_road(data)
    np.testing.assert_allclose(back.curvature[2:-2], g.curvature[2:-2], atol=2e-5)


def test_lrfi_records_are_fixed_width_and_wrapped(tmp_path: Path) -> None:
    g = _grid()
    text = crg.write_crg(tmp_path / "w.crg", crg.road_to_crg(g)).read_text()
    header, body = text.split("$$$$\n", 1)
    assert "#:LRFI" in header
    assert header.startswith("$CT\n")
    assert "$ROAD_CRG\n" in header
    assert "D:long section at v = -0.8,m" in header
    lines = body.splitlines()
    n_v = g.z.shape[1]  # 17 -> records of 8, 8, 1
    assert [len(x) for x in lines[:3]] == [80, 80, 10]
    assert len(lines) == g.z.shape[0] * 3
    assert max(len(x) for x in header.splitlines()) <= 72
    assert n_v == 17


def test_format_value() -> None:
    assert crg.format_value(0.0111111) == " 0.0111111"
    assert crg.format_value(-0.0222222) == "-0.0222222"
    assert crg.format_value(12.5) == " 12.500000"
    assert crg.format_value(float("nan")) == " *missing*"
    assert len(crg.format_value(-123456789.0)) == 10
    assert crg.format_value(0.0111111, "LDFI") == " 1.1111100000000e-02"


SAMPLE = """* a block comment before the header
$CT                     ! comment text block
hand-written sample: 3 m wide, 5 sections, numbered long sections
$
$ROAD_CRG
REFERENCE_LINE_INCREMENT = 0.5       ! du
LONG_SECTION_V_INCREMENT = 0.75
$
$KD_Definition
#:LRFI
U:reference line u,m,0,0.5
D:reference line phi,rad
D:long section 1,m
D:long section 2,m
D:long section 3,m
D:long section 4,m
D:long section 5,m
$
**unused** 0.0100000 0.0200000 0.0300000 0.0400000 0.0500000
 0.0000000 0.0100000 *missing* 0.0300000 0.0400000-0.0100000
 0.0000000 *missing* 0.0200000 0.0300000 0.0400000 *missing*
"""


def test_reads_hand_written_sample(tmp_path: Path) -> None:
    p = tmp_path / "sample.crg"
    p.write_text(SAMPLE)
    d = crg.read_crg(p)
    np.testing.assert_allclose(d.v, [-1.5, -0.75, 0.0, 0.75, 1.5])
    np.testing.assert_allclose(d.u, [0.0, 0.5, 1.0])
    assert np.isnan(d.z[1, 1])
    assert d.z[1, 4] == pytest.approx(-0.01)
    assert d.phi is not None
    assert d.phi[0] == 0.0
    assert "hand-written" in d.comment
    g = crg.crg_to_road(d)
    # y = -v: the right-most long section (v = -1.5, first column) is y = +1.5 (last column)
    assert g.y0 == -1.5
    assert g.z[0, -1] == pytest.approx(0.01)
    assert g.z[0, 0] == pytest.approx(0.05)
    assert g.z[1, 3] == pytest.approx(0.02)  # missing v = -0.75 (y = 0.75): interpolated
    assert g.z[2, 0] == pytest.approx(0.04)  # missing at the left edge -> constant


def test_non_uniform_v_is_resampled(tmp_path: Path) -> None:
    text = SAMPLE.replace("LONG_SECTION_V_INCREMENT = 0.75\n", "")
    for k, vv in enumerate(["-1.5", "-1.0", "0.0", "1.0", "1.5"], start=1):
        text = text.replace(f"D:long section {k},m", f"D:long section at v = {vv},m")
    p = tmp_path / "nu.crg"
    p.write_text(text)
    g = crg.load_crg_road(p)
    assert g.dy == pytest.approx(0.5)
    assert g.z.shape == (3, 7)
    assert g.height(0.0, 0.5) == pytest.approx(0.025)  # v = -0.5: between 0.02 and 0.03


def test_slope_and_banking_applied(tmp_path: Path) -> None:
    nu = 5
    d = crg.CrgData(u=0.5 * np.arange(nu), v=np.array([-1.0, 1.0]), z=np.zeros((nu, 2)),
                    slope=np.full(nu, 0.02), banking=np.full(nu, 0.01))
    g = crg.crg_to_road(crg.read_crg(crg.write_crg(tmp_path / "sb.crg", d)))
    # elevation rises 0.02 * 0.5 per row; left (v = +1, y = -1) is 0.01 higher than centre
    assert g.height(2.0, -1.0) == pytest.approx(0.04 + 0.01)
    assert g.height(2.0, 1.0) == pytest.approx(0.04 - 0.01)


@pytest.mark.parametrize(("edit", "match"), [
    (lambda t: t.replace("#:LRFI", "#:KRBI"), "KRBI not supported"),
    (lambda t: t.replace("REFERENCE_LINE_INCREMENT = 0.5       ! du\n", ""),
     "REFERENCE_LINE_INCREMENT"),
    (lambda t: t.rsplit("\n", 2)[0][:-20] + "\n", "expected 6 values"),
    (lambda t: t.replace(" 0.0000000 0.0100000 *missing*", " 0.0000000 0.01000x0 *missing*"),
     r"sample.crg:\d+: bad LRFI data record"),
    (lambda t: t.replace("$ROAD_CRG\n", "$ROAD_CRG_FILE\n"), "ROAD_CRG_FILE"),
])
def test_errors_name_file_and_cause(tmp_path: Path, edit: object, match: str) -> None:
    p = tmp_path / "sample.crg"
    p.write_text(edit(SAMPLE))  # type: ignore[operator]
    with pytest.raises(crg.CrgError, match=match):
        crg.read_crg(p)


def test_modifiers_are_refused_not_ignored(tmp_path: Path) -> None:
    p = tmp_path / "m.crg"
    p.write_text(SAMPLE.replace("$KD_Definition", "$ROAD_CRG_MODS\nREFLINE_OFFSET_Z = 1.0\n$\n"
                                                  "$KD_Definition"))
    d = crg.read_crg(p)
    assert d.modifiers == {"REFLINE_OFFSET_Z": "1.0"}
    with pytest.raises(crg.CrgError, match="ROAD_CRG_MODS"):
        crg.crg_to_road(d)
    with pytest.raises(crg.CrgError, match="cannot read"):
        crg.read_crg(tmp_path / "missing.crg")


@pytest.mark.parametrize("fmt", ["LRFI", "LDFI"])
def test_row_fast_path_equals_value_formatting(fmt: crg.CrgFormat) -> None:
    rng = np.random.default_rng(1)
    table = rng.normal(0.0, 1.0, (40, 11)) * 10.0 ** rng.integers(-9, 4, (40, 11))
    table[3, 4] = np.nan
    table[5, :] = 0.0
    table[7, 2] = 8.99999999
    lines = crg._format_rows(table, fmt)
    per = 8 if fmt == "LRFI" else 4
    for row, text in zip(table, lines, strict=True):
        vals = [crg.format_value(float(x), fmt) for x in row]
        assert text == "\n".join("".join(vals[k:k + per]) for k in range(0, row.size, per))
