"""Body configuration (``config/body.yaml``): sections, geometry, mass items, tuning, gauges.

Member kinds (:data:`SECTION_NAMES`), primary regions (:data:`PRIMARY_REGIONS`, assigned by the
generator, :mod:`.frame`) and derived regions (:data:`DERIVED_REGIONS`, computed from element
positions, :mod:`.model`); :class:`BodyConfig` and :func:`load_body_config`.
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass, field
from itertools import pairwise
from pathlib import Path
from typing import Any, ClassVar

from coach_rig_ros import config as cfgmod
from coach_rig_ros.channels import config_dir
from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.structure.sections import Material, RectTube

DEFAULT_CONFIG_PATH = config_dir() / "body.yaml"

SECTION_NAMES = (
    "chassis_rail", "chassis_cross", "chassis_post", "chassis_diagonal", "spring_tower",
    "engine_cradle", "floor_cross", "floor_stringer", "floor_side_rail", "pillar", "lower_rail",
    "belt_rail", "window_rail", "cant_rail", "side_diagonal", "roof_bow", "roof_rail",
    "frame_member", "door_post", "door_header", "door_sill", "bracket", "floor_diagonal",
    "roof_diagonal",
)
PRIMARY_REGIONS = (
    "front_module", "luggage_truss", "rear_module", "engine_bay", "floor", "side_wall_left",
    "side_wall_right", "right_door_portals", "roof", "front_frame", "rear_frame", "brackets",
)
DERIVED_REGIONS = ("underframe", "side_walls", "front_overhang", "rear_overhang",
                   "between_axles")
REGIONS = PRIMARY_REGIONS + DERIVED_REGIONS
_UNDERFRAME = ("front_module", "luggage_truss", "rear_module", "engine_bay")


class BodyModelError(CoachRigError):
    """Invalid body configuration or a body model that cannot be built as configured."""


@dataclass(frozen=True)
class TubeSpec(ConfigModel):
    """Rectangular tube ``b`` (local y) x ``h`` (local z) x wall ``t`` [m]."""

    b: float
    h: float
    t: float

    def validate(self) -> None:
        RectTube(self.b, self.h, self.t)

    def tube(self) -> RectTube:
        return RectTube(self.b, self.h, self.t)


@dataclass(frozen=True)
class GeometryConfig(ConfigModel):
    """Body dimensions [m] (defaults per the project's agreed coach geometry)."""

    x_front: float = -2.75
    x_rear: float = 9.35
    half_width: float = 1.275
    z_chassis: float = 0.55
    z_floor: float = 1.25
    z_lower_rail: float = 1.6
    z_belt: float = 2.2
    z_window: float = 3.1
    z_cant: float = 3.35
    z_roof: float = 3.6
    frame_rail_y: float = 0.5
    station_pitch: float = 0.8
    roof_bow_segments: int = 6
    front_axle_x: float = 0.0
    rear_axle_x: float = 6.1
    front_wheel_arch: tuple[float, float] = (-0.65, 0.65)
    rear_wheel_arch: tuple[float, float] = (5.45, 6.75)
    engine_bay_start: float = 7.0
    front_door: tuple[float, float] = (-2.5, -1.5)
    middle_door: tuple[float, float] = (5.0, 6.0)
    door_top_z: float = 3.1
    spring_tower_y: float = 0.85
    spring_tower_z: float = 1.0
    engine_cradle_y: float = 0.45
    engine_cradle_z: float = 0.8
    side_wall_diagonals: bool = True

    def validate(self) -> None:
        z = (self.z_chassis, self.z_floor, self.z_lower_rail, self.z_belt, self.z_window,
             self.z_cant, self.z_roof)
        if any(b <= a for a, b in pairwise(z)):
            raise ValueError("levels must increase: z_chassis < z_floor < z_lower_rail < z_belt "
                             f"< z_window < z_cant < z_roof, got {z}")
        if not self.x_front < self.front_wheel_arch[0] < self.front_wheel_arch[1] \
                < self.rear_wheel_arch[0] < self.rear_wheel_arch[1] < self.engine_bay_start \
                < self.x_rear:
            raise ValueError("need x_front < front_wheel_arch < rear_wheel_arch < "
                             "engine_bay_start < x_rear")
        for name in ("front_door", "middle_door"):
            a, b = getattr(self, name)
            if not self.x_front < a < b < self.x_rear:
                raise ValueError(f"{name} {a, b} must lie inside the body length")
        if not self.z_floor < self.door_top_z <= self.z_window:
            raise ValueError("door_top_z must lie in (z_floor, z_window]")
        if not 0 < self.frame_rail_y < self.half_width:
            raise ValueError("frame_rail_y must lie in (0, half_width)")
        if not self.station_pitch > 0.05:
            raise ValueError("station_pitch must be > 0.05 m")
        if self.roof_bow_segments < 2 or self.roof_bow_segments % 2:
            raise ValueError("roof_bow_segments must be an even number >= 2")


@dataclass(frozen=True)
class NonStructuralItem(ConfigModel):
    """Non-structural mass [kg] spread over the elements of ``regions`` by element length.

    ``kinds`` (section names) further restricts the members, ``x_range`` [m] the element
    midpoints. ``tunable`` items are rescaled by the mass tuning. ``payload`` items
    (passengers, luggage) are never tuned and not part of the tuning target: the tuned body is
    the body without payload, so changing the payload changes the total mass and CoG.
    """

    regions: tuple[str, ...]
    total_kg: float
    kinds: tuple[str, ...] = ()
    x_range: tuple[float, float] | None = None
    tunable: bool = True
    payload: bool = False
    description: str = ""

    def validate(self) -> None:
        if self.payload and self.tunable:
            raise ValueError("payload items cannot be tunable (set tunable: false)")
        bad = [r for r in self.regions if r not in REGIONS]
        if bad or not self.regions:
            raise ValueError(f"unknown region {bad[0] if bad else '(none)'}; "
                             f"regions: {', '.join(REGIONS)}")
        badk = [k for k in self.kinds if k not in SECTION_NAMES]
        if badk:
            raise ValueError(f"unknown member kind {badk[0]}; kinds: {', '.join(SECTION_NAMES)}")
        if not self.total_kg >= 0:
            raise ValueError(f"total_kg must be >= 0, got {self.total_kg}")


@dataclass(frozen=True)
class LumpedItem(ConfigModel):
    """Rigid lumped mass [kg] at ``xyz`` [m], principal inertia ``inertia`` [kg m²] about its own
    centre (axes parallel to vehicle axes), shared by the ``spread_nodes`` nearest frame joints
    (key points, never mid-member mesh nodes) of ``regions`` (all regions if empty).
    ``payload`` masses are excluded from the tuning target (see :class:`NonStructuralItem`)."""

    xyz: tuple[float, float, float]
    mass: float
    inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)
    spread_nodes: int = 4
    regions: tuple[str, ...] = ()
    payload: bool = False
    description: str = ""

    def validate(self) -> None:
        if not self.mass > 0:
            raise ValueError(f"mass must be > 0, got {self.mass}")
        if self.spread_nodes < 1:
            raise ValueError("spread_nodes must be >= 1")
        bad = [r for r in self.regions if r not in REGIONS]
        if bad:
            raise ValueError(f"unknown region {bad[0]}; regions: {', '.join(REGIONS)}")


@dataclass(frozen=True)
class TuningConfig:
    """Mass tuning targets: mass [kg] and CoG [m] (vehicle axes) of the sprung body *without*
    payload items (structure, equipment, interior)."""

    enabled: bool = True
    target_mass: float = 8700.0
    target_cog: tuple[float, float, float] = (3.25, 0.0, 1.7)
    scale_bounds: tuple[float, float] = (0.2, 5.0)


@dataclass(frozen=True)
class GaugeConfig(ConfigModel):
    """Strain gauge: nominal position [m], member kind it is glued on and (optional) outward
    face normal in vehicle axes (default: ``(0, sign(y), 0)``, the outer side-wall face)."""

    xyz: tuple[float, float, float]
    member: str
    face_normal: tuple[float, float, float] | None = None
    regions: tuple[str, ...] = ()

    def validate(self) -> None:
        if self.member not in SECTION_NAMES:
            raise ValueError(f"unknown member kind {self.member}; "
                             f"kinds: {', '.join(SECTION_NAMES)}")
        bad = [r for r in self.regions if r not in REGIONS]
        if bad:
            raise ValueError(f"unknown region {bad[0]}; regions: {', '.join(REGIONS)}")


@dataclass(frozen=True)
class BodyConfig(ConfigModel):
    """Whole body-in-white configuration (``config/body.yaml``)."""

    sections: dict[str, TubeSpec]
    attachments: dict[str, tuple[float, float, float]]
    nonstructural: dict[str, NonStructuralItem]
    lumped: dict[str, LumpedItem]
    geometry: GeometryConfig = field(default_factory=GeometryConfig)
    material: Material = field(default_factory=Material)
    tuning: TuningConfig = field(default_factory=TuningConfig)
    gauges: dict[str, GaugeConfig] = field(default_factory=dict)
    element_length: float = 1.0
    shear_deformation: bool = True
    bracket_nodes: int = 3
    stiffness_scale: dict[str, float] = field(default_factory=dict)

    invalid: ClassVar[type[Exception]] = BodyModelError
    invalid_prefix: ClassVar[str] = "body config: "

    def validate(self) -> None:
        missing = [s for s in SECTION_NAMES if s not in self.sections]
        if missing:
            raise ValueError(f"sections: missing section {missing[0]}")
        extra = [s for s in self.sections if s not in SECTION_NAMES]
        if extra:
            raise ValueError(f"sections: unknown section {extra[0]}; "
                             f"sections: {', '.join(SECTION_NAMES)}")
        if not self.element_length > 0.005:
            raise ValueError(f"element_length must be > 0.005 m, got {self.element_length}")
        if self.bracket_nodes < 1:
            raise ValueError("bracket_nodes must be >= 1")
        for r, f in self.stiffness_scale.items():
            if r not in REGIONS:
                raise ValueError(f"stiffness_scale: unknown region {r}; "
                                 f"regions: {', '.join(REGIONS)}")
            if not f > 0:
                raise ValueError(f"stiffness_scale.{r} must be > 0, got {f}")

    def with_changes(self, **changes: Any) -> BodyConfig:
        """Copy with top-level fields replaced (e.g. ``element_length=0.2``)."""
        return dataclasses.replace(self, **changes)  # checked when made (BodyModelError)

    def digest(self) -> str:
        """SHA-256 of the canonical config (part of the Craig-Bampton cache key)."""
        return hashlib.sha256(repr(dataclasses.asdict(self)).encode()).hexdigest()


def load_body_config(path: str | Path | None = None, **overrides: Any) -> BodyConfig:
    """Load and validate ``config/body.yaml`` (or ``path``); top-level ``overrides`` replace
    fields (``element_length=0.25``). Errors name the file and key (:class:`ConfigError`)."""
    p = DEFAULT_CONFIG_PATH if path is None else Path(path)
    cfg = cfgmod.load(BodyConfig, p)
    return cfg.with_changes(**overrides) if overrides else cfg
