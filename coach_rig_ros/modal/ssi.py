r"""Covariance-driven stochastic subspace identification (SSI-cov) and its stabilisation diagram.

Output-only model of the sampled responses :math:`y_k \in \mathbb{R}^l` (sample period
:math:`\Delta t = 1/f_s`) under broadband unmeasured excitation:

.. math:: x_{k+1} = A x_k + w_k, \qquad y_k = C x_k + v_k .

Its output correlations :math:`R_j = E[y_{k+j} y_k^T] = C A^{j-1} G` (with
:math:`G = E[x_{k+1} y_k^T]`) are estimated as :math:`\hat R_j = \frac{1}{N-j}\sum_k y_{k+j}
y_k^T` and stacked into the block Toeplitz matrix of ``i`` block rows

.. math:: T_{1|i} = \begin{bmatrix} R_i & R_{i-1} & \cdots & R_1 \\ R_{i+1} & R_i & \cdots
          & R_2 \\ \vdots & & & \vdots \\ R_{2i-1} & \cdots & & R_i \end{bmatrix}
          = \mathcal{O}_i\, \mathcal{C}_i ,

the product of the observability matrix :math:`\mathcal{O}_i = [C; CA; \dots; CA^{i-1}]` and the
reversed controllability matrix. With the SVD :math:`T = U S V^T` truncated to the model order
``n`` (even: a structural mode is a conjugate pole pair), :math:`\mathcal{O} = U_n S_n^{1/2}`,
:math:`C` is its first block row and :math:`A` follows from shift invariance,
:math:`A = \mathcal{O}_{\uparrow}^{+}\,\mathcal{O}_{\downarrow}` (all block rows but the last,
resp. the first). The eigenvalues :math:`\lambda` of ``A`` are the discrete poles; the
continuous ones :math:`\mu = f_s \ln\lambda` give

.. math:: f = \frac{|\mu|}{2\pi}\ \mathrm{[Hz]}, \qquad
          \zeta = -\frac{\operatorname{Re}\mu}{|\mu|}, \qquad \phi = C\psi

(frequency, damping ratio, complex shape at the sensors; :math:`\psi` the eigenvector of ``A``).
One pole of each conjugate pair (``Im λ > 0``) is kept; real poles are not oscillatory modes.

**Stabilisation diagram.** The poles are computed for a range of orders from the *same* SVD. A
pole is *stable* when the previous order in the list has a pole within the frequency tolerance
(relative), the damping tolerance (relative) and with a MAC above ``mac_min``: physical modes
reappear order after order, noise and computational poles wander. :func:`stabilisation` returns
every pole with its order and its stability flags.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from coach_rig_ros.modal.shapes import mac_matrix, normalised


@dataclass(frozen=True)
class StabilityTolerances:
    """Pole-to-pole tolerances between consecutive orders of the diagram.

    Attributes:
        frequency: relative frequency change ``|f_n - f_{n-1}| / f_n`` (default 1 %).
        damping: relative damping change ``|ζ_n - ζ_{n-1}| / ζ_n`` (default 5 %), or at most
            ``damping_abs`` absolute (default 1e-4: a harmonic's ζ ~ 0 is stable too).
        mac_min: minimum MAC of the two poles' shapes (default 0.98).
    """

    frequency: float = 0.01
    damping: float = 0.05
    damping_abs: float = 1e-4
    mac_min: float = 0.98


@dataclass(frozen=True, eq=False)  # holds arrays
class Poles:
    """Every pole of a stabilisation diagram (one entry per pole, ``p`` poles).

    Attributes:
        order: (p,) model order the pole was computed at.
        frequency_hz: (p,) undamped natural frequency [Hz]. damping: (p,) damping ratio [-].
        shapes: (l, p) complex shapes at the sensors (unit norm, largest entry real).
        stable_frequency / stable_damping / stable_shape: (p,) bool, the pole meets the
            frequency / damping / MAC tolerance against the previous order's nearest pole;
            ``stable`` is all three.
    """

    order: np.ndarray
    frequency_hz: np.ndarray
    damping: np.ndarray
    shapes: np.ndarray
    stable_frequency: np.ndarray
    stable_damping: np.ndarray
    stable_shape: np.ndarray

    @property
    def stable(self) -> np.ndarray:
        return self.stable_frequency & self.stable_damping & self.stable_shape

    def subset(self, mask: np.ndarray) -> Poles:
        return Poles(self.order[mask], self.frequency_hz[mask], self.damping[mask],
                     self.shapes[:, mask], self.stable_frequency[mask],
                     self.stable_damping[mask], self.stable_shape[mask])


def output_correlations(y: np.ndarray, max_lag: int) -> np.ndarray:
    r"""Unbiased output correlation estimates :math:`\hat R_j`, j = 0..max_lag: (max_lag+1, l, l).

    ``y`` is (N samples, l channels) and should be zero-mean.
    """
    n = y.shape[0]
    if max_lag >= n:
        raise ValueError(f"output_correlations: {max_lag} lags need more than {n} samples")
    return np.stack([y[j:].T @ y[:n - j] / (n - j) for j in range(max_lag + 1)])


def block_toeplitz(correlations: np.ndarray, block_rows: int) -> np.ndarray:
    """:math:`T_{1|i}` (i l, i l) from ``correlations`` holding lags 0..2i-1 (module docstring)."""
    i = block_rows
    lags, l, _ = correlations.shape
    if lags < 2 * i:
        raise ValueError(f"block_toeplitz: {i} block rows need lags up to {2 * i - 1}, "
                         f"got {lags - 1}")
    t = np.empty((i * l, i * l))
    for a in range(i):
        for b in range(i):
            t[a * l:(a + 1) * l, b * l:(b + 1) * l] = correlations[i + a - b]
    return t


@dataclass(frozen=True, eq=False)
class SubspaceFactor:
    """The SVD of the block Toeplitz matrix, from which every order's model is read."""

    u: np.ndarray
    s: np.ndarray
    n_channels: int
    sample_rate: float

    @property
    def max_order(self) -> int:
        return len(self.s)

    def poles(self, order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(frequency_hz, damping, shapes (l, m)) of the oscillatory poles at ``order``."""
        if not 0 < order <= self.max_order:
            raise ValueError(f"SSI order {order} outside 1..{self.max_order}")
        l = self.n_channels
        obs = self.u[:, :order] * np.sqrt(self.s[:order])
        a = np.linalg.lstsq(obs[:-l], obs[l:], rcond=None)[0]
        lam, psi = scipy.linalg.eig(a)
        keep = lam.imag > 0
        mu = np.log(lam[keep]) * self.sample_rate
        freq = np.abs(mu) / (2.0 * np.pi)
        zeta = -mu.real / np.abs(mu)
        phi = normalised(obs[:l] @ psi[:, keep])
        idx = np.argsort(freq)
        return freq[idx], zeta[idx], phi[:, idx]


def subspace_factor(y: np.ndarray, sample_rate: float, block_rows: int,
                    max_order: int | None = None) -> SubspaceFactor:
    """Correlations, block Toeplitz matrix and its leading singular triplets for ``y`` (N, l).

    With ``max_order`` only that many left singular vectors are computed, from the symmetric
    eigenproblem of :math:`T T^T` (its eigenvalues are :math:`s^2`): a fifth of the cost of
    the full SVD for the Toeplitz sizes of a 32-channel body, and exact in the leading
    subspace up to the conditioning of the squared singular values (1e-16 relative to
    :math:`s_1^2`, far below the noise floor the orders reach).
    """
    y = np.asarray(y, dtype=float)
    r = output_correlations(y, 2 * block_rows - 1)
    t = block_toeplitz(r, block_rows)
    m = t.shape[0]
    if max_order is not None and 2 * max_order < m:
        w, u = scipy.linalg.eigh(t @ t.T, subset_by_index=[m - max_order, m - 1])
        u, s = u[:, ::-1], np.sqrt(np.clip(w[::-1], 0.0, None))
    else:
        u, s, _ = np.linalg.svd(t, full_matrices=False)
    return SubspaceFactor(u, s, y.shape[1], float(sample_rate))


def stabilisation(factor: SubspaceFactor, orders: Sequence[int],
                  tolerances: StabilityTolerances | None = None) -> Poles:
    """Poles of every order in ``orders`` (ascending) with their stability flags."""
    tol = tolerances or StabilityTolerances()
    cols: list[tuple[np.ndarray, ...]] = []
    prev: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    for n in orders:
        f, z, phi = factor.poles(int(n))
        sf = np.zeros(len(f), bool)
        sd = np.zeros(len(f), bool)
        sm = np.zeros(len(f), bool)
        if prev is not None and len(prev[0]) and len(f):
            pf, pz, pphi = prev
            j = np.argmin(np.abs(f[:, None] - pf[None, :]), axis=1)
            sf = np.abs(f - pf[j]) <= tol.frequency * f
            sd = np.abs(z - pz[j]) <= np.maximum(tol.damping * np.abs(z), tol.damping_abs)
            sm = mac_matrix(phi, pphi)[np.arange(len(f)), j] >= tol.mac_min
        cols.append((np.full(len(f), int(n)), f, z, phi, sf, sd, sm))
        prev = (f, z, phi)
    if not cols:
        raise ValueError("stabilisation: no orders given")
    return Poles(np.concatenate([c[0] for c in cols]), np.concatenate([c[1] for c in cols]),
                 np.concatenate([c[2] for c in cols]), np.concatenate([c[3] for c in cols], 1),
                 np.concatenate([c[4] for c in cols]), np.concatenate([c[5] for c in cols]),
                 np.concatenate([c[6] for c in cols]))


__all__ = ["Poles", "StabilityTolerances", "SubspaceFactor", "block_toeplitz",
           "output_correlations", "stabilisation", "subspace_factor"]
