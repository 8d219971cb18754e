"""Frame generator: key points and members of the space frame, T-junction splitting, meshing.

Vehicle axes: x rearwards, y rightwards, z upwards; origin on the ground below the front-axle
centre.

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
"""

from __future__ import annotations

import math
from itertools import pairwise
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from coach_rig_ros.structure.bodyinwhite.config import (
    PRIMARY_REGIONS,
    SECTION_NAMES,
    GeometryConfig,
)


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
