"""Craig-Bampton reduction, Adams orthonormalisation, FlexBody outputs and the disk cache."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from coach_rig_ros.structure.beam import BeamSet, assemble_beams, strain_operator
from coach_rig_ros.structure.bodyinwhite import BodyModel, build_body, load_body_config
from coach_rig_ros.structure.craig_bampton import (
    CBOptions,
    CBReduction,
    CraigBamptonError,
    build_flex_body,
    reduce,
)
from coach_rig_ros.structure.modeshapes import free_modes
from coach_rig_ros.structure.sections import Material, RectTube

CUTOFF = 50.0  # [Hz] (at 30-40 Hz the worst mode under 0.67 x cut-off is 1.1 % off)


@pytest.fixture(scope="module")
def body() -> BodyModel:
    return build_body(load_body_config(element_length=1.0))


@pytest.fixture(scope="module")
def reduction(body: BodyModel) -> CBReduction:
    boundary = (6 * body.point_nodes[:, None] + np.arange(6)).ravel()
    return reduce(body.K, body.M, boundary, body.xyz, CBOptions(cutoff_hz=CUTOFF))


def test_cb_frequencies_converge_to_full_fe_below_two_thirds_of_cutoff(
        body: BodyModel, reduction: CBReduction) -> None:
    full = free_modes(body.K, body.M, 60).frequencies_hz
    assert reduction.fixed_hz.max() <= CUTOFF
    assert reduction.fixed_hz.size > 20
    sel = (full > 0.1) & (full < 0.67 * CUTOFF)
    assert sel.sum() >= 10
    cb = reduction.frequencies_hz[:full.size]
    rel = (cb[sel] - full[sel]) / full[sel]
    assert np.all(rel > -1e-6)  # Rayleigh-Ritz: CB frequencies are upper bounds
    assert rel.max() < 0.01


def test_orthonormalised_basis_is_mass_orthonormal_and_stiffness_diagonal(
        reduction: CBReduction) -> None:
    N = reduction.N
    np.testing.assert_allclose(N.T @ reduction.M_cb @ N, np.eye(N.shape[1]), rtol=0, atol=1e-8)
    KN = N.T @ reduction.K_cb @ N
    w2 = (2 * np.pi * reduction.frequencies_hz) ** 2
    scale = w2.max()
    np.testing.assert_allclose(KN[6:, 6:], np.diag(w2[6:]), rtol=0, atol=1e-8 * scale)
    assert reduction.n_rigid == 6
    assert np.all(reduction.frequencies_hz[:6] == 0)
    assert reduction.frequencies_hz[6] > 3.0
    assert np.all(np.diff(reduction.frequencies_hz[6:]) >= 0)


def test_physical_modes_match_full_fe_mode_shapes(body: BodyModel,
                                                  reduction: CBReduction) -> None:
    phi = reduction.basis_rows(np.arange(body.n_dof))
    full = free_modes(body.K, body.M, 12)
    M = body.M
    for j in (6, 7, 8):  # well-separated modes (closer pairs may rotate into each other)
        a, b = phi[:, j], full.shapes[:, j]
        mac = (a @ (M @ b)) ** 2 / ((a @ (M @ a)) * (b @ (M @ b)))
        assert mac > 0.995, (j, mac)
    # rigid-body modes are exact rigid motions: zero strain energy
    assert np.abs(phi[:, :6].T @ (body.K @ phi[:, :6])).max() < 1e-6


def test_free_free_beam_reduced_at_its_ends_matches_analytic() -> None:
    mat, tube, L, n = Material(), RectTube(0.05, 0.08, 0.003), 4.0, 40
    xyz = np.linspace(0, L, n + 1)[:, None] * [1.0, 0.0, 0.0]
    one = np.ones(n)
    b = BeamSet(np.c_[np.arange(n), np.arange(1, n + 1)], np.tile([0, 0, 1.0], (n, 1)),
                mat.E * one, mat.G * one, mat.rho * one, tube.area * one, tube.Iy * one,
                tube.Iz * one, tube.J * one, tube.shear_area_y * one, tube.shear_area_z * one,
                0 * one)
    K, M = assemble_beams(xyz, b, shear=False)
    boundary = np.r_[np.arange(6), 6 * n + np.arange(6)]
    red = reduce(K, M, boundary, xyz, CBOptions(n_modes=12))
    f = red.frequencies_hz
    mpl = mat.rho * tube.area
    for bl in (4.7300407449, 7.8532046241):
        for inertia in (tube.Iy, tube.Iz):
            ref = bl**2 / (2 * np.pi * L**2) * np.sqrt(mat.E * inertia / mpl)
            assert abs(f[np.argmin(np.abs(f - ref))] - ref) / ref < 1e-2
    assert red.n_rigid == 6


def test_wrong_rigid_body_count_is_an_error() -> None:
    mat, tube = Material(), RectTube(0.05, 0.05, 0.003)
    xyz = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]])
    one = np.ones(2)
    b = BeamSet(np.array([[0, 1], [1, 2]]), np.tile([0, 0, 1.0], (2, 1)), mat.E * one,
                mat.G * one, mat.rho * one, tube.area * one, tube.Iy * one, tube.Iz * one,
                tube.J * one, tube.shear_area_y * one, tube.shear_area_z * one, 0 * one)
    K, M = assemble_beams(xyz, b)
    K = K + sp.diags(np.r_[np.full(6, 1e9), np.zeros(12)])  # grounded node: no rigid modes
    with pytest.raises(CraigBamptonError, match="0 rigid-body modes"):
        reduce(K, M, np.arange(12, 18), xyz, CBOptions(n_modes=4))
    red = reduce(K, M, np.arange(12, 18), xyz, CBOptions(n_modes=4, expected_rigid=0))
    assert red.n_rigid == 0


@pytest.fixture(scope="module")
def flex_and_dir(body: BodyModel, tmp_path_factory: pytest.TempPathFactory) -> tuple:
    cache = tmp_path_factory.mktemp("cb-cache")
    sensors = {"ACDOHZ": (6.1, 1.2, 3.3), "ACBNVZ": (8.9, -1.2, 0.8)}
    fb = build_flex_body(body, CBOptions(n_modes=30), sensors, cache_dir=cache)
    return fb, cache, sensors


def test_flex_body_outputs(body: BodyModel, flex_and_dir: tuple) -> None:
    fb, _, sensors = flex_and_dir
    flex = fb.flex
    assert not fb.cache_hit
    assert flex.n_interface == 33
    assert flex.point_names[:33] == body.point_names
    assert flex.point_names[33:] == tuple(sensors)
    assert flex.n_modes == 6 * 33 + 30
    assert flex.point_modes.shape == (35, 6, flex.n_modes)
    assert flex.gauge_strain_modes.shape == (4, flex.n_modes)
    assert fb.point_snap_m[:33].max() == 0
    assert 0 < fb.point_snap_m[33:].max() < 0.5
    m = body.mass
    assert flex.mass == pytest.approx(m)
    # rigid translations: every point moves 1/sqrt(m) per unit q, gravity modes sqrt(m)
    for d in range(3):
        np.testing.assert_allclose(flex.point_modes[:, d, d], 1 / np.sqrt(m), rtol=1e-9)
    np.testing.assert_allclose(flex.gravity_modes[:, :3], np.sqrt(m) * np.eye(3), rtol=1e-9,
                               atol=1e-9 * np.sqrt(m))
    # flexible modes are mass-orthogonal to rigid translation: no gravity load on them
    assert np.abs(flex.gravity_modes[:, 6:]).max() < 1e-6 * np.sqrt(m)
    # rigid-body modes do not strain the gauges
    assert np.abs(flex.gauge_strain_modes[:, :6]).max() < 1e-9
    assert np.abs(flex.gauge_strain_modes[:, 6:]).max() > 1e-7


def test_gauge_strain_modes_match_direct_recovery(body: BodyModel, flex_and_dir: tuple) -> None:
    fb, _, _ = flex_and_dir
    boundary = (6 * body.point_nodes[:, None] + np.arange(6)).ravel()
    red = reduce(body.K, body.M, boundary, body.xyz, CBOptions(n_modes=30))
    g = body.gauges[0]
    S = strain_operator(body.xyz, body.beams, np.array([g.element]), np.array([g.xi]),
                        np.array([g.fibre_yz]))
    conn = body.beams.conn[g.element]
    dofs = np.r_[6 * conn[0] + np.arange(6), 6 * conn[1] + np.arange(6)]
    direct = S @ red.basis_rows(dofs)
    flex = fb.flex
    # modes are defined up to sign: compare magnitudes of well-separated flexible modes
    np.testing.assert_allclose(np.abs(direct[0, 6:12]), np.abs(flex.gauge_strain_modes[0, 6:12]),
                               rtol=1e-6)


def test_cache_hit_and_corrupt_cache_rebuild(body: BodyModel, flex_and_dir: tuple) -> None:
    fb, cache, sensors = flex_and_dir
    assert fb.cache_file is not None
    assert fb.cache_file.exists()
    assert not list(Path(cache).glob("*.tmp"))
    hit = build_flex_body(body, CBOptions(n_modes=30), sensors, cache_dir=cache)
    assert hit.cache_hit
    np.testing.assert_array_equal(hit.flex.point_modes, fb.flex.point_modes)
    np.testing.assert_array_equal(hit.flex.frequencies_hz, fb.flex.frequencies_hz)
    assert hit.flex.point_names == fb.flex.point_names
    assert hit.flex.config_hash == fb.flex.config_hash
    # corrupt the file: it is detected and rebuilt
    raw = fb.cache_file.read_bytes()
    fb.cache_file.write_bytes(raw[: len(raw) // 2])
    rebuilt = build_flex_body(body, CBOptions(n_modes=30), sensors, cache_dir=cache)
    assert not rebuilt.cache_hit
    np.testing.assert_allclose(rebuilt.flex.frequencies_hz, fb.flex.frequencies_hz, rtol=1e-10)
    assert build_flex_body(body, CBOptions(n_modes=30), sensors, cache_dir=cache).cache_hit
    # flipped bytes inside an array (valid zip) fail the content checksum
    raw = bytearray(fb.cache_file.read_bytes())
    i = raw.find(b"frequencies_hz")
    raw[i + 200] ^= 0xFF
    fb.cache_file.write_bytes(bytes(raw))
    assert not build_flex_body(body, CBOptions(n_modes=30), sensors, cache_dir=cache).cache_hit


def test_cache_key_depends_on_inputs(body: BodyModel, flex_and_dir: tuple) -> None:
    fb, cache, _ = flex_and_dir
    other = build_flex_body(body, CBOptions(n_modes=30), {"ACDOHZ": (6.1, 1.2, 3.0)},
                            cache_dir=cache)
    assert not other.cache_hit
    assert other.flex.config_hash != fb.flex.config_hash
    assert other.cache_file != fb.cache_file


def test_sensor_name_clash_is_rejected(body: BodyModel, tmp_path: Path) -> None:
    with pytest.raises(CraigBamptonError, match="FS_L_damper"):
        build_flex_body(body, CBOptions(n_modes=5), {"FS_L_damper": (0, 0, 1)},
                        cache_dir=tmp_path)


def test_truncated_flex_body_keeps_rigid_and_low_modes(flex_and_dir: tuple) -> None:
    flex = flex_and_dir[0].flex
    low = flex.truncated(50.0)
    assert low.n_rigid == 6
    assert low.frequencies_hz.max() <= 50.0
    assert low.n_modes == int(np.sum(flex.frequencies_hz <= 50.0))
    np.testing.assert_array_equal(low.point_modes, flex.point_modes[:, :, :low.n_modes])
    with pytest.raises(ValueError, match="rigid-body modes must be kept"):
        flex.select_modes([3, 4, 5, 6])


def test_default_cache_dir_honours_environment(monkeypatch: pytest.MonkeyPatch,
                                               tmp_path: Path) -> None:
    from coach_rig_ros.structure.craig_bampton import default_cache_dir

    monkeypatch.setenv("COACH_RIG_CACHE", str(tmp_path / "c"))
    assert default_cache_dir() == tmp_path / "c"
    monkeypatch.delenv("COACH_RIG_CACHE")
    assert default_cache_dir() == Path.home() / ".cache" / "coach_rig_ros"


def test_code_fingerprint_hashes_every_module_of_the_package(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The cache key's code fingerprint covers each module of the craig_bampton package (a
    module added without being listed would let stale reductions match) and refuses a missing
    source file instead of skipping it."""
    from coach_rig_ros.structure.craig_bampton import cache

    package = Path(cache.__file__).resolve().parent
    modules = {f"craig_bampton/{f.name}" for f in package.glob("*.py") if f.name != "__init__.py"}
    assert modules <= set(cache._FINGERPRINT_FILES)
    for name in cache._FINGERPRINT_FILES:
        assert (package.parent / name).is_file(), name
    fingerprint = cache._code_fingerprint.__wrapped__
    assert fingerprint() == cache._code_fingerprint()
    monkeypatch.setattr(cache, "_FINGERPRINT_FILES",
                        (*cache._FINGERPRINT_FILES, "craig_bampton/missing.py"))
    with pytest.raises(CraigBamptonError, match=r"missing\.py"):
        fingerprint()
