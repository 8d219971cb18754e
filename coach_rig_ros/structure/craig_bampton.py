r"""Craig-Bampton reduction with Adams-style orthonormalisation → :class:`FlexBody`.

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

Outputs (with ``Ψ* = W N``): point modes = rows of ``Ψ*`` at the points' nodes; gauge strain
modes = :func:`coach_rig_ros.structure.beam.strain_operator` rows times the gauge element's
rows of ``Ψ*``; gravity modes ``G_d = Ψ*ᵀ M r_d`` for unit translation fields ``r_d``.

**Mode ladder** (:func:`truncate`, :class:`CBLadder`): the basis of ``n`` fixed-interface modes
is the leading ``n_b + n`` columns of the basis of ``N >= n`` modes (``Φ`` is sorted by
frequency, ``Ψ`` does not depend on the count), so ``K_cb``, ``M_cb`` and every output row of
the n-mode body are leading sub-blocks of the N-mode ones; only the dense orthonormalisation
(size ``n_b + n``) is redone, no LU, no Lanczos. One reduction serves every kept-mode count.

Flex bodies are cached on disk as ``.npz`` keyed by a SHA-256 of every input (matrices,
interface dof, options, points, strain operators, code version), written atomically (temporary
file + ``os.replace``) and verified on load (key and content checksum); a corrupt file is
rebuilt. Beside them, the largest reduction of a model (the same key without the mode count) is
kept as a :class:`CBLadder` file, from which :func:`build_flex_body` cuts every smaller count.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import json
import logging
import os
import tempfile
import threading
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.structure.beam import element_dofs, rigid_body_modes, strain_operator
from coach_rig_ros.structure.bodyinwhite import BodyModel
from coach_rig_ros.structure.flexbody import FlexBody
from coach_rig_ros.structure.threads import blas_threads

try:
    import fcntl
except ImportError:  # not POSIX: no inter-process lock
    fcntl = None  # type: ignore[assignment]

log = logging.getLogger(__name__)

CACHE_VERSION = "cb-v2"

LADDER_GAP = 1e-6
"""Smallest relative gap ``(f_{n+1} - f_n) / f_{n+1}`` of the fixed-interface frequencies at
which an N-mode reduction is cut to ``n`` modes by :func:`build_flex_body`. Eigenvectors are
fixed only up to rotation inside a cluster of equal frequencies, so a cut through a cluster
would keep another subspace than a direct n-mode eigen-solution picks; such counts are solved
directly. Above the gap, Ritz vectors accurate to a residual ``ε |λ|`` differ between the two
solutions by about ``ε / gap`` (1e-10 here), their Rayleigh quotients by its square."""


class CraigBamptonError(CoachRigError):
    """Reduction failure (singular interior, wrong rigid-body count, lost orthonormality)."""


@dataclass(frozen=True)
class CBOptions:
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


def truncate(red: CBReduction, n_modes: int, xyz: np.ndarray,
             options: CBOptions) -> CBReduction:
    r"""The reduction with ``n_modes`` of the ``N >= n_modes`` fixed-interface modes of ``red``.

    No new eigen-solution: ``Φ``, ``fixed_hz``, ``K_cb`` and ``M_cb`` are sliced and only the
    orthonormalisation is redone (dense, size ``n_b + n``; ``xyz`` and ``options`` as for
    :func:`reduce`).

    Why the sub-blocks are exact. The fixed-interface modes are the eigenpairs of
    ``(K_ii, M_ii)`` in ascending ``ω``, so the n lowest are the first n columns of the N
    lowest, ``Φ_N = [Φ_n, Φ_r]``; the constraint modes ``Ψ = -K_ii⁻¹ K_ib`` do not depend on
    the count. Hence, with ``E_n = [I_{n_b+n}; 0]`` selecting the leading columns,

    .. math::
        W_n = \begin{bmatrix} I & 0 \\ Ψ & Φ_n \end{bmatrix} = W_N E_n, \qquad
        K_{cb}^{(n)} = W_n^T K W_n = E_n^T (W_N^T K W_N) E_n, \qquad
        M_{cb}^{(n)} = E_n^T M_{cb}^{(N)} E_n

    -- the leading principal ``(n_b + n)`` sub-blocks, block by block: ``K_bb + K_bi Ψ`` and the
    boundary mass do not involve ``Φ``, ``Φ_nᵀ K_ii Φ_n = diag(ω_1², …, ω_n²)``, and the mass
    coupling ``Φ_nᵀ (M_ib + M_ii Ψ)`` is the first n rows of the N-mode one. The outputs are
    linear in the columns of ``W`` likewise: point and gauge rows ``W_n[p] = W_N[p] E_n``,
    gravity loads ``W_nᵀ M r_d = E_nᵀ W_Nᵀ M r_d`` (:class:`CBLadder`). The rigid-body basis
    ``[R_b; 0]`` lives on the boundary rows alone, so it is the same for every count. What the
    slices cannot reproduce is what a direct n-mode solve leaves arbitrary: the sign of each
    ``φ_j`` (a ``diag(±1)`` congruence of ``K_cb``, ``M_cb`` that changes the orthonormalised
    modes ``Ψ* = W N`` by a sign per mode, not their span) and the choice of vectors inside a
    cluster of equal frequencies cut at ``n`` (:data:`LADDER_GAP`). The orthonormalised
    frequencies and the spans of ``Ψ*`` are therefore those of the direct n-mode reduction to
    round-off (``tests/structure/test_mode_ladder.py``).
    """
    m = red.Phi.shape[1]
    if not 0 <= n_modes <= m:
        raise CraigBamptonError(f"cannot truncate a {m}-mode reduction to {n_modes} modes")
    k = red.boundary.size + n_modes
    K_cb, M_cb = red.K_cb[:k, :k].copy(), red.M_cb[:k, :k].copy()
    with blas_threads():
        N, f, n_rigid, n_dropped = _orthonormal_modes(K_cb, M_cb, red.boundary, xyz, options)
    return CBReduction(boundary=red.boundary, interior=red.interior, Psi=red.Psi,
                       Phi=red.Phi[:, :n_modes], fixed_hz=red.fixed_hz[:n_modes], K_cb=K_cb,
                       M_cb=M_cb, N=N, frequencies_hz=f, n_rigid=n_rigid, n_dropped=n_dropped)


def separated_cut(fixed_hz: np.ndarray, n_modes: int, gap: float | None = None) -> bool:
    """Cutting the ascending ``fixed_hz`` after ``n_modes`` keeps whole clusters: the next
    frequency is more than ``gap`` (relative; default :data:`LADDER_GAP`) above the last kept
    one, or none is left. False when there are fewer than ``n_modes``."""
    if n_modes >= fixed_hz.size or n_modes == 0:
        return 0 <= n_modes <= fixed_hz.size
    hi, lo = float(fixed_hz[n_modes]), float(fixed_hz[n_modes - 1])
    return hi - lo > (LADDER_GAP if gap is None else gap) * hi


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


# ------------------------------------------------------------------------------- flex body


@dataclass(frozen=True)
class FlexBuild:
    """A :class:`FlexBody` with build diagnostics.

    Attributes:
        flex: the body.
        cache_hit: read from the body's own cache file.
        cache_file: the file it was read from or written to (the :class:`CBLadder` file for a
            body cut from a larger reduction); None without the cache.
        seconds: build time in this call (0 for the body's own cache file).
        n_fixed_modes, fixed_interface_hz: the body's fixed-interface modes.
        n_dropped: dependent directions filtered out; point_snap_m: sensor point snap distances.
        solved: this call ran a new eigen-solution (sparse LU + Lanczos); False for a cache
            hit and for a body cut from a cached reduction.
        truncated_from: ``N`` when the body was cut from an ``N > n_fixed_modes``-mode
            reduction (:func:`truncate`), None for a direct reduction.
    """

    flex: FlexBody
    cache_hit: bool
    cache_file: Path | None
    seconds: float
    n_fixed_modes: int
    fixed_interface_hz: np.ndarray
    n_dropped: int
    point_snap_m: np.ndarray
    solved: bool = False
    truncated_from: int | None = None


@dataclass(frozen=True)
class CBLadder:
    """An N-mode reduction as the flex bodies of every count ``n <= N`` need it.

    The Craig-Bampton matrices and the flex-body outputs in CB coordinates ``q`` (``u = W q``,
    before the orthonormalisation ``q = N η``): ``point_rows`` = rows of ``W`` at the points'
    dof (n_p, 6, n_b + N), ``gauge_rows`` = strain operators times ``W``'s rows at the gauge
    elements (n_g, n_b + N), ``gravity_rows`` = ``Wᵀ M r_d`` for the unit translation fields
    (3, n_b + N). The n-mode body takes the leading ``n_b + n`` columns of each
    (:func:`truncate` for why that is exact) and its own orthonormalisation: a few MB on disk
    for the default body, where ``Ψ`` and ``Φ`` would take the size of the FE model.
    """

    boundary: np.ndarray
    fixed_hz: np.ndarray
    K_cb: np.ndarray
    M_cb: np.ndarray
    point_rows: np.ndarray
    gauge_rows: np.ndarray
    gravity_rows: np.ndarray

    @property
    def n_modes(self) -> int:
        return int(self.fixed_hz.size)

    @classmethod
    def of(cls, red: CBReduction, M: sp.csr_matrix, nodes: np.ndarray, S: np.ndarray,
           gdofs: np.ndarray) -> CBLadder:
        """The ladder of ``red`` for the output points ``nodes`` and gauges (``S``, their
        element dof ``gdofs``)."""
        n_cb = red.K_cb.shape[0]
        pdofs = (6 * nodes[:, None] + np.arange(6)).ravel()
        point_rows = red.cb_rows(pdofs).reshape(nodes.size, 6, n_cb)
        if S.shape[0]:
            rows = red.cb_rows(gdofs.ravel()).reshape(S.shape[0], 12, n_cb)
            gauge_rows = np.einsum("gk,gkq->gq", S, rows)
        else:
            gauge_rows = np.zeros((0, n_cb))
        gravity_rows = np.zeros((3, n_cb))
        for d in range(3):
            r = np.zeros(M.shape[0])
            r[d::6] = 1.0
            fvec = M @ r
            gravity_rows[d] = np.concatenate([fvec[red.boundary] + red.Psi.T @ fvec[red.interior],
                                              red.Phi.T @ fvec[red.interior]])
        return cls(red.boundary, red.fixed_hz, red.K_cb, red.M_cb, point_rows, gauge_rows,
                   gravity_rows)

    def count(self, options: CBOptions) -> int | None:
        """The fixed-interface modes the body of ``options`` keeps, when this ladder holds
        exactly them (enough modes, a cut outside any cluster: :func:`separated_cut`), else
        None. By cut-off: only when a mode above it is known (so none below it is missing)."""
        f = self.fixed_hz
        if options.cutoff_hz is None:
            n = options.n_modes
        elif f.size and f[-1] > options.cutoff_hz:
            n = int(np.count_nonzero(f <= options.cutoff_hz))
        else:
            return None
        return n if separated_cut(f, n) else None

    def modes(self, n_modes: int, xyz: np.ndarray, options: CBOptions
              ) -> tuple[np.ndarray, np.ndarray, int, int]:
        """Orthonormalisation of the leading ``n_b + n_modes`` block: ``N``, frequencies [Hz],
        rigid count, dropped directions."""
        k = self.boundary.size + n_modes
        return _orthonormal_modes(self.K_cb[:k, :k].copy(), self.M_cb[:k, :k].copy(),
                                  self.boundary, xyz, options)

    def outputs(self, N: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Point modes (n_p, 6, n_q), gauge strain modes (n_g, n_q), gravity modes (3, n_q)
        of the body whose orthonormalisation is ``N`` (its rows: the leading CB columns)."""
        k = N.shape[0]
        return self.point_rows[:, :, :k] @ N, self.gauge_rows[:, :k] @ N, \
            self.gravity_rows[:, :k] @ N

    def arrays(self) -> dict[str, np.ndarray]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def default_cache_dir() -> Path:
    """``$COACH_RIG_CACHE`` or ``~/.cache/coach_rig_ros``."""
    env = os.environ.get("COACH_RIG_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "coach_rig_ros"


def _gauge_operators(model: BodyModel) -> tuple[np.ndarray, np.ndarray]:
    if not model.gauges:
        return np.zeros((0, 12)), np.zeros((0, 12), dtype=np.int64)
    el = np.array([g.element for g in model.gauges])
    S = strain_operator(model.xyz, model.beams, el, np.array([g.xi for g in model.gauges]),
                        np.array([g.fibre_yz for g in model.gauges]),
                        shear=model.config.shear_deformation)
    return S, element_dofs(model.beams.conn[el])


@functools.cache
def _code_fingerprint() -> bytes:
    """Digest of the reduction code itself: a cache entry written by other code (an edit of
    this package between runs) never matches, even for identical K and M."""
    h = hashlib.sha256()
    here = Path(__file__).resolve().parent
    for name in ("craig_bampton.py", "beam.py", "modeshapes.py", "flexbody.py"):
        f = here / name
        if f.is_file():
            h.update(f.read_bytes())
    return h.digest()


def _digest(parts: list[Any]) -> str:
    h = hashlib.sha256(CACHE_VERSION.encode())
    h.update(_code_fingerprint())
    for p in parts:
        if isinstance(p, np.ndarray):
            a = np.ascontiguousarray(p)
            h.update(str((a.dtype.str, a.shape)).encode())
            h.update(a.tobytes())
        else:
            h.update(repr(p).encode())
    return h.hexdigest()


def _content_checksum(arrays: Mapping[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for k in sorted(arrays):
        if k == "checksum":
            continue
        a = np.ascontiguousarray(arrays[k])
        h.update(k.encode())
        h.update(str((a.dtype.str, a.shape)).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _write_npz(path: Path, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any]) -> None:
    """``arrays`` + JSON ``meta`` + content checksum, written atomically."""
    out = dict(arrays)
    out["meta"] = np.frombuffer(json.dumps(dict(meta)).encode(), dtype=np.uint8)
    out["checksum"] = np.frombuffer(_content_checksum(out).encode(), dtype=np.uint8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.stem, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **out)  # type: ignore[arg-type]  # numpy's stub: **kwds vs allow_pickle
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _read_npz(path: Path, key: str) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Arrays and meta of a :func:`_write_npz` file whose meta ``key`` is ``key`` (raises on a
    checksum or key mismatch)."""
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    if bytes(arrays["checksum"]).decode() != _content_checksum(arrays):
        raise ValueError("content checksum mismatch")
    meta = json.loads(bytes(arrays["meta"]).decode())
    if meta["key"] != key:
        raise ValueError("cache key mismatch")
    return arrays, meta


def _save(path: Path, fb: FlexBuild) -> None:
    f = fb.flex
    meta = {"key": f.config_hash, "n_rigid": f.n_rigid, "point_names": list(f.point_names),
            "gauge_names": list(f.gauge_names), "mass": f.mass, "n_fe_dof": f.n_fe_dof,
            "n_fixed_modes": fb.n_fixed_modes, "n_dropped": fb.n_dropped,
            "n_interface": f.n_interface}
    _write_npz(path, {
        "frequencies_hz": f.frequencies_hz, "point_xyz": f.point_xyz,
        "point_modes": f.point_modes, "gauge_strain_modes": f.gauge_strain_modes,
        "gravity_modes": f.gravity_modes, "cog": f.cog, "inertia": f.inertia,
        "fixed_interface_hz": fb.fixed_interface_hz, "point_snap_m": fb.point_snap_m}, meta)


def _load(path: Path, key: str) -> FlexBuild | None:
    """Cached build, or None if missing; corrupt or mismatching files are reported and ignored."""
    if not path.exists():
        return None
    try:
        arrays, meta = _read_npz(path, key)
        flex = FlexBody(
            frequencies_hz=arrays["frequencies_hz"], n_rigid=int(meta["n_rigid"]),
            point_names=tuple(meta["point_names"]), point_xyz=arrays["point_xyz"],
            point_modes=arrays["point_modes"], gauge_names=tuple(meta["gauge_names"]),
            gauge_strain_modes=arrays["gauge_strain_modes"],
            gravity_modes=arrays["gravity_modes"], mass=float(meta["mass"]),
            cog=arrays["cog"], inertia=arrays["inertia"], n_fe_dof=int(meta["n_fe_dof"]),
            config_hash=key, n_interface=int(meta["n_interface"]))
    except Exception as exc:
        log.warning("flex-body cache %s is corrupt (%s); rebuilding", path, exc)
        return None
    return FlexBuild(flex=flex, cache_hit=True, cache_file=path, seconds=0.0,
                     n_fixed_modes=int(meta["n_fixed_modes"]),
                     fixed_interface_hz=arrays["fixed_interface_hz"],
                     n_dropped=int(meta["n_dropped"]), point_snap_m=arrays["point_snap_m"])


def _load_ladder(path: Path, key: str) -> CBLadder | None:
    """The cached ladder, or None (missing; a corrupt one is reported and ignored)."""
    if not path.exists():
        return None
    try:
        arrays, _meta = _read_npz(path, key)
        return CBLadder(**{f.name: arrays[f.name] for f in dataclasses.fields(CBLadder)})
    except Exception as exc:
        log.warning("reduction cache %s is corrupt (%s); ignoring it", path, exc)
        return None


_LOCKS: dict[str, threading.Lock] = {}
_LOCKS_GUARD = threading.Lock()


@contextlib.contextmanager
def _ladder_lock(path: Path, key: str) -> Iterator[None]:
    """Exclusive use of one model's ladder: threads of this process (a lock per key) and other
    processes on the cache directory (``flock`` on ``path``, where available), so parallel
    builds of counts of one model wait for one eigen-solution instead of each running their
    own."""
    with _LOCKS_GUARD:
        lock = _LOCKS.setdefault(key, threading.Lock())
    with lock, contextlib.ExitStack() as stack:
        if fcntl is not None:
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                fh = stack.enter_context(open(path, "a"))
            except OSError as exc:
                log.warning("cannot lock %s (%s); building without it", path, exc)
            else:
                fcntl.flock(fh, fcntl.LOCK_EX)
                stack.callback(fcntl.flock, fh, fcntl.LOCK_UN)
        yield


def build_flex_body(model: BodyModel, options: CBOptions | None = None,
                    sensor_points: Mapping[str, Any] | None = None,
                    cache_dir: str | Path | None = None, use_cache: bool = True,
                    reduce_modes: int = 0) -> FlexBuild:
    """Reduce ``model`` to a :class:`FlexBody` with the attachment points as interface nodes.

    Look-up order (with the cache): the body's own file (key: every input); else the model's
    :class:`CBLadder` file (key: every input but the mode count) when it holds at least the
    requested modes with a separated cut -- the body is then cut from it (:func:`truncate`,
    ``truncated_from`` set; not written as the body's own file, which holds direct reductions
    only); else a new eigen-solution, which replaces the ladder when it has more modes.

    Args:
        model: body-in-white FE model (its attachment points become the CB interface, 6 dof
            each, listed first in ``point_names``).
        options: CB settings (default: 170 fixed-interface modes).
        sensor_points: extra output points ``name -> (x, y, z)`` [m], snapped to the nearest
            node (``FlexBuild.point_snap_m`` holds the snap distances).
        cache_dir: cache directory (default :func:`default_cache_dir`); ``use_cache=False``
            neither reads nor writes it.
        reduce_modes: fixed-interface modes to solve for when a new eigen-solution is needed
            (0 or fewer than ``options.n_modes``: that count; ignored with ``cutoff_hz``). A
            caller about to build several counts of one model (the diagnosis's mode ladder, the
            mode study) passes the largest, so one eigen-solution serves them all.
    """
    opts = options or CBOptions()
    try:
        opts.validate()
    except ValueError as exc:
        raise CraigBamptonError(f"CB options: {exc}") from None
    sensors = dict(sensor_points or {})
    dup = set(sensors) & set(model.point_names)
    if dup:
        raise CraigBamptonError(f"sensor point {sorted(dup)[0]!r} clashes with an attachment "
                                "point name")
    names = list(model.point_names) + list(sensors)
    nodes = list(model.point_nodes)
    snap = [0.0] * len(model.point_names)
    for p in sensors.values():
        nd, d = model.nearest_node(p)
        nodes.append(nd)
        snap.append(d)
    nodes_a = np.asarray(nodes, dtype=np.int64)
    S, gdofs = _gauge_operators(model)
    K, M = model.K.tocsr(), model.M.tocsr()
    inputs = [K.data, K.indices, K.indptr, M.data, M.indices, M.indptr, model.xyz,
              model.point_nodes, names, nodes_a, S, gdofs, [g.name for g in model.gauges]]
    base = _digest(inputs)
    key = _digest([base, repr(opts)])
    ladder_key = _digest(["ladder", base, repr(dataclasses.replace(opts, n_modes=0,
                                                                   cutoff_hz=None))])
    cdir = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    path = cdir / f"flexbody-{key[:32]}.npz"
    ladder_path = cdir / f"cbladder-{ladder_key[:32]}.npz"
    if use_cache:
        hit = _load(path, key)
        if hit is not None:
            return hit
    t0 = time.perf_counter()
    boundary = (6 * np.asarray(model.point_nodes)[:, None] + np.arange(6)).ravel()

    def solve(n_modes: int) -> tuple[CBLadder, CBReduction]:
        red = reduce(K, M, boundary, model.xyz, dataclasses.replace(opts, n_modes=n_modes))
        with blas_threads():
            return CBLadder.of(red, M, nodes_a, S, gdofs), red

    def body(ladder: CBLadder, n: int, red: CBReduction | None) -> FlexBuild:
        """The n-mode body of ``ladder`` (``red``: its reduction when solved in this call)."""
        with blas_threads():
            if red is not None and red.Phi.shape[1] == n:
                N, f, n_rigid, n_dropped = red.N, red.frequencies_hz, red.n_rigid, red.n_dropped
            else:
                N, f, n_rigid, n_dropped = ladder.modes(n, model.xyz, opts)
            point_modes, gauge_modes, grav = ladder.outputs(N)
        flex = FlexBody(frequencies_hz=f, n_rigid=n_rigid, point_names=tuple(names),
                        point_xyz=model.xyz[nodes_a].copy(), point_modes=point_modes,
                        gauge_names=tuple(g.name for g in model.gauges),
                        gauge_strain_modes=gauge_modes, gravity_modes=grav, mass=model.mass,
                        cog=model.cog.copy(), inertia=model.inertia.copy(),
                        n_fe_dof=model.n_dof, config_hash=key,
                        n_interface=len(model.point_names))
        cut = n < ladder.n_modes
        fb = FlexBuild(flex=flex, cache_hit=False,
                       cache_file=(ladder_path if cut else path) if use_cache else None,
                       seconds=time.perf_counter() - t0, n_fixed_modes=n,
                       fixed_interface_hz=ladder.fixed_hz[:n].copy(), n_dropped=n_dropped,
                       point_snap_m=np.asarray(snap), solved=red is not None,
                       truncated_from=ladder.n_modes if cut else None)
        if use_cache and not cut:
            try:
                _save(path, fb)
            except OSError as exc:
                log.warning("cannot write flex-body cache %s: %s", path, exc)
        if cut:
            log.info("flex body: %d fixed-interface modes cut from the %d-mode reduction "
                     "(%.2f s)", n, ladder.n_modes, fb.seconds)
        return fb

    def build() -> FlexBuild:
        old = _load_ladder(ladder_path, ladder_key) if use_cache else None
        if old is not None and (n := old.count(opts)) is not None:
            return body(old, n, None)
        want = opts.n_modes
        if opts.cutoff_hz is None and (old is None or old.n_modes < opts.n_modes):
            want = max(opts.n_modes, reduce_modes)  # else: the old ladder's cut splits a cluster
        ladder, red = solve(want)
        if use_cache and (old is None or ladder.n_modes > old.n_modes):
            try:
                _write_npz(ladder_path, ladder.arrays(),
                           {"key": ladder_key, "n_modes": ladder.n_modes})
            except OSError as exc:
                log.warning("cannot write reduction cache %s: %s", ladder_path, exc)
        if want == opts.n_modes:  # solved as asked (by cut-off, or capped at n_i - 2 modes)
            return body(ladder, ladder.n_modes, red)
        n = ladder.count(opts)
        if n is None:  # the cut at the asked count splits a cluster: solve for it directly
            ladder, red = solve(opts.n_modes)
            n = ladder.n_modes
        return body(ladder, n, red)

    if not use_cache:
        return build()
    with _ladder_lock(ladder_path.with_suffix(".lock"), ladder_key):
        return build()


def flex_body(model: BodyModel, options: CBOptions | None = None,
              sensor_points: Mapping[str, Any] | None = None,
              cache_dir: str | Path | None = None, use_cache: bool = True,
              reduce_modes: int = 0) -> FlexBody:
    """:func:`build_flex_body` returning only the :class:`FlexBody`."""
    return build_flex_body(model, options, sensor_points, cache_dir, use_cache,
                           reduce_modes).flex
