r"""The road surface and reference line of an OpenCRG data set as the C API evaluates them
(:class:`CrgSurface`, :func:`crg_surface`; ``crgMgr.c``, ``crgEvalz.c``, ``crgEvalpk.c``),
modifiers (:mod:`coach_rig_ros.vehicle.crg.modifiers`) applied.

**Reference line** (per cross section ``i = 0 .. n-1``, :math:`u_i = u_0 + i\,\Delta u`). The
phi column holds the heading :math:`\varphi_i` of the segment from row ``i-1`` to ``i``;
:math:`\varphi_0` = ``REFERENCE_LINE_START_PHI`` (the first row's field is a placeholder). The
points are Euler sums :math:`x_{i+1} = x_i + \Delta u \cos\varphi_{i+1}`,
:math:`y_{i+1} = y_i + \Delta u \sin\varphi_{i+1}` from ``START_X/Y``; when ``END_X`` and
``END_Y`` are given the C API blends a backward sum from the end point :math:`\tilde x_i` in:
:math:`x_{i+1} = (1-f_i)(x_i + \Delta u\cos\varphi_{i+1}) + f_i \tilde x_{i+1}`,
:math:`f_i = (i+1)/(n-1)`. Without a phi column the line is straight with heading
:math:`\varphi_0`. The **curvature** of row ``i`` is OpenCRG's three-point value over
:math:`n_U = \max(1, \lfloor 0.5\,\mathrm{m}/\Delta u \rfloor)` rows,

.. math:: \kappa_i = \frac{(P_i - P_{i-n_U}) \times (P_{i+n_U} - P_i)}{(n_U \Delta u)^3}
          \quad [1/\mathrm{m}],\ \text{left turn positive},

and 0 where the stencil leaves the grid (:math:`i < n_U` or :math:`i + n_U \ge n`) or without a
phi column; the C API returns it for every ``u`` in :math:`[u_i, u_{i+1})`.
Reference-line elevation: :math:`z_{ref,0}` = ``START_Z``,
:math:`z_{ref,i+1} = z_{ref,i} + s_{i+1}\,\Delta u` (slope column, or the constant ``START_S``;
with ``END_Z`` blended like x with :math:`f_i = i/(n-1)`, the last value being the backward sum);
constant ``START_Z`` when there is neither.

**Surface**: :math:`z(u_i, v_j) = z_{ij} + z_{ref,i} + b_i v_j`, banking :math:`b_i` (column or
``START_B``), bilinear between nodes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from coach_rig_ros.vehicle.crg.data import CrgData, CrgError
from coach_rig_ros.vehicle.crg.modifiers import (
    _OFFSET_KEYS,
    _REFPOINT_KEYS,
    crg_modifiers,
    fill_missing,
)

_CURV_STENCIL_M = 0.5
"""Half length [m] of OpenCRG's three-point curvature stencil (``n_U = floor(0.5 / du)``)."""


@dataclass(frozen=True)
class CrgSurface:
    """An OpenCRG road as the official reader evaluates it: modifiers applied, per cross section.

    Attributes:
        u: (n_u,) reference-line coordinate [m] (``SCALE_LENGTH`` applied).
        v: (n_v,) long-section positions [m], positive left (``SCALE_WIDTH`` applied).
        z: (n_u, n_v) surface elevation at the nodes [m]:
            :math:`z_{ij} + z_{ref,i} + b_i v_j` plus the positioning shift; NaN only where
            ``GRID_NAN_MODE = 0`` (or a modifier block without it) kept missing values.
        x, y: (n_u,) reference-line points [m] (positioning applied).
        phi: (n_u,) heading [rad], phi[i] that of the segment from row i-1 to i.
        curvature: (n_u,) reference-line curvature :math:`\\kappa_i` [1/m], left positive.
        z_ref: (n_u,) reference-line elevation [m] (before the positioning shift).
        banking: (n_u,) cross slope [m/m].
        modifiers: the modifiers that were applied.
    """

    u: np.ndarray
    v: np.ndarray
    z: np.ndarray
    x: np.ndarray
    y: np.ndarray
    phi: np.ndarray
    curvature: np.ndarray
    z_ref: np.ndarray
    banking: np.ndarray
    modifiers: dict[str, float]

    @property
    def du(self) -> float:
        """Cross-section spacing [m]."""
        return float(self.u[1] - self.u[0])

    def height(self, u: np.ndarray | float, v: np.ndarray | float) -> np.ndarray:
        """Bilinear surface height z(u, v) [m], clamped to the grid beyond its borders (the
        OpenCRG default border mode, keep last)."""
        ub, vb = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        nu = self.u.shape[0]
        fu = np.clip((ub - self.u[0]) / self.du, 0.0, nu - 1.0)
        i = np.minimum(fu.astype(int), nu - 2)
        tu = fu - i
        vc = np.clip(vb, self.v[0], self.v[-1])
        j = np.clip(np.searchsorted(self.v, vc, side="right") - 1, 0, self.v.shape[0] - 2)
        tv = (vc - self.v[j]) / (self.v[j + 1] - self.v[j])
        z = self.z
        return ((1 - tu) * ((1 - tv) * z[i, j] + tv * z[i, j + 1])
                + tu * ((1 - tv) * z[i + 1, j] + tv * z[i + 1, j + 1]))

    def heading_at(self, u: float) -> float:
        """Heading [rad] the C API reports at ``u``: phi[i] of the row interval
        :math:`[u_i, u_{i+1})`, the first row's heading where the curvature stencil does not fit
        at the start and the last row's at the end (there the C API uses the header's
        ``REFERENCE_LINE_END_PHI``, or 0 when it is absent; without a phi column it reports that
        value everywhere, this method the start heading)."""
        nu = self.u.shape[0]
        n_u = _stencil(self.du)
        f = (u - self.u[0]) / self.du
        i = 0 if f < 0 else min(int(f), nu - 2)
        if i < n_u:
            return float(self.phi[0])
        if i + n_u >= nu:
            return float(self.phi[-1])
        return float(self.phi[i])

    def xy_at(self, u: float, v: float) -> tuple[float, float]:
        """Plane position [m] of the surface point (u, v), as the C API maps it: linear along
        each reference-line segment, offset by v along the mitred normals at its ends; straight
        continuation beyond the ends."""
        x, y, du, nu = self.x, self.y, self.du, self.u.shape[0]
        f = (u - self.u[0]) / du
        i = 0 if f < 0 else min(int(f), nu - 2)
        t = f - i
        if t < 0 or t > 1:
            h = self.phi[0] if t < 0 else self.phi[-1]
            k = 0 if t < 0 else nu - 1
            d = (t if t < 0 else t - 1) * du
            return (float(x[k] + d * math.cos(h) - v * math.sin(h)),
                    float(y[k] + d * math.sin(h) + v * math.cos(h)))

        def unit_normal(a: int, b: int) -> np.ndarray:
            n = np.array([-(y[b] - y[a]), x[b] - x[a]])
            ln = math.hypot(n[0], n[1])
            return n / ln if ln >= 1e-10 else n

        n12 = unit_normal(i, i + 1)
        n1 = unit_normal(i - 1, i + 1) if i > 0 else n12
        n2 = unit_normal(i, i + 2) if i < nu - 2 else n12
        d1, d2 = float(n1 @ n12), float(n2 @ n12)
        n1 = n1 / d1 if abs(d1) > 1e-10 else n1
        n2 = n2 / d2 if abs(d2) > 1e-10 else n2
        a = np.array([x[i], y[i]]) + v * n1
        b = np.array([x[i + 1], y[i + 1]]) + v * n2
        pt = a + t * (b - a)
        return float(pt[0]), float(pt[1])


def _stencil(du: float) -> int:
    return max(1, int(_CURV_STENCIL_M / du))


def _blend(start: float, end: float, steps: np.ndarray, first: int) -> np.ndarray:
    """C-API forward/backward integration of ``steps`` (steps[i] = increment from i-1 to i):
    the backward sum from ``end`` blended into the forward sum, weight ``(i + first)/(n - 1)``
    on the backward value (x/y: first = 1 over all rows; z: first = 0, last row backward)."""
    n = steps.shape[0]
    back = np.empty(n)
    back[-1] = end
    back[:-1] = end - np.cumsum(steps[:0:-1])[::-1]
    out = np.empty(n)
    out[0] = start
    s, b = steps.tolist(), back.tolist()
    cur = start
    last = n - 1 if first == 1 else n - 2
    for i in range(last):
        f = (i + first) / (n - 1)
        cur = (1.0 - f) * (cur + s[i + 1]) + f * b[i + 1]
        out[i + 1] = cur
    if first == 0:
        out[-1] = back[-1]
    return out


def crg_surface(data: CrgData) -> CrgSurface:
    """The road surface and reference line of ``data`` with its modifiers applied (module
    docstring: reference line, curvature, surface; modifiers:
    :mod:`coach_rig_ros.vehicle.crg.modifiers`), as the C API evaluates it after
    ``crgLoaderReadFile`` + ``crgCheck`` + ``crgDataSetModifiersApply``."""
    mods = crg_modifiers(data)
    prm = data.params
    nu = data.u.shape[0]
    u0, du = float(data.u[0]), data.du
    v = np.asarray(data.v, float).copy()
    z = np.array(data.z, dtype=float)
    phi = None if data.phi is None else np.asarray(data.phi, float).copy()
    slope = None if data.slope is None else np.asarray(data.slope, float).copy()
    bank = None if data.banking is None else np.asarray(data.banking, float).copy()
    s_const = prm.get("REFERENCE_LINE_START_S", 0.0)
    b_const = prm.get("REFERENCE_LINE_START_B", 0.0)
    use_end_xy = "REFERENCE_LINE_END_X" in prm and "REFERENCE_LINE_END_Y" in prm
    use_end_z = "REFERENCE_LINE_END_Z" in prm
    if "SCALE_Z_GRID" in mods:
        z *= mods["SCALE_Z_GRID"]
    if "SCALE_SLOPE" in mods:
        s_const *= mods["SCALE_SLOPE"]
        if slope is not None:
            slope *= mods["SCALE_SLOPE"]
        use_end_z = False
    if "SCALE_BANKING" in mods:
        b_const *= mods["SCALE_BANKING"]
        if bank is not None:
            bank *= mods["SCALE_BANKING"]
    if "SCALE_LENGTH" in mods:
        du *= mods["SCALE_LENGTH"]
        use_end_xy = use_end_z = False
    if "SCALE_WIDTH" in mods:
        v *= mods["SCALE_WIDTH"]
    if "SCALE_CURVATURE" in mods and phi is not None:
        phi[1:] = phi[0] + mods["SCALE_CURVATURE"] * (phi[1:] - phi[0])
        use_end_xy = False
    if "GRID_NAN_MODE" in mods:
        z = fill_missing(z, int(mods["GRID_NAN_MODE"]), mods.get("GRID_NAN_OFFSET", 0.0))
    u = u0 + du * np.arange(nu)

    # reference line x, y, heading
    x0, y0 = prm.get("REFERENCE_LINE_START_X", 0.0), prm.get("REFERENCE_LINE_START_Y", 0.0)
    phi0 = prm.get("REFERENCE_LINE_START_PHI", 0.0)
    if phi is None:
        heading = np.full(nu, phi0)
        x = x0 + du * np.arange(nu) * math.cos(phi0)
        y = y0 + du * np.arange(nu) * math.sin(phi0)
    else:
        heading = phi
        cx, sy = du * np.cos(phi), du * np.sin(phi)
        if use_end_xy:
            x = _blend(x0, prm["REFERENCE_LINE_END_X"], cx, 1)
            y = _blend(y0, prm["REFERENCE_LINE_END_Y"], sy, 1)
        else:
            x = x0 + np.concatenate([[0.0], np.cumsum(cx[1:])])
            y = y0 + np.concatenate([[0.0], np.cumsum(sy[1:])])
    curv = np.zeros(nu)
    n_u = _stencil(du)
    if phi is not None and nu > 2 * n_u:
        i = np.arange(n_u, nu - n_u)
        dx0, dx1 = x[i] - x[i - n_u], x[i + n_u] - x[i]
        dy0, dy1 = y[i] - y[i - n_u], y[i + n_u] - y[i]
        curv[i] = (dx0 * dy1 - dy0 * dx1) * (1.0 / (du * n_u) ** 3)

    # reference line elevation and banking
    z0 = prm.get("REFERENCE_LINE_START_Z", 0.0)
    if slope is None and s_const == 0.0:
        z_ref = np.full(nu, z0)
    else:
        steps = du * (slope if slope is not None else np.full(nu, s_const))
        if use_end_z:
            z_ref = _blend(z0, prm["REFERENCE_LINE_END_Z"], steps, 0)
        else:
            z_ref = z0 + np.concatenate([[0.0], np.cumsum(steps[1:])])
    b = bank if bank is not None else np.full(nu, b_const)
    zs = z + z_ref[:, None] + b[:, None] * v[None, :]
    surf = CrgSurface(u=u, v=v, z=zs, x=x, y=y, phi=heading, curvature=curv, z_ref=z_ref,
                      banking=b, modifiers=mods)
    return _position(surf, mods, data.where)


def _position(s: CrgSurface, mods: dict[str, float], where: str) -> CrgSurface:
    """Apply the positioning modifiers (reference point or reference-line offset)."""
    if any(k in mods for k in _REFPOINT_KEYS):
        if "REFPOINT_U" in mods:
            up = mods["REFPOINT_U"]
        else:
            up = (s.u[0] + mods.get("REFPOINT_U_FRACTION", 0.0) * (s.u[-1] - s.u[0])
                  + mods.get("REFPOINT_U_OFFSET", 0.0))
        if "REFPOINT_V" in mods:
            vp = mods["REFPOINT_V"]
        else:
            vp = (s.v[0] + mods.get("REFPOINT_V_FRACTION", 0.0) * (s.v[-1] - s.v[0])
                  + mods.get("REFPOINT_V_OFFSET", 0.0))
        xf, yf = s.xy_at(float(up), float(vp))
        zf = float(s.height(up, vp))
        if not math.isfinite(zf):
            raise CrgError(f"{where}: the reference point (u = {up}, v = {vp}) has no height "
                           "(missing values kept); cannot apply REFPOINT_Z")
        rot = mods.get("REFPOINT_PHI", 0.0) - s.heading_at(float(up))
        cx, cy = xf, yf
        tx, ty = mods.get("REFPOINT_X", 0.0) - xf, mods.get("REFPOINT_Y", 0.0) - yf
        tz = mods.get("REFPOINT_Z", 0.0) - zf
    elif any(k in mods for k in _OFFSET_KEYS):
        cx = mods.get("REFLINE_ROTCENTER_X", float(s.x[0]))
        cy = mods.get("REFLINE_ROTCENTER_Y", float(s.y[0]))
        rot = mods.get("REFLINE_OFFSET_PHI", 0.0)
        tx, ty = mods.get("REFLINE_OFFSET_X", 0.0), mods.get("REFLINE_OFFSET_Y", 0.0)
        tz = mods.get("REFLINE_OFFSET_Z", 0.0)
    else:
        return s
    c, sn = math.cos(rot), math.sin(rot)
    dx, dy = s.x - cx, s.y - cy
    x = cx + c * dx - sn * dy + tx
    y = cy + sn * dx + c * dy + ty
    return CrgSurface(u=s.u, v=s.v, z=s.z + tz, x=x, y=y, phi=s.phi + rot,
                      curvature=s.curvature, z_ref=s.z_ref, banking=s.banking,
                      modifiers=s.modifiers)
