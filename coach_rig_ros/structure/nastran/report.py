"""The ``coach-rig model import`` text of an imported body (:func:`import_report`)."""

from __future__ import annotations

import numpy as np

from coach_rig_ros.structure.nastran.mass import _rigid_mass_properties
from coach_rig_ros.structure.nastran.model import NastranModel, natural_frequencies


def import_report(model: NastranModel, n_modes: int = 12) -> str:
    """``coach-rig model import`` text: sizes, elements, constraints, mass properties, skipped
    cards and the lowest natural frequencies of an imported body."""
    mass, cog, inertia = _rigid_mass_properties(model.M, model.xyz)
    f = natural_frequencies(model, n_modes=n_modes)
    n_q = model.shell_ids.get(4, np.zeros(0)).size
    n_t = model.shell_ids.get(3, np.zeros(0)).size
    kinds = {t: int((model.beam_types == t).sum()) for t in np.unique(model.beam_types)}
    lines = [
        f"deck:        {model.source}  (units {model.units}, {model.mass_mode} mass"
        f"{', WTMASS ' + format(model.wtmass, 'g') if model.wtmass != 1.0 else ''})",
        f"grids:       {model.n_nodes}   dof {model.n_dof}   independent dof {model.a_dofs.size}"
        f"   rigid-element dependent dof {model.n_rigid_constraints}",
        f"shells:      {n_q} CQUAD4, {n_t} CTRIA3"
        + ("   bars/beams/rods: " + ", ".join(f"{v} {k}" for k, v in kinds.items())
           if kinds else ""),
        f"mass:        {mass:.6g} kg   CoG ({cog[0]:.4g}, {cog[1]:.4g}, {cog[2]:.4g}) m",
        "inertia:     Ixx {:.5g}  Iyy {:.5g}  Izz {:.5g} kg m² (about the CoG)".format(
            *np.diag(inertia)),
        f"auto-SPC:    {len(model.auto_spc)} dof without stiffness removed"
        + (f" (first: GRID {model.auto_spc[0][0]} component {model.auto_spc[0][1]})"
           if model.auto_spc else ""),
        "skipped:     " + (", ".join(f"{k} x{v}" for k, v in model.ignored.items())
                           if model.ignored else "none"),
        "",
        f"{'mode':>5} {'frequency [Hz]':>15}",
    ]
    lines += [f"{k:5d} {fk:15.4f}" for k, fk in enumerate(f, 1)]
    return "\n".join(lines)
