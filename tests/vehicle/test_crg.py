"""OpenCRG reader/writer: exact round trip, format details, conversion, modifiers, errors.

The comparison with the official C API on the OpenCRG sample files is test_crg_opencrg.py.
"""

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
    # OpenCRG's curvature: three points 0.5 m apart (25 rows of 0.02 m), 0 where they do not fit;
    # for 0.01 sin(s / 3) the chord smoothing is ~ k h^2 / 54 = 5e-5 at h = 0.5 m
    n = 25
    np.testing.assert_allclose(back.curvature[n:-n], g.curvature[n:-n], atol=5e-5)
    assert np.all(back.curvature[:n] == 0.0)
    assert np.all(back.curvature[-n:] == 0.0)
    np.testing.assert_array_equal(back.z, crg.quantize(g.z, "LDFI"))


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
* a comment between the last header block and the data marker
  * and an indented one
$$$$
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
    assert d.phi[0] == 0.0  # REFERENCE_LINE_START_PHI absent: 0 (not the first segment's)
    assert d.modifiers is None
    assert "hand-written" in d.comment
    g = crg.crg_to_road(d)
    # no $ROAD_CRG_MODS: OpenCRG's default reference point puts (u0, right-most v) at z = 0
    zr = 0.01
    # y = -v: the right-most long section (v = -1.5, first column) is y = +1.5 (last column)
    assert g.y0 == -1.5
    assert g.z[0, -1] == pytest.approx(0.01 - zr)
    assert g.z[0, 0] == pytest.approx(0.05 - zr)
    # default GRID_NAN_MODE 2 (keep last): a missing value takes its right neighbour (lower v)
    assert g.z[1, 3] == pytest.approx(0.01 - zr)  # v = -0.75 (y = 0.75) <- v = -1.5
    assert g.z[2, 4] == pytest.approx(0.02 - zr)  # v = -1.5 (right edge) <- v = -0.75
    assert g.z[2, 0] == pytest.approx(0.04 - zr)  # v = 1.5 (left edge) <- v = 0.75
    e = crg.read_crg(_with_mods(tmp_path, "GRID_NAN_MODE = 1\nGRID_NAN_OFFSET = -0.2"))
    ge = crg.crg_to_road(e)
    assert ge.z[1, 3] == pytest.approx(-0.2)  # block without REFPOINT_*: heights as they are
    assert ge.z[0, -1] == pytest.approx(0.01)


def _with_mods(tmp_path: Path, block: str, text: str = SAMPLE) -> Path:
    p = tmp_path / "sample.crg"
    p.write_text(text.replace("$KD_Definition", f"$ROAD_CRG_MODS\n{block}\n$\n$KD_Definition"))
    return p


def test_non_uniform_v_is_resampled(tmp_path: Path) -> None:
    text = SAMPLE.replace("LONG_SECTION_V_INCREMENT = 0.75\n", "")
    for k, vv in enumerate(["-1.5", "-1.0", "0.0", "1.0", "1.5"], start=1):
        text = text.replace(f"D:long section {k},m", f"D:long section at v = {vv},m")
    p = tmp_path / "nu.crg"
    p.write_text(text)
    g = crg.load_crg_road(p)
    assert g.dy == pytest.approx(0.5)
    assert g.z.shape == (3, 7)
    # v = -0.5: between 0.02 and 0.03; the default reference point (v = -1.5) lowers by 0.01
    assert g.height(0.0, 0.5) == pytest.approx(0.025 - 0.01)


def test_slope_and_banking_applied(tmp_path: Path) -> None:
    nu = 5
    d = crg.CrgData(u=0.5 * np.arange(nu), v=np.array([-1.0, 1.0]), z=np.zeros((nu, 2)),
                    slope=np.full(nu, 0.02), banking=np.full(nu, 0.01))
    g = crg.crg_to_road(crg.read_crg(crg.write_crg(tmp_path / "sb.crg", d)))
    # elevation rises 0.02 * 0.5 per row; left (v = +1, y = -1) is 0.01 higher than centre; no
    # modifier block: the default reference point (u = 0, v = -1, z = -0.01) is moved to z = 0
    assert g.height(2.0, -1.0) == pytest.approx(0.04 + 0.01 + 0.01)
    assert g.height(2.0, 1.0) == pytest.approx(0.04 - 0.01 + 0.01)
    d0 = crg.CrgData(u=d.u, v=d.v, z=d.z, slope=d.slope, banking=d.banking, modifiers={})
    g0 = crg.crg_to_road(crg.read_crg(crg.write_crg(tmp_path / "sb0.crg", d0)))
    assert g0.height(2.0, -1.0) == pytest.approx(0.04 + 0.01)


@pytest.mark.parametrize(("edit", "match"), [
    (lambda t: t.replace("#:LRFI", "#:KRFI"), r"sample.crg: data format #:KRFI not supported"),
    (lambda t: t.split("$$$$")[0], r"sample.crg: no \$\$\$\$ line"),
    (lambda t: t.replace("$$$$\n", ""),
     r"sample.crg:22: text outside any section \(data start only after the \$\$\$\$ line\)"),
    (lambda t: t.replace("* a comment between", "a text between"),
     r"sample.crg:19: text outside any section .*'a text between"),
    (lambda t: t.replace("D:reference line phi,rad", "D:reference line x,m"),
     r"sample.crg:12: data channel 'reference line x' is not supported"),
    (lambda t: t.replace("LONG_SECTION_V_INCREMENT = 0.75", "LONG_SECTION_V_INCREMENT = 0.75\n"
                         "REFERENCE_LINE_OFFSET_Z = 0.5"),
     r"sample.crg:8: REFERENCE_LINE_OFFSET_Z = 0.5 is not applied .* REFLINE_OFFSET_Z"),
    (lambda t: t.replace("LONG_SECTION_V_INCREMENT = 0.75", "LONG_SECTION_V_INCREMENT = 0.75\n"
                         "LONG_SECTION_V_RIGHT = -1.5\nLONG_SECTION_V_LEFT = 2.0"),
     r"sample.crg: LONG_SECTION_V_LEFT = 2.0 does not match V_RIGHT = -1.5"),
    (lambda t: t.replace("D:long section 5,m", "D:long section 6,m"),
     r"sample.crg: numbered long sections must be 1 \.\. 5"),
    (lambda t: t.replace(" 0.0000000 0.0100000 *missing*", " *missing* 0.0100000 *missing*"),
     r"sample.crg: reference line phi is missing in cross section 1 \(u = 0.5\)"),
    (lambda t: t.replace("$CT ", "$ROAD_CRG_BOGUS "), r"sample.crg:2: unknown CRG section"),
    (lambda t: t.replace("hand-written sample", "$$$$\nhand-written sample"),
     r"sample.crg:4: text outside any section .*'hand-written sample"),
    (lambda t: t.replace("REFERENCE_LINE_INCREMENT = 0.5       ! du\n", ""),
     "REFERENCE_LINE_INCREMENT"),
    (lambda t: t.rsplit("\n", 2)[0][:-20] + "\n", "expected 6 values"),
    (lambda t: t.replace(" 0.0000000 0.0100000 *missing*", " 0.0000000 0.01000x0 *missing*"),
     r"sample.crg:23: bad LRFI data record"),
    (lambda t: t.replace("$ROAD_CRG\n", "$ROAD_CRG_FILE\n"), "ROAD_CRG_FILE"),
])
def test_errors_name_file_and_cause(tmp_path: Path, edit: object, match: str) -> None:
    p = tmp_path / "sample.crg"
    p.write_text(edit(SAMPLE))  # type: ignore[operator]
    with pytest.raises(crg.CrgError, match=match):
        crg.read_crg(p)


def test_truncated_data_names_the_line(tmp_path: Path) -> None:
    d = crg.CrgData(u=np.arange(3.0), v=np.linspace(-1.0, 1.0, 6), z=np.zeros((3, 6)),
                    modifiers={}, fmt="LDFI")
    p = crg.write_crg(tmp_path / "t.crg", d)  # 6 values a row: lines of 4 + 2
    lines = p.read_text().splitlines()
    p.write_text("\n".join(lines[:-1]) + "\n")
    with pytest.raises(crg.CrgError, match=rf"t.crg:{len(lines) - 1}: truncated data: the last "
                                           r"cross section \(row 2\) has 4 of 6 values"):
        crg.read_crg(p)


def test_modifiers_are_applied_and_bad_ones_refused(tmp_path: Path) -> None:
    d = crg.read_crg(_with_mods(tmp_path, "REFLINE_OFFSET_Z = 1.0 ! up\nscale_z_grid = 2\n"
                                          "GRID_NAN_MODE = 2"))
    assert d.modifiers == {"REFLINE_OFFSET_Z": "1.0", "SCALE_Z_GRID": "2", "GRID_NAN_MODE": "2"}
    assert crg.crg_modifiers(d) == {"REFLINE_OFFSET_Z": 1.0, "SCALE_Z_GRID": 2.0,
                                    "GRID_NAN_MODE": 2.0}
    g = crg.crg_to_road(d)
    assert g.z[0, -1] == pytest.approx(2 * 0.01 + 1.0)
    # a block restating the defaults (as in OpenCRG's fileref_mods.crg) changes nothing
    defaults = ("GRID_NAN_MODE = 2.000000000+e00\nGRID_NAN_OFFSET = 0\nREFPOINT_U_FRACTION = 0\n"
                "REFPOINT_U_OFFSET = 0\nREFPOINT_V = -1.5\nREFPOINT_X = 0\nREFPOINT_Y = 0\n"
                "REFPOINT_Z = 0\nREFPOINT_PHI = 0")
    gd = crg.load_crg_road(_with_mods(tmp_path, defaults))
    np.testing.assert_array_equal(gd.z, crg.load_crg_road(_plain(tmp_path)).z)
    with pytest.raises(crg.CrgError, match="cannot read"):
        crg.read_crg(tmp_path / "missing.crg")


def _plain(tmp_path: Path) -> Path:
    p = tmp_path / "plain.crg"
    p.write_text(SAMPLE)
    return p


@pytest.mark.parametrize(("block", "match"), [
    ("SCALE_FOO = 1", r"sample.crg: \$ROAD_CRG_MODS SCALE_FOO is not an OpenCRG modifier"),
    ("GRID_NAN_MODE = 3", r"sample.crg: \$ROAD_CRG_MODS GRID_NAN_MODE = 3 must be 0"),
    ("GRID_NAN_MODE = 0\nGRID_NAN_OFFSET = 1", r"GRID_NAN_OFFSET with GRID_NAN_MODE = 0"),
    ("SCALE_LENGTH = 0", r"sample.crg: \$ROAD_CRG_MODS SCALE_LENGTH = 0 must be > 0"),
    ("SCALE_WIDTH = abc", r"sample.crg: \$ROAD_CRG_MODS SCALE_WIDTH = 'abc' is not a number"),
    ("REFPOINT_U = 1\nREFPOINT_U_FRACTION = 0.5", r"gives both REFPOINT_U and REFPOINT_U_FRAC"),
    ("REFPOINT_X = 1\nREFLINE_OFFSET_Z = 1", r"REFPOINT_X .* and REFLINE_OFFSET_Z .* exclude"),
])
def test_bad_modifiers_are_refused_naming_the_key(tmp_path: Path, block: str,
                                                  match: str) -> None:
    d = crg.read_crg(_with_mods(tmp_path, block))
    with pytest.raises(crg.CrgError, match=match):
        crg.crg_to_road(d)


def test_missing_heights_kept_by_the_modifiers_are_refused(tmp_path: Path) -> None:
    for block, why in (("SCALE_Z_GRID = 1", r"the \$ROAD_CRG_MODS block has no GRID_NAN_MODE"),
                       ("GRID_NAN_MODE = 0", "GRID_NAN_MODE = 0 keeps them")):
        d = crg.read_crg(_with_mods(tmp_path, block))
        with pytest.raises(crg.CrgError, match=r"sample.crg: 3 missing heights remain, first in "
                                               rf"cross section 1 \(u = 0.5\): {why}"):
            crg.crg_to_road(d)
        assert np.isnan(crg.crg_surface(d).z).sum() == 3


def test_fill_missing_modes() -> None:
    nan = np.nan
    z = np.array([[nan, 1.0, nan, nan, 4.0, nan], [nan, nan, nan, nan, nan, nan]])
    np.testing.assert_array_equal(crg.fill_missing(z, 2), [[1, 1, 1, 1, 4, 4], [nan] * 6])
    np.testing.assert_array_equal(crg.fill_missing(z, 2, 0.5)[0], [1.5, 1, 1.5, 1.5, 4, 4.5])
    np.testing.assert_array_equal(crg.fill_missing(z, 1, -1.0)[0], [-1, 1, -1, -1, 4, -1])
    np.testing.assert_array_equal(np.isnan(crg.fill_missing(z, 0)), np.isnan(z))


def _binary_file(tmp_path: Path, fmt: str, table: np.ndarray, end_u: float | None,
                 extra: bytes = b"") -> Path:
    nch = table.shape[1]
    hdr = ["$CT", "binary test file", "$", "$ROAD_CRG", "REFERENCE_LINE_INCREMENT = 0.5",
           "LONG_SECTION_V_RIGHT = -1.0", "LONG_SECTION_V_INCREMENT = 1.0"]
    if end_u is not None:
        hdr.append(f"REFERENCE_LINE_END_U = {end_u}")
    hdr += ["$", "$KD_Definition", f"#:{fmt}", "D:reference line phi,rad"]
    hdr += [f"D:long section {k},m" for k in range(1, nch)]
    hdr += ["$", "* comment before the data", "$$$$" + "$" * 68]
    dtype = ">f4" if fmt[1] == "R" else ">f8"
    w = 4 if fmt[1] == "R" else 8
    recs = b""
    for row in table:
        rec = row.astype(dtype).tobytes()
        if fmt[0] == "L":
            rec += b"\0" * (-(nch * w) % 80)
        recs += rec
    p = tmp_path / f"b_{fmt}.crg"
    p.write_bytes(("\n".join(hdr) + "\n").encode("latin-1") + recs + extra)
    return p


@pytest.mark.parametrize("fmt", ["KRBI", "KDBI", "LRBI", "LDBI"])
def test_binary_formats(tmp_path: Path, fmt: str) -> None:
    rng = np.random.default_rng(3)
    table = rng.normal(0.0, 0.01, (6, 4))
    table[0, 0] = np.nan  # the phi placeholder
    table[2, 1] = np.nan  # a missing height (right edge)
    table[:, 0] = np.concatenate([[np.nan], np.cumsum(np.full(5, 0.02))])
    want = table.astype(np.float32).astype(float) if fmt[1] == "R" else table
    for end_u, extra in ((2.5, b"\0" * 72), (None, b"")):
        d = crg.read_crg(_binary_file(tmp_path, fmt, table, end_u, extra))
        assert d.fmt == fmt
        np.testing.assert_array_equal(d.z, want[:, 1:])
        np.testing.assert_array_equal(d.phi[1:], want[1:, 0])
        np.testing.assert_array_equal(d.v, [-1.0, 0.0, 1.0])
        assert crg.crg_to_road(d).z.shape == (6, 3)


def test_binary_errors_name_file_and_record(tmp_path: Path) -> None:
    table = np.zeros((6, 4))
    p = _binary_file(tmp_path, "KRBI", table, 3.5)
    with pytest.raises(crg.CrgError, match=r"b_KRBI.crg: truncated KRBI data: REFERENCE_LINE_END_U "
                                           r"implies 8 records of 16 bytes, the data block holds "
                                           r"96 bytes \(record 7 is incomplete\)"):
        crg.read_crg(p)
    # without END_U the records fill the block; left-over bytes beyond 80 (padding) are an error
    p = _binary_file(tmp_path, "KDBI", np.zeros((6, 12)), None, b"\0" * 180)
    with pytest.raises(crg.CrgError, match=r"b_KDBI.crg: KDBI data block of 756 bytes is not a "
                                           r"whole number of 96-byte records \(record 8 is"):
        crg.read_crg(p)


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
