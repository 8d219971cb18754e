"""The OpenCRG reader against the official C API on the official sample files.

Oracle: ``tests/data/opencrg/capi_reference.json``, figures the OpenCRG C API 1.2.0 computed
(see the README there): ``crgEvaluv2z`` at grid nodes, cell centres and random points,
``crgEvaluv2xy`` / ``crgEvaluv2pk`` on the reference line at ``u_i + du/4`` of every row
interval. Files: the 13 self-contained ``crg-txt`` samples, the C API demo's binary laser scan
``belgian_block.crg`` (KRBI) and samples derived from them with modifier blocks and missing
values (``mods/``). They are third-party files, not in the repository: each test that reads one
finds it with :func:`tests.lab_data.lab_file` (``$COACH_RIG_LAB_DATA/opencrg/``) and checks its
SHA-256 (``tests/data/opencrg/sha256.json``), or skips saying which file is missing.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.vehicle import crg

from ..lab_data import lab_file, lab_manifest

DATA = Path(__file__).resolve().parents[1] / "data" / "opencrg"
SHA256 = lab_manifest("opencrg")
SELF_CONTAINED = {"handmade_arc", "handmade_banked", "handmade_circle", "handmade_curved",
                  "handmade_curved_banked_sloped", "handmade_curved_minimalist",
                  "handmade_platform", "handmade_sloped", "handmade_sloped_opts",
                  "handmade_straight", "handmade_straight_double",
                  "handmade_straight_minimalist", "handmade_vtest"}
Z_TOL = 1e-6  # [m]
CURV_TOL = 1e-4  # [1/m]
XY_REL_ONLY = {
    # v positions not equally spaced and no LONG_SECTION_V_RIGHT: the C API takes its default
    # reference point at v = 0 (the header value's default), this reader at the right-most long
    # section (v = -1.5); the placements differ by that shift only
    "handmade_curved_minimalist",
}


@cache
def _reference() -> dict:  # type: ignore[type-arg]
    return json.loads((DATA / "capi_reference.json").read_text())


def _names() -> list[str]:
    return list(_reference()["files"])


def _crg(rel: str) -> Path:
    """The OpenCRG file ``rel`` (relative to the lab-data folder); skips the test if absent."""
    return lab_file("opencrg", rel, SHA256[rel])


def test_reference_covers_every_self_contained_sample_and_the_binary_scan() -> None:
    ref = _reference()
    assert "OpenCRG C-API release 1.2.0" in ref["source"]
    assert SELF_CONTAINED | {"belgian_block"} <= set(ref["files"])
    assert {Path(p).stem for p in SHA256 if "/" not in p} == SELF_CONTAINED | {"belgian_block"}
    assert {f["file"] for f in ref["files"].values()} == set(SHA256)


@pytest.mark.parametrize("name", _names())
def test_heights_equal_the_c_api(name: str) -> None:
    ref = _reference()["files"][name]
    data = crg.read_crg(_crg(ref["file"]))
    grid = crg.crg_to_road(data, name=name)
    surf = crg.crg_surface(data)
    pts = np.array(ref["z"])
    u, v = pts[:, 0], pts[:, 1] - ref["v_shift"]
    assert np.all(np.isfinite(pts[:, 2]))
    dz_grid = np.abs(grid.height(u, -v) - pts[:, 2])  # road grid: s = u, y = -v
    dz_surf = np.abs(surf.height(u, v) - pts[:, 2])
    worst = pts[dz_grid.argmax()]
    assert dz_grid.max() <= Z_TOL, f"{name}: max |dz| {dz_grid.max():.2e} m at {worst}"
    assert dz_surf.max() <= Z_TOL
    assert grid.s0 == ref["urange"][0]
    assert grid.s0 + grid.length == pytest.approx(ref["urange"][1], abs=1e-9)


@pytest.mark.parametrize("name", _names())
def test_reference_line_equals_the_c_api(name: str) -> None:
    ref = _reference()["files"][name]
    data = crg.read_crg(_crg(ref["file"]))
    grid = crg.crg_to_road(data, name=name)
    surf = crg.crg_surface(data)
    rl = np.array(ref["refline"])
    rows = rl[:, 0].astype(int)
    assert rows.tolist() == list(range(surf.u.shape[0] - 1))
    dk = np.abs(grid.curvature[rows] - rl[:, 5])
    assert dk.max() <= CURV_TOL, f"{name}: max |dcurvature| {dk.max():.2e} 1/m, row {dk.argmax()}"
    # heading: phi[i] where the C API reports the row's own value (away from the ends)
    n_u = max(1, int(0.5 / surf.du))
    inner = (rows >= n_u) & (rows + n_u < surf.u.shape[0])
    np.testing.assert_allclose(surf.phi[rows[inner]], rl[inner, 4], rtol=0, atol=1e-9)
    np.testing.assert_allclose([surf.heading_at(a) for a in rl[inner, 1]], rl[inner, 4],
                               rtol=0, atol=1e-9)
    xy = np.array([surf.xy_at(a, 0.0) for a in rl[:, 1]])
    if name in XY_REL_ONLY:
        xy, want = xy - xy[0], rl[:, 2:4] - rl[0, 2:4]
    else:
        want = rl[:, 2:4]
    np.testing.assert_allclose(xy, want, rtol=0, atol=1e-6)


def test_c_api_curvature_of_handmade_curved_row_1() -> None:
    """The issue's figure: the C API gives 0.011 at row 1 of handmade_curved (np.gradient over
    segment headings gave 0.0055). Needs only the committed figures."""
    k1 = _reference()["files"]["handmade_curved"]["refline"][1][5]
    assert k1 == pytest.approx(0.011, abs=1e-5)


def test_curvature_is_not_half_a_row_behind() -> None:
    k1 = _reference()["files"]["handmade_curved"]["refline"][1][5]
    g = crg.load_crg_road(_crg("handmade_curved.crg"))
    assert g.curvature[1] == pytest.approx(k1, abs=1e-12)


def test_belgian_block_binary_scan() -> None:
    path = _crg("belgian_block.crg")
    d = crg.read_crg(path)
    assert d.fmt == "KRBI"
    assert d.z.shape == (1001, 341)
    assert d.u[0] == 730.0
    assert d.du == 0.01
    assert np.isnan(d.z).any()  # the scan's edges have gaps, filled by the default mode
    g = crg.load_crg_road(path)
    assert np.all(np.isfinite(g.z))
    assert g.y0 == pytest.approx(-1.7)
    assert g.dy == pytest.approx(0.01)
    assert np.abs(g.curvature).max() > 0.01  # the scanned track curves


@pytest.mark.parametrize("name", ["handmade_arc", "handmade_circle", "handmade_platform",
                                  "handmade_sloped_opts", "handmade_straight",
                                  "handmade_straight_double", "handmade_vtest"])
def test_samples_with_comment_lines_before_the_data_marker_read(name: str) -> None:
    """These have '*' comment lines between the last header block and $$$$ (the issue's
    'bad LRFI data record': they were read as data)."""
    path = _crg(f"{name}.crg")
    head = path.read_text(encoding="latin-1").split("\n$$$$")[0]
    after_kd = head.split("$KD_Definition", 1)[1].splitlines()
    end = next(i for i, ln in enumerate(after_kd) if ln.startswith("$"))
    assert any(ln.startswith("*") for ln in after_kd[end + 1:])
    d = crg.read_crg(path)
    assert d.z.shape[1] == 7
    assert np.nanmax(np.abs(d.z)) < 10.0


def test_default_modifiers_restated_are_accepted() -> None:
    d = crg.read_crg(_crg("handmade_platform.crg"))  # grid_nan_mode = 2.000000000+e00
    assert crg.crg_modifiers(d) == {"GRID_NAN_MODE": 2.0}
