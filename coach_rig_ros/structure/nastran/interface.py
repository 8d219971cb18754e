"""Where an imported body is attached and measured: Craig-Bampton interface GRIDs
(:func:`interface_nodes`) and shell strain gauges (:class:`StrainGauge`,
:func:`gauge_operators`)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from coach_rig_ros.structure import beam as beammod
from coach_rig_ros.structure import shell as shellmod
from coach_rig_ros.structure.nastran.deck import NastranImportError
from coach_rig_ros.structure.nastran.model import NastranModel


@dataclass(frozen=True)
class StrainGauge:
    """A strain gauge on a shell element: element id, surface ``"Z1"``/``"Z2"`` and the
    in-plane direction, either ``angle_deg`` from the element x axis or a ``direction`` vector
    (basic frame, projected onto the element plane)."""

    name: str
    element_id: int
    surface: str
    angle_deg: float | None = None
    direction: tuple[float, float, float] | None = None


def interface_nodes(model: NastranModel, grid_ids: Iterable[int]) -> np.ndarray:
    """Node indices of interface (attachment) GRIDs; each must keep all six dof independent
    and unconstrained (not dependent in a rigid element, not SPC'd), as a Craig-Bampton
    interface node must."""
    out = []
    a = set(model.a_dofs.tolist())
    for g in grid_ids:
        i = model.node_index(int(g))
        missing = [c + 1 for c in range(6) if 6 * i + c not in a]
        if missing:
            raise NastranImportError(f"{model.source}: interface GRID {g}: components "
                                     f"{missing} are dependent or constrained")
        out.append(i)
    if len(set(out)) != len(out):
        raise NastranImportError(f"{model.source}: interface GRIDs repeated")
    return np.asarray(out, dtype=np.int64)


def gauge_operators(model: NastranModel, gauges: Iterable[StrainGauge]) -> tuple[np.ndarray,
                                                                                 np.ndarray]:
    """Validate the gauges and return their strain rows ``S`` (n_g, 24) over the element's
    global dof ``dofs`` (n_g, 24) (triangles padded with zeros; strain = ``S · u[dofs]``)."""
    S_rows, D_rows = [], []
    names: set[str] = set()
    for g in gauges:
        if g.name in names:
            raise NastranImportError(f"{model.source}: gauge {g.name!r} defined twice")
        names.add(g.name)
        if g.surface not in ("Z1", "Z2"):
            raise NastranImportError(f"{model.source}: gauge {g.name!r}: surface {g.surface!r} "
                                     "must be Z1 or Z2")
        hit = None
        for kind, ids in model.shell_ids.items():
            rows = np.flatnonzero(ids == g.element_id)
            if rows.size:
                hit = (kind, int(rows[0]))
        if hit is None:
            raise NastranImportError(f"{model.source}: gauge {g.name!r}: element {g.element_id} "
                                     "is not a CQUAD4/CTRIA3 of the model")
        if (g.angle_deg is None) == (g.direction is None):
            raise NastranImportError(f"{model.source}: gauge {g.name!r}: give exactly one of "
                                     "angle_deg or direction")
        kind, k = hit
        s = model.shells[kind]
        R, _ = shellmod.element_frames(model.xyz, s.conn[k:k + 1])
        if g.direction is not None:
            d = np.asarray(g.direction, dtype=float)
            dx, dy = float(R[0, 0] @ d), float(R[0, 1] @ d)
            if np.hypot(dx, dy) <= 1e-6 * max(float(np.linalg.norm(d)), 1e-300):
                raise NastranImportError(f"{model.source}: gauge {g.name!r}: direction is "
                                         f"normal to element {g.element_id}")
            ang = np.arctan2(dy, dx)
        else:
            ang = np.deg2rad(float(g.angle_deg))  # type: ignore[arg-type]
        z = s.z1[k] if g.surface == "Z1" else s.z2[k]
        row = shellmod.surface_strain_operator(model.xyz, s, np.array([k]), np.array([z]),
                                               np.array([ang]))[0]
        dofs = beammod.element_dofs(s.conn[k:k + 1])[0]
        S_rows.append(np.pad(row, (0, 24 - row.size)))
        D_rows.append(np.pad(dofs, (0, 24 - dofs.size), constant_values=dofs[0]))
    if not S_rows:
        return np.zeros((0, 24)), np.zeros((0, 24), np.int64)
    return np.array(S_rows), np.array(D_rows, dtype=np.int64)
