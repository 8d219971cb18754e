r"""Nastran bulk-data import: an FE body from the CAE engineer's own model, read with pyNastran.

The deck is read by pyNastran (a library only: the cards' fields); stiffness and mass are built
here with this project's elements, in the conventions of :mod:`coach_rig_ros.structure.beam`:
node ``n`` = the n-th GRID in ascending id order, global dof ``6 n + c``, components
``(u_x, u_y, u_z, θ_x, θ_y, θ_z)`` in the **basic** (global) frame, SI units.

**Supported cards** (anything else is refused, naming the card, its id and the file and line;
the import stops, no card is ever dropped silently): GRID and CORD1R/CORD2R (cylindrical and
spherical systems only as GRID ``CP``), CQUAD4/CTRIA3 + PSHELL + MAT1, CBAR/CBEAM/CROD/CONROD
with their properties, CBUSH, CELAS1/CELAS2, CONM2, CMASS1/CMASS2, RBE2/RBAR/RBE3,
SPC/SPC1/SPCADD and PARAM,WTMASS / PARAM,COUPMASS; how each is built: :mod:`.builder`. Cards
that carry no stiffness or mass are skipped and listed: :mod:`.deck`.

**Units.** ``units="m-kg-s"`` (N, Pa) or ``"mm-t-s"`` (N, MPa, t/mm³); every quantity is
converted to SI on reading (length ``L``, mass ``m``, force ``m L / s²``). Frequencies of a
deck in another consistent unit set are unaffected by the choice.

**Constraints.** Rigid elements and SPCs are linear constraints (their equations:
:mod:`.builder`), eliminated by the transformation ``u = T u_a``, ``K_a = Tᵀ K T``,
``M_a = Tᵀ M T`` (:mod:`.model`).

**Entry points.** :func:`import_bdf` → :class:`NastranModel`; :func:`natural_frequencies`;
:func:`interface_nodes`, :func:`gauge_operators` (:class:`StrainGauge`: element id, Z1/Z2,
direction); :func:`nastran_flex_body` (Craig-Bampton :class:`FlexBody`); the YAML route
:class:`NastranBodyConfig` / :func:`load_nastran_body`; :func:`export_body_bdf` writes the
procedural beam body as bulk data.

**Modules** (each name below is re-exported here):

* :mod:`.deck` — reading the deck with pyNastran, the card check (supported, skipped,
  refused) and the ``file:line`` of a card for error messages; :class:`NastranImportError`.
* :mod:`.builder` — the cards translated into stiffness, mass and constraint equations.
* :mod:`.mass` — Nastran's beam mass conventions; rigid-body mass properties.
* :mod:`.model` — :class:`NastranModel`, :func:`import_bdf` (assembly, constraint
  transformation, auto-SPC), :func:`natural_frequencies`.
* :mod:`.interface` — interface GRIDs and shell strain gauges.
* :mod:`.reduction` — :func:`nastran_flex_body`, the Craig-Bampton body.
* :mod:`.report` — :func:`import_report`, the ``coach-rig model import`` text.
* :mod:`.export` — :func:`export_body_bdf`.
* :mod:`.body` — the body YAML (:class:`NastranBodyConfig`, :func:`load_nastran_body`,
  :func:`write_nastran_body`).
"""

from __future__ import annotations

from coach_rig_ros.structure.nastran.body import (
    GaugeConfig,
    NastranBodyConfig,
    load_nastran_body,
    write_nastran_body,
)
from coach_rig_ros.structure.nastran.builder import LIBRARY_SHEAR_FACTORS, MID3_BLANK_SHEAR_FACTOR
from coach_rig_ros.structure.nastran.deck import (
    IGNORED_CARDS,
    SUPPORTED_CARDS,
    UNITS,
    NastranImportError,
)
from coach_rig_ros.structure.nastran.export import export_body_bdf
from coach_rig_ros.structure.nastran.interface import StrainGauge, gauge_operators, interface_nodes
from coach_rig_ros.structure.nastran.model import NastranModel, import_bdf, natural_frequencies
from coach_rig_ros.structure.nastran.reduction import nastran_flex_body
from coach_rig_ros.structure.nastran.report import import_report

__all__ = [
    "IGNORED_CARDS",
    "LIBRARY_SHEAR_FACTORS",
    "MID3_BLANK_SHEAR_FACTOR",
    "SUPPORTED_CARDS",
    "UNITS",
    "GaugeConfig",
    "NastranBodyConfig",
    "NastranImportError",
    "NastranModel",
    "StrainGauge",
    "export_body_bdf",
    "gauge_operators",
    "import_bdf",
    "import_report",
    "interface_nodes",
    "load_nastran_body",
    "nastran_flex_body",
    "natural_frequencies",
    "write_nastran_body",
]
