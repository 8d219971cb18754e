"""The contract between the structure (Craig-Bampton) and the vehicle assembly.

A :class:`FlexBody` is the orthonormalised Craig-Bampton body in a small-motion formulation about
the undeformed geometry (vehicle axes: x rearwards, y rightwards, z upwards; origin on the ground
below the front-axle centre). Physical nodal dof ``u ≈ Ψ q`` with ``Ψᵀ M Ψ = I`` and
``Ψᵀ K Ψ = diag(ω²)``; the first ``n_rigid`` columns are the rigid-body modes (ω = 0). Rigid-body
rotations are small (linearised), which is acceptable for durability load cases about static
equilibrium. Equation of motion of the generalised coordinates::

    q̈ + diag(2 ζ ω) q̇ + diag(ω²) q = Σ_p Φ_pᵀ f_p + Gᵀ a_body

where ``Φ_p = point_modes[p]`` (6 x n_q: 3 translations [m] and 3 rotations [rad] of point p per
unit q), ``f_p`` the 6-vector of force [N] and moment [N m] applied at point p, and
``G = gravity_modes`` (3 x n_q) the generalised force per unit body-force acceleration field
[m/s²] in x, y, z (gravity: ``a_body = (0, 0, -9.81)``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np


@dataclass(frozen=True)
class FlexBody:
    """Reduced flexible body (see module docstring for the equations).

    Attributes:
        frequencies_hz: (n_q,) natural frequencies of the orthonormalised modes [Hz], ascending,
            rigid-body modes first (≈0).
        n_rigid: number of rigid-body modes (6 for a free-free body).
        point_names: names of the points (interface attachment points and sensor points).
        point_xyz: (n_points, 3) undeformed positions [m].
        point_modes: (n_points, 6, n_q) translations [m] and rotations [rad] per unit q.
        gauge_names: strain gauge names.
        gauge_strain_modes: (n_gauges, n_q) strain [m/m] at the gauge fibre per unit q.
        gravity_modes: (3, n_q) generalised force per unit acceleration field in x, y, z.
        mass: total mass [kg]; cog: (3,) centre of gravity [m]; inertia: (3, 3) about cog [kg m²].
        n_fe_dof: dof count of the FE model it was reduced from.
        config_hash: hash of the inputs (cache key).
        n_interface: the first ``n_interface`` points are the Craig-Bampton interface
            (attachment) points; the rest are output-only sensor points snapped to FE nodes.
    """

    frequencies_hz: np.ndarray
    n_rigid: int
    point_names: tuple[str, ...]
    point_xyz: np.ndarray
    point_modes: np.ndarray
    gauge_names: tuple[str, ...]
    gauge_strain_modes: np.ndarray
    gravity_modes: np.ndarray
    mass: float
    cog: np.ndarray
    inertia: np.ndarray
    n_fe_dof: int = 0
    config_hash: str = ""
    n_interface: int = 0

    @property
    def n_modes(self) -> int:
        return int(self.frequencies_hz.shape[0])

    def point_index(self, name: str) -> int:
        try:
            return self.point_names.index(name)
        except ValueError:
            raise KeyError(f"flex body has no point {name!r}") from None

    def select_modes(self, indices: np.ndarray | list[int]) -> FlexBody:
        """Copy keeping only the modes ``indices`` (0-based, ascending; must include the rigid
        modes if ``n_rigid`` > 0). Mass normalisation is unaffected (modes are orthonormal)."""
        idx = np.asarray(indices, dtype=np.int64)
        if np.any(np.diff(idx) <= 0) or (idx.size and (idx[0] < 0 or idx[-1] >= self.n_modes)):
            raise ValueError(f"mode indices must be ascending within 0..{self.n_modes - 1}")
        if not np.array_equal(idx[:self.n_rigid], np.arange(self.n_rigid)):
            raise ValueError(f"the {self.n_rigid} rigid-body modes must be kept")
        return replace(self, frequencies_hz=self.frequencies_hz[idx],
                       point_modes=self.point_modes[:, :, idx],
                       gauge_strain_modes=self.gauge_strain_modes[:, idx],
                       gravity_modes=self.gravity_modes[:, idx])

    def truncated(self, max_hz: float) -> FlexBody:
        """Copy without the modes above ``max_hz`` [Hz] (rigid-body modes always kept), like
        disabling high orthonormalised modes in Adams. The discarded boundary modes carry the
        local static compliance at the attachments, so keep ``max_hz`` well above the input
        band."""
        keep = np.flatnonzero((self.frequencies_hz <= max_hz)
                              | (np.arange(self.n_modes) < self.n_rigid))
        return self.select_modes(keep)
