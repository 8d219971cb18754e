r"""OpenCRG modifiers (``$ROAD_CRG_MODS``): which apply (:func:`crg_modifiers`) and the filling
of missing heights (:func:`fill_missing`); :func:`coach_rig_ros.vehicle.crg.surface.crg_surface`
applies them.

**Modifiers** (``$ROAD_CRG_MODS``; names case-insensitive). Without the block OpenCRG applies
the defaults ``GRID_NAN_MODE = 2`` and ``REFPOINT_X = REFPOINT_Y = REFPOINT_Z = REFPOINT_PHI = 0``
(reference point u0 and the right-most v: the road is moved so that this point lies at
x = y = z = 0 with heading 0). A block replaces the defaults: only what it lists applies. All C-API
modifiers are implemented: ``SCALE_Z_GRID``, ``SCALE_SLOPE``, ``SCALE_BANKING``, ``SCALE_LENGTH``
(du), ``SCALE_WIDTH`` (v), ``SCALE_CURVATURE`` (:math:`\varphi_i \to \varphi_0 + c(\varphi_i -
\varphi_0)`), ``GRID_NAN_MODE`` (0 keep NaN, 1 replace by ``GRID_NAN_OFFSET``, 2 keep the last
value: a missing value takes the nearest valid value to its right (lower v), missing values at
the right edge the nearest to their left, plus ``GRID_NAN_OFFSET``), ``REFPOINT_U[_FRACTION]``,
``REFPOINT_U_OFFSET``, ``REFPOINT_V[_FRACTION]``, ``REFPOINT_V_OFFSET``, ``REFPOINT_X/Y/Z/PHI``
(move the surface point at the reference point to the given place and heading) and, when no
``REFPOINT_*`` is given, ``REFLINE_OFFSET_X/Y/Z/PHI`` with ``REFLINE_ROTCENTER_X/Y`` (rotate by
the phi offset about the centre, default the start point, then shift). Unknown keys, out-of-range
values and contradictory pairs are refused, naming the key. Known differences from the C API (not
in its samples): it adds ``GRID_NAN_OFFSET`` to the first filled run of a cross section only (a
flag it does not reset), this module to every run; with unequally spaced v positions and no
``LONG_SECTION_V_RIGHT`` its default reference point is at v = 0, here at the right-most section.
"""

from __future__ import annotations

import math

import numpy as np

from coach_rig_ros.vehicle.crg.data import CrgData, CrgError
from coach_rig_ros.vehicle.crg.reader import _leading_number

_MOD_KEYS = frozenset({
    "SCALE_Z_GRID", "SCALE_SLOPE", "SCALE_BANKING", "SCALE_LENGTH", "SCALE_WIDTH",
    "SCALE_CURVATURE", "GRID_NAN_MODE", "GRID_NAN_OFFSET", "REFLINE_ROTCENTER_X",
    "REFLINE_ROTCENTER_Y", "REFLINE_OFFSET_PHI", "REFLINE_OFFSET_X", "REFLINE_OFFSET_Y",
    "REFLINE_OFFSET_Z", "REFPOINT_U_FRACTION", "REFPOINT_U_OFFSET", "REFPOINT_U",
    "REFPOINT_V_FRACTION", "REFPOINT_V_OFFSET", "REFPOINT_V", "REFPOINT_X", "REFPOINT_Y",
    "REFPOINT_Z", "REFPOINT_PHI"})
_REFPOINT_KEYS = ("REFPOINT_U_FRACTION", "REFPOINT_U", "REFPOINT_V_FRACTION", "REFPOINT_V",
                  "REFPOINT_X", "REFPOINT_Y", "REFPOINT_Z", "REFPOINT_PHI")
_OFFSET_KEYS = ("REFLINE_OFFSET_PHI", "REFLINE_OFFSET_X", "REFLINE_OFFSET_Y", "REFLINE_OFFSET_Z")
DEFAULT_MODIFIERS: dict[str, float] = {"GRID_NAN_MODE": 2.0, "REFPOINT_X": 0.0,
                                       "REFPOINT_Y": 0.0, "REFPOINT_Z": 0.0,
                                       "REFPOINT_PHI": 0.0}
"""What OpenCRG applies when a file has no ``$ROAD_CRG_MODS`` block."""


def crg_modifiers(data: CrgData) -> dict[str, float]:
    """The modifiers that apply to ``data`` (upper-case key -> value), checked.

    :data:`DEFAULT_MODIFIERS` when the file has no ``$ROAD_CRG_MODS`` block, else exactly the
    block's entries. Raises :class:`CrgError` naming the key for an unknown modifier, a value
    that is not a number, ``GRID_NAN_MODE`` outside 0/1/2, ``SCALE_LENGTH``/``SCALE_WIDTH``
    <= 0, ``GRID_NAN_OFFSET`` with ``GRID_NAN_MODE = 0``, both ``REFPOINT_U`` and
    ``REFPOINT_U_FRACTION`` (or v), or ``REFPOINT_*`` together with ``REFLINE_OFFSET_*``.
    """
    where = data.where
    if data.modifiers is None:
        return dict(DEFAULT_MODIFIERS)
    out: dict[str, float] = {}
    for key, text in data.modifiers.items():
        k = key.upper()
        if k not in _MOD_KEYS:
            raise CrgError(f"{where}: $ROAD_CRG_MODS {key} is not an OpenCRG modifier (known: "
                           "SCALE_*, GRID_NAN_*, REFLINE_*, REFPOINT_*)")
        val = _leading_number(text)
        if val is None or not math.isfinite(val):
            raise CrgError(f"{where}: $ROAD_CRG_MODS {key} = {text!r} is not a number")
        out[k] = val
    if "GRID_NAN_MODE" in out and out["GRID_NAN_MODE"] not in (0.0, 1.0, 2.0):
        raise CrgError(f"{where}: $ROAD_CRG_MODS GRID_NAN_MODE = {out['GRID_NAN_MODE']:g} "
                       "must be 0 (keep NaN), 1 (set to offset) or 2 (keep last value)")
    for k in ("SCALE_LENGTH", "SCALE_WIDTH"):
        if k in out and not out[k] > 0:
            raise CrgError(f"{where}: $ROAD_CRG_MODS {k} = {out[k]:g} must be > 0")
    if "GRID_NAN_OFFSET" in out:
        mode = out.setdefault("GRID_NAN_MODE", 2.0)
        if mode == 0.0:
            raise CrgError(f"{where}: $ROAD_CRG_MODS GRID_NAN_OFFSET with GRID_NAN_MODE = 0 "
                           "(NaNs kept) is contradictory")
    for a, b in (("REFPOINT_U", "REFPOINT_U_FRACTION"), ("REFPOINT_V", "REFPOINT_V_FRACTION")):
        if a in out and b in out:
            raise CrgError(f"{where}: $ROAD_CRG_MODS gives both {a} and {b}; use one")
    byref = [k for k in _REFPOINT_KEYS if k in out]
    byoff = [k for k in _OFFSET_KEYS if k in out]
    if byref and byoff:
        raise CrgError(f"{where}: $ROAD_CRG_MODS {byref[0]} (position by reference point) and "
                       f"{byoff[0]} (position by offset) exclude each other")
    return out


def fill_missing(z: np.ndarray, mode: int = 2, offset: float = 0.0) -> np.ndarray:
    """Missing heights (NaN) of a (n_u, n_v) grid filled per cross section, OpenCRG's
    ``GRID_NAN_MODE``: 0 keep, 1 set to ``offset``, 2 (default) keep the last value — the
    nearest valid value at lower v (to the right), or at the right edge the nearest valid value
    at higher v — plus ``offset``. A cross section without any valid value stays NaN."""
    out = np.array(z, dtype=float)
    if mode == 0:
        return out
    nan = np.isnan(out)
    if not nan.any():
        return out
    if mode == 1:
        out[nan] = offset
        return out
    nv = out.shape[1]
    idx = np.where(~nan, np.arange(nv)[None, :], -1)
    last = np.maximum.accumulate(idx, axis=1)  # nearest valid column at or below j
    idx_hi = np.where(~nan, np.arange(nv)[None, :], nv)
    first = np.minimum.accumulate(idx_hi[:, ::-1], axis=1)[:, ::-1]  # nearest valid at or above
    src = np.where(last >= 0, last, first)
    rows = np.arange(out.shape[0])[:, None]
    ok = src < nv
    filled = np.where(ok, out[rows, np.clip(src, 0, nv - 1)], np.nan)
    out[nan] = filled[nan] + offset
    return out
