"""Model sanity table (``coach-rig model info``): mass, CoG, dof, interface, mode table.

In the spirit of pyyeti's ``cbcheck``: a user can call :func:`model_info` on their own body
config and see at a glance whether the model is plausible — mass and CoG against the tuning
target, exactly 6 rigid-body modes, the first torsion and vertical bending frequencies (mode
types identified from the shapes, :mod:`coach_rig_ros.structure.modeshapes`) and, if a
Craig-Bampton body is given, its frequencies next to the full FE ones.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coach_rig_ros.structure.bodyinwhite import (
    PRIMARY_REGIONS,
    BodyModel,
    build_body,
    load_body_config,
)
from coach_rig_ros.structure.craig_bampton import CBOptions, flex_body
from coach_rig_ros.structure.flexbody import FlexBody
from coach_rig_ros.structure.modeshapes import ModeShapeError, classify_modes, free_modes


@dataclass(frozen=True)
class ModeRow:
    """One row of the mode table: 1-based mode number, FE frequency [Hz], type label, and the
    Craig-Bampton frequency [Hz] of the same mode number (NaN if no CB body given)."""

    number: int
    frequency_hz: float
    label: str
    cb_frequency_hz: float


@dataclass(frozen=True)
class ModelInfo:
    """Summary of a body model (see :func:`model_info`)."""

    n_nodes: int
    n_elements: int
    n_dof: int
    mass: float
    cog: tuple[float, float, float]
    tuned_mass: float
    tuned_cog: tuple[float, float, float]
    target_mass: float
    target_cog: tuple[float, float, float]
    n_interface: int
    n_rigid: int
    first_torsion_hz: float
    first_vertical_bending_hz: float
    modes: tuple[ModeRow, ...]
    mass_breakdown: dict[str, float]
    gauges: tuple[tuple[str, int, float], ...]
    n_cb_modes: int

    def format(self) -> str:
        """Human-readable multi-line table."""
        lines = [
            f"nodes {self.n_nodes}   elements {self.n_elements}   dof {self.n_dof}   "
            f"interface points {self.n_interface} ({6 * self.n_interface} dof)",
            f"mass {self.mass:10.1f} kg   CoG ({self.cog[0]:.4f}, {self.cog[1]:.4f}, "
            f"{self.cog[2]:.4f}) m   (whole body incl. payload)",
            f"without payload {self.tuned_mass:.1f} kg, CoG ({self.tuned_cog[0]:.4f}, "
            f"{self.tuned_cog[1]:.4f}, {self.tuned_cog[2]:.4f}) m   (tuning target "
            f"{self.target_mass:.1f} kg, ({self.target_cog[0]:.4f}, {self.target_cog[1]:.4f}, "
            f"{self.target_cog[2]:.4f}) m)",
            f"rigid-body modes {self.n_rigid}   first torsion {self.first_torsion_hz:.2f} Hz   "
            f"first vertical bending {self.first_vertical_bending_hz:.2f} Hz",
        ]
        if self.n_cb_modes:
            lines.append(f"Craig-Bampton body: {self.n_cb_modes} orthonormalised modes")
        lines.append("mass breakdown [kg]:")
        lines += [f"  {k:38s} {v:9.1f}" for k, v in self.mass_breakdown.items()]
        if self.gauges:
            lines.append("strain gauges (element, distance to nominal position [m]):")
            lines += [f"  {n:12s} element {e:6d}  {d:.3f}" for n, e, d in self.gauges]
        lines.append("mode  f_FE [Hz]  f_CB [Hz]  type")
        for r in self.modes:
            cb = "" if np.isnan(r.cb_frequency_hz) else f"{r.cb_frequency_hz:9.3f}"
            lines.append(f"{r.number:4d}  {r.frequency_hz:9.3f}  {cb:>9s}  {r.label}")
        return "\n".join(lines)


def _dominant_region(model: BodyModel, node_mass: np.ndarray, shape: np.ndarray) -> str:
    """Primary region whose nodes carry the largest share of the mode's kinetic energy."""
    u = shape.reshape(-1, 6)[:, :3]
    ke = node_mass * np.einsum("ij,ij->i", u, u)
    best, share = "", -1.0
    for r in PRIMARY_REGIONS:
        nodes = np.unique(model.beams.conn[model.region_mask(r)].ravel())
        e = float(ke[nodes].sum()) if nodes.size else 0.0
        if e > share:
            best, share = r, e
    return best


def model_info(model: BodyModel, flex: FlexBody | None = None, n_modes: int = 26) -> ModelInfo:
    """Free-free modes of ``model`` (the first ``n_modes``, rigid-body modes included) with type
    labels (``local`` modes name the region with the most kinetic energy), mass properties
    against the tuning target and (optionally) CB frequencies."""
    modes = free_modes(model.K, model.M, n_modes)
    labels = classify_modes(model.xyz, model.M, modes)
    f = modes.frequencies_hz

    def first(pattern: str) -> float:
        try:
            return float(f[labels.first(pattern)])
        except ModeShapeError:
            return float("nan")

    label_list = list(labels.labels)
    node_mass = np.asarray(model.M.diagonal()).reshape(-1, 6)[:, :3].mean(axis=1)
    for i, lab in enumerate(label_list):
        if lab == "local":
            label_list[i] = f"local ({_dominant_region(model, node_mass, modes.shapes[:, i])})"
    cbf = flex.frequencies_hz if flex is not None else np.zeros(0)
    rows = tuple(ModeRow(number=i + 1, frequency_hz=float(fi), label=lab,
                         cb_frequency_hz=float(cbf[i]) if i < cbf.size else float("nan"))
                 for i, (fi, lab) in enumerate(zip(f, label_list, strict=True)))
    tun = model.config.tuning
    return ModelInfo(
        n_nodes=model.n_nodes, n_elements=model.n_elements, n_dof=model.n_dof,
        mass=model.mass, cog=tuple(float(c) for c in model.cog),  # type: ignore[arg-type]
        tuned_mass=model.tuned_mass,
        tuned_cog=tuple(float(c) for c in model.tuned_cog),  # type: ignore[arg-type]
        target_mass=tun.target_mass, target_cog=tun.target_cog,
        n_interface=len(model.point_names), n_rigid=sum(lab == "rigid" for lab in labels.labels),
        first_torsion_hz=first("torsion"), first_vertical_bending_hz=first("vertical bending"),
        modes=rows, mass_breakdown=dict(model.mass_breakdown),
        gauges=tuple((g.name, g.element, g.distance) for g in model.gauges),
        n_cb_modes=flex.n_modes if flex is not None else 0)


def model_info_text(config_path: str | Path | None = None, element_length: float | None = None,
                    cb_modes: int | None = None, cache_dir: str | Path | None = None,
                    n_modes: int = 26) -> str:
    """The text ``coach-rig model info`` prints: build the body from ``config_path`` (default
    ``config/body.yaml``; ``element_length`` overrides the mesh size), optionally reduce it with
    ``cb_modes`` fixed-interface modes (cached in ``cache_dir``), and format :func:`model_info`."""
    overrides = {} if element_length is None else {"element_length": element_length}
    model = build_body(load_body_config(config_path, **overrides))
    flex = None
    if cb_modes is not None:
        flex = flex_body(model, CBOptions(n_modes=cb_modes), cache_dir=cache_dir)
    return model_info(model, flex, n_modes=n_modes).format()
