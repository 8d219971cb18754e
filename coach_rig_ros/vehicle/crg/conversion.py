r"""OpenCRG data to and from this project's road grid
(:class:`~coach_rig_ros.vehicle.road.RoadGrid`).

**Conversion to the road grid** (:func:`crg_to_road`): track coordinate ``s = u``, lateral
``y = -v`` (vehicle y is rightwards), columns reversed so that y ascends; heights the surface
(:func:`coach_rig_ros.vehicle.crg.surface.crg_surface`, modifiers applied); non-uniform v is
resampled linearly onto a uniform grid of the smallest v spacing; :attr:`RoadGrid.curvature`
is :math:`\kappa_i`. :func:`road_to_crg` is the inverse (straight reference line unless the
grid has curvature; an empty modifier block so that OpenCRG readers take the heights as they
are; a closed loop's period is not stored).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coach_rig_ros.vehicle.crg.data import CrgData, CrgError, CrgFormat
from coach_rig_ros.vehicle.crg.reader import read_crg
from coach_rig_ros.vehicle.crg.surface import crg_surface
from coach_rig_ros.vehicle.road import RoadGrid


def crg_to_road(data: CrgData, name: str = "") -> RoadGrid:
    """Road grid (s = u, y = -v) of a CRG data set, modifiers applied (see module docstring)."""
    surf = crg_surface(data)
    label = data.source or f"CRG {name!r}"
    z = surf.z
    missing = np.isnan(z)
    if missing.any():
        i = int(np.flatnonzero(missing.any(axis=1))[0])
        mode = surf.modifiers.get("GRID_NAN_MODE")
        why = ("GRID_NAN_MODE = 0 keeps them" if mode == 0.0 else
               "the $ROAD_CRG_MODS block has no GRID_NAN_MODE" if mode is None else
               "the cross section has no valid height")
        raise CrgError(f"{label}: {int(missing.sum())} missing heights remain, first in cross "
                       f"section {i} (u = {surf.u[i]:g}): {why}")
    v = surf.v
    du = surf.du
    steps = np.diff(v)
    dv = float(np.round((v[-1] - v[0]) / (v.shape[0] - 1), 12))
    if not np.allclose(steps, dv, rtol=1e-9, atol=1e-12):
        dv = float(steps.min())
        nv = round((v[-1] - v[0]) / dv) + 1
        vu = v[0] + dv * np.arange(nv)
        z = np.array([np.interp(vu, v, row) for row in z])
        v = vu
    y = -v[::-1]
    zg = np.ascontiguousarray(z[:, ::-1])
    return RoadGrid(z=zg, s0=float(surf.u[0]), ds=du, y0=float(y[0]), dy=dv,
                    curvature=surf.curvature, name=name)


def road_to_crg(grid: RoadGrid, comment: str = "", fmt: CrgFormat = "LRFI") -> CrgData:
    """CRG data set of a road grid (inverse of :func:`crg_to_road`); an empty modifier block
    keeps OpenCRG readers from moving the heights (no default reference point)."""
    u = grid.s
    v = np.round(-grid.y[::-1], 12) + 0.0  # + 0.0: no "-0.0" long section
    z = grid.z[:, ::-1].copy()
    phi = None
    if np.any(grid.curvature != 0.0):
        # heading at the nodes (trapezoidal integral of the curvature), then per segment: phi_i
        # is the heading of the segment from row i-1 to i, the mean of its end headings
        k = grid.curvature
        h = np.concatenate([[0.0], np.cumsum(0.5 * (k[1:] + k[:-1]) * grid.ds)])
        phi = np.concatenate([[0.0], 0.5 * (h[1:] + h[:-1])])
    return CrgData(u=u, v=v, z=z, phi=phi, comment=comment or f"road {grid.name}", fmt=fmt,
                   modifiers={})


def load_crg_road(path: str | Path) -> RoadGrid:
    """Read an OpenCRG file straight into a :class:`RoadGrid` (named after the file)."""
    p = Path(path)
    return crg_to_road(read_crg(p), name=p.stem)
