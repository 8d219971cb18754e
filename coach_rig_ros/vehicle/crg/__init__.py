r"""OpenCRG road files: reader (ASCII ``LRFI``/``LDFI``, binary ``KRBI``/``KDBI``/``LRBI``/
``LDBI``), writer (ASCII), reference line and surface as OpenCRG defines them, road grid.

OpenCRG ("curved regular grid", ASAM; the format of the laser-scanned road the thesis drove its
virtual coach over, 3.5.1) stores heights on a grid along a reference line: ``u`` along it,
``v`` across it, **v positive to the left**, heights ``z(u, v)`` [m] relative to the reference
line. The semantics (in the modules' docstrings) follow the official OpenCRG C API 1.2.0
(``crgLoader.c``, ``crgMgr.c``, ``crgEvalz.c``, ``crgEvalpk.c`` of asam-ev/OpenCRG); the tests
compare this package with figures the C API computed on the official sample files
(``tests/data/opencrg/capi_reference.json``; the samples themselves are not in the repository).

**Modules** (each public name below is re-exported here):

* :mod:`.data` — :class:`CrgData` (a file's contents), :class:`CrgError`, the formats.
* :mod:`.reader` — :func:`read_crg`: file layout, header sections, ASCII and binary data.
* :mod:`.modifiers` — ``$ROAD_CRG_MODS``: :func:`crg_modifiers`, :data:`DEFAULT_MODIFIERS`,
  :func:`fill_missing` (``GRID_NAN_MODE``).
* :mod:`.surface` — :class:`CrgSurface`, :func:`crg_surface`: reference line, curvature,
  elevation, banking, positioning, as the C API evaluates them.
* :mod:`.writer` — :func:`write_crg`, :func:`format_value`, :func:`quantize` (precision).
* :mod:`.conversion` — :func:`crg_to_road`, :func:`road_to_crg`, :func:`load_crg_road`.
"""

from __future__ import annotations

from coach_rig_ros.vehicle.crg.conversion import crg_to_road, load_crg_road, road_to_crg
from coach_rig_ros.vehicle.crg.data import CrgData, CrgError, CrgFileFormat, CrgFormat
from coach_rig_ros.vehicle.crg.modifiers import DEFAULT_MODIFIERS, crg_modifiers, fill_missing
from coach_rig_ros.vehicle.crg.reader import read_crg
from coach_rig_ros.vehicle.crg.surface import CrgSurface, crg_surface
from coach_rig_ros.vehicle.crg.writer import (
    _format_rows as _format_rows,  # private; tests/vehicle/test_crg.py uses crg._format_rows
)
from coach_rig_ros.vehicle.crg.writer import format_value, quantize, write_crg

__all__ = [
    "DEFAULT_MODIFIERS",
    "CrgData",
    "CrgError",
    "CrgFileFormat",
    "CrgFormat",
    "CrgSurface",
    "crg_modifiers",
    "crg_surface",
    "crg_to_road",
    "fill_missing",
    "format_value",
    "load_crg_road",
    "quantize",
    "read_crg",
    "road_to_crg",
    "write_crg",
]
