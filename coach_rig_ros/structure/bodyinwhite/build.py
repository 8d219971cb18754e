"""Body assembly: attachment brackets, mass items, mass tuning, gauges; :func:`build_body`.

The frame comes from :mod:`.frame` (topology, mesh); the attachment points are connected here
by bracket beams to their ``bracket_nodes`` nearest underframe nodes (see :mod:`.frame`).

**Mass.** Structural mass ``ρ A`` of every tube, non-structural mass items (panels, glazing,
seats, interior, passengers) distributed over the elements of their regions in proportion to
element length (kg/m added to the consistent mass), and lumped masses (fuel tank, roof AC,
cooling package, …) as rigid offset point masses shared by their ``spread_nodes`` nearest nodes
(exact position of the mass, so the CoG is exact). **Mass tuning** (the thesis tuned the FE mass
distribution to the measured mass and CoG, section 3.1): the scale factors ``s_g`` of the
*tunable* non-structural items are the minimum-change solution of the four linear equations

.. math:: \\sum_g s_g m_g = m^* - m_f, \\qquad \\sum_g s_g m_g c_g = m^* c^* - m_f c_f

(``min Σ m_g (s_g - 1)²``: heavy items absorb most of the change; ``m_f, c_f`` mass and
CoG of structure, fixed items and non-payload lumped masses), so mass and CoG of the body
*without payload* hit the target exactly (payload items — passengers, luggage — are added on
top, so a payload change moves the total mass and CoG as it physically would); a scale outside
``tuning.scale_bounds`` is an error that names the item (the targets are then not reachable
with plausible masses).

**Joint stiffness model extension.** ``stiffness_scale: {region: factor}`` multiplies E and G of
the region's elements (mass unchanged); :func:`scale_region_stiffness` does the same on a built
model.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from coach_rig_ros.structure.beam import BeamSet, assemble_beams, point_mass_matrix
from coach_rig_ros.structure.bodyinwhite.config import (
    _UNDERFRAME,
    PRIMARY_REGIONS,
    SECTION_NAMES,
    BodyConfig,
    BodyModelError,
)
from coach_rig_ros.structure.bodyinwhite.frame import _build_frame, _mesh, _split_members
from coach_rig_ros.structure.bodyinwhite.model import BodyModel, GaugeSpec, _region_mask


def _attach_points(cfg: BodyConfig, xyz: np.ndarray, conn: np.ndarray, region: np.ndarray,
                   ) -> tuple[np.ndarray, np.ndarray, list[tuple[int, int]]]:
    """Attachment point nodes (new or merged) and bracket element connectivity."""
    under = np.isin(region, [PRIMARY_REGIONS.index(r) for r in (*_UNDERFRAME, "floor")])
    cand = np.unique(conn[under].ravel())
    tree = cKDTree(xyz[cand])
    new_xyz: list[np.ndarray] = []
    nodes = []
    brackets: list[tuple[int, int]] = []
    n = xyz.shape[0]
    for name, p in cfg.attachments.items():
        pv = np.asarray(p, dtype=float)
        d, k = tree.query(pv, k=cfg.bracket_nodes)
        d, k = np.atleast_1d(d), np.atleast_1d(k)
        if d[0] < 1e-3:
            nodes.append(int(cand[k[0]]))
            continue
        if d[0] > 0.6:
            raise BodyModelError(f"attachment point {name} at {list(p)} is {d[0]:.2f} m from the "
                                 "nearest underframe node; check attachments/geometry")
        node = n + len(new_xyz)
        new_xyz.append(pv)
        nodes.append(node)
        brackets.extend((node, int(cand[j])) for j in k)
    xyz = np.vstack([xyz, *new_xyz]) if new_xyz else xyz
    return xyz, np.asarray(nodes, dtype=np.int64), brackets


def _beamset(cfg: BodyConfig, xyz: np.ndarray, conn: np.ndarray, kinds: np.ndarray,
             region: np.ndarray, orient: np.ndarray, nsm: np.ndarray) -> BeamSet:
    mat = cfg.material
    tubes = [cfg.sections[s].tube() for s in SECTION_NAMES]
    tab = np.array([[t.area, t.Iy, t.Iz, t.J, t.shear_area_y, t.shear_area_z] for t in tubes])
    props = tab[kinds]
    scale = np.ones(conn.shape[0])
    for r, fct in cfg.stiffness_scale.items():
        scale[_region_mask(r, region, xyz, conn, cfg.geometry)] *= fct
    rho = np.full(conn.shape[0], mat.rho)
    return BeamSet(conn=conn, orient=orient, E=mat.E * scale, G=mat.G * scale,
                   rho=rho, A=props[:, 0], Iy=props[:, 1], Iz=props[:, 2],
                   J=props[:, 3], Asy=props[:, 4], Asz=props[:, 5], nsm=nsm)


def _rigid_mass_props(M: sp.csr_matrix, xyz: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass [kg], CoG [m] and inertia about the CoG [kg m²] from ``Rᵀ M R``."""
    from coach_rig_ros.structure.beam import rigid_body_modes

    R = rigid_body_modes(xyz)
    Mr = R.T @ (M @ R)
    m = float(Mr[0, 0])
    # first moments: Mr[i, 3+k] = Σ m (e_k × x)_i = m (e_k × c)_i
    S = Mr[:3, 3:] / m
    cog = np.array([S[1, 2], S[2, 0], S[0, 1]])
    Rc = rigid_body_modes(xyz, cog)
    Mc = Rc.T @ (M @ Rc)
    return m, cog, Mc[3:, 3:]


def _element_lengths(xyz: np.ndarray, conn: np.ndarray) -> np.ndarray:
    return np.linalg.norm(xyz[conn[:, 1]] - xyz[conn[:, 0]], axis=1)


def build_body(cfg: BodyConfig) -> BodyModel:
    """Generate, mesh, mass-tune and assemble the body-in-white (see the package docstring)."""
    g = cfg.geometry
    frame = _build_frame(g)
    pts = np.asarray(frame.pts, dtype=float)
    members = _split_members(pts, frame.members)
    xyz, conn, kinds, region, orient = _mesh(pts, members, cfg.element_length)
    n_joints = pts.shape[0]
    xyz, pnodes, brackets = _attach_points(cfg, xyz, conn, region)
    if brackets:
        bc = np.asarray(brackets, dtype=np.int64)
        conn = np.vstack([conn, bc])
        kinds = np.concatenate([kinds, np.full(len(bc), SECTION_NAMES.index("bracket"))])
        region = np.concatenate([region, np.full(len(bc), PRIMARY_REGIONS.index("brackets"))])
        d = xyz[bc[:, 1]] - xyz[bc[:, 0]]
        ori = np.where((np.abs(d[:, 2]) < 0.9 * np.linalg.norm(d, axis=1))[:, None],
                       [0.0, 0.0, 1.0], [1.0, 0.0, 0.0])
        orient = np.vstack([orient, ori])
    ne = conn.shape[0]
    Le = _element_lengths(xyz, conn)
    xm = 0.5 * (xyz[conn[:, 0]] + xyz[conn[:, 1]])

    # non-structural mass: per item, kg/m on its elements (unit scale first)
    items = list(cfg.nonstructural.items())
    per_item = np.zeros((len(items), ne))
    for j, (name, it) in enumerate(items):
        mask = np.zeros(ne, bool)
        for r in it.regions:
            mask |= _region_mask(r, region, xyz, conn, g)
        if it.kinds:
            mask &= np.isin(kinds, [SECTION_NAMES.index(k) for k in it.kinds])
        if it.x_range is not None:
            mask &= (xm[:, 0] >= it.x_range[0]) & (xm[:, 0] <= it.x_range[1])
        if not mask.any() and it.total_kg > 0:
            raise BodyModelError(f"nonstructural.{name}: no elements match its regions/kinds")
        per_item[j, mask] = it.total_kg / max(Le[mask].sum(), 1e-12)

    # lumped masses: rigid offset masses shared among the nearest nodes
    lm_nodes, lm_mass, lm_off, lm_J, lm_pay = [], [], [], [], []
    for name, lit in cfg.lumped.items():
        emask = np.ones(ne, bool)
        if lit.regions:
            emask[:] = False
            for r in lit.regions:
                emask |= _region_mask(r, region, xyz, conn, g)
        cand = np.unique(conn[emask].ravel())
        cand = cand[cand < n_joints]  # frame joints only, never mid-member mesh nodes
        if cand.size < lit.spread_nodes:
            raise BodyModelError(f"lumped.{name}: fewer than spread_nodes nodes in its regions")
        p = np.asarray(lit.xyz, dtype=float)
        k = np.argsort(np.linalg.norm(xyz[cand] - p, axis=1))[:lit.spread_nodes]
        share = lit.mass / lit.spread_nodes
        for node in cand[k]:
            lm_nodes.append(int(node))
            lm_mass.append(share)
            lm_off.append(p - xyz[node])
            lm_J.append(np.diag(lit.inertia) / lit.spread_nodes)
            lm_pay.append(lit.payload)
    n_nodes = xyz.shape[0]
    pay = np.asarray(lm_pay, dtype=bool)

    def lumped_matrix(sel: np.ndarray) -> sp.csr_matrix:
        return point_mass_matrix(n_nodes, np.asarray(lm_nodes, dtype=np.int64)[sel],
                                 np.asarray(lm_mass)[sel], np.asarray(lm_off).reshape(-1, 3)[sel],
                                 np.asarray(lm_J).reshape(-1, 3, 3)[sel])

    M_lumped, M_payload = lumped_matrix(~pay), lumped_matrix(pay)

    # mass tuning: the mass matrix is linear in the item scales
    zero = np.zeros(ne)
    base = _beamset(cfg, xyz, conn, kinds, region, orient, zero)
    K, M_struct = assemble_beams(xyz, base, shear=cfg.shear_deformation)
    m_f, c_f, _ = _rigid_mass_props(M_struct + M_lumped, xyz)
    item_m = np.array([it.total_kg for _, it in items])
    item_c = np.array([(per_item[j] * Le) @ xm / max(item_m[j], 1e-12) for j in range(len(items))]
                      ).reshape(-1, 3)
    scales = np.ones(len(items))
    tun = cfg.tuning
    if tun.enabled:
        tunable = np.array([it.tunable for _, it in items], dtype=bool)
        fixed = ~tunable & ~np.array([it.payload for _, it in items], dtype=bool)
        fixed_m = m_f + item_m[fixed].sum()
        fixed_mom = m_f * c_f + (item_m[fixed, None] * item_c[fixed]).sum(axis=0)
        A = np.vstack([item_m[tunable], (item_m[tunable, None] * item_c[tunable]).T])
        rhs = np.concatenate([[tun.target_mass - fixed_m],
                              tun.target_mass * np.asarray(tun.target_cog) - fixed_mom])
        if A.shape[1] < 4 or np.linalg.matrix_rank(A) < 4:
            raise BodyModelError("tuning: need at least 4 tunable non-structural items with "
                                 "independent centres (front/rear, left/right, low/high)")
        # minimum mass-weighted change: min Σ m_g (s_g - 1)²  s.t.  A s = rhs
        s0 = np.ones(A.shape[1])
        winv = 1.0 / np.maximum(item_m[tunable], 1e-9)
        AW = A * winv[None, :]
        s = s0 + AW.T @ np.linalg.solve(AW @ A.T, rhs - A @ s0)
        lo, hi = tun.scale_bounds
        for (name, _), sj in zip([it for it in items if it[1].tunable], s, strict=True):
            if not lo <= sj <= hi:
                raise BodyModelError(
                    f"tuning: nonstructural.{name} would need scale {sj:.3f} outside "
                    f"scale_bounds {tun.scale_bounds} to reach target_mass {tun.target_mass} kg "
                    f"and target_cog {list(tun.target_cog)}")
        scales[tunable] = s
    payload_items = np.array([it.payload for _, it in items], dtype=bool)
    _, M_curb = assemble_beams(xyz, dataclasses.replace(base, nsm=scales[~payload_items]
                                                        @ per_item[~payload_items]),
                               shear=cfg.shear_deformation)
    tuned_mass, tuned_cog, _ = _rigid_mass_props(M_curb + M_lumped, xyz)
    nsm = scales @ per_item
    beams = dataclasses.replace(base, nsm=nsm)
    _, M = assemble_beams(xyz, beams, shear=cfg.shear_deformation)
    M = (M + M_lumped + M_payload).tocsr()
    mass, cog, inertia = _rigid_mass_props(M, xyz)
    breakdown = {"structure": float(m_f - np.asarray(lm_mass)[~pay].sum()),
                 **{f"nonstructural.{n}": float(sc * it.total_kg)
                    for (n, it), sc in zip(items, scales, strict=True)},
                 **{f"lumped.{n}": float(it.mass) for n, it in cfg.lumped.items()}}
    gauges = _resolve_gauges(cfg, xyz, beams, kinds, region)
    return BodyModel(config=cfg, xyz=xyz, beams=beams, kinds=kinds, region=region, K=K, M=M,
                     point_names=tuple(cfg.attachments), point_nodes=pnodes, gauges=gauges,
                     nsm_scales={n: float(s) for (n, _), s in zip(items, scales, strict=True)},
                     mass=mass, cog=cog, inertia=inertia, mass_breakdown=breakdown,
                     tuned_mass=tuned_mass, tuned_cog=tuned_cog)


def _resolve_gauges(cfg: BodyConfig, xyz: np.ndarray, beams: BeamSet, kinds: np.ndarray,
                    region: np.ndarray) -> tuple[GaugeSpec, ...]:
    """Pick each gauge's element (nearest of its member kind), ξ and outer fibre."""
    from coach_rig_ros.structure.beam import local_frames

    out = []
    conn = beams.conn
    for name, gc in cfg.gauges.items():
        mask = kinds == SECTION_NAMES.index(gc.member)
        for r in gc.regions:
            mask &= _region_mask(r, region, xyz, conn, cfg.geometry)
        el = np.flatnonzero(mask)
        if el.size == 0:
            raise BodyModelError(f"gauges.{name}: no {gc.member} members (in {list(gc.regions)})")
        p = np.asarray(gc.xyz, dtype=float)
        a, b = xyz[conn[el, 0]], xyz[conn[el, 1]]
        d = b - a
        s = np.clip(np.einsum("ij,ij->i", p - a, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
        dist = np.linalg.norm(a + s[:, None] * d - p, axis=1)
        k = int(np.argmin(dist))
        e = int(el[k])
        _, R = local_frames(xyz, conn[e:e + 1], beams.orient[e:e + 1])
        normal = np.asarray(gc.face_normal if gc.face_normal is not None
                            else (0.0, math.copysign(1.0, p[1] if p[1] != 0 else 1.0), 0.0))
        ny, nz = float(R[0, 1] @ normal), float(R[0, 2] @ normal)
        tube = cfg.sections[gc.member].tube()
        fibre = (math.copysign(tube.c_y, ny), 0.0) if abs(ny) >= abs(nz) else \
            (0.0, math.copysign(tube.c_z, nz))
        out.append(GaugeSpec(name=name, element=e, xi=float(s[k]), fibre_yz=fibre,
                             distance=float(dist[k])))
    return tuple(out)


def scale_region_stiffness(model: BodyModel, region: str, factor: float) -> BodyModel:
    """Copy of ``model`` with E and G of ``region``'s elements multiplied by ``factor`` (joint
    stiffness model extension; mass unchanged). Equivalent to building with
    ``stiffness_scale: {region: factor}`` (scales compound)."""
    if not factor > 0:
        raise BodyModelError(f"stiffness scale factor for {region} must be > 0, got {factor}")
    mask = model.region_mask(region)
    E = model.beams.E.copy()
    G = model.beams.G.copy()
    E[mask] *= factor
    G[mask] *= factor
    beams = dataclasses.replace(model.beams, E=E, G=G)
    K, _ = assemble_beams(model.xyz, beams, shear=model.config.shear_deformation)
    sc = dict(model.config.stiffness_scale)
    sc[region] = sc.get(region, 1.0) * factor
    cfg = dataclasses.replace(model.config, stiffness_scale=sc)
    return dataclasses.replace(model, config=cfg, beams=beams, K=K)
