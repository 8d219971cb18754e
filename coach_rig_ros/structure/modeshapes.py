"""Free-free normal modes of an FE model and automatic mode-type labels from the mode shape.

**Classification.** The body is cut into ``n_slices`` slices along x. In every slice the nodal
translations ``u_n`` of a mode are fitted (mass-weighted least squares) by a rigid section motion
``u ≈ t + θ × (x_n - c)`` (``c`` = slice centre of mass). The kinetic-energy-like norm
``Σ m_n |·|²`` of the fitted field is split into the ideal global patterns

* vertical bending: ``t_z`` with the section rotation ``θ_y`` that goes with it,
* lateral bending: ``t_y`` with ``θ_z``,
* torsion: section rotation ``θ_x`` about the longitudinal axis,
* longitudinal: ``t_x``,

and each pattern's share of the mode's total norm is its correlation with that ideal shape. A
flexible mode is labelled by its dominant pattern if that share is ≥ ``min_share`` (default
0.45), otherwise ``local`` (panel, cross-section breathing/racking, sub-frame modes). Rigid-body
modes (|f| below ``rigid_tol_hz``) are labelled ``rigid``. Numbered labels (``torsion 1``,
``vertical bending 1``, …) count in ascending frequency.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.structure.threads import blas_threads

PATTERNS = ("vertical bending", "lateral bending", "torsion", "longitudinal")


class ModeShapeError(CoachRigError):
    """Eigen-solution or mode-classification failure."""


@dataclass(frozen=True)
class Modes:
    """Normal modes: ``frequencies_hz`` (n,), ``shapes`` (n_dof, n) mass-normalised."""

    frequencies_hz: np.ndarray
    shapes: np.ndarray


@dataclass(frozen=True)
class ModeLabels:
    """Per-mode labels and pattern shares (n, 4) in the order of :data:`PATTERNS`."""

    labels: tuple[str, ...]
    shares: np.ndarray

    def first(self, pattern: str) -> int:
        """Index of the first mode labelled ``pattern`` (raises if none)."""
        for i, lab in enumerate(self.labels):
            if lab.startswith(pattern):
                return i
        raise ModeShapeError(f"no {pattern} mode among {len(self.labels)} modes")


def free_modes(K: sp.spmatrix, M: sp.spmatrix, n_modes: int, sigma_hz: float = -0.5) -> Modes:
    """Lowest ``n_modes`` eigenpairs of ``K φ = ω² M φ`` (shift-invert about a slightly
    negative shift ``σ = -(2π |σ_hz|)²`` so that the singular free-free K is factorisable);
    shapes mass-normalised (``φᵀ M φ = 1``). Negative round-off eigenvalues give f = 0."""
    n = K.shape[0]
    k = min(n_modes, n - 2)
    sigma = -(2 * np.pi * abs(sigma_hz)) ** 2
    try:
        v0 = np.random.default_rng(12345).standard_normal(n)  # deterministic Lanczos start
        with blas_threads():
            w2, phi = sla.eigsh(K.tocsc(), k=k, M=M.tocsc(), sigma=sigma, which="LM", v0=v0)
    except (RuntimeError, sla.ArpackError) as exc:
        raise ModeShapeError(f"eigen-solution failed: {exc}") from None
    order = np.argsort(w2)
    w2, phi = w2[order], phi[:, order]
    mm = np.einsum("ij,ij->j", phi, M @ phi)
    phi = phi / np.sqrt(mm)
    f = np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi)
    return Modes(frequencies_hz=f, shapes=phi)


def pattern_shares(xyz: np.ndarray, node_mass: np.ndarray, shapes: np.ndarray,
                   n_slices: int = 24) -> np.ndarray:
    """Shares (n_modes, 4) of the ideal patterns in each mode (see module docstring)."""
    x = xyz[:, 0]
    edges = np.linspace(x.min(), x.max() + 1e-9, n_slices + 1)
    sl = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, n_slices - 1)
    nm = shapes.shape[1]
    U = shapes.reshape(xyz.shape[0], 6, nm)[:, :3, :]
    total = np.einsum("n,nim->m", node_mass, U**2)
    parts = np.zeros((nm, 4))
    for s in range(n_slices):
        idx = np.flatnonzero(sl == s)
        if idx.size < 3:
            continue
        w = node_mass[idx]
        if w.sum() <= 0:
            continue
        c = (w[:, None] * xyz[idx]).sum(0) / w.sum()
        r = xyz[idx] - c
        # basis: t_x, t_y, t_z, θ_x, θ_y, θ_z; u = t + θ × r
        B = np.zeros((idx.size, 3, 6))
        B[:, 0, 0] = B[:, 1, 1] = B[:, 2, 2] = 1.0
        for k in range(3):
            e = np.zeros(3)
            e[k] = 1.0
            B[:, :, 3 + k] = np.cross(e, r)
        sw = np.sqrt(w)[:, None, None]
        A = (sw * B).reshape(-1, 6)
        rhs = (sw * U[idx]).reshape(-1, nm)
        coef = np.linalg.lstsq(A, rhs, rcond=None)[0]
        groups = {0: (2, 4), 1: (1, 5), 2: (3,), 3: (0,)}
        for gi, cols in groups.items():
            fit = np.einsum("nij,jm->nim", B[:, :, list(cols)], coef[list(cols)])
            parts[:, gi] += np.einsum("n,nim->m", w, fit**2)
    return parts / np.maximum(total, 1e-300)[:, None]


def classify_modes(xyz: np.ndarray, M: sp.spmatrix, modes: Modes, rigid_tol_hz: float = 0.1,
                   min_share: float = 0.45, n_slices: int = 24) -> ModeLabels:
    """Label every mode (module docstring): ``rigid``, ``<pattern> <k>`` or ``local``."""
    node_mass = np.asarray(M.diagonal()).reshape(-1, 6)[:, :3].mean(axis=1)
    shares = pattern_shares(xyz, node_mass, modes.shapes, n_slices=n_slices)
    counts = dict.fromkeys(PATTERNS, 0)
    labels = []
    for f, sh in zip(modes.frequencies_hz, shares, strict=True):
        if abs(f) < rigid_tol_hz:
            labels.append("rigid")
            continue
        j = int(np.argmax(sh))
        if sh[j] >= min_share:
            counts[PATTERNS[j]] += 1
            labels.append(f"{PATTERNS[j]} {counts[PATTERNS[j]]}")
        else:
            labels.append("local")
    return ModeLabels(labels=tuple(labels), shares=shares)
