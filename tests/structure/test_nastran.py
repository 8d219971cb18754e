"""Nastran bulk-data import: frequencies against Nastran's own results (pyNastran's stored
decks), card refusal, units, constraints, springs and masses against closed-form results.

The pyNastran decks are third-party files, not in the repository: the tests that import one find
it with :func:`tests.lab_data.lab_folder` (``$COACH_RIG_LAB_DATA/nastran/``, SHA-256s in
``tests/data/nastran/sha256.json``, sources in the README there) or skip naming the missing
files. Nastran's frequencies (``frequencies.json``) are committed.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.structure.beam import rigid_body_modes
from coach_rig_ros.structure.craig_bampton import CBOptions
from coach_rig_ros.structure.nastran import (
    NastranImportError,
    StrainGauge,
    gauge_operators,
    import_bdf,
    interface_nodes,
    nastran_flex_body,
    natural_frequencies,
)

from ..lab_data import lab_folder, lab_manifest

DATA = Path(__file__).resolve().parents[1] / "data" / "nastran"
ORACLE = json.loads((DATA / "frequencies.json").read_text())["models"]


def lab_deck(rel: str) -> Path:
    """The pyNastran deck ``rel`` (``folder/deck``) with its INCLUDE files; skips if absent."""
    folder, name = rel.split("/", 1)
    return lab_folder("nastran", folder) / name

# Relative tolerance per model on the elastic modes. Where the element formulations are the
# same (bars, beams, rods, springs, masses, rigid elements; quadrilaterals on the coarse plates)
# the agreement is to the F06's printed digits; plate_py (free-free 20 x 10 CQUAD4 plate in
# bending) differs by 0.12-0.63 %: MITC4 against MSC's QUAD4 on a coarse mesh. Refined 8 x
# (160 x 80 MITC4) the same plate converges to 6331.1 / 7472.7 / 16206.7 / 17101.8 Hz, 0.03-0.35 %
# below Nastran's coarse-mesh values: MSC's QUAD4 is the more accurate element on this mesh.
TOLERANCE = {"plate_py": 0.01, "bah_plane": 1e-5, "beam_modes": 1e-5, "goland": 1e-4,
             "flutter_0012": 1e-5, "pt145": 1e-5}


@pytest.mark.parametrize("name", sorted(ORACLE))
def test_frequencies_match_nastran(name: str) -> None:
    entry = ORACLE[name]
    nas = np.asarray(entry["cycles_hz"])
    model = import_bdf(lab_deck(entry["deck"]))
    ours = natural_frequencies(model, n_modes=nas.size)
    nr = entry["n_rigid"]
    assert np.all(ours[:nr] < 0.01), ours[:nr]
    err = np.abs(ours[nr:nr + 10] / nas[nr:nr + 10] - 1)
    assert err.max() < TOLERANCE[name], f"{name}: errors {np.round(100 * err, 4)} %"


def test_oracle_names_a_listed_deck_for_every_model() -> None:
    assert len(ORACLE) >= 6
    assert {e["deck"] for e in ORACLE.values()} <= set(lab_manifest("nastran"))
    assert all(len(e["cycles_hz"]) > e["n_rigid"] for e in ORACLE.values())


def test_oracle_has_the_promised_models() -> None:
    """At least three decks with shells and three with bars/beams/rods (the F06s hold as many
    modes as Nastran was asked for: 1 to 30)."""
    assert len(ORACLE) >= 3
    kinds = {n: import_bdf(lab_deck(e["deck"])) for n, e in ORACLE.items()}
    shells = [n for n, m in kinds.items() if m.shells]
    beams = [n for n, m in kinds.items() if m.beams.n_elements]
    assert len(shells) >= 3 and len(beams) >= 3


def _deck(tmp_path: Path, bulk: str, case: str = "", name: str = "deck.bdf") -> Path:
    p = tmp_path / name
    lines = "".join(ln.strip() + "\n" for ln in bulk.splitlines())
    p.write_text(f"SOL 103\nCEND\n{case}BEGIN BULK\n{lines}ENDDATA\n")
    return p


PLATE = """\
GRID,1,,0.,0.,0.
GRID,2,,1.,0.,0.
GRID,3,,1.,1.,0.
GRID,4,,0.,1.,0.
CQUAD4,10,1,1,2,3,4
PSHELL,1,7,0.01,7,,7
MAT1,7,2.1e11,,0.3,7850.
"""


def test_unsupported_card_is_refused_with_file_line_and_id(tmp_path: Path) -> None:
    p = _deck(tmp_path, PLATE + "GRID,5,,0.,0.,1.\nGRID,6,,1.,0.,1.\nGRID,7,,1.,1.,1.\n"
              "GRID,8,,0.,1.,1.\nCHEXA,77,2,1,2,3,4,5,6,+\n+,7,8\nPSOLID,2,7\n")
    with pytest.raises(NastranImportError) as exc:
        import_bdf(p)
    line = p.read_text().splitlines().index("CHEXA,77,2,1,2,3,4,5,6,+") + 1
    assert str(exc.value).startswith(f"{p}:{line}: unsupported card CHEXA 77")


def test_unsupported_feature_is_refused_naming_card_and_id(tmp_path: Path) -> None:
    p = _deck(tmp_path, PLATE + "CBAR,5,3,1,2,0.,0.,1.,,+\n+,,,,0.,0.,0.1\n"
              "PBAR,3,7,1e-4,1e-8,1e-8,2e-8\n")
    line = p.read_text().splitlines().index("CBAR,5,3,1,2,0.,0.,1.,,+") + 1
    with pytest.raises(NastranImportError, match=rf"deck.bdf:{line}: CBAR 5: offsets"):
        import_bdf(p)


def test_include_file_location_is_reported(tmp_path: Path) -> None:
    (tmp_path / "part.inc").write_text("GRID,9,,5.,5.,5.\nCTETRA,12,2,1,2,3,9\nPSOLID,2,7\n")
    p = _deck(tmp_path, PLATE + "INCLUDE 'part.inc'\n")
    with pytest.raises(NastranImportError, match=r"part.inc:2: unsupported card CTETRA 12"):
        import_bdf(p)


def test_mm_t_s_and_m_kg_s_decks_give_the_same_si_body(tmp_path: Path) -> None:
    si = _deck(tmp_path, PLATE + "CONM2,20,3,,2.0\n", name="si.bdf")
    mm = _deck(tmp_path, """\
        GRID,1,,0.,0.,0.
        GRID,2,,1000.,0.,0.
        GRID,3,,1000.,1000.,0.
        GRID,4,,0.,1000.,0.
        CQUAD4,10,1,1,2,3,4
        PSHELL,1,7,10.,7,,7
        MAT1,7,2.1e5,,0.3,7.85e-9
        CONM2,20,3,,2.0e-3
        """, name="mm.bdf")
    a = import_bdf(si, units="m-kg-s")
    b = import_bdf(mm, units="mm-t-s")
    np.testing.assert_allclose(b.xyz, a.xyz, atol=1e-12)
    np.testing.assert_allclose(b.mass, a.mass, rtol=1e-12)
    np.testing.assert_allclose(a.mass, 7850 * 0.01 + 2.0, rtol=1e-12)
    np.testing.assert_allclose(b.K.toarray(), a.K.toarray(), rtol=1e-9,
                               atol=1e-9 * abs(a.K).max())


def test_wtmass_scales_all_mass(tmp_path: Path) -> None:
    base = PLATE + "CONM2,20,3,,2.0\n"
    a = import_bdf(_deck(tmp_path, base, name="a.bdf"))
    b = import_bdf(_deck(tmp_path, base + "PARAM,WTMASS,0.25\n", name="b.bdf"))
    np.testing.assert_allclose(b.M.toarray(), 0.25 * a.M.toarray(), rtol=1e-12)
    assert a.mass_mode == "lumped"
    c = import_bdf(_deck(tmp_path, base + "PARAM,COUPMASS,1\n", name="c.bdf"))
    assert c.mass_mode == "consistent"


def test_celas2_and_conm2_oscillator(tmp_path: Path) -> None:
    """A mass on a grounded spring: f = √(k/m) / 2π, the other dof of the grid SPC'd."""
    p = _deck(tmp_path, """\
        GRID,1,,0.,0.,0.,,12456
        CELAS2,5,4.0e5,1,3
        CONM2,6,1,,10.0
        """)
    f = natural_frequencies(import_bdf(p), n_modes=1)
    np.testing.assert_allclose(f[0], np.sqrt(4.0e5 / 10.0) / (2 * np.pi), rtol=1e-10)


def test_cbush_six_springs_in_a_rotated_frame(tmp_path: Path) -> None:
    """Grid 2 carries a mass m with isotropic inertia J on a CBUSH to the clamped grid 1 (same
    position), element axes = CORD2R 9 (rotated): six frequencies √(K_i/m), √(K_j/J)."""
    m, J = 3.0, 0.2
    k = np.array([1e5, 2e5, 3e5, 4e3, 5e3, 6e3])
    p = _deck(tmp_path, f"""\
        CORD2R,9,,0.,0.,0.,0.3,0.5,0.8,+
        +,1.,-0.2,0.1
        GRID,1,,0.2,0.1,0.,,123456
        GRID,2,,0.2,0.1,0.
        CBUSH,7,8,1,2,,,,9
        PBUSH,8,K,{k[0]},{k[1]},{k[2]},{k[3]},{k[4]},{k[5]}
        CONM2,3,2,,{m},,,,,+
        +,{J},0.,{J},0.,0.,{J}
        """)
    f = natural_frequencies(import_bdf(p), n_modes=6)
    want = np.sort(np.sqrt(k / np.array([m] * 3 + [J] * 3)) / (2 * np.pi))
    np.testing.assert_allclose(f, want, rtol=1e-9)


def test_conm2_offset_gives_rigid_mass_properties(tmp_path: Path) -> None:
    p = _deck(tmp_path, """\
        GRID,1,,1.,2.,3.
        CONM2,3,1,,5.0,0.1,-0.2,0.3,,+
        +,1.,0.1,2.,0.2,0.3,3.
        """)
    model = import_bdf(p)
    R = rigid_body_modes(model.xyz)
    Mr = R.T @ (model.M @ R)
    np.testing.assert_allclose(Mr[0, 0], 5.0)
    cog = np.array([Mr[1, 5], Mr[2, 3], Mr[0, 4]]) / 5.0  # first moments m r
    np.testing.assert_allclose(cog, [1.1, 1.8, 3.3], rtol=1e-12)
    Jc = np.array([[1.0, -0.1, -0.2], [-0.1, 2.0, -0.3], [-0.2, -0.3, 3.0]])
    r = cog
    Jo = Jc + 5.0 * (r @ r * np.eye(3) - np.outer(r, r))  # parallel axes to the origin
    np.testing.assert_allclose(Mr[3:, 3:], Jo, rtol=1e-12)


def test_rbe2_mass_keeps_six_rigid_modes_and_moves_rigidly(tmp_path: Path) -> None:
    p = _deck(tmp_path, PLATE + """\
        GRID,9,,0.5,0.5,0.4
        RBE2,30,3,123456,9
        CONM2,20,9,,2.0,,,,,+
        +,0.1,,0.1,,,0.1
        """)
    model = import_bdf(p)
    assert model.n_rigid_constraints == 6
    f = natural_frequencies(model, n_modes=8)
    assert np.all(f[:6] < 1e-2) and f[6] > 1.0
    i9, i3 = model.node_index(9), model.node_index(3)
    rows = model.T[6 * i9:6 * i9 + 6].toarray()
    cols = np.searchsorted(model.a_dofs, 6 * i3 + np.arange(6))
    r = model.xyz[i9] - model.xyz[i3]
    G = np.eye(6)
    G[:3, 3:] = -np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
    np.testing.assert_allclose(rows[:, cols], G, atol=1e-12)
    assert np.abs(np.delete(rows, cols, axis=1)).max() == 0


def test_rbe3_reference_follows_the_weighted_mean(tmp_path: Path) -> None:
    """A reference grid at the centroid of four independent grids (components 123, equal
    weights): its translation is the mean of theirs, its rotation the least-squares rotation
    of a symmetric cross, e.g. θ_z = Σ (x_i v_i - y_i u_i) / Σ r_i²."""
    p = _deck(tmp_path, PLATE + """\
        GRID,9,,0.5,0.5,0.
        RBE3,31,,9,123456,1.0,123,1,2,+
        +,3,4
        """)
    model = import_bdf(p)
    i9 = model.node_index(9)
    rows = model.T[6 * i9:6 * i9 + 6].toarray()
    for n in (1, 2, 3, 4):
        cols = np.searchsorted(model.a_dofs, 6 * model.node_index(n) + np.arange(3))
        np.testing.assert_allclose(rows[:3, cols], 0.25 * np.eye(3), atol=1e-12)
        x, y = model.xyz[model.node_index(n), :2] - 0.5
        np.testing.assert_allclose(rows[5, cols[:2]], np.array([-y, x]) / (4 * 0.5),
                                   atol=1e-12)


def test_constraint_conflicts_are_refused(tmp_path: Path) -> None:
    twice = _deck(tmp_path, PLATE + "RBE2,30,1,123,3\nRBE2,31,2,3,3\n", name="twice.bdf")
    with pytest.raises(NastranImportError, match=r"RBE2 31: dof 3 of GRID 3 is already "
                       r"dependent in RBE2 30"):
        import_bdf(twice)
    spc = _deck(tmp_path, PLATE + "RBE2,30,1,123,3\nSPC1,5,3,3\n", case="SPC = 5\n",
                name="spc.bdf")
    with pytest.raises(NastranImportError, match="both dependent and constrained"):
        import_bdf(spc)
    undefined = _deck(tmp_path, PLATE, case="SPC = 8\n", name="undef.bdf")
    with pytest.raises(NastranImportError, match="SPC set 8 is selected but not defined"):
        import_bdf(undefined)


def test_interface_and_gauges_are_validated(tmp_path: Path) -> None:
    p = _deck(tmp_path, PLATE + "GRID,9,,0.5,0.5,0.4\nRBE2,30,3,123456,9\n")
    model = import_bdf(p)
    assert interface_nodes(model, [1, 3]).tolist() == [0, 2]
    with pytest.raises(NastranImportError, match=r"interface GRID 9: components \[1, 2"):
        interface_nodes(model, [9])
    with pytest.raises(NastranImportError, match="no GRID 99"):
        interface_nodes(model, [99])
    for bad, why in ((StrainGauge("g", 11, "Z1", 0.0), "element 11 is not"),
                     (StrainGauge("g", 10, "Z3", 0.0), "surface 'Z3'"),
                     (StrainGauge("g", 10, "Z1"), "exactly one of"),
                     (StrainGauge("g", 10, "Z1", direction=(0.0, 0.0, 1.0)), "normal")):
        with pytest.raises(NastranImportError, match=why):
            gauge_operators(model, [bad])


def test_gauge_reads_membrane_plus_bending_strain(tmp_path: Path) -> None:
    """Uniform stretch ε_x = 1e-3 plus bending κ_x = 0.2/m (w = -x²/10, θ_y = -w_,x = x/5):
    a gauge along x reads ε_x + z κ_x at z = Z1 = -t/2 and Z2 = +t/2, one along y reads 0."""
    model = import_bdf(_deck(tmp_path, PLATE))
    x = model.xyz[:, 0]
    u = np.zeros((model.n_nodes, 6))
    u[:, 0] = 1e-3 * x
    u[:, 2] = -0.1 * x**2
    u[:, 4] = 0.2 * x
    S, D = gauge_operators(model, [StrainGauge("z1", 10, "Z1", direction=(1.0, 0.0, 0.0)),
                                   StrainGauge("z2", 10, "Z2", angle_deg=None,
                                               direction=(2.0, 0.0, 0.0)),
                                   StrainGauge("y", 10, "Z2", direction=(0.0, 1.0, 0.0))])
    eps = np.einsum("gk,gk->g", S, u.ravel()[D])
    np.testing.assert_allclose(eps, [1e-3 - 0.005 * 0.2, 1e-3 + 0.005 * 0.2, 0.0],
                               atol=1e-15)


def test_flex_body_of_an_imported_plate(tmp_path: Path) -> None:
    """Craig-Bampton reduction of the plate_py deck at two corner grids: six rigid modes,
    the mass of the deck, and elastic frequencies bounding the full model's from above
    (Rayleigh-Ritz) within 0.1 %."""
    model = import_bdf(lab_deck("plate_py/plate_py.dat"))
    full = natural_frequencies(model, n_modes=10)[6:]
    fb = nastran_flex_body(model, {"corner_a": 1, "corner_b": 231}, CBOptions(n_modes=40),
                           gauges=[StrainGauge("g", 6, "Z1", angle_deg=0.0)])
    assert fb.n_rigid == 6 and fb.point_names == ("corner_a", "corner_b")
    np.testing.assert_allclose(fb.mass, model.mass, rtol=1e-12)
    cb = fb.frequencies_hz[6:10]
    assert np.all(cb >= full * (1 - 1e-9)) and np.all(cb / full - 1 < 1e-3)
    assert fb.gauge_strain_modes.shape == (1, fb.n_modes)
    assert np.abs(fb.gauge_strain_modes[0, :6]).max() < 1e-9 * np.abs(
        fb.gauge_strain_modes[0]).max()  # rigid-body modes do not strain the gauge


def test_export_of_the_beam_body_round_trips(tmp_path: Path) -> None:
    """import(export(body)) reproduces the generated body's K and M and therefore its modes;
    the Craig-Bampton body reduced from the re-imported deck at the exported attachment GRIDs
    has the frequencies of the project's own reduction of the generated body."""
    from coach_rig_ros.structure.bodyinwhite import build_body, load_body_config
    from coach_rig_ros.structure.craig_bampton import flex_body
    from coach_rig_ros.structure.modeshapes import free_modes
    from coach_rig_ros.structure.nastran import export_body_bdf

    body = build_body(load_body_config(element_length=1.0))
    deck = export_body_bdf(body, tmp_path / "body.bdf")
    model = import_bdf(deck)
    assert model.mass_mode == "consistent" and not model.auto_spc
    assert abs(model.K - body.K).max() <= 1e-12 * abs(body.K).max()
    assert abs(model.M - body.M).max() <= 1e-12 * abs(body.M).max()
    ours = natural_frequencies(model, n_modes=16)
    ref = free_modes(body.K, body.M, 16).frequencies_hz
    np.testing.assert_allclose(ours[6:], ref[6:], rtol=1e-9)
    grids = {}
    for line in deck.read_text().splitlines():
        if line.startswith("$ attachment "):
            _, _, name, _, gid = line.split()
            grids[name] = int(gid)
    assert list(grids) == list(body.point_names)
    opts = CBOptions(n_modes=30)
    fb = nastran_flex_body(model, grids, opts)
    ref_fb = flex_body(body, opts, use_cache=False)
    np.testing.assert_allclose(fb.frequencies_hz[6:40], ref_fb.frequencies_hz[6:40], rtol=1e-7)
    np.testing.assert_allclose(fb.mass, ref_fb.mass, rtol=1e-12)


def test_card_pynastran_does_not_know_is_refused_with_its_line(tmp_path: Path) -> None:
    p = _deck(tmp_path, "GRID,1,,0.,0.,0.\nFOOBAR,17,2,3\n")
    with pytest.raises(NastranImportError, match=rf"{p}:5: unsupported card FOOBAR 17"):
        import_bdf(p)


def test_zero_length_rod_is_refused(tmp_path: Path) -> None:
    p = _deck(tmp_path, "GRID,1,,0.,0.,0.\nGRID,2,,0.,0.,0.\nCROD,4,5,1,2\nPROD,5,7,1e-3\n"
              "MAT1,7,2.1e11,,0.3,7850.\n")
    with pytest.raises(NastranImportError, match="CROD 4: zero length"):
        import_bdf(p)


BAR_LINE = """\
GRID,1,,0.,0.,0.,,123456
GRID,2,,1.,0.,0.
GRID,3,,2.,0.,0.
MAT1,7,2.1e11,8.0e10,,7850.
PARAM,COUPMASS,1
"""


def test_prismatic_pbeam_equals_pbar_and_conrod_equals_crod(tmp_path: Path) -> None:
    """The same section on PBAR (A I1 I2 J NSM … K1 K2) and on a two-station PBEAM
    (A I1 I2 I12 J NSM … K1 K2) gives the same stiffness and, but for the polar inertia, the
    same mass; CONROD and CROD + PROD give the same matrices."""
    bar = _deck(tmp_path, BAR_LINE + """\
        CBAR,1,1,1,2,0.,1.,0.
        CBAR,2,1,2,3,0.,1.,0.
        PBAR,1,7,2e-3,3e-6,1e-6,4e-6,0.5,,+
        +,,,,,,,,,+
        +,0.8,0.7
        """, name="bar.bdf")
    beam = _deck(tmp_path, BAR_LINE + """\
        CBEAM,1,1,1,2,0.,1.,0.
        CBEAM,2,1,2,3,0.,1.,0.
        PBEAM,1,7,2e-3,3e-6,1e-6,,4e-6,0.5,+
        +,,,,,,,,,+
        +,YES,1.0,2e-3,3e-6,1e-6,,4e-6,0.5,+
        +,,,,,,,,,+
        +,0.8,0.7
        """, name="beam.bdf")
    a, b = import_bdf(bar), import_bdf(beam)
    assert a.mass_mode == b.mass_mode == "consistent"
    np.testing.assert_allclose(a.beams.Asz, 0.7 * 2e-3)
    np.testing.assert_allclose(b.K.toarray(), a.K.toarray(), rtol=0, atol=1e-12 * abs(a.K).max())
    # coupled mass: CBEAM carries the polar inertia ρ (I1 + I2) L / 6 [[2, 1], [1, 2]] on the
    # twist (θ_x here), Nastran's CBAR does not (pt145's F06)
    jp = 7850.0 * (3e-6 + 1e-6) * 1.0 / 6.0
    want = np.zeros((18, 18))
    for e in (0, 1):
        i, j = 6 * e + 3, 6 * e + 9
        want[np.ix_([i, j], [i, j])] += jp * np.array([[2.0, 1.0], [1.0, 2.0]])
    np.testing.assert_allclose((b.M - a.M).toarray(), want, rtol=0,
                               atol=1e-12 * abs(a.M).max())
    rod = import_bdf(_deck(tmp_path, BAR_LINE + "CROD,1,5,1,2\nCROD,2,5,2,3\n"
                           "PROD,5,7,2e-3,4e-6\n", name="rod.bdf"))
    con = import_bdf(_deck(tmp_path, BAR_LINE + "CONROD,1,1,2,7,2e-3,4e-6\n"
                           "CONROD,2,2,3,7,2e-3,4e-6\n", name="conrod.bdf"))
    np.testing.assert_allclose(con.K.toarray(), rod.K.toarray(), atol=1e-12 * abs(rod.K).max())
    np.testing.assert_allclose(con.M.toarray(), rod.M.toarray(), atol=1e-12 * abs(rod.M).max())
    # a line of rods has axial and torsion stiffness only: the transverse translations and
    # bending rotations of the free grids are singular and removed (like Nastran's AUTOSPC)
    assert sorted(rod.auto_spc) == [(g, c) for g in (2, 3) for c in (2, 3, 5, 6)]


def test_spring_on_a_component_of_a_rotated_displacement_frame(tmp_path: Path) -> None:
    """CELAS2 on component 1 of a grid whose CD frame is rotated 30° about z, mass free in
    the plane: one mode √(k/m) along the frame's x, one zero mode along its y; the grid's
    position is given in a shifted, rotated CP frame."""
    c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
    p = _deck(tmp_path, f"""\
        CORD2R,4,,1.,2.,3.,1.,2.,4.,+
        +,{1 + c},{2 + s},3.
        GRID,1,4,0.5,0.,0.,4,3456
        CELAS2,5,4.0e5,1,1
        CONM2,6,1,,10.0
        """)
    model = import_bdf(p)
    np.testing.assert_allclose(model.xyz[0], [1 + 0.5 * c, 2 + 0.5 * s, 3.0], atol=1e-12)
    np.testing.assert_allclose(model.K[:2, :2].toarray(), 4.0e5 * np.outer([c, s], [c, s]),
                               atol=1e-6)
    f = natural_frequencies(model, n_modes=2)
    np.testing.assert_allclose(f, [0.0, np.sqrt(4.0e5 / 10.0) / (2 * np.pi)], atol=1e-6)


def test_cylindrical_cd_is_accepted_until_a_component_is_referenced(tmp_path: Path) -> None:
    cyl = "CORD2C,3,,0.,0.,0.,0.,0.,1.,+\n+,1.,0.,0.\n"
    plate = PLATE.replace("GRID,3,,1.,1.,0.", "GRID,3,,1.,1.,0.,3")
    ok = import_bdf(_deck(tmp_path, cyl + plate + "PARAM,K6ROT,100.\n", name="ok.bdf"))
    assert ok.ignored["PARAM,K6ROT"] == 1 and "CORD2C" not in ok.ignored
    bad = _deck(tmp_path, cyl + plate + "SPC1,4,3,3\n", case="SPC = 4\n", name="bad.bdf")
    with pytest.raises(NastranImportError, match=r"SPC1 4: refers to components of GRID 3, "
                       r"whose CD=3 is CORD2C"):
        import_bdf(bad)


def test_body_yaml_names_interface_and_gauges(tmp_path: Path) -> None:
    from coach_rig_ros.config import ConfigError
    from coach_rig_ros.structure.nastran import load_nastran_body

    _deck(tmp_path, PLATE, name="plate.bdf")
    good = tmp_path / "body.yaml"
    good.write_text("deck: plate.bdf\ninterface: {corner: 1}\n"
                    "gauges: {g1: {element: 10, surface: Z2, angle_deg: 30.0}}\n")
    model, cfg = load_nastran_body(good)
    assert cfg.interface == {"corner": 1} and cfg.strain_gauges()[0].angle_deg == 30.0
    assert model.shell_ids[4].tolist() == [10]
    bad = tmp_path / "bad.yaml"
    bad.write_text("deck: plate.bdf\ngauges: {g1: {element: 10, surface: Z2}}\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: gauges.g1 give exactly one of"):
        load_nastran_body(bad)
    wrong = tmp_path / "wrong.yaml"
    wrong.write_text("deck: plate.bdf\ngauges: {g1: {element: 99, surface: Z1, "
                     "angle_deg: 0.0}}\n")
    with pytest.raises(NastranImportError, match="element 99 is not a CQUAD4/CTRIA3"):
        load_nastran_body(wrong)
