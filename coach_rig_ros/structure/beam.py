r"""3-D two-node beam elements (6 dof per node), vectorised over many elements, and assembly.

Nodal dof order ``(u_x, u_y, u_z, θ_x, θ_y, θ_z)`` in global axes; global dof index of node n,
component c is ``6 n + c``. Small displacements and rotations (linear theory).

**Local frame.** ``e_x = (x_2 - x_1) / L``; the orientation vector ``v`` (any vector not parallel
to the member) fixes local z: ``e_z = (v - (v·e_x) e_x) / |…|``, ``e_y = e_z × e_x``. The section
width ``b`` lies along ``e_y`` and the height ``h`` along ``e_z`` (see
:mod:`coach_rig_ros.structure.sections`). Local displacements ``u_l = T u_g`` with
``T = diag(R, R, R, R)``, ``R`` = rows ``(e_x, e_y, e_z)``; element matrices in global axes are
``K_g = Tᵀ K_l T``, ``M_g = Tᵀ M_l T``.

**Stiffness: Timoshenko** (Przemieniecki 1968, shear-flexible two-node element, exact for
end-loaded prismatic members). With ``Φ_y = 12 E I_z / (G A_sy L²)`` and
``Φ_z = 12 E I_y / (G A_sz L²)`` the bending block in the x-y plane on ``(v_1, θ_z1, v_2, θ_z2)``
is

.. math::
    \frac{E I_z}{(1+Φ_y) L^3}\begin{bmatrix}12 & 6L & -12 & 6L\\ 6L & (4+Φ_y)L^2 & -6L & (2-Φ_y)L^2
    \\ -12 & -6L & 12 & -6L\\ 6L & (2-Φ_y)L^2 & -6L & (4+Φ_y)L^2\end{bmatrix}

and likewise in x-z on ``(w_1, θ_y1, w_2, θ_y2)`` with ``I_y, Φ_z`` and the sign of the
coupling terms flipped (``θ_y = -∂w/∂x``). Axial ``EA/L``, torsion ``GJ/L`` (Saint-Venant).
``shear=False`` (``Φ = 0``) gives the Euler-Bernoulli element exactly; the verification tests
against analytic Euler-Bernoulli frequencies use that switch.

**Mass: consistent**, from the Euler-Bernoulli (cubic Hermite / linear) interpolation, with
``m' = ρ A + μ_ns`` [kg/m] (``μ_ns`` = non-structural mass per length carried on the member axis):
axial ``m' L / 6 [[2, 1], [1, 2]]``, torsion ``ρ I_p L / 6 [[2, 1], [1, 2]]``, bending
``m' L / 420 [[156, 22L, 54, -13L], …]`` (Przemieniecki eq. 11.36). Rotary inertia of bending and
the shear-dependent terms of the Timoshenko mass are neglected — both are O(Φ) and O((r/L)²),
below 0.1 % for the body's members at the element sizes used.

**Point masses** are rigid offset masses: a mass ``m`` at ``x_n + r`` with inertia ``J`` about its
own centre, attached to node n, adds ``[[m I, -m S(r)], [m S(r), J - m S(r)²]]`` with
``S(r) θ = r × θ`` (exact rigid-attachment kinetic energy, parallel-axis theorem included).

**Strain recovery** (:func:`strain_operator`): element end forces ``f_l = K_l u_l`` give the
internal axial force ``N = f_l[6]`` and bending moments linearly interpolated between the ends,
``M_z(ξ) = -(1-ξ) f_l[5] + ξ f_l[11]``, ``M_y(ξ) = -(1-ξ) f_l[4] + ξ f_l[10]``; the axial strain at
fibre ``(y_f, z_f)`` is ``ε = (N/A - M_z y_f / I_z + M_y z_f / I_y) / E`` (tension positive).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from coach_rig_ros.errors import CoachRigError


class BeamError(CoachRigError):
    """Invalid beam-element input (degenerate element, bad orientation, bad index)."""


@dataclass(frozen=True)
class BeamSet:
    """Properties of ``n_e`` beam elements, one entry per element (SI units).

    Attributes:
        conn: (n_e, 2) node indices. orient: (n_e, 3) orientation vectors (local x-z plane).
        E, G: moduli [Pa]. rho: density [kg/m³]. A: area [m²]. Iy, Iz: second moments [m⁴].
        J: torsion constant [m⁴]. Asy, Asz: shear areas [m²]. nsm: non-structural mass [kg/m].
    """

    conn: np.ndarray
    orient: np.ndarray
    E: np.ndarray
    G: np.ndarray
    rho: np.ndarray
    A: np.ndarray
    Iy: np.ndarray
    Iz: np.ndarray
    J: np.ndarray
    Asy: np.ndarray
    Asz: np.ndarray
    nsm: np.ndarray

    @property
    def n_elements(self) -> int:
        return int(self.conn.shape[0])


def local_frames(xyz: np.ndarray, conn: np.ndarray,
                 orient: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Element lengths ``L`` (n_e,) [m] and rotations ``R`` (n_e, 3, 3), rows = local axes."""
    d = xyz[conn[:, 1]] - xyz[conn[:, 0]]
    L = np.linalg.norm(d, axis=1)
    if np.any(L <= 1e-9):
        bad = int(np.argmin(L))
        raise BeamError(f"element {bad} (nodes {conn[bad].tolist()}) has zero length")
    ex = d / L[:, None]
    v = np.asarray(orient, dtype=float)
    vz = v - np.sum(v * ex, axis=1)[:, None] * ex
    nz = np.linalg.norm(vz, axis=1)
    vn = np.linalg.norm(v, axis=1)
    if np.any(nz <= 1e-6 * np.maximum(vn, 1e-300)):
        bad = int(np.argmin(nz / np.maximum(vn, 1e-300)))
        raise BeamError(f"element {bad}: orientation vector {v[bad].tolist()} is parallel to "
                        "the member axis (or zero)")
    ez = vz / nz[:, None]
    ey = np.cross(ez, ex)
    R = np.stack([ex, ey, ez], axis=1)
    return L, R


def _transformation(R: np.ndarray) -> np.ndarray:
    n = R.shape[0]
    T = np.zeros((n, 12, 12))
    for k in range(4):
        T[:, 3 * k:3 * k + 3, 3 * k:3 * k + 3] = R
    return T


def _put(mat: np.ndarray, idx: tuple[int, ...], block: np.ndarray) -> None:
    """Add (n_e, k, k) ``block`` into (n_e, 12, 12) ``mat`` at dof indices ``idx``."""
    ii = np.asarray(idx)
    mat[:, ii[:, None], ii[None, :]] += block


def stiffness_local(L: np.ndarray, beams: BeamSet, shear: bool = True) -> np.ndarray:
    """Timoshenko (or Euler-Bernoulli if ``shear=False``) local stiffness, (n_e, 12, 12)."""
    E, G = beams.E, beams.G
    n = L.shape[0]
    K = np.zeros((n, 12, 12))
    ka = E * beams.A / L
    _put(K, (0, 6), ka[:, None, None] * np.array([[1.0, -1.0], [-1.0, 1.0]]))
    kt = G * beams.J / L
    _put(K, (3, 9), kt[:, None, None] * np.array([[1.0, -1.0], [-1.0, 1.0]]))
    for I, As, idx, s in ((beams.Iz, beams.Asy, (1, 5, 7, 11), 1.0),
                          (beams.Iy, beams.Asz, (2, 4, 8, 10), -1.0)):
        if shear:
            with np.errstate(divide="ignore"):
                phi = np.where(As > 0, 12.0 * E * I / (G * np.where(As > 0, As, 1.0) * L**2), 0.0)
        else:
            phi = np.zeros_like(L)
        c = E * I / ((1.0 + phi) * L**3)
        b = np.zeros((n, 4, 4))
        b[:, 0, 0] = b[:, 2, 2] = 12.0
        b[:, 0, 2] = b[:, 2, 0] = -12.0
        b[:, 0, 1] = b[:, 1, 0] = b[:, 0, 3] = b[:, 3, 0] = s * 6.0 * L
        b[:, 2, 1] = b[:, 1, 2] = b[:, 2, 3] = b[:, 3, 2] = -s * 6.0 * L
        b[:, 1, 1] = b[:, 3, 3] = (4.0 + phi) * L**2
        b[:, 1, 3] = b[:, 3, 1] = (2.0 - phi) * L**2
        _put(K, idx, c[:, None, None] * b)
    return K


def mass_local(L: np.ndarray, beams: BeamSet) -> np.ndarray:
    """Consistent local mass (Euler-Bernoulli interpolation), (n_e, 12, 12)."""
    n = L.shape[0]
    M = np.zeros((n, 12, 12))
    m = (beams.rho * beams.A + beams.nsm) * L
    _put(M, (0, 6), (m / 6.0)[:, None, None] * np.array([[2.0, 1.0], [1.0, 2.0]]))
    mt = beams.rho * (beams.Iy + beams.Iz) * L
    _put(M, (3, 9), (mt / 6.0)[:, None, None] * np.array([[2.0, 1.0], [1.0, 2.0]]))
    for idx, s in (((1, 5, 7, 11), 1.0), ((2, 4, 8, 10), -1.0)):
        b = np.zeros((n, 4, 4))
        b[:, 0, 0] = b[:, 2, 2] = 156.0
        b[:, 0, 2] = b[:, 2, 0] = 54.0
        b[:, 0, 1] = b[:, 1, 0] = s * 22.0 * L
        b[:, 2, 3] = b[:, 3, 2] = -s * 22.0 * L
        b[:, 0, 3] = b[:, 3, 0] = -s * 13.0 * L
        b[:, 2, 1] = b[:, 1, 2] = s * 13.0 * L
        b[:, 1, 1] = b[:, 3, 3] = 4.0 * L**2
        b[:, 1, 3] = b[:, 3, 1] = -3.0 * L**2
        _put(M, idx, (m / 420.0)[:, None, None] * b)
    return M


def element_dofs(conn: np.ndarray) -> np.ndarray:
    """Global dof indices (n_e, 6 n_n) of the elements' n_n nodes (node-major, 6 per node:
    (n_e, 12) for beams, 18/24 for 3/4-node shells)."""
    conn = np.asarray(conn, dtype=np.int64)
    return (6 * conn[:, :, None] + np.arange(6)).reshape(conn.shape[0], -1)


def assemble(n_nodes: int, conn: np.ndarray, mats: np.ndarray) -> sp.csr_matrix:
    """Assemble global-axis element matrices (n_e, 6 n_n, 6 n_n) into a (6 n_nodes)² CSR
    matrix (COO → CSR; beams and shells alike)."""
    dofs = element_dofs(conn)
    rows = np.broadcast_to(dofs[:, :, None], mats.shape).ravel()
    cols = np.broadcast_to(dofs[:, None, :], mats.shape).ravel()
    n = 6 * n_nodes
    return sp.coo_matrix((mats.ravel(), (rows, cols)), shape=(n, n)).tocsr()


def assemble_beams(xyz: np.ndarray, beams: BeamSet,
                   shear: bool = True) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Global stiffness ``K`` [N/m, N m/rad] and consistent mass ``M`` [kg, kg m²] of all beams."""
    xyz = np.asarray(xyz, dtype=float)
    conn = np.asarray(beams.conn, dtype=np.int64)
    if conn.size and (conn.min() < 0 or conn.max() >= xyz.shape[0]):
        raise BeamError(f"element connectivity refers to nodes outside 0..{xyz.shape[0] - 1}")
    L, R = local_frames(xyz, conn, beams.orient)
    T = _transformation(R)
    Tt = T.transpose(0, 2, 1)
    Kg = Tt @ stiffness_local(L, beams, shear=shear) @ T
    Mg = Tt @ mass_local(L, beams) @ T
    K = assemble(xyz.shape[0], conn, Kg)
    M = assemble(xyz.shape[0], conn, Mg)
    return K, M


def _skew(r: np.ndarray) -> np.ndarray:
    """(n, 3) → (n, 3, 3) with ``S(r) θ = r × θ``."""
    S = np.zeros((r.shape[0], 3, 3))
    S[:, 0, 1], S[:, 0, 2] = -r[:, 2], r[:, 1]
    S[:, 1, 0], S[:, 1, 2] = r[:, 2], -r[:, 0]
    S[:, 2, 0], S[:, 2, 1] = -r[:, 1], r[:, 0]
    return S


def point_mass_matrix(n_nodes: int, nodes: np.ndarray, masses: np.ndarray,
                      offsets: np.ndarray | None = None,
                      inertias: np.ndarray | None = None) -> sp.csr_matrix:
    """Mass matrix of rigid offset point masses (see module docstring).

    Args:
        nodes: (n,) node each mass is attached to. masses: (n,) [kg].
        offsets: (n, 3) position of the mass relative to its node [m] (default 0).
        inertias: (n, 3, 3) inertia about the mass's own centre [kg m²] (default 0).
    """
    nodes = np.asarray(nodes, dtype=np.int64)
    m = np.asarray(masses, dtype=float)
    n = nodes.shape[0]
    r = np.zeros((n, 3)) if offsets is None else np.asarray(offsets, dtype=float)
    J = np.zeros((n, 3, 3)) if inertias is None else np.asarray(inertias, dtype=float)
    if n and (nodes.min() < 0 or nodes.max() >= n_nodes):
        raise BeamError(f"point mass attached to a node outside 0..{n_nodes - 1}")
    S = _skew(r)
    blk = np.zeros((n, 6, 6))
    eye = np.eye(3)
    blk[:, :3, :3] = m[:, None, None] * eye
    blk[:, :3, 3:] = -m[:, None, None] * S
    blk[:, 3:, :3] = m[:, None, None] * S
    blk[:, 3:, 3:] = J - m[:, None, None] * (S @ S)
    dofs = 6 * nodes[:, None] + np.arange(6)
    rows = np.broadcast_to(dofs[:, :, None], blk.shape).ravel()
    cols = np.broadcast_to(dofs[:, None, :], blk.shape).ravel()
    N = 6 * n_nodes
    return sp.coo_matrix((blk.ravel(), (rows, cols)), shape=(N, N)).tocsr()


def rigid_body_modes(xyz: np.ndarray, ref: np.ndarray | None = None) -> np.ndarray:
    """Rigid-body displacement fields (6 n_nodes, 6): x, y, z translations, rotations about
    axes through ``ref`` (default origin): ``u = e_k × (x - ref)``, ``θ = e_k``."""
    xyz = np.asarray(xyz, dtype=float)
    p = xyz - (np.zeros(3) if ref is None else np.asarray(ref, dtype=float))
    n = xyz.shape[0]
    Rm = np.zeros((n, 6, 6))
    for k in range(3):
        Rm[:, k, k] = 1.0
        e = np.zeros(3)
        e[k] = 1.0
        Rm[:, :3, 3 + k] = np.cross(e, p)
        Rm[:, 3 + k, 3 + k] = 1.0
    return Rm.reshape(6 * n, 6)


def strain_operator(xyz: np.ndarray, beams: BeamSet, elements: np.ndarray, xi: np.ndarray,
                    fibre_yz: np.ndarray, shear: bool = True) -> np.ndarray:
    """Rows (n_g, 12) mapping each selected element's global nodal dof (order of
    :func:`element_dofs`) to axial strain [m/m] at position ``ξ ∈ [0, 1]`` along the element and
    section fibre ``(y_f, z_f)`` [m] in local axes (module docstring, tension positive)."""
    el = np.asarray(elements, dtype=np.int64)
    sub = BeamSet(**{f: getattr(beams, f)[el] for f in BeamSet.__dataclass_fields__})
    L, R = local_frames(np.asarray(xyz, dtype=float), sub.conn, sub.orient)
    Kl = stiffness_local(L, sub, shear=shear)
    T = _transformation(R)
    xi = np.asarray(xi, dtype=float)
    yf, zf = np.asarray(fibre_yz, dtype=float).T
    sel = np.zeros((el.shape[0], 12))
    sel[:, 6] = 1.0 / sub.A
    sel[:, 5] = (1.0 - xi) * yf / sub.Iz
    sel[:, 11] = -xi * yf / sub.Iz
    sel[:, 4] = -(1.0 - xi) * zf / sub.Iy
    sel[:, 10] = xi * zf / sub.Iy
    sel /= sub.E[:, None]
    return np.einsum("ei,eij,ejk->ek", sel, Kl, T)
