"""Mode ladder: an n-mode Craig-Bampton body cut from an N-mode reduction equals the direct one.

Oracle: the direct n-mode reduction (its own LU + Lanczos). Fixed-interface modes are defined
up to sign, the orthonormalised modes likewise (and up to rotation inside a cluster), so shapes
are compared per mode after aligning signs, and responses through a sign- and rotation-invariant
quantity: the receptance of the points, ``H(ω) = Σ_j φ_j φ_jᵀ / (ω_j² - ω² + 2iζ ω_j ω)``.
"""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.structure.bodyinwhite import BodyModel, build_body, load_body_config
from coach_rig_ros.structure.craig_bampton import (
    CBOptions,
    CBReduction,
    CraigBamptonError,
    FlexBuild,
    build_flex_body,
    reduce,
    separated_cut,
    truncate,
)

# patched where the names are looked up at call time: fixed_interface_modes in .reduction,
# LADDER_GAP in .ladder (the package only re-exports them)
from coach_rig_ros.structure.craig_bampton import ladder as cb_ladder
from coach_rig_ros.structure.craig_bampton import reduction as cb_reduction
from coach_rig_ros.structure.flexbody import FlexBody

N_BIG = 60
SENSORS = {"ACDOHZ": (6.1, 1.2, 3.3), "ACBNVZ": (8.9, -1.2, 0.8)}


@pytest.fixture(scope="module")
def body() -> BodyModel:
    return build_body(load_body_config(element_length=1.0))


@pytest.fixture(scope="module")
def boundary(body: BodyModel) -> np.ndarray:
    return (6 * body.point_nodes[:, None] + np.arange(6)).ravel()


@pytest.fixture(scope="module")
def big(body: BodyModel, boundary: np.ndarray) -> CBReduction:
    return reduce(body.K, body.M, boundary, body.xyz, CBOptions(n_modes=N_BIG))


@pytest.fixture(scope="module")
def direct30(body: BodyModel) -> FlexBuild:
    return build_flex_body(body, CBOptions(n_modes=30), SENSORS, use_cache=False)


def _aligned(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a`` (..., n_q) with each mode's sign flipped to match ``b``."""
    dots = np.einsum("pq,pq->q", a.reshape(-1, a.shape[-1]), b.reshape(-1, b.shape[-1]))
    return a * np.where(dots < 0, -1.0, 1.0)


def _receptance(flex: FlexBody, zeta: float = 0.02) -> np.ndarray:
    """Point receptance at 5, 20 and 45 Hz over the flexible modes (n_points*6)²."""
    phi = flex.point_modes[:, :, flex.n_rigid:].reshape(-1, flex.n_modes - flex.n_rigid)
    wj = 2 * np.pi * flex.frequencies_hz[flex.n_rigid:]
    out = []
    for f in (5.0, 20.0, 45.0):
        w = 2 * np.pi * f
        out.append((phi / (wj**2 - w**2 + 2j * zeta * wj * w)) @ phi.T)
    return np.array(out)


def _assert_same_body(cut: FlexBody, direct: FlexBody) -> None:
    np.testing.assert_array_equal(cut.frequencies_hz[:cut.n_rigid], 0.0)
    assert cut.n_rigid == direct.n_rigid == 6
    assert cut.n_modes == direct.n_modes
    f, g = cut.frequencies_hz[6:], direct.frequencies_hz[6:]
    assert np.abs(f / g - 1).max() < 1e-9
    # shapes: per mode, up to sign, relative to the mode's largest entry; the rigid-body modes
    # are the clean rigid basis in both, so equal without sign freedom
    for a, b in ((cut.point_modes, direct.point_modes),
                 (cut.gauge_strain_modes[:, 6:], direct.gauge_strain_modes[:, 6:]),
                 (cut.gravity_modes[:, :6], direct.gravity_modes[:, :6])):
        scale = np.abs(b).reshape(-1, b.shape[-1]).max(axis=0)
        err = np.abs(_aligned(a, b) - b).reshape(-1, b.shape[-1]).max(axis=0)
        assert np.all(err <= 1e-7 * scale + 1e-14), err / scale
    np.testing.assert_allclose(cut.point_modes[:, :, :6], direct.point_modes[:, :, :6],
                               rtol=0, atol=1e-12 * np.abs(direct.point_modes[:, :, :6]).max())
    # flexible modes carry no net gravity load in either (mass-orthogonal to translation)
    scale = np.abs(direct.gravity_modes[:, :6]).max()
    assert np.abs(cut.gravity_modes[:, 6:]).max() < 1e-6 * scale
    Hc, Hd = _receptance(cut), _receptance(direct)
    assert np.abs(Hc - Hd).max() < 1e-8 * np.abs(Hd).max()


@pytest.mark.parametrize("n", [20, 45])
def test_truncated_reduction_equals_direct(body: BodyModel, boundary: np.ndarray,
                                           big: CBReduction, n: int) -> None:
    opts = CBOptions(n_modes=n)
    cut = truncate(big, n, body.xyz, opts)
    direct = reduce(body.K, body.M, boundary, body.xyz, opts)
    k = boundary.size + n
    # exact sub-blocks (the derivation): the same matrices up to the sign of each φ_j
    np.testing.assert_array_equal(cut.K_cb, big.K_cb[:k, :k])
    np.testing.assert_allclose(np.abs(cut.K_cb), np.abs(direct.K_cb), rtol=1e-9,
                               atol=1e-12 * np.abs(direct.K_cb).max())
    np.testing.assert_allclose(np.abs(cut.M_cb), np.abs(direct.M_cb), rtol=1e-7,
                               atol=1e-11 * np.abs(direct.M_cb).max())
    np.testing.assert_allclose(cut.fixed_hz, direct.fixed_hz, rtol=1e-12)
    assert cut.Phi.shape == direct.Phi.shape
    np.testing.assert_allclose(np.abs(cut.Phi), np.abs(direct.Phi), rtol=0,
                               atol=1e-8 * np.abs(direct.Phi).max())
    assert (cut.n_rigid, cut.n_dropped) == (direct.n_rigid, direct.n_dropped)
    assert np.abs(cut.frequencies_hz[6:] / direct.frequencies_hz[6:] - 1).max() < 1e-9
    # the orthonormalised basis spans the same space: its M-orthogonal projector is equal
    rows = np.arange(0, body.n_dof, 5)
    Pc = cut.basis_rows(rows) @ cut.basis_rows(rows).T
    Pd = direct.basis_rows(rows) @ direct.basis_rows(rows).T
    assert np.abs(Pc - Pd).max() < 1e-9 * np.abs(Pd).max()


def test_truncate_to_all_modes_is_the_reduction(body: BodyModel, big: CBReduction) -> None:
    same = truncate(big, N_BIG, body.xyz, CBOptions(n_modes=N_BIG))
    np.testing.assert_array_equal(same.frequencies_hz, big.frequencies_hz)
    np.testing.assert_array_equal(same.N, big.N)
    with pytest.raises(CraigBamptonError, match="cannot truncate"):
        truncate(big, N_BIG + 1, body.xyz, CBOptions())


def test_separated_cut() -> None:
    f = np.array([1.0, 2.0, 2.0 + 1e-9, 3.0])
    assert separated_cut(f, 1) and separated_cut(f, 3) and separated_cut(f, 4)
    assert separated_cut(f, 0)
    assert not separated_cut(f, 2)          # splits the pair at 2 Hz
    assert not separated_cut(f, 5)          # not enough modes
    assert separated_cut(f, 2, gap=1e-12)


def _no_eigen_solution(monkeypatch: pytest.MonkeyPatch) -> None:
    def boom(*_a: object, **_k: object) -> None:
        raise AssertionError("a new fixed-interface eigen-solution was computed")
    monkeypatch.setattr(cb_reduction, "fixed_interface_modes", boom)


def test_flex_body_cut_from_cached_reduction_equals_direct(
        body: BodyModel, direct30: FlexBuild, tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    top = build_flex_body(body, CBOptions(n_modes=N_BIG), SENSORS, cache_dir=tmp_path)
    assert top.solved and top.truncated_from is None and not top.cache_hit
    ladders = list(tmp_path.glob("cbladder-*.npz"))
    assert len(ladders) == 1
    _no_eigen_solution(monkeypatch)
    cut = build_flex_body(body, CBOptions(n_modes=30), SENSORS, cache_dir=tmp_path)
    assert (cut.solved, cut.cache_hit, cut.truncated_from) == (False, False, N_BIG)
    assert cut.cache_file == ladders[0]
    assert cut.n_fixed_modes == 30
    np.testing.assert_allclose(cut.fixed_interface_hz, direct30.fixed_interface_hz, rtol=1e-12)
    _assert_same_body(cut.flex, direct30.flex)
    # the cut body is not stored as the direct body's file; its key is the n-mode one
    assert cut.flex.config_hash == direct30.flex.config_hash
    assert len(list(tmp_path.glob("flexbody-*.npz"))) == 1
    # the full count out of the ladder is the direct body, stored as its own file again
    top.cache_file.unlink()
    again = build_flex_body(body, CBOptions(n_modes=N_BIG), SENSORS, cache_dir=tmp_path)
    assert (again.solved, again.cache_hit, again.truncated_from) == (False, False, None)
    np.testing.assert_array_equal(again.flex.frequencies_hz, top.flex.frequencies_hz)
    assert build_flex_body(body, CBOptions(n_modes=N_BIG), SENSORS, cache_dir=tmp_path).cache_hit


def test_reduce_modes_solves_the_largest_count_once(body: BodyModel, direct30: FlexBuild,
                                                    tmp_path: Path,
                                                    eigen_solutions: list[int]) -> None:
    calls = eigen_solutions
    builds: dict[int, FlexBuild] = {}

    def one(n: int) -> None:
        builds[n] = build_flex_body(body, CBOptions(n_modes=n), SENSORS, cache_dir=tmp_path,
                                    reduce_modes=N_BIG)

    threads = [threading.Thread(target=one, args=(n,)) for n in (30, 45, 20)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert calls == [N_BIG]                 # one eigen-solution, at the largest count
    assert sorted(b.solved for b in builds.values()) == [False, False, True]
    assert all(b.truncated_from == N_BIG for b in builds.values())
    _assert_same_body(builds[30].flex, direct30.flex)
    # a count above the ladder solves anew and replaces it
    more = build_flex_body(body, CBOptions(n_modes=N_BIG + 10), SENSORS, cache_dir=tmp_path)
    assert more.solved and more.truncated_from is None
    assert calls == [N_BIG, N_BIG + 10]
    assert build_flex_body(body, CBOptions(n_modes=N_BIG), SENSORS,
                           cache_dir=tmp_path).truncated_from == N_BIG + 10
    # without the cache nothing is read: a fresh eigen-solution at reduce_modes, then cut
    fresh = build_flex_body(body, CBOptions(n_modes=30), SENSORS, use_cache=False,
                            reduce_modes=N_BIG)
    assert fresh.solved and fresh.truncated_from == N_BIG and fresh.cache_file is None
    assert calls[-1] == N_BIG


def test_cut_off_counts_from_the_ladder(body: BodyModel, tmp_path: Path,
                                        monkeypatch: pytest.MonkeyPatch) -> None:
    top = build_flex_body(body, CBOptions(n_modes=N_BIG), SENSORS, cache_dir=tmp_path)
    f = top.fixed_interface_hz
    cutoff = 0.5 * (f[34] + f[35])
    direct = build_flex_body(body, CBOptions(cutoff_hz=cutoff), SENSORS, use_cache=False)
    assert direct.n_fixed_modes == 35
    with monkeypatch.context() as m:
        _no_eigen_solution(m)
        cut = build_flex_body(body, CBOptions(cutoff_hz=cutoff), SENSORS, cache_dir=tmp_path)
    assert cut.truncated_from == N_BIG and cut.n_fixed_modes == 35
    _assert_same_body(cut.flex, direct.flex)
    # above the ladder's highest mode the ladder cannot tell what is missing: solved anew
    above = build_flex_body(body, CBOptions(cutoff_hz=f[-1] * 1.01), SENSORS,
                            cache_dir=tmp_path)
    assert above.solved and above.truncated_from is None


def test_ladder_is_not_used_across_inputs_nor_when_corrupt_or_cut_in_a_cluster(
        body: BodyModel, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    build_flex_body(body, CBOptions(n_modes=40), SENSORS, cache_dir=tmp_path)
    (ladder,) = tmp_path.glob("cbladder-*.npz")
    other_points = build_flex_body(body, CBOptions(n_modes=30), {"ACDOHZ": (6.1, 1.2, 3.0)},
                                   cache_dir=tmp_path)
    assert other_points.solved
    other_option = build_flex_body(body, CBOptions(n_modes=30, sigma_hz=0.2), SENSORS,
                                   cache_dir=tmp_path)
    assert other_option.solved
    assert len(list(tmp_path.glob("cbladder-*.npz"))) == 3
    # a cut inside a cluster (here: every cut, by a huge gap) is solved directly
    monkeypatch.setattr(cb_ladder, "LADDER_GAP", 10.0)
    clustered = build_flex_body(body, CBOptions(n_modes=30), SENSORS, cache_dir=tmp_path)
    assert clustered.solved and clustered.truncated_from is None
    monkeypatch.setattr(cb_ladder, "LADDER_GAP", 1e-6)
    raw = bytearray(ladder.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    ladder.write_bytes(bytes(raw))
    rebuilt = build_flex_body(body, CBOptions(n_modes=20), SENSORS, cache_dir=tmp_path)
    assert rebuilt.solved and rebuilt.truncated_from is None
