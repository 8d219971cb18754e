"""3-D beam element verification against analytic Euler-Bernoulli / Timoshenko results."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from coach_rig_ros.structure.beam import (
    BeamError,
    BeamSet,
    assemble_beams,
    point_mass_matrix,
    rigid_body_modes,
    strain_operator,
)
from coach_rig_ros.structure.sections import Material, RectTube

MAT = Material()
TUBE = RectTube(0.05, 0.08, 0.003)
LENGTH = 2.0
# roots of the cantilever and free-free characteristic equations (beta_n L)
CANTILEVER = (1.8751040687, 4.6940911330, 7.8547574382)
FREE_FREE = (4.7300407449, 7.8532046241, 10.9956078380)


def _line(n: int, direction: np.ndarray | None = None, orient: np.ndarray | None = None,
          nsm: float = 0.0) -> tuple[np.ndarray, BeamSet]:
    d = np.array([1.0, 0.0, 0.0]) if direction is None else direction / np.linalg.norm(direction)
    xyz = np.linspace(0.0, LENGTH, n + 1)[:, None] * d
    one = np.ones(n)
    o = np.tile([0.0, 0.0, 1.0] if orient is None else orient, (n, 1))
    b = BeamSet(conn=np.c_[np.arange(n), np.arange(1, n + 1)], orient=o, E=MAT.E * one,
                G=MAT.G * one, rho=MAT.rho * one, A=TUBE.area * one, Iy=TUBE.Iy * one,
                Iz=TUBE.Iz * one, J=TUBE.J * one, Asy=TUBE.shear_area_y * one,
                Asz=TUBE.shear_area_z * one, nsm=nsm * one)
    return xyz, b


def _bending_hz(beta_l: float, inertia: float, mpl: float) -> float:
    return beta_l**2 / (2 * np.pi * LENGTH**2) * np.sqrt(MAT.E * inertia / mpl)


def _eig_hz(K: np.ndarray, M: np.ndarray) -> np.ndarray:
    w2 = sla.eigh(K, M, eigvals_only=True)
    return np.sqrt(np.clip(w2, 0, None)) / (2 * np.pi)


def _cantilever_hz(n: int, **kw: object) -> np.ndarray:
    xyz, b = _line(n, **kw)  # type: ignore[arg-type]
    K, M = assemble_beams(xyz, b, shear=False)
    free = np.arange(6, 6 * (n + 1))
    return _eig_hz(K[free][:, free].toarray(), M[free][:, free].toarray())


def _closest(f: np.ndarray, target: float) -> float:
    return float(f[np.argmin(np.abs(f - target))])


@pytest.mark.parametrize("inertia", [TUBE.Iy, TUBE.Iz])
def test_cantilever_bending_frequencies_match_euler_bernoulli(inertia: float) -> None:
    f = _cantilever_hz(20)
    for bl in CANTILEVER:
        ref = _bending_hz(bl, inertia, MAT.rho * TUBE.area)
        assert _closest(f, ref) == pytest.approx(ref, rel=1e-2)
        assert abs(_closest(f, ref) - ref) / ref < 1e-3  # 20 elements: far inside 1 %


def test_non_structural_mass_lowers_frequency_as_sqrt_of_mass() -> None:
    nsm = 2.0 * MAT.rho * TUBE.area
    f = _cantilever_hz(20, nsm=nsm)
    ref = _bending_hz(CANTILEVER[0], TUBE.Iz, 3.0 * MAT.rho * TUBE.area)
    assert f[0] == pytest.approx(ref, rel=1e-3)


def test_free_free_beam_has_six_rigid_modes_and_analytic_bending() -> None:
    xyz, b = _line(24)
    K, M = assemble_beams(xyz, b, shear=False)
    f = _eig_hz(K.toarray(), M.toarray())
    assert np.sum(f < 1e-2) == 6
    assert f[6] > 1.0
    for bl in FREE_FREE:
        for inertia in (TUBE.Iy, TUBE.Iz):
            ref = _bending_hz(bl, inertia, MAT.rho * TUBE.area)
            assert abs(_closest(f, ref) - ref) / ref < 1e-2


def test_frequency_converges_from_above_with_element_size() -> None:
    ref = _bending_hz(CANTILEVER[2], TUBE.Iz, MAT.rho * TUBE.area)
    errs = []
    for n in (2, 4, 8, 16):
        f = _cantilever_hz(n)
        errs.append((_closest(f, ref) - ref) / ref)
    assert all(e > 0 for e in errs)  # consistent mass: upper bound
    assert all(b < a for a, b in itertools.pairwise(errs))
    assert errs[0] > 1e-2 > errs[-1]
    # h-refinement of cubic Hermite elements converges at ~h^4 for frequencies
    assert errs[2] / errs[3] > 8


def test_rotated_beam_has_same_frequencies() -> None:
    xyz, b = _line(10)
    K, M = assemble_beams(xyz, b)
    d = np.array([0.3, -0.5, 0.8])
    ez = np.cross(d, [1.0, 0.0, 0.0])
    xyz2, b2 = _line(10, direction=d, orient=ez)
    K2, M2 = assemble_beams(xyz2, b2)
    np.testing.assert_allclose(_eig_hz(K2.toarray(), M2.toarray())[6:20],
                               _eig_hz(K.toarray(), M.toarray())[6:20], rtol=1e-7)


@pytest.mark.parametrize("shear", [False, True])
def test_cantilever_static_tip_deflection(shear: bool) -> None:
    n, P = 8, 1000.0
    xyz, b = _line(n)
    K, _ = assemble_beams(xyz, b, shear=shear)
    free = np.arange(6, 6 * (n + 1))
    F = np.zeros(6 * (n + 1))
    F[6 * n + 2] = P  # tip load along global z = local z -> bending about local y
    F[6 * n + 1] = P  # and along y -> bending about local z
    u = np.zeros_like(F)
    u[free] = spla.spsolve(K[free][:, free].tocsc(), F[free])
    wz = P * LENGTH**3 / (3 * MAT.E * TUBE.Iy)
    wy = P * LENGTH**3 / (3 * MAT.E * TUBE.Iz)
    if shear:  # Timoshenko adds the shear deflection P L / (G A_s)
        wz += P * LENGTH / (MAT.G * TUBE.shear_area_z)
        wy += P * LENGTH / (MAT.G * TUBE.shear_area_y)
    assert u[6 * n + 2] == pytest.approx(wz, rel=1e-9)
    assert u[6 * n + 1] == pytest.approx(wy, rel=1e-9)
    # tip rotation of the z deflection: theta_y = -P L^2 / (2 E I_y)
    assert u[6 * n + 4] == pytest.approx(-P * LENGTH**2 / (2 * MAT.E * TUBE.Iy), rel=1e-9)


def test_cantilever_torsion_and_axial() -> None:
    n = 4
    xyz, b = _line(n)
    K, _ = assemble_beams(xyz, b)
    free = np.arange(6, 6 * (n + 1))
    F = np.zeros(6 * (n + 1))
    F[6 * n] = 5e4
    F[6 * n + 3] = 200.0
    u = np.zeros_like(F)
    u[free] = spla.spsolve(K[free][:, free].tocsc(), F[free])
    assert u[6 * n] == pytest.approx(5e4 * LENGTH / (MAT.E * TUBE.area), rel=1e-9)
    assert u[6 * n + 3] == pytest.approx(200.0 * LENGTH / (MAT.G * TUBE.J), rel=1e-9)


def test_strain_recovery_of_cantilever_matches_beam_theory() -> None:
    n, P, N_ax = 8, 1000.0, 2e4
    xyz, b = _line(n)
    K, _ = assemble_beams(xyz, b)
    free = np.arange(6, 6 * (n + 1))
    F = np.zeros(6 * (n + 1))
    F[6 * n + 2] = P
    F[6 * n] = N_ax
    u = np.zeros_like(F)
    u[free] = spla.spsolve(K[free][:, free].tocsc(), F[free])
    # root element, xi = 0.25 -> x = L/32; top fibre z = +h/2 of the tube
    x = 0.25 * LENGTH / n
    S = strain_operator(xyz, b, np.array([0, 0]), np.array([0.25, 0.25]),
                        np.array([[0.0, TUBE.c_z], [0.0, -TUBE.c_z]]))
    eps = S @ u[:12]
    # upward tip load: curvature w'' = P (L - x) / (E I_y) > 0, top fibre (z > 0) compressed
    eb = P * (LENGTH - x) * TUBE.c_z / (MAT.E * TUBE.Iy)
    ea = N_ax / (MAT.E * TUBE.area)
    assert eps[0] == pytest.approx(ea - eb, rel=1e-9)
    assert eps[1] == pytest.approx(ea + eb, rel=1e-9)


def test_point_mass_matrix_gives_exact_rigid_body_mass_properties() -> None:
    xyz = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    off = np.array([[0.0, 0.5, 0.2], [0.0, 0.0, -1.0]])
    J = np.array([np.diag([1.0, 2.0, 3.0]), np.zeros((3, 3))])
    M = point_mass_matrix(2, np.array([0, 1]), np.array([10.0, 5.0]), off, J).toarray()
    R = rigid_body_modes(xyz)
    Mr = R.T @ M @ R
    assert Mr[0, 0] == pytest.approx(15.0)
    # moment of inertia about the x axis through the origin
    ixx = 1.0 + 10.0 * (0.5**2 + 0.2**2) + 5.0 * 1.0**2
    assert Mr[3, 3] == pytest.approx(ixx)
    assert np.all(np.linalg.eigvalsh(M) > -1e-12)


def test_degenerate_input_is_rejected() -> None:
    xyz, b = _line(2)
    with pytest.raises(BeamError, match="parallel"):
        assemble_beams(xyz, BeamSet(**{**b.__dict__, "orient": np.tile([1.0, 0, 0], (2, 1))}))
    xyz0 = xyz.copy()
    xyz0[1] = xyz0[0]
    with pytest.raises(BeamError, match="zero length"):
        assemble_beams(xyz0, b)
