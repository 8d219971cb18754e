r"""Flat 4-node (MITC4 + QM6) and 3-node (MITC3 + CST) shell elements, vectorised, and assembly.

Nodal dof are those of :mod:`coach_rig_ros.structure.beam`: ``(u_x, u_y, u_z, θ_x, θ_y, θ_z)``
in global axes, global index ``6 n + c``. SI units throughout (m, kg, s, N, Pa).

**Element frame** (MSC/NX Nastran's convention, so that element strains mean the same thing as
in Nastran's output). Quadrilateral ``G1..G4``: ``e_z ∝ d_13 × d_24`` (diagonals
``d_13 = x_3 - x_1``, ``d_24 = x_4 - x_2``); ``e_x ∝ d̂_13 - d̂_24`` (bisects the angle between
the diagonals, roughly along G1→G2); ``e_y = e_z × e_x``. Triangle: ``e_x ∝ x_2 - x_1``,
``e_z ∝ (x_2 - x_1) × (x_3 - x_1)``. Nodes are projected onto the element's mean plane through
the centroid and joined to their grids by rigid links (warping correction: the node at height
``h`` drives its projection by ``u_p = u + θ × (-h e_z)``), so that a warped quadrilateral keeps
exact rigid-body modes; its flat-element stiffness is otherwise that of the projection (fine for
the mild warp of automotive meshes). Local dof ``u_l = T W u_g`` with ``T = diag(R, …)``,
``R`` = rows ``(e_x, e_y, e_z)``, ``W`` the rigid links; ``K_g = (T W)ᵀ K_l (T W)``.

**Kinematics** (Reissner-Mindlin). A point at height ``z`` above the mid-surface moves by
``u(z) = u_0 + z β_x``, ``v(z) = v_0 + z β_y`` with ``β_x = θ_y``, ``β_y = -θ_x`` (right-hand
rotation vector, ``θ × z e_z``). Strains: ``ε(z) = ε_m + z κ`` with membrane
``ε_m = (u_{,x}, v_{,y}, u_{,y} + v_{,x})`` and curvature
``κ = (β_{x,x}, β_{y,y}, β_{x,y} + β_{y,x})`` (engineering shear), transverse shear
``γ = (w_{,x} + β_x, w_{,y} + β_y)``. Stress resultants ``N = t C ε_m``,
``M = (12 I/t³) (t³/12) C_b κ``, ``Q = (t_s/t) t G_s γ`` with the plane-stress matrix
``C = E/(1-ν²) [[1, ν, 0], [ν, 1, 0], [0, 0, (1-ν)/2]]`` (the factors ``12 I/t³`` and ``t_s/t``
are Nastran's PSHELL fields, default 1 and 5/6).

**Quadrilateral.** Bilinear shape functions ``N_i = ¼ (1 + ξ ξ_i)(1 + η η_i)`` on
``ξ, η ∈ [-1, 1]``, node ``i`` at ``(ξ_i, η_i) = (-1,-1), (1,-1), (1,1), (-1,1)``.

* Membrane: QM6 (Taylor, Beresford & Wilson 1976): the bilinear field plus the incompatible modes
  ``(1 - ξ²), (1 - η²)`` in ``u`` and ``v``, whose derivatives are taken with the centre Jacobian
  ``J_0`` and scaled by ``det J_0 / det J`` so that the element passes the patch test; the four
  internal parameters are condensed statically. This removes the shear locking of the plain
  bilinear element in in-plane bending (exact for a rectangle in pure bending). 2 x 2 Gauss.
* Bending: bilinear ``β`` (2 x 2 Gauss). Transverse shear: MITC4 (Dvorkin & Bathe 1984): the
  covariant shear strains ``e_ξ = γ · x_{,ξ} = w_{,ξ} + β · x_{,ξ}`` (likewise ``e_η``) are
  sampled at the edge midpoints and interpolated, ``ẽ_ξ = ½(1+η) e_ξ(0,1) + ½(1-η) e_ξ(0,-1)``,
  ``ẽ_η = ½(1+ξ) e_η(1,0) + ½(1-ξ) e_η(-1,0)``; the Cartesian strain is ``γ = J^{-1} ẽ`` with
  ``J = [[x_{,ξ}, y_{,ξ}], [x_{,η}, y_{,η}]]``. Free of shear locking; a Kirchhoff plate is the
  limit ``G_s → ∞``.

**Triangle.** Linear shape functions ``N = (1 - r - s, r, s)``. Membrane: constant strain (CST).
Bending: linear ``β``; shear MITC3 (Lee & Bathe 2004): tangential covariant shear strains tied
at the edge midpoints, ``ẽ_r = e_r^{(1)} + c s``, ``ẽ_s = e_s^{(2)} - c r`` with
``e_r^{(1)} = e_r(½, 0)``, ``e_s^{(2)} = e_s(0, ½)`` and
``c = (e_s^{(2)} - e_r^{(1)}) - (e_s - e_r)(½, ½)`` (so that the tangential strain of edge 2-3
is tied at its midpoint too). 3-point Gauss rule (interior points 1/6, 2/3).

**Drilling stiffness.** A flat shell has no physical stiffness about its normal. The rotation
``θ_z`` is tied to the in-plane rotation of the membrane, ``ω = ½ (v_{,x} - u_{,y})``, by the
penalty ``½ α G t ∫ (θ_z - ω)² dA`` (Hughes & Brezzi 1989, with a small ``α`` =
:data:`DRILL_ALPHA` = 1e-3 instead of their ``α = 1``), integrated with the element's full rule
(2 x 2 or 3 points). It vanishes for every rigid motion (exact rigid-body modes, free-free bodies
keep six zero frequencies), vanishes in every constant-strain state (the patch tests hold with
``θ_z = ω``), makes the drilling dof non-singular without an AUTOSPC step, and stiffens the
membrane by about ``α`` relative — below 0.1 %. Nastran's K6ROT plays the same role.

**Mass.** Consistent: ``∫ (ρ t + μ) N_i N_j dA`` on ``u, v, w`` (``μ`` = non-structural mass per
area [kg/m²]) plus rotary inertia ``∫ ρ t³/12 N_i N_j dA`` on ``θ_x, θ_y`` (none on ``θ_z``).
Lumped (``lumped=True``, Nastran's default without PARAM,COUPMASS): the row sums of the
translational consistent mass (tributary areas; a quarter each on a parallelogram), no rotary
inertia.

**Strain recovery** (:func:`surface_strain_operator`): at the element centre
(``ξ = η = 0`` or the triangle's centroid) and fibre height ``z`` (Nastran's Z1/Z2, default
``∓ t/2``), ``ε(z) = ε_m + z κ`` in the element frame; the normal strain along the in-plane
direction at angle ``φ`` from ``e_x`` is ``ε_φ = ε_xx c² + ε_yy s² + γ_xy c s``
(``c = cos φ``, ``s = sin φ``), tension positive. The incompatible membrane parameters are
recovered from the nodal dof through the condensation.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import scipy.sparse as sp

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.structure.beam import assemble

DRILL_ALPHA = 1e-3
"""Drilling penalty factor ``α`` (stiffness ``α G t`` per unit area, see module docstring)."""

_G2 = 1.0 / np.sqrt(3.0)
_QUAD_GAUSS = np.array([[-_G2, -_G2], [_G2, -_G2], [_G2, _G2], [-_G2, _G2]])
_QUAD_NODES = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
_TRI_GAUSS = np.array([[1.0 / 6, 1.0 / 6], [2.0 / 3, 1.0 / 6], [1.0 / 6, 2.0 / 3]])
_TRI_W = np.full(3, 1.0 / 6)


class ShellError(CoachRigError):
    """Invalid shell-element input (degenerate element, bad property, bad index)."""


@dataclass(frozen=True)
class ShellSet:
    """Properties of ``n_e`` shell elements of one kind (all quadrilaterals or all triangles).

    Attributes:
        conn: (n_e, 4) or (n_e, 3) node indices, counter-clockwise about the element normal.
        t: thickness [m]. E: Young's modulus [Pa]. nu: Poisson's ratio.
        rho: density [kg/m³]. nsm: non-structural mass per area [kg/m²].
        bend_ratio: ``12 I / t³`` (bending stiffness factor, 1 for a homogeneous plate).
        Gs: transverse shear modulus [Pa] (0 with bend_ratio 0: membrane only).
        ts_ratio: ``t_s / t`` (5/6 for a homogeneous plate).
        z1, z2: fibre heights of the two surfaces [m] (default ``-t/2``, ``+t/2``).
    """

    conn: np.ndarray
    t: np.ndarray
    E: np.ndarray
    nu: np.ndarray
    rho: np.ndarray
    nsm: np.ndarray
    bend_ratio: np.ndarray
    Gs: np.ndarray
    ts_ratio: np.ndarray
    z1: np.ndarray
    z2: np.ndarray

    @property
    def n_elements(self) -> int:
        return int(self.conn.shape[0])

    @property
    def n_nodes_per_element(self) -> int:
        return int(self.conn.shape[1])

    def subset(self, index: np.ndarray) -> ShellSet:
        return ShellSet(**{f.name: np.asarray(getattr(self, f.name))[index] for f in fields(self)})


def shell_set(conn: np.ndarray, t: float | np.ndarray, E: float | np.ndarray,
              nu: float | np.ndarray, rho: float | np.ndarray, nsm: float | np.ndarray = 0.0,
              bend_ratio: float | np.ndarray = 1.0, Gs: float | np.ndarray | None = None,
              ts_ratio: float | np.ndarray = 5.0 / 6.0, z1: float | np.ndarray | None = None,
              z2: float | np.ndarray | None = None) -> ShellSet:
    """:class:`ShellSet` with scalars broadcast over the elements (``Gs`` defaults to the
    isotropic ``E / (2 (1 + ν))``, ``z1, z2`` to ``∓ t/2``) and the properties validated."""
    conn = np.asarray(conn, dtype=np.int64)
    if conn.ndim != 2 or conn.shape[1] not in (3, 4):
        raise ShellError(f"shell connectivity must be (n, 3) or (n, 4), got {conn.shape}")
    n = conn.shape[0]

    def arr(v: float | np.ndarray) -> np.ndarray:
        return np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy()

    t_, E_, nu_ = arr(t), arr(E), arr(nu)
    Gs_ = E_ / (2.0 * (1.0 + nu_)) if Gs is None else arr(Gs)
    s = ShellSet(conn=conn, t=t_, E=E_, nu=nu_, rho=arr(rho), nsm=arr(nsm),
                 bend_ratio=arr(bend_ratio), Gs=Gs_, ts_ratio=arr(ts_ratio),
                 z1=-0.5 * t_ if z1 is None else arr(z1), z2=0.5 * t_ if z2 is None else arr(z2))
    for name in ("t", "E", "ts_ratio"):
        v = getattr(s, name)
        if np.any(~(v > 0)):
            bad = int(np.flatnonzero(~(v > 0))[0])
            raise ShellError(f"shell element {bad}: {name} = {v[bad]} must be > 0")
    if np.any(~((s.nu > -1.0) & (s.nu < 0.5))):
        bad = int(np.flatnonzero(~((s.nu > -1.0) & (s.nu < 0.5)))[0])
        raise ShellError(f"shell element {bad}: Poisson's ratio {s.nu[bad]} outside (-1, 0.5)")
    if (np.any(s.rho < 0) or np.any(s.nsm < 0) or np.any(s.bend_ratio < 0)
            or np.any(s.Gs < 0)):
        raise ShellError("shell density, non-structural mass, 12I/t³ and G_s must be ≥ 0")
    return s


def element_frames(xyz: np.ndarray, conn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Element rotations ``R`` (n_e, 3, 3) (rows = local axes, module docstring) and the nodes'
    in-plane local coordinates ``xy`` (n_e, n_n, 2) [m] relative to the centroid."""
    x = np.asarray(xyz, dtype=float)[conn]
    if conn.shape[1] == 4:
        d13 = x[:, 2] - x[:, 0]
        d24 = x[:, 3] - x[:, 1]
        ez = np.cross(d13, d24)
        l13 = np.linalg.norm(d13, axis=1)
        l24 = np.linalg.norm(d24, axis=1)
        if np.any(l13 <= 0) or np.any(l24 <= 0):
            bad = int(np.flatnonzero((l13 <= 0) | (l24 <= 0))[0])
            raise ShellError(f"quadrilateral {bad} (nodes {conn[bad].tolist()}) is degenerate")
        ex = d13 / l13[:, None] - d24 / l24[:, None]
    else:
        ex = x[:, 1] - x[:, 0]
        ez = np.cross(ex, x[:, 2] - x[:, 0])
    nz = np.linalg.norm(ez, axis=1)
    nx = np.linalg.norm(ex, axis=1)
    scale = np.max(np.linalg.norm(x - x.mean(axis=1, keepdims=True), axis=2), axis=1)
    bad_mask = (nz <= 1e-12 * np.maximum(scale, 1e-300) ** 2) | (nx <= 0)
    if np.any(bad_mask):
        bad = int(np.flatnonzero(bad_mask)[0])
        raise ShellError(f"shell element {bad} (nodes {conn[bad].tolist()}) has zero area")
    ez = ez / nz[:, None]
    ex = ex - np.sum(ex * ez, axis=1)[:, None] * ez
    ex = ex / np.linalg.norm(ex, axis=1)[:, None]
    ey = np.cross(ez, ex)
    R = np.stack([ex, ey, ez], axis=1)
    rel = x - x.mean(axis=1, keepdims=True)
    xy = np.einsum("eij,enj->eni", R[:, :2], rel)
    return R, xy


def _plane_stress(E: np.ndarray, nu: np.ndarray) -> np.ndarray:
    C = np.zeros((E.shape[0], 3, 3))
    f = E / (1.0 - nu**2)
    C[:, 0, 0] = C[:, 1, 1] = f
    C[:, 0, 1] = C[:, 1, 0] = f * nu
    C[:, 2, 2] = f * (1.0 - nu) / 2.0
    return C


def _shape(kind: int, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shape functions (n_p, n_n) and natural derivatives (n_p, 2, n_n) at points (n_p, 2)."""
    if kind == 4:
        xi, eta = pts[:, 0:1], pts[:, 1:2]
        a, b = _QUAD_NODES[:, 0][None, :], _QUAD_NODES[:, 1][None, :]
        N = 0.25 * (1 + xi * a) * (1 + eta * b)
        dN = np.stack([0.25 * a * (1 + eta * b), 0.25 * b * (1 + xi * a)], axis=1)
        return N, dN
    r, s = pts[:, 0], pts[:, 1]
    N = np.stack([1 - r - s, r, s], axis=1)
    dN = np.broadcast_to(np.array([[-1.0, 1.0, 0.0], [-1.0, 0.0, 1.0]]), (pts.shape[0], 2, 3))
    return N, dN.copy()


def _jac(dN: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """J (n_e, 2, 2) = [[x_ξ, y_ξ], [x_η, y_η]], det J, J⁻¹, for dN (2, n_n), xy (n_e, n_n, 2)."""
    J = dN @ xy
    det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    inv = np.stack([np.stack([J[:, 1, 1], -J[:, 0, 1]], -1),
                    np.stack([-J[:, 1, 0], J[:, 0, 0]], -1)], 1) / det[:, None, None]
    return J, det, inv


def _cov_shear(kind: int, pt: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Covariant transverse shear rows (n_e, 2, 6 n_n) at natural point ``pt``:
    ``e_a = w_{,a} + β · x_{,a}`` with ``β_x = θ_y``, ``β_y = -θ_x``."""
    N, dN = _shape(kind, pt[None, :])
    J, _, _ = _jac(dN[0], xy)
    nn = N.shape[1]
    rows = np.zeros((xy.shape[0], 2, 6 * nn))
    for i in range(nn):
        for a in range(2):
            rows[:, a, 6 * i + 2] = dN[0, a, i]
            rows[:, a, 6 * i + 4] = N[0, i] * J[:, a, 0]
            rows[:, a, 6 * i + 3] = -N[0, i] * J[:, a, 1]
    return rows


def _tied_shear(kind: int, pt: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Assumed covariant shear strain rows (n_e, 2, 6 n_n) at ``pt`` (MITC4 / MITC3)."""
    xi, eta = float(pt[0]), float(pt[1])
    if kind == 4:
        eA = _cov_shear(4, np.array([0.0, 1.0]), xy)[:, 0]
        eC = _cov_shear(4, np.array([0.0, -1.0]), xy)[:, 0]
        eD = _cov_shear(4, np.array([1.0, 0.0]), xy)[:, 1]
        eB = _cov_shear(4, np.array([-1.0, 0.0]), xy)[:, 1]
        return np.stack([0.5 * (1 + eta) * eA + 0.5 * (1 - eta) * eC,
                         0.5 * (1 + xi) * eD + 0.5 * (1 - xi) * eB], axis=1)
    e1 = _cov_shear(3, np.array([0.5, 0.0]), xy)[:, 0]
    e2 = _cov_shear(3, np.array([0.0, 0.5]), xy)[:, 1]
    e3 = _cov_shear(3, np.array([0.5, 0.5]), xy)
    c = (e2 - e1) - (e3[:, 1] - e3[:, 0])
    return np.stack([e1 + c * eta, e2 - c * xi], axis=1)


def _gauss(kind: int) -> tuple[np.ndarray, np.ndarray]:
    return (_QUAD_GAUSS, np.ones(4)) if kind == 4 else (_TRI_GAUSS, _TRI_W)


def _b_matrices(kind: int, pt: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, ...]:
    """At natural point ``pt``: membrane B_m (n_e, 3, 6n), curvature B_b (n_e, 3, 6n), shear
    B_s (n_e, 2, 6n), drilling row B_d (n_e, 6n) (``θ_z - ω``), det J (n_e,), shape N (n,)."""
    N, dN = _shape(kind, pt[None, :])
    N, dN = N[0], dN[0]
    _, det, inv = _jac(dN, xy)
    dx = inv @ dN  # (n_e, 2, n_n) Cartesian derivatives
    ne, nn = xy.shape[0], N.shape[0]
    Bm = np.zeros((ne, 3, 6 * nn))
    Bb = np.zeros((ne, 3, 6 * nn))
    Bd = np.zeros((ne, 6 * nn))
    for i in range(nn):
        u, v, tx, ty, tz = 6 * i, 6 * i + 1, 6 * i + 3, 6 * i + 4, 6 * i + 5
        Bm[:, 0, u] = dx[:, 0, i]
        Bm[:, 1, v] = dx[:, 1, i]
        Bm[:, 2, u] = dx[:, 1, i]
        Bm[:, 2, v] = dx[:, 0, i]
        Bb[:, 0, ty] = dx[:, 0, i]
        Bb[:, 1, tx] = -dx[:, 1, i]
        Bb[:, 2, ty] = dx[:, 1, i]
        Bb[:, 2, tx] = -dx[:, 0, i]
        Bd[:, tz] = N[i]
        Bd[:, v] -= 0.5 * dx[:, 0, i]
        Bd[:, u] += 0.5 * dx[:, 1, i]
    Bs = inv @ _tied_shear(kind, pt, xy)
    return Bm, Bb, Bs, Bd, det, N


def _incompatible(pt: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """QM6 incompatible-mode membrane B (n_e, 3, 4) at ``pt`` (centre-Jacobian derivatives,
    scaled by det J_0 / det J), parameters ``(a_u1, a_u2, a_v1, a_v2)``."""
    xi, eta = float(pt[0]), float(pt[1])
    _, dN0 = _shape(4, np.zeros((1, 2)))
    _, det0, inv0 = _jac(dN0[0], xy)
    _, dN = _shape(4, pt[None, :])
    _, det, _ = _jac(dN[0], xy)
    dnat = np.array([[-2 * xi, 0.0], [0.0, -2 * eta]])  # d(1-ξ², 1-η²)/d(ξ, η), cols = modes
    dx = (inv0 @ dnat) * (det0 / det)[:, None, None]
    B = np.zeros((xy.shape[0], 3, 4))
    B[:, 0, 0:2] = dx[:, 0]
    B[:, 1, 2:4] = dx[:, 1]
    B[:, 2, 0:2] = dx[:, 1]
    B[:, 2, 2:4] = dx[:, 0]
    return B


def _stiffness_and_condensation(kind: int, xy: np.ndarray,
                                shells: ShellSet) -> tuple[np.ndarray, np.ndarray]:
    """Local stiffness (n_e, 6n, 6n) and the map (n_e, 4, 6n) from nodal dof to the condensed
    incompatible parameters (zeros for triangles)."""
    ne, nn = xy.shape[0], kind
    C = _plane_stress(shells.E, shells.nu)
    Dm = shells.t[:, None, None] * C
    Db = (shells.bend_ratio * shells.t**3 / 12.0)[:, None, None] * C
    ds = shells.ts_ratio * shells.t * shells.Gs
    kd = DRILL_ALPHA * shells.E / (2.0 * (1.0 + shells.nu)) * shells.t
    K = np.zeros((ne, 6 * nn, 6 * nn))
    Kci = np.zeros((ne, 6 * nn, 4))
    Kii = np.zeros((ne, 4, 4))
    pts, w = _gauss(kind)
    for p, wp in zip(pts, w, strict=True):
        Bm, Bb, Bs, Bd, det, _ = _b_matrices(kind, p, xy)
        if np.any(det <= 0):
            bad = int(np.flatnonzero(det <= 0)[0])
            raise ShellError(f"shell element {bad} (nodes {shells.conn[bad].tolist()}) is "
                             "inverted or concave (det J ≤ 0 at a Gauss point)")
        dA = (wp * det)[:, None, None]
        DmBm = Dm @ Bm
        K += dA * (Bm.transpose(0, 2, 1) @ DmBm
                   + Bb.transpose(0, 2, 1) @ (Db @ Bb)
                   + ds[:, None, None] * (Bs.transpose(0, 2, 1) @ Bs)
                   + kd[:, None, None] * (Bd[:, :, None] * Bd[:, None, :]))
        if kind == 4:
            Bi = _incompatible(p, xy)
            Kci += dA * (DmBm.transpose(0, 2, 1) @ Bi)
            Kii += dA * (Bi.transpose(0, 2, 1) @ (Dm @ Bi))
    if kind == 4:
        G = -np.linalg.solve(Kii, Kci.transpose(0, 2, 1))  # α = G u
        K = K + Kci @ G
    else:
        G = np.zeros((ne, 4, 6 * nn))
    return 0.5 * (K + K.transpose(0, 2, 1)), G


def _mass_local(kind: int, xy: np.ndarray, shells: ShellSet, lumped: bool) -> np.ndarray:
    ne, nn = xy.shape[0], kind
    mt = shells.rho * shells.t + shells.nsm
    mr = shells.rho * shells.t**3 / 12.0
    NN = np.zeros((ne, nn, nn))
    pts, w = _gauss(kind)
    for p, wp in zip(pts, w, strict=True):
        N, dN = _shape(kind, p[None, :])
        _, det, _ = _jac(dN[0], xy)
        NN += (wp * det)[:, None, None] * np.outer(N[0], N[0])[None]
    M = np.zeros((ne, 6 * nn, 6 * nn))
    idx = 6 * np.arange(nn)
    if lumped:
        share = NN.sum(axis=2) * mt[:, None]
        for c in range(3):
            M[:, idx + c, idx + c] = share
        return M
    for c, f in ((0, mt), (1, mt), (2, mt), (3, mr), (4, mr)):
        M[:, (idx + c)[:, None], (idx + c)[None, :]] = f[:, None, None] * NN
    return M


def _transformation(R: np.ndarray, nn: int) -> np.ndarray:
    T = np.zeros((R.shape[0], 6 * nn, 6 * nn))
    for k in range(2 * nn):
        T[:, 3 * k:3 * k + 3, 3 * k:3 * k + 3] = R
    return T


def _to_local(xyz: np.ndarray, conn: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Global nodal dof → local dof at the nodes projected onto the mean plane,
    ``T W`` (n_e, 6n, 6n): ``W`` is the rigid link from each node to its projection
    ``d = -h e_z`` (``h`` = the node's height above the plane through the centroid),
    ``u_p = u + θ × d``, so that a warped element still has exact rigid-body modes."""
    x = np.asarray(xyz, dtype=float)[conn]
    h = np.einsum("eni,ei->en", x - x.mean(axis=1, keepdims=True), R[:, 2])
    d = -h[:, :, None] * R[:, None, 2, :]  # (n_e, n_n, 3)
    nn = conn.shape[1]
    W = np.broadcast_to(np.eye(6 * nn), (conn.shape[0], 6 * nn, 6 * nn)).copy()
    for i in range(nn):
        dx, dy, dz = d[:, i, 0], d[:, i, 1], d[:, i, 2]
        b = 6 * i  # -S(d): rows u, columns θ
        W[:, b, b + 4], W[:, b, b + 5] = dz, -dy
        W[:, b + 1, b + 3], W[:, b + 1, b + 5] = -dz, dx
        W[:, b + 2, b + 3], W[:, b + 2, b + 4] = dy, -dx
    return _transformation(R, nn) @ W


def element_matrices(xyz: np.ndarray, shells: ShellSet,
                     lumped: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Global-axis element stiffness and mass, each (n_e, 6 n_n, 6 n_n)."""
    conn = np.asarray(shells.conn, dtype=np.int64)
    R, xy = element_frames(xyz, conn)
    kind = conn.shape[1]
    Kl, _ = _stiffness_and_condensation(kind, xy, shells)
    Ml = _mass_local(kind, xy, shells, lumped)
    T = _to_local(xyz, conn, R)
    Tt = T.transpose(0, 2, 1)
    return Tt @ Kl @ T, Tt @ Ml @ T


def assemble_shells(xyz: np.ndarray, shells: ShellSet,
                    lumped: bool = False) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Global stiffness ``K`` and mass ``M`` (consistent, or lumped) of all shells."""
    xyz = np.asarray(xyz, dtype=float)
    conn = np.asarray(shells.conn, dtype=np.int64)
    n = xyz.shape[0]
    if conn.size and (conn.min() < 0 or conn.max() >= n):
        raise ShellError(f"shell connectivity refers to nodes outside 0..{n - 1}")
    if conn.shape[0] == 0:
        z = sp.csr_matrix((6 * n, 6 * n))
        return z, z.copy()
    Kg, Mg = element_matrices(xyz, shells, lumped=lumped)
    return assemble(n, conn, Kg), assemble(n, conn, Mg)


def surface_strain_operator(xyz: np.ndarray, shells: ShellSet, elements: np.ndarray,
                            surface_z: np.ndarray, angle_rad: np.ndarray) -> np.ndarray:
    """Rows (n_g, 6 n_n) mapping each selected element's global nodal dof (order of
    :func:`element_dofs`) to the normal strain [m/m] at the element centre, fibre height
    ``surface_z`` [m] (use the element's ``z1``/``z2``), along the in-plane direction at
    ``angle_rad`` from the element x axis (module docstring; tension positive)."""
    el = np.asarray(elements, dtype=np.int64)
    sub = shells.subset(el)
    conn = np.asarray(sub.conn, dtype=np.int64)
    kind = conn.shape[1]
    R, xy = element_frames(xyz, conn)
    _, G = _stiffness_and_condensation(kind, xy, sub)
    centre = np.zeros(2) if kind == 4 else np.array([1.0, 1.0]) / 3.0
    Bm, Bb, _, _, _, _ = _b_matrices(kind, centre, xy)
    if kind == 4:
        Bm = Bm + np.einsum("eai,eik->eak", _incompatible(centre, xy), G)
    z = np.asarray(surface_z, dtype=float)
    B = Bm + z[:, None, None] * Bb
    phi = np.asarray(angle_rad, dtype=float)
    c, s = np.cos(phi), np.sin(phi)
    sel = np.stack([c * c, s * s, c * s], axis=1)
    rows_local = np.einsum("ea,eak->ek", sel, B)
    return np.einsum("ek,ekl->el", rows_local, _to_local(xyz, conn, R))
