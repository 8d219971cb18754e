"""Shell element verification: patch tests (exact constant-strain states on a distorted mesh),
rigid-body modes, and simply supported plate frequencies against Kirchhoff plate theory."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from coach_rig_ros.structure.beam import element_dofs, rigid_body_modes
from coach_rig_ros.structure.shell import (
    ShellError,
    assemble_shells,
    element_frames,
    element_matrices,
    shell_set,
    surface_strain_operator,
)

E, NU, RHO = 2.1e11, 0.3, 7850.0
T_PATCH = 0.001

# MacNeal & Harder (1985) patch: unit-less 0.24 x 0.12 rectangle with a distorted interior
PATCH_XY = np.array([[0.0, 0.0], [0.24, 0.0], [0.24, 0.12], [0.0, 0.12],
                     [0.04, 0.02], [0.18, 0.03], [0.16, 0.08], [0.08, 0.08]])
PATCH_QUADS = np.array([[0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7], [4, 5, 6, 7]])
PATCH_TRIAS = np.concatenate([PATCH_QUADS[:, [0, 1, 2]], PATCH_QUADS[:, [0, 2, 3]]])
OUTER = np.arange(4)
INNER = np.arange(4, 8)

# a rotation taking the patch out of the x-y plane (all transformations exercised)
_a, _b = 0.7, -0.4
Q = (np.array([[1, 0, 0], [0, np.cos(_a), -np.sin(_a)], [0, np.sin(_a), np.cos(_a)]])
     @ np.array([[np.cos(_b), 0, np.sin(_b)], [0, 1, 0], [-np.sin(_b), 0, np.cos(_b)]]))
ORIGIN = np.array([0.3, -0.2, 1.1])


def _patch_xyz() -> np.ndarray:
    p = np.c_[PATCH_XY, np.zeros(len(PATCH_XY))]
    return ORIGIN + p @ Q.T


def _solve_patch(conn: np.ndarray, u_exact: np.ndarray) -> np.ndarray:
    """Prescribe the exact field on the outer nodes, solve the unloaded interior."""
    xyz = _patch_xyz()
    K, _ = assemble_shells(xyz, shell_set(conn, T_PATCH, E, NU, RHO))
    K = K.tocsr()
    fixed = (6 * OUTER[:, None] + np.arange(6)).ravel()
    free = (6 * INNER[:, None] + np.arange(6)).ravel()
    u = np.zeros(6 * len(xyz))
    u[fixed] = u_exact[fixed]
    rhs = -K[free][:, fixed] @ u[fixed]
    u[free] = spla.spsolve(K[free][:, free].tocsc(), rhs)
    return u


def _to_global(disp_local: np.ndarray, rot_local: np.ndarray) -> np.ndarray:
    """Nodal (n, 3) translations and rotations in patch axes → global 6-dof vector."""
    return np.c_[disp_local @ Q.T, rot_local @ Q.T].ravel()


def _gauge_angles(conn: np.ndarray, direction_local: np.ndarray) -> np.ndarray:
    """Angle of a patch-plane direction from each element's own x axis."""
    R, _ = element_frames(_patch_xyz(), conn)
    d = Q @ direction_local
    return np.arctan2(R[:, 1] @ d, R[:, 0] @ d)


def _strain_at(conn: np.ndarray, u: np.ndarray, z: float, direction_local: np.ndarray):
    shells = shell_set(conn, T_PATCH, E, NU, RHO)
    el = np.arange(len(conn))
    S = surface_strain_operator(_patch_xyz(), shells, el, np.full(len(conn), z),
                                _gauge_angles(conn, direction_local))
    return np.einsum("ek,ek->e", S, u[element_dofs(conn)])


@pytest.mark.parametrize("conn", [PATCH_QUADS, PATCH_TRIAS], ids=["quad", "tria"])
def test_membrane_patch_reproduces_constant_strain(conn: np.ndarray) -> None:
    a = np.array([1e-4, 2e-3, -1e-3])  # u = a0 + a1 x + a2 y
    b = np.array([-2e-4, 1.5e-3, 0.5e-3])  # v = b0 + b1 x + b2 y
    x, y = PATCH_XY.T
    disp = np.c_[a[0] + a[1] * x + a[2] * y, b[0] + b[1] * x + b[2] * y, np.zeros(8)]
    omega = 0.5 * (b[1] - a[2])
    rot = np.c_[np.zeros(8), np.zeros(8), np.full(8, omega)]
    exact = _to_global(disp, rot)
    u = _solve_patch(conn, exact)
    np.testing.assert_allclose(u, exact, rtol=0, atol=1e-9 * np.abs(exact).max())
    exx, eyy, gxy = a[1], b[2], a[2] + b[1]
    for d in (np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), np.array([0.6, 0.8, 0])):
        want = exx * d[0] ** 2 + eyy * d[1] ** 2 + gxy * d[0] * d[1]
        for z in (-T_PATCH / 2, T_PATCH / 2):
            np.testing.assert_allclose(_strain_at(conn, u, z, d), want, rtol=1e-9)


@pytest.mark.parametrize("conn", [PATCH_QUADS, PATCH_TRIAS], ids=["quad", "tria"])
def test_bending_patch_reproduces_constant_curvature(conn: np.ndarray) -> None:
    c = np.array([0.3, -0.2, 0.15, 1e-3, -2e-3, 4e-4])  # w = c0 x² + c1 y² + c2 xy + c3 + …
    x, y = PATCH_XY.T
    w = c[0] * x**2 + c[1] * y**2 + c[2] * x * y + c[3] + c[4] * x + c[5] * y
    wx = 2 * c[0] * x + c[2] * y + c[4]
    wy = 2 * c[1] * y + c[2] * x + c[5]
    # Kirchhoff rotations (zero transverse shear): θ_x = w_,y, θ_y = -w_,x
    exact = _to_global(np.c_[np.zeros(8), np.zeros(8), w], np.c_[wy, -wx, np.zeros(8)])
    u = _solve_patch(conn, exact)
    np.testing.assert_allclose(u, exact, rtol=0, atol=1e-9 * np.abs(exact).max())
    kxx, kyy, kxy = -2 * c[0], -2 * c[1], -2 * c[2]  # κ = ∇β with β = -∇w
    for d in (np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), np.array([0.6, -0.8, 0])):
        kd = kxx * d[0] ** 2 + kyy * d[1] ** 2 + kxy * d[0] * d[1]
        for z in (-T_PATCH / 2, T_PATCH / 2):
            np.testing.assert_allclose(_strain_at(conn, u, z, d), z * kd, rtol=1e-9)


@pytest.mark.parametrize("nn", [3, 4])
def test_free_element_has_exactly_six_rigid_modes_and_its_mass(nn: int) -> None:
    xyz = _patch_xyz()[[0, 1, 5, 4][:nn]]
    conn = np.arange(nn)[None]
    K, _ = element_matrices(xyz, shell_set(conn, 0.002, E, NU, RHO))
    w = np.linalg.eigvalsh(K[0])
    assert np.sum(np.abs(w) < 1e-9 * w.max()) == 6
    assert w[6] > 1e-9 * w.max()
    Rb = rigid_body_modes(xyz)
    assert np.abs(Rb.T @ K[0] @ Rb).max() < 1e-12 * w.max()
    xy = PATCH_XY[[0, 1, 5, 4][:nn]]
    area = 0.5 * abs(np.sum(xy[:, 0] * np.roll(xy[:, 1], -1) - np.roll(xy[:, 0], -1) * xy[:, 1]))
    for lumped in (False, True):
        _, Ml = element_matrices(xyz, shell_set(conn, 0.002, E, NU, RHO), lumped=lumped)
        m = Rb.T @ Ml[0] @ Rb
        np.testing.assert_allclose(np.diag(m)[:3], RHO * 0.002 * area, rtol=1e-12)


def _plate(nx: int, ny: int, a: float, b: float, tria: bool = False):
    xs, ys = np.linspace(0, a, nx + 1), np.linspace(0, b, ny + 1)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    xyz = np.c_[X.ravel(), Y.ravel(), np.zeros(X.size)]
    node = np.arange(X.size).reshape(nx + 1, ny + 1)
    q = np.array([[node[i, j], node[i + 1, j], node[i + 1, j + 1], node[i, j + 1]]
                  for i in range(nx) for j in range(ny)])
    conn = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]]) if tria else q
    return xyz, conn


def _ss_plate_frequencies(nx: int, tria: bool, n_modes: int = 6) -> np.ndarray:
    a, b, t = 1.0, 0.8, 0.005
    ny = max(2, round(nx * b / a))
    xyz, conn = _plate(nx, ny, a, b, tria)
    K, M = assemble_shells(xyz, shell_set(conn, t, E, NU, RHO))
    x, y = xyz[:, 0], xyz[:, 1]
    fix = np.zeros((len(xyz), 6), bool)
    fix[:, [0, 1, 5]] = True  # membrane decoupled from bending in a flat plate
    ex = np.isclose(x, 0) | np.isclose(x, a)
    ey = np.isclose(y, 0) | np.isclose(y, b)
    fix[ex | ey, 2] = True  # w = 0 on the edges
    fix[ex, 3] = True  # hard simple support: tangential rotation zero
    fix[ey, 4] = True
    free = np.flatnonzero(~fix.ravel())
    Kf = sp.csc_matrix(K[free][:, free])
    Mf = sp.csc_matrix(M[free][:, free])
    w2 = spla.eigsh(Kf, k=n_modes, M=Mf, sigma=0.0, which="LM",
                    v0=np.ones(free.size), return_eigenvectors=False)
    return np.sort(np.sqrt(w2)) / (2 * np.pi)


def _kirchhoff_ss(n_modes: int = 6) -> np.ndarray:
    a, b, t = 1.0, 0.8, 0.005
    D = E * t**3 / (12 * (1 - NU**2))
    f = [np.pi / 2 * ((m / a) ** 2 + (n / b) ** 2) * np.sqrt(D / (RHO * t))
         for m in range(1, 6) for n in range(1, 6)]
    return np.sort(f)[:n_modes]


@pytest.mark.parametrize("tria", [False, True], ids=["quad", "tria"])
def test_simply_supported_plate_frequencies_converge_to_kirchhoff(tria: bool) -> None:
    """Navier's solution f_mn = π/2 (m²/a² + n²/b²) √(D/ρt), first six modes. The error must
    shrink with the mesh and be below 1 % on the finest mesh (t/a = 1/200: the Mindlin
    shear correction is < 0.05 %)."""
    exact = _kirchhoff_ss()
    meshes = (6, 12, 24, 48) if not tria else (12, 24, 48)
    errs = np.array([np.abs(_ss_plate_frequencies(n, tria) / exact - 1) for n in meshes])
    worst = errs.max(axis=1)
    assert np.all(np.diff(worst) < 0), f"not converging: {worst}"
    assert worst[-1] < 0.01, f"finest-mesh error {worst[-1]:.4f}"
    assert errs[-1, 0] < 0.002
    if not tria:  # bilinear element: O(h²), the error quarters when h halves
        assert np.all(worst[1:] < 0.4 * worst[:-1])


def test_degenerate_and_invalid_elements_are_refused() -> None:
    xyz = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [1, 1, 0]])
    with pytest.raises(ShellError, match="zero area"):
        assemble_shells(xyz, shell_set(np.array([[0, 1, 2]]), 0.01, E, NU, RHO))
    with pytest.raises(ShellError, match="Poisson"):
        shell_set(np.array([[0, 1, 3]]), 0.01, E, 0.5, RHO)
    with pytest.raises(ShellError, match="t = 0"):
        shell_set(np.array([[0, 1, 3]]), 0.0, E, NU, RHO)
    concave = np.array([[0.0, 0, 0], [1, 0, 0], [0.1, 0.1, 0], [0, 1, 0]])
    with pytest.raises(ShellError, match="inverted or concave"):
        assemble_shells(concave, shell_set(np.array([[0, 1, 2, 3]]), 0.01, E, NU, RHO))


def test_warped_quadrilateral_keeps_exact_rigid_body_modes() -> None:
    """Corners alternately 2 % of the size above and below the mean plane, the element tilted
    in space: six zero-energy modes, the rigid motions among them (the rigid links to the mean
    plane make rotations about in-plane axes strain-free), and no mass lost."""
    flat = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    warp = flat + np.array([[0, 0, 0.02], [0, 0, -0.02], [0, 0, 0.02], [0, 0, -0.02]])
    xyz = ORIGIN + warp @ Q.T
    K, M = element_matrices(xyz, shell_set(np.array([[0, 1, 2, 3]]), 0.002, E, NU, RHO))
    w = np.linalg.eigvalsh(K[0])
    assert np.sum(np.abs(w) < 1e-9 * w.max()) == 6
    Rb = rigid_body_modes(xyz)
    assert np.abs(Rb.T @ K[0] @ Rb).max() < 1e-12 * w.max()
    np.testing.assert_allclose(np.diag(Rb.T @ M[0] @ Rb)[:3], RHO * 0.002 * 1.0, rtol=1e-12)
