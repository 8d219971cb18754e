r"""The imported body: :class:`NastranModel`, built by :func:`import_bdf`, and its verification
eigen-solution :func:`natural_frequencies`.

:func:`import_bdf` reads and checks the deck (:mod:`coach_rig_ros.structure.nastran.deck`),
builds the cards (:mod:`coach_rig_ros.structure.nastran.builder`) and assembles
``K`` and ``M`` (beam mass: :mod:`coach_rig_ros.structure.nastran.mass`).

**Constraints.** Dependent dof (the rigid elements' rows of the builder) are eliminated by the
transformation ``u = T u_a`` (chains of rigid elements resolved by substitution; a dof
dependent twice, or both dependent and constrained, is refused), SPC'd dof are removed, and dof
without any stiffness (e.g. rotations of grids joined only by rods) are removed automatically
(like Nastran's AUTOSPC; listed in :attr:`NastranModel.auto_spc`).
``K_a = Tᵀ K T``, ``M_a = Tᵀ M T``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from coach_rig_ros.structure import beam as beammod
from coach_rig_ros.structure import shell as shellmod
from coach_rig_ros.structure.beam import BeamSet
from coach_rig_ros.structure.nastran.builder import _Builder
from coach_rig_ros.structure.nastran.deck import (
    UNITS,
    NastranImportError,
    _check_cards,
    _Locator,
    _read,
)
from coach_rig_ros.structure.nastran.mass import _consistent_torsion_mass, _lumped_beam_mass
from coach_rig_ros.structure.shell import ShellSet
from coach_rig_ros.structure.threads import blas_threads

_AUTOSPC_RTOL = 1e-10
_DENSE_MAX = 600


@dataclass(frozen=True)
class NastranModel:
    """An imported FE body (SI units, basic frame, 6 dof per GRID in ascending id order).

    Attributes:
        source: the deck's path. units: unit system of the deck.
        grid_ids: (n,) GRID ids; xyz: (n, 3) positions [m].
        K, M: (6 n)² stiffness and mass (before constraints).
        T: (6 n, n_a) constraint transformation ``u = T u_a``; a_dofs: (n_a,) the global dof
            each column stands for (independent, unconstrained dof).
        shells: {3: tria ShellSet, 4: quad ShellSet}; shell_ids: {3: ids, 4: ids}.
        beams: BeamSet of all bars, beams and rods; beam_ids: their element ids;
            beam_types: their card names.
        mass_mode: "lumped" or "consistent". wtmass: PARAM,WTMASS applied.
        ignored: {card name: count} skipped cards. auto_spc: [(grid id, component 1..6)].
        n_rigid_constraints: number of dependent dof.
    """

    source: str
    units: str
    grid_ids: np.ndarray
    xyz: np.ndarray
    K: sp.csr_matrix
    M: sp.csr_matrix
    T: sp.csr_matrix
    a_dofs: np.ndarray
    shells: dict[int, ShellSet]
    shell_ids: dict[int, np.ndarray]
    beams: BeamSet
    beam_ids: np.ndarray
    beam_types: np.ndarray
    mass_mode: str
    wtmass: float
    ignored: dict[str, int] = field(default_factory=dict)
    auto_spc: tuple[tuple[int, int], ...] = ()
    n_rigid_constraints: int = 0

    @property
    def n_nodes(self) -> int:
        return int(self.xyz.shape[0])

    @property
    def n_dof(self) -> int:
        return 6 * self.n_nodes

    def node_index(self, grid_id: int) -> int:
        k = int(np.searchsorted(self.grid_ids, grid_id))
        if k >= self.grid_ids.size or self.grid_ids[k] != grid_id:
            raise NastranImportError(f"{self.source}: no GRID {grid_id}")
        return k

    def reduced(self) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """``K_a = Tᵀ K T`` and ``M_a = Tᵀ M T`` on the independent, unconstrained dof."""
        Tt = self.T.T.tocsr()
        return (Tt @ self.K @ self.T).tocsr(), (Tt @ self.M @ self.T).tocsr()

    @property
    def mass(self) -> float:
        r = np.zeros(self.n_dof)
        r[0::6] = 1.0
        return float(r @ (self.M @ r))


def _transformation(n6: int, dep: Mapping[int, tuple[str, dict[int, float]]], fixed: set[int],
                    path: str) -> tuple[sp.csr_matrix, np.ndarray]:
    bad = sorted(set(dep) & fixed)
    if bad:
        d = bad[0]
        raise NastranImportError(f"{path}: {dep[d][0]}: dof {d % 6 + 1} of grid index {d // 6} "
                                 "is both dependent and constrained by an SPC")
    rows, cols, vals = list(range(n6)), list(range(n6)), [1.0] * n6
    depset = np.array(sorted(dep), dtype=np.int64)
    keep = np.ones(n6, bool)
    keep[depset] = False
    for d, (_, row) in dep.items():
        vals[d] = 0.0
        for j, c in row.items():
            rows.append(d)
            cols.append(j)
            vals.append(c)
    A = sp.coo_matrix((vals, (rows, cols)), shape=(n6, n6)).tocsc()
    A.eliminate_zeros()
    for _ in range(64):
        if depset.size == 0 or A[:, depset].nnz == 0:
            break
        A = (A @ A).tocsc()
        A.eliminate_zeros()
    else:
        raise NastranImportError(f"{path}: rigid elements form a dependency cycle")
    keep[np.fromiter(fixed, dtype=np.int64, count=len(fixed))] = False
    a = np.flatnonzero(keep)
    return A[:, a].tocsr(), a


def import_bdf(path: str | Path, units: str = "m-kg-s", mass: str = "deck",
               spc_set: int | str | None = "case", autospc: bool = True) -> NastranModel:
    """Read a Nastran bulk-data deck into a :class:`NastranModel` (package docstring).

    Args:
        path: the deck (INCLUDE files are followed).
        units: ``"m-kg-s"`` or ``"mm-t-s"``.
        mass: ``"deck"`` (lumped unless PARAM,COUPMASS > 0, as Nastran), ``"lumped"`` or
            ``"consistent"``.
        spc_set: ``"case"`` (the SPC set the case control selects, if any), an SPC set id, or
            None (only GRID PS).
        autospc: remove dof without stiffness (after constraints).
    """
    p = Path(path)
    if units not in UNITS:
        raise NastranImportError(f"{p}: units {units!r} not one of {sorted(UNITS)}")
    if mass not in ("deck", "lumped", "consistent"):
        raise NastranImportError(f"{p}: mass {mass!r} not one of deck, lumped, consistent")
    rd = _read(p)
    loc = _Locator(rd.files)
    ignored = _check_cards(rd.bdf, p, loc)
    sid = rd.spc_case if spc_set == "case" else spc_set
    b = _Builder(rd.bdf, p, units, mass, None if sid is None else int(sid), loc)
    shells, shell_ids = b.shells()
    beams, beam_ids = b.beams()
    n6 = 6 * b.n
    K = sp.csr_matrix((n6, n6))
    M = sp.csr_matrix((n6, n6))
    for s in shells.values():
        Ks, Ms = shellmod.assemble_shells(b.xyz, s, lumped=b.lumped)
        K, M = K + Ks, M + Ms
    if beams.n_elements:
        Kb, Mb = beammod.assemble_beams(b.xyz, beams)
        if b.lumped:
            Mb = _lumped_beam_mass(b.xyz, beams, b.beam_types == "CBEAM")
        else:
            Mb = Mb - _consistent_torsion_mass(b.xyz, beams, b.beam_types == "CBAR")
        K, M = K + Kb, M + Mb
    K = K + b.springs()
    M = (M + b.masses() + b.scalar_masses()) * b.wtmass
    fixed = b.spc_dofs()
    dep = b.rigid()
    T, a = _transformation(n6, dep, fixed, str(p))
    auto: list[tuple[int, int]] = []
    if autospc:
        Ka_diag = np.asarray(T.multiply(K @ T).sum(axis=0)).ravel()
        weak = np.zeros(a.size, bool)
        for block in (0, 1):
            sel = (a % 6) // 3 == block
            ref = float(np.max(np.abs(Ka_diag[sel]))) if np.any(sel) else 0.0
            weak |= sel & (np.abs(Ka_diag) <= _AUTOSPC_RTOL * max(ref, 1e-300))
        auto = [(int(b.grid_ids[d // 6]), int(d % 6 + 1)) for d in a[weak]]
        T, a = T[:, ~weak].tocsr(), a[~weak]
    return NastranModel(source=str(p), units=units, grid_ids=b.grid_ids, xyz=b.xyz, K=K.tocsr(),
                        M=M.tocsr(), T=T, a_dofs=a, shells=shells, shell_ids=shell_ids,
                        beams=beams, beam_ids=beam_ids, beam_types=b.beam_types,
                        mass_mode="lumped" if b.lumped else "consistent", wtmass=b.wtmass,
                        ignored=ignored, auto_spc=tuple(auto), n_rigid_constraints=len(dep))


def natural_frequencies(model: NastranModel, n_modes: int = 20,
                        sigma_hz: float | None = None) -> np.ndarray:
    """Lowest ``n_modes`` natural frequencies [Hz] of the constrained model, ``K_a φ = ω² M_a φ``.

    ``eigsh`` shift-invert about ``σ = -(2π f_σ)²`` (factorisable with rigid-body modes). The
    Lanczos accuracy of a mode degrades with the spread ``(ω² - σ) / |σ|`` between it and the
    rigid-body modes (a 6 kHz plate with a 1 Hz shift loses ~1e-4), so by default
    (``sigma_hz=None``) a first solve at 1 Hz is followed by one at 30 % of the lowest
    elastic frequency it found. Small models (≤ 600 dof) are solved densely. Round-off
    negative eigenvalues give 0."""
    Ka, Ma = model.reduced()
    n = Ka.shape[0]
    if n <= _DENSE_MAX:  # small models: dense shift-invert (ARPACK needs n >> k)
        sigma = -(2 * np.pi * (1.0 if sigma_hz is None else abs(sigma_hz))) ** 2
        A = np.linalg.solve((Ka - sigma * Ma).toarray(), Ma.toarray())
        mu = np.linalg.eigvals(A).real
        mu = np.sort(mu[mu > 1e-12 * max(float(np.abs(mu).max()), 1e-300)])[::-1]
        w2 = sigma + 1.0 / mu[:n_modes]
        return np.sqrt(np.clip(np.sort(w2), 0.0, None)) / (2 * np.pi)
    k = min(n_modes, n - 2)
    v0 = np.random.default_rng(12345).standard_normal(n)

    def solve(f_sigma: float) -> np.ndarray:
        sigma = -(2 * np.pi * f_sigma) ** 2
        try:
            with blas_threads():
                w2 = spla.eigsh(Ka.tocsc(), k=k, M=Ma.tocsc(), sigma=sigma, which="LM", v0=v0,
                                return_eigenvectors=False)
        except (RuntimeError, spla.ArpackError) as exc:
            raise NastranImportError(f"{model.source}: eigen-solution failed: {exc}") from None
        return np.sqrt(np.clip(np.sort(w2), 0.0, None)) / (2 * np.pi)

    if sigma_hz is not None:
        return solve(abs(sigma_hz))
    f = solve(1.0)
    elastic = f[f > 1.0]
    if elastic.size and 0.3 * elastic[0] > 3.0:
        f = solve(0.3 * float(elastic[0]))
    return f
