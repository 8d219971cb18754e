"""BDF export: the procedural beam body as Nastran bulk data (:func:`export_body_bdf`), which
:func:`coach_rig_ros.structure.nastran.model.import_bdf` reads back to the same ``K`` and ``M``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from coach_rig_ros.structure import beam as beammod
from coach_rig_ros.structure.nastran.deck import _bdf_class


def export_body_bdf(body: Any, path: str | Path) -> Path:
    """Write the procedural beam body (:class:`~coach_rig_ros.structure.bodyinwhite.BodyModel`)
    as Nastran bulk data (SI: m, kg, s, N), written by pyNastran in large-field format.

    GRID ``n + 1`` = node ``n``; CBEAM ``e + 1`` with its own prismatic PBEAM ``e + 1`` (``I1``
    = this project's ``I_z``, ``I2`` = ``I_y``, ``K1 = A_sy/A``, ``K2 = A_sz/A``, 0 = rigid in
    shear when the body is built without shear deformation; NSM = the tuned non-structural mass
    per length; CBEAM rather than CBAR because Nastran's coupled CBAR mass has no polar
    inertia, which this project's consistent beam mass has) and one
    MAT1 per distinct ``(E, G, ρ)`` (region stiffness scales included); orientation vector
    ``X`` = the member's local ``y`` (Nastran's ``v`` spans the element x-y plane). The lumped
    masses are the difference ``M - M_beams``: the 6 x 6 block at each node is a rigid-body
    mass matrix ``[[m I, -m S(r)], [m S(r), J - m S(r)²]]`` and becomes one CONM2 with that
    ``m``, offset ``r`` and inertia ``J`` about its centre. PARAM,COUPMASS,1 selects the
    consistent mass this project uses; the attachment points are listed as comments
    (``$ attachment NAME GRID id``). Import with ``import_bdf(path)`` reproduces ``K`` and
    ``M``."""
    BDF = _bdf_class()
    beams = body.beams
    xyz = body.xyz
    shear = bool(body.config.shear_deformation)
    bdf = BDF(debug=None)
    bdf.add_param("COUPMASS", [1])
    for n, x in enumerate(xyz):
        bdf.add_grid(n + 1, [float(v) for v in x])
    mats: dict[tuple[float, float, float], int] = {}
    _, R = beammod.local_frames(xyz, beams.conn, beams.orient)
    for e in range(beams.n_elements):
        key = (float(beams.E[e]), float(beams.G[e]), float(beams.rho[e]))
        if key not in mats:
            mats[key] = len(mats) + 1
            bdf.add_mat1(mats[key], key[0], key[1], None, rho=key[2])
        A = float(beams.A[e])
        k1 = float(beams.Asy[e]) / A if shear and beams.Asy[e] > 0 else 0.0
        k2 = float(beams.Asz[e]) / A if shear and beams.Asz[e] > 0 else 0.0
        bdf.add_pbeam(e + 1, mats[key], [0.0], ["YES"], [A], [float(beams.Iz[e])],
                      [float(beams.Iy[e])], [0.0], [float(beams.J[e])],
                      nsm=[float(beams.nsm[e])], k1=k1, k2=k2)
        bdf.add_cbeam(e + 1, e + 1, [int(beams.conn[e, 0]) + 1, int(beams.conn[e, 1]) + 1],
                      [float(v) for v in R[e, 1]], None)
    _, Mb = beammod.assemble_beams(xyz, beams, shear=shear)
    Mp = (body.M - Mb).tocsr()
    eid = beams.n_elements
    for n in range(xyz.shape[0]):
        blk = Mp[6 * n:6 * n + 6, 6 * n:6 * n + 6].toarray()
        m = blk[0, 0]
        if m <= 1e-12 * max(body.mass, 1.0):
            continue
        S = blk[3:, :3] / m
        r = np.array([S[2, 1], S[0, 2], S[1, 0]])
        J = blk[3:, 3:] + m * (S @ S)
        eid += 1
        bdf.add_conm2(eid, n + 1, float(m), X=[float(v) for v in r],
                      I=[float(J[0, 0]), float(-J[1, 0]), float(J[1, 1]), float(-J[2, 0]),
                         float(-J[2, 1]), float(J[2, 2])])
    out = Path(path)
    bdf.write_bdf(str(out), size=16, is_double=False, enddata=True)
    notes = "".join(f"$ attachment {name} GRID {int(node) + 1}\n"
                    for name, node in zip(body.point_names, body.point_nodes, strict=True))
    out.write_text("$ coach_rig_ros body-in-white (SI: m, kg, s, N)\n" + notes + out.read_text())
    return out
