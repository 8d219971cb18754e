"""The Craig-Bampton body of an imported model (:func:`nastran_flex_body`)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from coach_rig_ros.structure.nastran.interface import (
    StrainGauge,
    gauge_operators,
    interface_nodes,
)
from coach_rig_ros.structure.nastran.mass import _rigid_mass_properties
from coach_rig_ros.structure.nastran.model import NastranModel


def nastran_flex_body(model: NastranModel, interface: Mapping[str, int] | Iterable[int],
                      options: Any = None,
                      gauges: Iterable[StrainGauge] = ()) -> Any:
    """Craig-Bampton :class:`~coach_rig_ros.structure.flexbody.FlexBody` of an imported body.

    The reduction is the project's own (:func:`coach_rig_ros.structure.craig_bampton.reduce`)
    applied to ``K_a, M_a`` with the a-set reordered so that the interface GRIDs' six dof come
    first (boundary ``0 … 6 k - 1``, whose rigid-body motions are those of the interface
    positions). Physical outputs go back through ``u = T u_a``: point modes at the interface
    GRIDs, gauge strain modes from :func:`gauge_operators`, gravity modes
    ``G_d = Ψ*ᵀ Tᵀ M r_d``; mass, CoG and inertia from the unreduced ``M``.

    Args:
        interface: ``{name: GRID id}`` or GRID ids (named ``"GRID<id>"``).
        options: :class:`~coach_rig_ros.structure.craig_bampton.CBOptions` (default ones).
        gauges: shell strain gauges.
    """
    import hashlib

    from coach_rig_ros.structure import craig_bampton as cb
    from coach_rig_ros.structure.flexbody import FlexBody

    if isinstance(interface, Mapping):
        names = list(interface)
        grids = [int(interface[k]) for k in names]
    else:
        grids = [int(g) for g in interface]
        names = [f"GRID{g}" for g in grids]
    nodes = interface_nodes(model, grids)
    gauges = tuple(gauges)
    S, D = gauge_operators(model, gauges)
    opts = options or cb.CBOptions()
    Ka, Ma = model.reduced()
    na = Ka.shape[0]
    bglob = (6 * nodes[:, None] + np.arange(6)).ravel()
    bpos = np.searchsorted(model.a_dofs, bglob)
    perm = np.concatenate([bpos, np.setdiff1d(np.arange(na), bpos)])
    inv = np.empty(na, dtype=np.int64)
    inv[perm] = np.arange(na)
    Kp = Ka[perm][:, perm].tocsr()
    Mp = Ma[perm][:, perm].tocsr()
    red = cb.reduce(Kp, Mp, np.arange(bpos.size), model.xyz[nodes], opts)
    nq = red.N.shape[1]
    point_modes = red.basis_rows(np.arange(bpos.size)).reshape(nodes.size, 6, nq)
    if S.shape[0]:
        Tg = model.T[D.ravel()].tocsr()
        cols = np.unique(Tg.indices)  # the a-set columns the gauge elements' dof depend on
        rows = Tg[:, cols] @ red.basis_rows(inv[cols])
        gauge_modes = np.einsum("gk,gkq->gq", S, rows.reshape(S.shape[0], S.shape[1], nq))
    else:
        gauge_modes = np.zeros((0, nq))
    grav = np.zeros((3, nq))
    b, i = red.boundary, red.interior
    for d in range(3):
        r = np.zeros(model.n_dof)
        r[d::6] = 1.0
        f = (model.T.T @ (model.M @ r))[perm]
        wt = np.concatenate([f[b] + red.Psi.T @ f[i], red.Phi.T @ f[i]])
        grav[d] = red.N.T @ wt
    mass, cog, inertia = _rigid_mass_properties(model.M, model.xyz)
    h = hashlib.sha256()
    for arr in (model.K.data, model.M.data, model.T.data, np.asarray(grids), S):
        h.update(np.ascontiguousarray(arr).tobytes())
    h.update(repr(opts).encode())
    return FlexBody(frequencies_hz=red.frequencies_hz, n_rigid=red.n_rigid,
                    point_names=tuple(names), point_xyz=model.xyz[nodes].copy(),
                    point_modes=point_modes, gauge_names=tuple(g.name for g in gauges),
                    gauge_strain_modes=gauge_modes, gravity_modes=grav, mass=mass, cog=cog,
                    inertia=inertia, n_fe_dof=model.n_dof, config_hash=h.hexdigest(),
                    n_interface=len(names))
