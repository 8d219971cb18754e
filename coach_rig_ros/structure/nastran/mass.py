"""Mass conventions of Nastran's bar, beam and rod elements, and rigid-body mass properties.

:func:`_lumped_beam_mass` is Nastran's lumped mass (the default); the coupled mass
(PARAM,COUPMASS > 0) is this project's consistent beam mass less, for CBAR, the polar inertia
:func:`_consistent_torsion_mass`. :func:`_rigid_mass_properties` gives mass, centre of gravity
and inertia of an imported body (Craig-Bampton body, import report).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from coach_rig_ros.structure import beam as beammod
from coach_rig_ros.structure.beam import BeamSet


def _consistent_torsion_mass(xyz: np.ndarray, beams: BeamSet,
                             select: np.ndarray) -> sp.csr_matrix:
    """The polar-inertia part ``ρ (I_y + I_z) L / 6 [[2, 1], [1, 2]] ⊗ e_x e_xᵀ`` of the
    consistent beam mass for the ``select``-ed members. Nastran's coupled CBAR mass has no
    polar inertia (pt145: with it, the torsion-coupled modes came out 0.01-0.03 % low; without
    it they match the F06 to its digits), so it is subtracted for CBAR; CBEAM keeps it."""
    n = xyz.shape[0]
    sel = np.flatnonzero(select)
    d = xyz[beams.conn[sel, 1]] - xyz[beams.conn[sel, 0]]
    L = np.linalg.norm(d, axis=1)
    ex = d / L[:, None]
    jp = beams.rho[sel] * (beams.Iy[sel] + beams.Iz[sel]) * L / 6.0
    rows, cols, vals = [], [], []
    for i in range(2):
        for j in range(2):
            c = (2.0 if i == j else 1.0) * jp[:, None, None] * np.einsum("ei,ej->eij", ex, ex)
            r = 6 * beams.conn[sel, i][:, None] + 3 + np.arange(3)
            q = 6 * beams.conn[sel, j][:, None] + 3 + np.arange(3)
            rows.append(np.broadcast_to(r[:, :, None], c.shape).ravel())
            cols.append(np.broadcast_to(q[:, None, :], c.shape).ravel())
            vals.append(c.ravel())
    if not sel.size:
        return sp.csr_matrix((6 * n, 6 * n))
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(6 * n, 6 * n)).tocsr()


def _lumped_beam_mass(xyz: np.ndarray, beams: BeamSet, torsion: np.ndarray) -> sp.csr_matrix:
    """Nastran's lumped mass of bars, beams and rods: half the member mass ``(ρ A + μ) L / 2``
    on each end's translations; for CBEAM also half the polar inertia ``ρ (I_y + I_z) L / 2``
    about the member axis (Nastran's lumped CBAR and CROD carry none; verified on the
    beam_modes deck, whose torsion mode needs it)."""
    n = xyz.shape[0]
    d = xyz[beams.conn[:, 1]] - xyz[beams.conn[:, 0]]
    L = np.linalg.norm(d, axis=1)
    ex = d / L[:, None]
    half = 0.5 * (beams.rho * beams.A + beams.nsm) * L
    jp = np.where(torsion, 0.5 * beams.rho * (beams.Iy + beams.Iz) * L, 0.0)
    blk = np.zeros((beams.n_elements, 6, 6))
    blk[:, [0, 1, 2], [0, 1, 2]] = half[:, None]
    blk[:, 3:, 3:] = jp[:, None, None] * np.einsum("ei,ej->eij", ex, ex)
    rows, cols, vals = [], [], []
    for end in (0, 1):
        dofs = 6 * beams.conn[:, end:end + 1] + np.arange(6)
        rows.append(np.broadcast_to(dofs[:, :, None], blk.shape).ravel())
        cols.append(np.broadcast_to(dofs[:, None, :], blk.shape).ravel())
        vals.append(blk.ravel())
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(6 * n, 6 * n)).tocsr()


def _rigid_mass_properties(M: sp.csr_matrix,
                           xyz: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass [kg], centre of gravity [m] and inertia about it [kg m²] from ``Rᵀ M R``."""
    R = beammod.rigid_body_modes(xyz)
    Mr = R.T @ (M @ R)
    mass = float(Mr[0, 0])
    S = Mr[:3, 3:] / mass
    cog = np.array([S[1, 2], S[2, 0], S[0, 1]])
    Rc = beammod.rigid_body_modes(xyz, cog)
    return mass, cog, (Rc.T @ (M @ Rc))[3:, 3:]
