"""Procedural body-in-white beam model of the coach, from ``config/body.yaml``.

Vehicle axes: x rearwards, y rightwards, z upwards; origin on the ground below the front-axle
centre (the project's agreed coach geometry). The body is a space frame of thin-walled
rectangular steel tubes (:mod:`coach_rig_ros.structure.sections`) discretised with 3-D
Timoshenko beam elements (:mod:`coach_rig_ros.structure.beam`).

**Overview.** :func:`load_body_config` reads and validates the configuration
(:class:`BodyConfig`); :func:`build_body` generates the frame (stations, underframe, floor, side
walls with the right-side door portals, roof, end frames, shear-panel diagonals), meshes it,
attaches the attachment points with bracket beams, distributes and tunes the mass (the
non-structural items rescaled so mass and CoG of the body without payload hit the targets) and
assembles the :class:`BodyModel` (``K``, ``M``, regions, attachment points, resolved strain
gauges). Joint stiffness model extension: ``stiffness_scale: {region: factor}`` multiplies E
and G of a region's elements (mass unchanged); :func:`scale_region_stiffness` does the same on a
built model.

**Modules** (each public name below is re-exported here):

* :mod:`.config` — member kinds and regions (:data:`SECTION_NAMES`, :data:`PRIMARY_REGIONS`,
  :data:`DERIVED_REGIONS`, :data:`REGIONS`), the configuration dataclasses,
  :func:`load_body_config`, :class:`BodyModelError`.
* :mod:`.model` — :class:`BodyModel`, :class:`GaugeSpec`, the region masks (derived region tags).
* :mod:`.frame` — the frame generator (topology) and the mesh.
* :mod:`.build` — :func:`build_body` (attachment brackets, mass items, mass tuning, gauges) and
  :func:`scale_region_stiffness`.
"""

from __future__ import annotations

from coach_rig_ros.structure.bodyinwhite.build import build_body, scale_region_stiffness
from coach_rig_ros.structure.bodyinwhite.config import (
    DEFAULT_CONFIG_PATH,
    DERIVED_REGIONS,
    PRIMARY_REGIONS,
    REGIONS,
    SECTION_NAMES,
    BodyConfig,
    BodyModelError,
    GaugeConfig,
    GeometryConfig,
    LumpedItem,
    NonStructuralItem,
    TubeSpec,
    TuningConfig,
    load_body_config,
)
from coach_rig_ros.structure.bodyinwhite.model import BodyModel, GaugeSpec

__all__ = [
    "DEFAULT_CONFIG_PATH",
    "DERIVED_REGIONS",
    "PRIMARY_REGIONS",
    "REGIONS",
    "SECTION_NAMES",
    "BodyConfig",
    "BodyModel",
    "BodyModelError",
    "GaugeConfig",
    "GaugeSpec",
    "GeometryConfig",
    "LumpedItem",
    "NonStructuralItem",
    "TubeSpec",
    "TuningConfig",
    "build_body",
    "load_body_config",
    "scale_region_stiffness",
]
