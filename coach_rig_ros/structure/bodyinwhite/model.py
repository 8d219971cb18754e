"""The assembled body-in-white FE model (:class:`BodyModel`) and its region masks.

Derived region tags: ``underframe``, ``side_walls``, ``front_overhang`` (element midpoint ahead
of the front wheel arch), ``rear_overhang`` (behind the rear wheel arch), ``between_axles``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from coach_rig_ros.structure.beam import BeamSet
from coach_rig_ros.structure.bodyinwhite.config import (
    _UNDERFRAME,
    PRIMARY_REGIONS,
    REGIONS,
    BodyConfig,
    BodyModelError,
    GeometryConfig,
)


@dataclass(frozen=True)
class GaugeSpec:
    """A strain gauge resolved on the mesh: element, position ξ ∈ [0, 1] along it, local fibre
    ``(y_f, z_f)`` [m] and the distance [m] from the nominal position to the element axis."""

    name: str
    element: int
    xi: float
    fibre_yz: tuple[float, float]
    distance: float


@dataclass(frozen=True)
class BodyModel:
    """Assembled body-in-white FE model.

    Attributes:
        config: the (validated) configuration it was built from.
        xyz: (n_nodes, 3) node positions [m].
        beams: element properties (E and G already carry the region stiffness scales).
        kinds: (n_e,) member kind (index into :data:`SECTION_NAMES`).
        region: (n_e,) primary region (index into :data:`PRIMARY_REGIONS`).
        K, M: (6 n_nodes)² stiffness [N/m …] and mass [kg …] matrices (CSR).
        point_names, point_nodes: attachment points and their nodes.
        gauges: resolved strain gauges.
        nsm_scales: tuning scale per non-structural item.
        mass, cog, inertia: rigid-body mass [kg], CoG [m] and inertia about the CoG [kg m²]
            of the whole body including payload.
        mass_breakdown: mass [kg] per item (after tuning).
        tuned_mass, tuned_cog: mass [kg] and CoG [m] without the payload items (what the
            tuning targets).
    """

    config: BodyConfig
    xyz: np.ndarray
    beams: BeamSet
    kinds: np.ndarray
    region: np.ndarray
    K: sp.csr_matrix
    M: sp.csr_matrix
    point_names: tuple[str, ...]
    point_nodes: np.ndarray
    gauges: tuple[GaugeSpec, ...]
    nsm_scales: dict[str, float]
    mass: float
    cog: np.ndarray
    inertia: np.ndarray
    mass_breakdown: dict[str, float]
    tuned_mass: float
    tuned_cog: np.ndarray

    @property
    def n_nodes(self) -> int:
        return int(self.xyz.shape[0])

    @property
    def n_dof(self) -> int:
        return 6 * self.n_nodes

    @property
    def n_elements(self) -> int:
        return self.beams.n_elements

    def region_mask(self, name: str) -> np.ndarray:
        """Boolean (n_e,) mask of the elements of a primary or derived region."""
        return _region_mask(name, self.region, self.xyz, self.beams.conn, self.config.geometry)

    def node_mask(self, regions: tuple[str, ...] | list[str]) -> np.ndarray:
        """Boolean (n_nodes,) mask of nodes touched by elements of ``regions``."""
        mask = np.zeros(self.n_nodes, bool)
        for r in regions:
            mask[self.beams.conn[self.region_mask(r)].ravel()] = True
        return mask

    def nearest_node(self, xyz: Any,
                     regions: tuple[str, ...] | list[str] = ()) -> tuple[int, float]:
        """Node nearest to ``xyz`` [m] (restricted to nodes of ``regions`` if given) and its
        distance [m]; used to snap accelerometer positions onto the structure."""
        p = np.asarray(xyz, dtype=float).reshape(3)
        cand = np.flatnonzero(self.node_mask(regions)) if regions else np.arange(self.n_nodes)
        if cand.size == 0:
            raise BodyModelError(f"no nodes in regions {list(regions)}")
        d = np.linalg.norm(self.xyz[cand] - p, axis=1)
        k = int(np.argmin(d))
        return int(cand[k]), float(d[k])

    def point_node(self, name: str) -> int:
        try:
            return int(self.point_nodes[self.point_names.index(name)])
        except ValueError:
            raise BodyModelError(f"body has no attachment point {name!r}") from None


def _region_mask(name: str, region: np.ndarray, xyz: np.ndarray, conn: np.ndarray,
                 g: GeometryConfig) -> np.ndarray:
    if name in PRIMARY_REGIONS:
        return region == PRIMARY_REGIONS.index(name)
    xm = 0.5 * (xyz[conn[:, 0], 0] + xyz[conn[:, 1], 0])
    if name == "underframe":
        return np.isin(region, [PRIMARY_REGIONS.index(r) for r in _UNDERFRAME])
    if name == "side_walls":
        return np.isin(region, [PRIMARY_REGIONS.index(r) for r in
                                ("side_wall_left", "side_wall_right", "right_door_portals")])
    if name == "front_overhang":
        return (xm < g.front_wheel_arch[0]) & (region != PRIMARY_REGIONS.index("brackets"))
    if name == "rear_overhang":
        return (xm > g.rear_wheel_arch[1]) & (region != PRIMARY_REGIONS.index("brackets"))
    if name == "between_axles":
        return (xm > g.front_axle_x) & (xm < g.rear_axle_x) & (
            region != PRIMARY_REGIONS.index("brackets"))
    raise BodyModelError(f"unknown region {name!r}; regions: {', '.join(REGIONS)}")
