"""Procedural body-in-white beam model of the coach, from ``config/body.yaml``.

Vehicle axes: x rearwards, y rightwards, z upwards; origin on the ground below the front-axle
centre (the project's agreed coach geometry). The body is a space frame of thin-walled
rectangular steel tubes (:mod:`coach_rig_ros.structure.sections`) discretised with 3-D
Timoshenko beam elements (:mod:`coach_rig_ros.structure.beam`).

Topology (all dimensions from :class:`GeometryConfig`):

* **Stations** ``x_i``: a uniform pitch (``station_pitch``) between front and rear end, plus
  forced stations at door edges, wheel-arch edges and module boundaries. Pillars, roof bows,
  floor cross members and underframe frames sit at stations; longitudinal members run station to
  station so every crossing is a shared node.
* **Underframe** (``z_chassis`` … ``z_floor``): chassis rails at ``y = ±frame_rail_y`` top and
  bottom, outer luggage-bay rails at ``y = ±half_width`` (not over the wheel arches), bottom
  cross members, posts and alternating diagonals in the rail planes. Region by x: front axle
  module (``front_module``), middle luggage truss (``luggage_truss``), rear module with the drive
  axle (``rear_module``) and the engine bay (``engine_bay``). The axle modules carry spring /
  damper towers (longitudinals at ``y = ±spring_tower_y``) and the engine bay an engine cradle.
* **Floor** (``floor``): cross members at every station, stringers and the side sills.
* **Side walls** (``side_wall_left`` / ``side_wall_right``): pillars at every station, lower,
  belt, window and cant rails, diagonals below the lower rail. **Door portals** on the right
  side (``right_door_portals``): no side-wall member inside the opening (x range, floor to
  ``door_top_z``); portal posts, header and sill with their own (stiffer) sections.
* **Roof** (``roof``): circular-arc bows (polyline of ``roof_bow_segments``) from cant rail to
  crown at every station and longitudinal roof rails at the bow vertices.
* **Front / rear frames** (``front_frame`` / ``rear_frame``): cross members and mullions in the
  end planes.
* **Shear panels**: single diagonals in every floor bay and roof bay stand for the in-plane
  shear stiffness of the bonded floor boards and roof skin (``floor_diagonal``,
  ``roof_diagonal``).
* **Attachment points** (suspension, anti-roll bar, steering, powertrain mounts): one node each,
  connected by steel bracket beams (``brackets``, with their mass: without it the interface
  rotations would be massless and the orthonormalised boundary modes would reach ~60 kHz instead
  of ~5 kHz) to the ``bracket_nodes`` nearest underframe nodes (merged with a node closer than
  1 mm).

Derived region tags: ``underframe``, ``side_walls``, ``front_overhang`` (element midpoint ahead
of the front wheel arch), ``rear_overhang`` (behind the rear wheel arch), ``between_axles``.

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
import hashlib
import math
from dataclasses import dataclass, field
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from coach_rig_ros import config as cfgmod
from coach_rig_ros.channels import config_dir
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.structure.beam import BeamSet, assemble_beams, point_mass_matrix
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


# ----------------------------------------------------------------------------------- config


@dataclass(frozen=True)
class TubeSpec:
    """Rectangular tube ``b`` (local y) x ``h`` (local z) x wall ``t`` [m]."""

    b: float
    h: float
    t: float

    def validate(self) -> None:
        RectTube(self.b, self.h, self.t)

    def tube(self) -> RectTube:
        return RectTube(self.b, self.h, self.t)


@dataclass(frozen=True)
class GeometryConfig:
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
class NonStructuralItem:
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
class LumpedItem:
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
class GaugeConfig:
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
class BodyConfig:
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
        new = dataclasses.replace(self, **changes)
        try:
            new.validate()
        except ValueError as exc:
            raise BodyModelError(f"body config: {exc}") from None
        return new

    def digest(self) -> str:
        """SHA-256 of the canonical config (part of the Craig-Bampton cache key)."""
        return hashlib.sha256(repr(dataclasses.asdict(self)).encode()).hexdigest()


def load_body_config(path: str | Path | None = None, **overrides: Any) -> BodyConfig:
    """Load and validate ``config/body.yaml`` (or ``path``); top-level ``overrides`` replace
    fields (``element_length=0.25``). Errors name the file and key (:class:`ConfigError`)."""
    p = DEFAULT_CONFIG_PATH if path is None else Path(path)
    cfg = cfgmod.load(BodyConfig, p)
    return cfg.with_changes(**overrides) if overrides else cfg


# ----------------------------------------------------------------------------------- model


@dataclass(frozen=True)
class GaugeSpec:
    """A strain gauge resolved on the mesh: element, position ξ ∈ [0, 1] along it, local fibre
    ``(y_f, z_f)`` [m] and the distance [m] from the nominal position to the element axis."""

    name: str
    element: int
    xi: float
    fibre_yz: tuple[float, float]
    distance: float


@dataclass(frozen=True)
class BodyModel:
    """Assembled body-in-white FE model.

    Attributes:
        config: the (validated) configuration it was built from.
        xyz: (n_nodes, 3) node positions [m].
        beams: element properties (E and G already carry the region stiffness scales).
        kinds: (n_e,) member kind (index into :data:`SECTION_NAMES`).
        region: (n_e,) primary region (index into :data:`PRIMARY_REGIONS`).
        K, M: (6 n_nodes)² stiffness [N/m …] and mass [kg …] matrices (CSR).
        point_names, point_nodes: attachment points and their nodes.
        gauges: resolved strain gauges.
        nsm_scales: tuning scale per non-structural item.
        mass, cog, inertia: rigid-body mass [kg], CoG [m] and inertia about the CoG [kg m²]
            of the whole body including payload.
        mass_breakdown: mass [kg] per item (after tuning).
        tuned_mass, tuned_cog: mass [kg] and CoG [m] without the payload items (what the
            tuning targets).
    """

    config: BodyConfig
    xyz: np.ndarray
    beams: BeamSet
    kinds: np.ndarray
    region: np.ndarray
    K: sp.csr_matrix
    M: sp.csr_matrix
    point_names: tuple[str, ...]
    point_nodes: np.ndarray
    gauges: tuple[GaugeSpec, ...]
    nsm_scales: dict[str, float]
    mass: float
    cog: np.ndarray
    inertia: np.ndarray
    mass_breakdown: dict[str, float]
    tuned_mass: float
    tuned_cog: np.ndarray

    @property
    def n_nodes(self) -> int:
        return int(self.xyz.shape[0])

    @property
    def n_dof(self) -> int:
        return 6 * self.n_nodes

    @property
    def n_elements(self) -> int:
        return self.beams.n_elements

    def region_mask(self, name: str) -> np.ndarray:
        """Boolean (n_e,) mask of the elements of a primary or derived region."""
        return _region_mask(name, self.region, self.xyz, self.beams.conn, self.config.geometry)

    def node_mask(self, regions: tuple[str, ...] | list[str]) -> np.ndarray:
        """Boolean (n_nodes,) mask of nodes touched by elements of ``regions``."""
        mask = np.zeros(self.n_nodes, bool)
        for r in regions:
            mask[self.beams.conn[self.region_mask(r)].ravel()] = True
        return mask

    def nearest_node(self, xyz: Any,
                     regions: tuple[str, ...] | list[str] = ()) -> tuple[int, float]:
        """Node nearest to ``xyz`` [m] (restricted to nodes of ``regions`` if given) and its
        distance [m]; used to snap accelerometer positions onto the structure."""
        p = np.asarray(xyz, dtype=float).reshape(3)
        cand = np.flatnonzero(self.node_mask(regions)) if regions else np.arange(self.n_nodes)
        if cand.size == 0:
            raise BodyModelError(f"no nodes in regions {list(regions)}")
        d = np.linalg.norm(self.xyz[cand] - p, axis=1)
        k = int(np.argmin(d))
        return int(cand[k]), float(d[k])

    def point_node(self, name: str) -> int:
        try:
            return int(self.point_nodes[self.point_names.index(name)])
        except ValueError:
            raise BodyModelError(f"body has no attachment point {name!r}") from None


def _region_mask(name: str, region: np.ndarray, xyz: np.ndarray, conn: np.ndarray,
                 g: GeometryConfig) -> np.ndarray:
    if name in PRIMARY_REGIONS:
        return region == PRIMARY_REGIONS.index(name)
    xm = 0.5 * (xyz[conn[:, 0], 0] + xyz[conn[:, 1], 0])
    if name == "underframe":
        return np.isin(region, [PRIMARY_REGIONS.index(r) for r in _UNDERFRAME])
    if name == "side_walls":
        return np.isin(region, [PRIMARY_REGIONS.index(r) for r in
                                ("side_wall_left", "side_wall_right", "right_door_portals")])
    if name == "front_overhang":
        return (xm < g.front_wheel_arch[0]) & (region != PRIMARY_REGIONS.index("brackets"))
    if name == "rear_overhang":
        return (xm > g.rear_wheel_arch[1]) & (region != PRIMARY_REGIONS.index("brackets"))
    if name == "between_axles":
        return (xm > g.front_axle_x) & (xm < g.rear_axle_x) & (
            region != PRIMARY_REGIONS.index("brackets"))
    raise BodyModelError(f"unknown region {name!r}; regions: {', '.join(REGIONS)}")


# ------------------------------------------------------------------------------ generator


class _Frame:
    """Key points (merged within 0.1 mm) and straight members between them."""

    def __init__(self) -> None:
        self.pts: list[tuple[float, float, float]] = []
        self.index: dict[tuple[int, int, int], int] = {}
        self.members: list[tuple[int, int, int, int, tuple[float, float, float]]] = []

    def point(self, x: float, y: float, z: float) -> int:
        key = (round(x * 1e4), round(y * 1e4), round(z * 1e4))
        i = self.index.get(key)
        if i is None:
            i = len(self.pts)
            self.pts.append((x, y, z))
            self.index[key] = i
        return i

    def member(self, p: tuple[float, float, float], q: tuple[float, float, float], kind: str,
               region: str, orient: tuple[float, float, float] | None = None) -> None:
        a, b = self.point(*p), self.point(*q)
        if a == b:
            return
        d = np.subtract(q, p)
        if orient is None:
            orient = (0.0, 0.0, 1.0) if abs(d[2]) < 0.9 * np.linalg.norm(d) else (1.0, 0.0, 0.0)
        self.members.append((a, b, SECTION_NAMES.index(kind), PRIMARY_REGIONS.index(region),
                             orient))

    def polyline(self, pts: list[tuple[float, float, float]], kind: str, region: str,
                 orient: tuple[float, float, float] | None = None) -> None:
        for p, q in pairwise(pts):
            self.member(p, q, kind, region, orient)


def _stations(g: GeometryConfig) -> np.ndarray:
    forced = [g.x_front, g.x_rear, *g.front_wheel_arch, *g.rear_wheel_arch, g.engine_bay_start,
              *g.front_door, *g.middle_door, g.front_axle_x, g.rear_axle_x]
    forced = sorted({round(x, 6) for x in forced})
    xs = list(forced)
    for a, b in pairwise(forced):
        n = max(1, math.ceil((b - a) / g.station_pitch - 1e-9))
        xs.extend(np.linspace(a, b, n + 1)[1:-1].tolist())
    return np.unique(np.round(np.array(xs), 6))


def _in(x: float, rng: tuple[float, float], tol: float = 1e-6) -> bool:
    return rng[0] - tol <= x <= rng[1] + tol


def _inside(x: float, rng: tuple[float, float], tol: float = 1e-6) -> bool:
    return rng[0] + tol < x < rng[1] - tol


def _underframe_region(xm: float, g: GeometryConfig) -> str:
    if xm < g.front_wheel_arch[1]:
        return "front_module"
    if xm < g.rear_wheel_arch[0]:
        return "luggage_truss"
    if xm < g.engine_bay_start:
        return "rear_module"
    return "engine_bay"


def _roof_profile(g: GeometryConfig) -> list[tuple[float, float]]:
    """(y, z) vertices of a circular roof bow from (-W, z_cant) over (0, z_roof) to (W, z_cant)."""
    w, dz = g.half_width, g.z_roof - g.z_cant
    r = (w**2 + dz**2) / (2 * dz)
    zc = g.z_roof - r
    a = math.asin(w / r)
    return [(r * math.sin(t), zc + r * math.cos(t))
            for t in np.linspace(-a, a, g.roof_bow_segments + 1)]


def _build_frame(g: GeometryConfig) -> _Frame:
    f = _Frame()
    xs = _stations(g)
    W, yr = g.half_width, g.frame_rail_y
    zc, zf = g.z_chassis, g.z_floor
    arches = (g.front_wheel_arch, g.rear_wheel_arch)
    doors_right = (g.front_door, g.middle_door)

    def in_arch(x: float) -> bool:
        return any(_inside(x, a) for a in arches)

    def bay_in_arch(x0: float, x1: float) -> bool:
        return any(_in(x0, a) and _in(x1, a) for a in arches)

    def in_door(x: float) -> bool:
        return any(_inside(x, d) for d in doors_right)

    def bay_in_door(x0: float, x1: float) -> bool:
        return any(_in(x0, d) and _in(x1, d) for d in doors_right)

    floor_y = (-W, -yr, 0.0, yr, W)
    # --- underframe and floor -----------------------------------------------------------
    for i, x in enumerate(xs):
        reg = _underframe_region(x + 1e-6 if i == 0 else x - 1e-6, g)
        f.polyline([(x, y, zf) for y in floor_y], "floor_cross", "floor")
        outer = not in_arch(x)
        ys_bottom = (-W, -yr, yr, W) if outer else (-yr, yr)
        f.polyline([(x, y, zc) for y in ys_bottom], "chassis_cross", reg)
        for y in ys_bottom:
            f.member((x, y, zc), (x, y, zf), "chassis_post", reg)
    for i, (x0, x1) in enumerate(pairwise(xs)):
        reg = _underframe_region(0.5 * (x0 + x1), g)
        for y in (-yr, yr):
            f.member((x0, y, zc), (x1, y, zc), "chassis_rail", reg)
            f.member((x0, y, zf), (x1, y, zf), "chassis_rail", reg)
        f.member((x0, 0.0, zf), (x1, 0.0, zf), "floor_stringer", "floor")
        for y in (-W, W):
            door = y > 0 and bay_in_door(x0, x1)
            f.member((x0, y, zf), (x1, y, zf), "door_sill" if door else "floor_side_rail",
                     "right_door_portals" if door else "floor")
        for j, (ya, yb) in enumerate(pairwise(floor_y)):
            a, b = ((x0, ya, zf), (x1, yb, zf)) if (i + j) % 2 else ((x0, yb, zf), (x1, ya, zf))
            f.member(a, b, "floor_diagonal", "floor")
        ys_diag = [-yr, yr]
        if not bay_in_arch(x0, x1):
            for y in (-W, W):
                f.member((x0, y, zc), (x1, y, zc), "chassis_rail", reg)
            ys_diag += [-W, W]
        for y in ys_diag:
            if i % 2:
                f.member((x0, y, zc), (x1, y, zf), "chassis_diagonal", reg, (0.0, 1.0, 0.0))
            else:
                f.member((x0, y, zf), (x1, y, zc), "chassis_diagonal", reg, (0.0, 1.0, 0.0))
    # --- axle modules: spring/damper towers ---------------------------------------------
    ys, zs = g.spring_tower_y, g.spring_tower_z
    for arch in arches:
        sx = [x for x in xs if _in(x, arch)]
        reg = _underframe_region(0.5 * (arch[0] + arch[1]), g)
        for s in (-1.0, 1.0):
            f.polyline([(x, s * ys, zs) for x in sx], "spring_tower", reg)
            for x in sx:
                f.member((x, s * yr, zs), (x, s * ys, zs), "spring_tower", reg)
                f.member((x, s * ys, zs), (x, s * W, zf), "spring_tower", reg)
                f.member((x, s * yr, zc), (x, s * ys, zs), "spring_tower", reg)
    # --- engine cradle --------------------------------------------------------------------
    yc, zcr = g.engine_cradle_y, g.engine_cradle_z
    ex = [x for x in xs if x >= g.engine_bay_start - 1e-6]
    for s in (-1.0, 1.0):
        f.polyline([(x, s * yc, zcr) for x in ex], "engine_cradle", "engine_bay")
        for x in ex:
            f.member((x, s * yc, zcr), (x, s * yr, zc), "engine_cradle", "engine_bay")
            f.member((x, s * yc, zcr), (x, s * yr, zf), "engine_cradle", "engine_bay")
    # --- side walls -------------------------------------------------------------------------
    rails = (("lower_rail", g.z_lower_rail), ("belt_rail", g.z_belt),
             ("window_rail", g.z_window), ("cant_rail", g.z_cant))
    wall_z = [zf] + [z for _, z in rails]
    door_edges = {round(x, 6) for d in doors_right for x in d}
    for s in (-1.0, 1.0):
        side = "side_wall_right" if s > 0 else "side_wall_left"
        y = s * W
        for i, (x0, x1) in enumerate(pairwise(xs)):
            door = s > 0 and bay_in_door(x0, x1)
            for kind, z in rails:
                if door and z < g.door_top_z - 1e-6:
                    continue
                if door and abs(z - g.door_top_z) < 1e-6:
                    f.member((x0, y, z), (x1, y, z), "door_header", "right_door_portals",
                             (0.0, 1.0, 0.0))
                else:
                    f.member((x0, y, z), (x1, y, z), kind, side, (0.0, 1.0, 0.0))
            if door and g.door_top_z < g.z_window - 1e-6:
                f.member((x0, y, g.door_top_z), (x1, y, g.door_top_z), "door_header",
                         "right_door_portals", (0.0, 1.0, 0.0))
            if g.side_wall_diagonals and not door:
                a, b = ((x0, y, zf), (x1, y, g.z_lower_rail)) if i % 2 else \
                    ((x0, y, g.z_lower_rail), (x1, y, zf))
                f.member(a, b, "side_diagonal", side, (0.0, 1.0, 0.0))
        for x in xs:
            if s > 0 and in_door(x):
                continue
            post = s > 0 and round(x, 6) in door_edges
            zs_p = sorted(set(wall_z + ([g.door_top_z] if post else [])))
            for z0, z1 in pairwise(zs_p):
                if post and z1 <= g.door_top_z + 1e-6:
                    f.member((x, y, z0), (x, y, z1), "door_post", "right_door_portals",
                             (0.0, 1.0, 0.0))
                else:
                    f.member((x, y, z0), (x, y, z1), "pillar", side, (0.0, 1.0, 0.0))
    # --- roof -------------------------------------------------------------------------------
    prof = _roof_profile(g)
    for x in xs:
        f.polyline([(x, y, z) for y, z in prof], "roof_bow", "roof", (1.0, 0.0, 0.0))
    for y, z in prof[1:-1]:
        f.polyline([(x, y, z) for x in xs], "roof_rail", "roof")
    for i, (x0, x1) in enumerate(pairwise(xs)):
        for j, ((ya, za), (yb, zb)) in enumerate(pairwise(prof)):
            a, b = ((x0, ya, za), (x1, yb, zb)) if (i + j) % 2 else ((x0, yb, zb), (x1, ya, za))
            f.member(a, b, "roof_diagonal", "roof")
    # --- front and rear frames ----------------------------------------------------------------
    for x, reg, levels in ((g.x_front, "front_frame", (g.z_lower_rail, g.z_belt)),
                           (g.x_rear, "rear_frame", (g.z_lower_rail, g.z_belt, g.z_window))):
        for z in levels:
            f.polyline([(x, y, z) for y in floor_y], "frame_member", reg, (1.0, 0.0, 0.0))
        for y in (-yr, 0.0, yr):
            zz = [zf, *levels]
            f.polyline([(x, y, z) for z in zz], "frame_member", reg, (1.0, 0.0, 0.0))
    return f


def _split_members(pts: np.ndarray, members: list[Any]) -> list[Any]:
    """Split members at key points lying on them (T-junctions), tolerance 0.1 mm."""
    out: list[Any] = []
    tree = cKDTree(pts)
    for a, b, kind, reg, orient in members:
        p, q = pts[a], pts[b]
        L = float(np.linalg.norm(q - p))
        cand = tree.query_ball_point(0.5 * (p + q), 0.5 * L + 1e-4)
        inner = []
        d = (q - p) / L
        for c in cand:
            if c in (a, b):
                continue
            r = pts[c] - p
            s = float(r @ d)
            if 1e-4 < s < L - 1e-4 and np.linalg.norm(r - s * d) < 1e-4:
                inner.append((s, c))
        chain = [a] + [c for _, c in sorted(inner)] + [b]
        out.extend((u, v, kind, reg, orient) for u, v in pairwise(chain))
    return out


def _mesh(pts: np.ndarray, members: list[Any], h: float) -> tuple[np.ndarray, ...]:
    """Subdivide every member into ``ceil(L / h)`` elements; returns xyz, conn, kind, region,
    orient arrays."""
    xyz = [pts]
    n_nodes = pts.shape[0]
    conn: list[tuple[int, int]] = []
    kinds: list[Any] = []
    regs: list[Any] = []
    ors: list[Any] = []
    for a, b, kind, reg, orient in members:
        p, q = pts[a], pts[b]
        n = max(1, math.ceil(float(np.linalg.norm(q - p)) / h - 1e-9))
        if n > 1:
            t = np.linspace(0.0, 1.0, n + 1)[1:-1, None]
            xyz.append(p + t * (q - p))
            chain = [a, *range(n_nodes, n_nodes + n - 1), b]
            n_nodes += n - 1
        else:
            chain = [a, b]
        conn.extend(pairwise(chain))
        kinds.extend([kind] * n)
        regs.extend([reg] * n)
        ors.extend([orient] * n)
    return (np.vstack(xyz), np.asarray(conn, dtype=np.int64), np.asarray(kinds),
            np.asarray(regs), np.asarray(ors, dtype=float))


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
    """Generate, mesh, mass-tune and assemble the body-in-white (see module docstring)."""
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
