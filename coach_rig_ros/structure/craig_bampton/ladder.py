r"""The mode ladder: every kept-mode count from one Craig-Bampton reduction.

**Mode ladder** (:func:`truncate`, :class:`CBLadder`): the basis of ``n`` fixed-interface modes
is the leading ``n_b + n`` columns of the basis of ``N >= n`` modes (``Φ`` is sorted by
frequency, ``Ψ`` does not depend on the count), so ``K_cb``, ``M_cb`` and every output row of
the n-mode body are leading sub-blocks of the N-mode ones; only the dense orthonormalisation
(size ``n_b + n``) is redone, no LU, no Lanczos. One reduction serves every kept-mode count.

:data:`LADDER_GAP` is looked up here at call time by :func:`separated_cut`: a test that changes
it patches this module (``craig_bampton.ladder``), not the package.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from coach_rig_ros.structure.craig_bampton.reduction import (
    CBOptions,
    CBReduction,
    CraigBamptonError,
    _orthonormal_modes,
)
from coach_rig_ros.structure.threads import blas_threads

LADDER_GAP = 1e-6
"""Smallest relative gap ``(f_{n+1} - f_n) / f_{n+1}`` of the fixed-interface frequencies at
which an N-mode reduction is cut to ``n`` modes by :func:`~.build.build_flex_body`.
Eigenvectors are fixed only up to rotation inside a cluster of equal frequencies, so a cut
through a cluster would keep another subspace than a direct n-mode eigen-solution picks; such
counts are solved directly. Above the gap, Ritz vectors accurate to a residual ``ε |λ|`` differ
between the two solutions by about ``ε / gap`` (1e-10 here), their Rayleigh quotients by its
square."""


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
