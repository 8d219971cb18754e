"""Print how far the project's OpenCRG reader is from the C API figures in capi_reference.json.

    COACH_RIG_LAB_DATA=/path/to/lab-data python tests/data/opencrg/compare_capi.py

The OpenCRG files are third-party and not in the repository; they are looked up like the
tests do (``tests/lab_data.py``: ``$COACH_RIG_LAB_DATA/opencrg/``, ``../shared/lab-data/opencrg/``
beside the clone; SHA-256s in ``sha256.json``, sources in ``README.md``). Files that are absent
are listed as missing; the script compares the others.

Per file: max |dz| [m] over the stored (u, v) points (the project's road grid
``crg.load_crg_road(...).height(u, -v)`` and :meth:`CrgSurface.height`), max |d curvature|
[1/m] per row (``RoadGrid.curvature`` and ``CrgSurface.curvature``), max |d heading| [rad] on
interior rows and max |dx|, |dy| [m] of the reference line (:meth:`CrgSurface.xy_at`).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[2]))

from coach_rig_ros.vehicle import crg  # noqa: E402
from tests.lab_data import find_lab_file, lab_dirs, lab_manifest  # noqa: E402

XY_REL_ONLY = {"handmade_curved_minimalist"}
"""Non-uniform v without LONG_SECTION_V_RIGHT: the C API's default reference point is v = 0, this
reader's the right-most long section (see tests/vehicle/test_crg_opencrg.py)."""


def deviations(name: str, ref: dict, path: Path) -> dict[str, float]:  # type: ignore[type-arg]
    """Max absolute deviations of the project's reader from the C API for one file."""
    data = crg.read_crg(path)
    surf = crg.crg_surface(data)
    grid = crg.crg_to_road(data, name=name)
    shift = ref["v_shift"]
    pts = np.array(ref["z"])
    u, v = pts[:, 0], pts[:, 1] - shift
    dz_grid = np.abs(grid.height(u, -v) - pts[:, 2]).max()
    dz_surf = np.abs(surf.height(u, v) - pts[:, 2]).max()
    rl = np.array(ref["refline"])
    rows = rl[:, 0].astype(int)
    dk = np.abs(grid.curvature[rows] - rl[:, 5]).max()
    dk_surf = np.abs(surf.curvature[rows] - rl[:, 5]).max()
    nu_st = max(1, int(0.5 / surf.du))
    inner = (rows >= nu_st) & (rows + nu_st < surf.u.shape[0])
    dphi = np.abs(surf.phi[rows[inner]] - rl[inner, 4]).max() if inner.any() else 0.0
    xy = np.array([surf.xy_at(a, 0.0) for a in rl[:, 1]])
    want = rl[:, 2:4]
    if name in XY_REL_ONLY:  # placements differ by a known shift: compare relative to row 0
        xy, want = xy - xy[0], want - want[0]
    dxy = np.abs(xy - want).max()
    return {"dz": float(max(dz_grid, dz_surf)), "dcurv": float(max(dk, dk_surf)),
            "dphi": float(dphi), "dxy": float(dxy), "n_z": len(pts), "n_rows": len(rl)}


def main() -> None:
    doc = json.loads((HERE / "capi_reference.json").read_text())
    sha256 = lab_manifest("opencrg")
    print(doc["source"])
    print(f"{'file':32s} {'max|dz| m':>10s} {'max|dk| 1/m':>12s} {'max|dphi|':>10s} "
          f"{'max|dxy| m':>10s}  points")
    missing = []
    for name, ref in doc["files"].items():
        path = find_lab_file("opencrg", ref["file"], sha256[ref["file"]])
        if path is None:
            missing.append(ref["file"])
            print(f"{name:32s} missing")
            continue
        d = deviations(name, ref, path)
        print(f"{name:32s} {d['dz']:10.2e} {d['dcurv']:12.2e} {d['dphi']:10.2e} {d['dxy']:10.2e}"
              f"  {d['n_z']} z, {d['n_rows']} rows")
    if missing:
        print(f"{len(missing)} of {len(doc['files'])} files not found in "
              f"{', '.join(map(str, lab_dirs('opencrg')))} (COACH_RIG_LAB_DATA: the lab-data "
              "folder; sources: tests/data/opencrg/README.md)")


if __name__ == "__main__":
    main()
