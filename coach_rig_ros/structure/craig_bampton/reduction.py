r"""The Craig-Bampton reduction and the Adams-style orthonormalisation.

Partition the FE dof into boundary ``b`` (the 6 dof of every interface node) and interior ``i``
(thesis eq. 31). The reduction basis (thesis eq. 40)

.. math::
    u = W q, \qquad W = \begin{bmatrix} I & 0 \\ Ψ & Φ \end{bmatrix}, \qquad
    Ψ = -K_{ii}^{-1} K_{ib}, \qquad (K_{ii} - ω_j^2 M_{ii}) φ_j = 0

holds the static constraint modes ``Ψ`` (one sparse LU factorisation of ``K_ii``, ``splu``) and
the fixed-interface normal modes ``Φ`` (shift-invert Lanczos, ``eigsh`` with a slightly negative
shift, by count or up to a cut-off frequency), mass-normalised. Projection gives
``K_cb = Wᵀ K W`` (block-diagonal: ``K_bb + K_bi Ψ`` and ``diag(ω²)``) and
``M_cb = Wᵀ M W`` (thesis eqs. 41-43).

**Orthonormalisation** (Adams, thesis eqs. 45-47): dependent basis vectors are filtered first —
``M_cb = V diag(μ) Vᵀ``, directions with ``μ < dependency_tol · max μ`` are dropped and
``T = V_k diag(μ_k)^{-1/2}``; then the reduced eigenproblem ``Tᵀ K_cb T x = λ x`` is solved
(dense ``eigh``) and ``N = T X`` so that ``Nᵀ M_cb N = I`` and ``Nᵀ K_cb N = diag(ω²)``.
Modes with ``ω < 2π · rigid_tol_hz`` are the rigid-body modes (exactly ``expected_rigid`` = 6
for the free-free body, else an error); their subspace is replaced by the clean rigid-body basis
``q = [R_b; 0]`` (``R_b`` = rigid motion of the boundary dof; the interior follows exactly, since
``Ψ R_b = R_i``), mass-normalised: three translations ``1/√m`` and three rotations about the
principal axes through the CoG. The check ``max |Nᵀ M_cb N - I| ≤ mass_tol`` (1e-8) is enforced.

:func:`fixed_interface_modes` is looked up here at call time by :func:`reduce`: a test that
replaces it patches this module (``craig_bampton.reduction``), not the package.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.structure.beam import rigid_body_modes
from coach_rig_ros.structure.threads import blas_threads


class CraigBamptonError(CoachRigError):
    """Reduction failure (singular interior, wrong rigid-body count, lost orthonormality)."""


@dataclass(frozen=True)
class CBOptions(ConfigModel):
    """Craig-Bampton settings.

    Attributes:
        n_modes: number of fixed-interface normal modes (used if ``cutoff_hz`` is None).
        cutoff_hz: keep all fixed-interface modes up to this frequency [Hz] instead.
        sigma_hz: shift ``σ = -(2π sigma_hz)²`` of the shift-invert eigensolver.
        rigid_tol_hz: orthonormalised modes below this frequency are rigid-body modes.
        expected_rigid: required number of rigid-body modes (None: do not check).
        dependency_tol: relative eigenvalue of M_cb below which a direction is dependent.
        mass_tol: tolerance on ``max |Nᵀ M_cb N - I|``.
    """

    n_modes: int = 170
    cutoff_hz: float | None = None
    sigma_hz: float = 0.1
    rigid_tol_hz: float = 0.05
    expected_rigid: int | None = 6
    dependency_tol: float = 1e-12
    mass_tol: float = 1e-8

    invalid: ClassVar[type[Exception]] = CraigBamptonError
    invalid_prefix: ClassVar[str] = "CB options: "

    def validate(self) -> None:
        if self.cutoff_hz is None and self.n_modes < 1:
            raise ValueError("n_modes must be >= 1")
        if self.cutoff_hz is not None and not self.cutoff_hz > 0:
            raise ValueError("cutoff_hz must be > 0")


@dataclass(frozen=True)
class CBReduction:
    """Craig-Bampton matrices of an FE model.

    Attributes:
        boundary: (n_b,) boundary dof; interior: (n_i,) interior dof (ascending).
        Psi: (n_i, n_b) constraint modes (interior part). Phi: (n_i, m) fixed-interface modes.
        fixed_hz: (m,) fixed-interface frequencies [Hz].
        K_cb, M_cb: reduced matrices (n_b + m)².
        N: (n_b + m, n_q) orthonormalisation; frequencies_hz: (n_q,); n_rigid; n_dropped:
        dependent directions filtered out.
    """

    boundary: np.ndarray
    interior: np.ndarray
    Psi: np.ndarray
    Phi: np.ndarray
    fixed_hz: np.ndarray
    K_cb: np.ndarray
    M_cb: np.ndarray
    N: np.ndarray
    frequencies_hz: np.ndarray
    n_rigid: int
    n_dropped: int

    def basis_rows(self, dofs: np.ndarray) -> np.ndarray:
        """Rows of the orthonormalised physical basis ``Ψ* = W N`` at the global ``dofs``."""
        return self.cb_rows(dofs) @ self.N

    def cb_rows(self, dofs: np.ndarray) -> np.ndarray:
        """Rows of the Craig-Bampton basis ``W`` (before orthonormalisation) at ``dofs``."""
        dofs = np.asarray(dofs, dtype=np.int64)
        nb = self.boundary.size
        W = np.zeros((dofs.size, nb + self.Phi.shape[1]))
        bpos = np.searchsorted(self.boundary, dofs)
        isb = (bpos < nb) & (self.boundary[np.minimum(bpos, nb - 1)] == dofs)
        W[np.flatnonzero(isb), bpos[isb]] = 1.0
        ipos = np.searchsorted(self.interior, dofs[~isb])
        W[np.flatnonzero(~isb), :nb] = self.Psi[ipos]
        W[np.flatnonzero(~isb), nb:] = self.Phi[ipos]
        return W


def fixed_interface_modes(K_ii: sp.csc_matrix, M_ii: sp.csc_matrix, n_modes: int,
                          cutoff_hz: float | None, sigma_hz: float) -> tuple[np.ndarray, ...]:
    """Fixed-interface modes (ω² ascending, mass-normalised Φ) by count or cut-off."""
    n = K_ii.shape[0]
    sigma = -(2 * np.pi * sigma_hz) ** 2
    try:
        lu = spla.splu((K_ii - sigma * M_ii).tocsc())
    except RuntimeError as exc:
        raise CraigBamptonError(f"interior stiffness K_ii is singular: {exc}") from None
    opinv = spla.LinearOperator(K_ii.shape, matvec=lu.solve, dtype=float)
    v0 = np.random.default_rng(12345).standard_normal(n)  # deterministic Lanczos start
    k = min(n_modes if cutoff_hz is None else 60, n - 2)
    while True:
        try:
            w2, phi = spla.eigsh(K_ii, k=k, M=M_ii, sigma=sigma, which="LM", OPinv=opinv,
                                 v0=v0)
        except (RuntimeError, spla.ArpackError) as exc:
            raise CraigBamptonError(f"fixed-interface eigen-solution failed: {exc}") from None
        order = np.argsort(w2)
        w2, phi = w2[order], phi[:, order]
        if cutoff_hz is None or w2[-1] > (2 * np.pi * cutoff_hz) ** 2 or k >= n - 2:
            break
        k = min(2 * k, n - 2)
    if cutoff_hz is not None:
        keep = w2 <= (2 * np.pi * cutoff_hz) ** 2
        w2, phi = w2[keep], phi[:, keep]
    if w2.size and w2[0] <= 0:
        raise CraigBamptonError("interior stiffness K_ii is singular (a mechanism remains with "
                                "the interface fixed); add interface points or connect members")
    mm = np.einsum("ij,ij->j", phi, M_ii @ phi)
    return w2, phi / np.sqrt(mm)


def reduce(K: sp.spmatrix, M: sp.spmatrix, boundary: np.ndarray, xyz: np.ndarray,
           options: CBOptions) -> CBReduction:
    """Craig-Bampton reduction and orthonormalisation (module docstring)."""
    with blas_threads():
        return _reduce(K, M, boundary, xyz, options)


def _reduce(K: sp.spmatrix, M: sp.spmatrix, boundary: np.ndarray, xyz: np.ndarray,
            options: CBOptions) -> CBReduction:
    n = K.shape[0]
    b = np.unique(np.asarray(boundary, dtype=np.int64))
    interior = np.setdiff1d(np.arange(n), b)
    K, M = sp.csr_matrix(K), sp.csr_matrix(M)
    K_ii = K[interior][:, interior].tocsc()
    M_ii = M[interior][:, interior].tocsc()
    K_ib = K[interior][:, b]
    M_ib = M[interior][:, b]
    try:
        lu = spla.splu(K_ii)
    except RuntimeError as exc:
        raise CraigBamptonError(f"interior stiffness K_ii is singular: {exc}") from None
    Psi = -lu.solve(K_ib.toarray())
    w2, Phi = fixed_interface_modes(K_ii, M_ii, options.n_modes, options.cutoff_hz,
                                    options.sigma_hz)
    nb, m = b.size, Phi.shape[1]
    K_bb = K[b][:, b].toarray()
    M_bb = M[b][:, b].toarray()
    MiiPsi = M_ii @ Psi
    M_cc = M_bb + M_ib.T @ Psi + Psi.T @ M_ib.toarray() + Psi.T @ MiiPsi
    M_nc = Phi.T @ (M_ib.toarray() + MiiPsi)
    K_cc = K_bb + K_ib.T @ Psi
    K_nn = Phi.T @ (K_ii @ Phi)
    M_nn = Phi.T @ (M_ii @ Phi)
    K_cb = np.zeros((nb + m, nb + m))
    M_cb = np.zeros((nb + m, nb + m))
    K_cb[:nb, :nb], K_cb[nb:, nb:] = K_cc, K_nn
    M_cb[:nb, :nb], M_cb[nb:, nb:] = M_cc, M_nn
    M_cb[nb:, :nb], M_cb[:nb, nb:] = M_nc, M_nc.T
    K_cb = 0.5 * (K_cb + K_cb.T)
    M_cb = 0.5 * (M_cb + M_cb.T)
    N, f, n_rigid, n_dropped = _orthonormal_modes(K_cb, M_cb, b, xyz, options)
    return CBReduction(boundary=b, interior=interior, Psi=Psi, Phi=Phi,
                       fixed_hz=np.sqrt(w2) / (2 * np.pi), K_cb=K_cb, M_cb=M_cb, N=N,
                       frequencies_hz=f, n_rigid=n_rigid, n_dropped=n_dropped)


def _orthonormal_modes(K_cb: np.ndarray, M_cb: np.ndarray, boundary: np.ndarray,
                       xyz: np.ndarray, options: CBOptions
                       ) -> tuple[np.ndarray, np.ndarray, int, int]:
    """:func:`orthonormalise` with frequencies [Hz] (rigid-body modes exactly 0)."""
    N, lam, n_rigid, n_dropped = orthonormalise(K_cb, M_cb, boundary, xyz, options)
    f = np.sqrt(np.clip(lam, 0.0, None)) / (2 * np.pi)
    f[:n_rigid] = 0.0
    return N, f, n_rigid, n_dropped


def orthonormalise(K_cb: np.ndarray, M_cb: np.ndarray, boundary: np.ndarray, xyz: np.ndarray,
                   options: CBOptions) -> tuple[np.ndarray, np.ndarray, int, int]:
    """Adams-style orthonormalisation: returns ``N``, eigenvalues ω², rigid count, dropped.

    Numerics: the CB coordinates are first equilibrated by ``D = diag(M_cb)^{-1/2}`` (interface
    rotations with little inertia make ``M_cb`` badly scaled); after the rigid-body subspace is
    replaced, the flexible modes ``P`` are projected M-orthogonal to it and refined by one
    Rayleigh-Ritz step -- the generalised eigenproblem ``(Pᵀ K_cb P) Z = (Pᵀ M_cb P) Z Λ``
    (Cholesky-based ``eigh``), ``P ← P Z`` -- so that ``Nᵀ M_cb N = I`` holds to round-off. The
    step is repeated once only when the projection had moved ``P`` off M-orthonormality by more
    than ``1e-6`` (``Pᵀ M_cb P`` off the identity): from a basis that close, a second step
    changes the frequencies by round-off (about 1e-11 on the default body) at the cost of the
    first, and the cut bodies of the mode ladder are bought by this routine alone.
    """
    dm = np.diag(M_cb).copy()
    d = np.where(dm > 0, 1.0 / np.sqrt(np.where(dm > 0, dm, 1.0)), 1.0)
    Ms = d[:, None] * M_cb * d[None, :]
    Ks = d[:, None] * K_cb * d[None, :]
    mu, V = sla.eigh(Ms)
    keep = mu > options.dependency_tol * mu.max()
    T = V[:, keep] / np.sqrt(mu[keep])
    n_dropped = int((~keep).sum())
    lam, X = sla.eigh(T.T @ Ks @ T)
    N = d[:, None] * (T @ X)
    rigid = lam < (2 * np.pi * options.rigid_tol_hz) ** 2
    n_rigid = int(rigid.sum())
    if options.expected_rigid is not None and n_rigid != options.expected_rigid:
        raise CraigBamptonError(
            f"orthonormalised body has {n_rigid} rigid-body modes below "
            f"{options.rigid_tol_hz} Hz, expected {options.expected_rigid} "
            f"(lowest frequencies {np.sqrt(np.abs(lam[:8])) / (2 * np.pi)} Hz)")
    if n_rigid == 6:
        N[:, :6] = _rigid_basis(M_cb, boundary, xyz)
        lam[:6] = 0.0
    Nr, P = N[:, :n_rigid], N[:, n_rigid:]
    for _ in range(2):
        P = P - Nr @ (Nr.T @ M_cb @ P)
        C = P.T @ M_cb @ P
        A = P.T @ K_cb @ P
        lf, Z = sla.eigh(0.5 * (A + A.T), 0.5 * (C + C.T))
        P = P @ Z
        if not np.abs(C - np.eye(C.shape[0])).max() > 1e-6:
            break
    N = np.hstack([Nr, P])
    lam = np.concatenate([lam[:n_rigid], lf])
    err = float(np.abs(N.T @ M_cb @ N - np.eye(N.shape[1])).max())
    if err > options.mass_tol:
        raise CraigBamptonError(f"orthonormalised modal mass deviates from identity by {err:.2e}"
                                f" (> mass_tol {options.mass_tol:.0e})")
    return N, lam, n_rigid, n_dropped


def _rigid_basis(M_cb: np.ndarray, boundary: np.ndarray, xyz: np.ndarray) -> np.ndarray:
    """Mass-normalised rigid-body modes in CB coordinates: translations, principal rotations."""
    n_cb = M_cb.shape[0]
    R = rigid_body_modes(xyz)[boundary]
    Q = np.zeros((n_cb, 6))
    Q[:boundary.size] = R
    Mq = Q.T @ M_cb @ Q
    mass = Mq[0, 0]
    S = Mq[:3, 3:] / mass
    cog = np.array([S[1, 2], S[2, 0], S[0, 1]])
    Q[:boundary.size] = rigid_body_modes(xyz, cog)[boundary]
    Mq = Q.T @ M_cb @ Q
    Jc, axes = np.linalg.eigh(Mq[3:, 3:])
    out = np.zeros((n_cb, 6))
    out[:, :3] = Q[:, :3] / np.sqrt(mass)
    out[:, 3:] = (Q[:, 3:] @ axes) / np.sqrt(Jc)
    return out
