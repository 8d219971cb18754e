r"""Assembly of the flexible body with the multibody parts; static equilibrium; linearisation.

State vector (all SI): :math:`z = [q;\ z_1; \dots; z_P]` with the FlexBody generalised
coordinates :math:`q` (n_q, orthonormalised Craig-Bampton modes, rigid-body modes first) followed
by six dof per rigid part (CoG translation ux, uy, uz [m], small rotation rx, ry, rz [rad]).
Small-motion formulation throughout: the body deforms and moves as :math:`u_p = \Phi_p q`
about its undeformed design geometry, parts as :math:`u = u_c + \theta \times (p - c)`, element
axes keep their design directions (see :mod:`~coach_rig_ros.vehicle.topology`).

Equations of motion (``B`` stacks the element rows, :math:`s = B z`; ``F`` are the row forces of
:mod:`~coach_rig_ros.vehicle.force_elements`)::

    M z̈ + D_C ż + D_K z + Bᵀ F(B z - d(t), B ż - ḋ(t)) = f_g + f_ext(t)

with the *diagonal* matrices ``M = diag(1…1, m, m, m, Ixx, Iyy, Izz, …)``,
``D_C = diag(2 ζ_i ω_i, 0…)``, ``D_K = diag(ω_i², 0…)``, gravity
``f_g = [Gᵀ (0, 0, -g); (0, 0, -m g, 0, 0, 0); …]``, ``d`` the prescribed spindle motion seen by
the actuator-rod rows and ``f_ext`` external forces (the road/tyre hook: forces at the wheel
centres, ``f_ext = Σ_w T_wᵀ f_w`` with the wheel-centre translation operator ``T_w``). Every
force element between two points contributes through the body's ``point_modes`` on the body
side and through the rigid-part kinematics on the other.

Static equilibrium (:func:`static_equilibrium`): spindles held at their design position
(``d = 0``), the nonlinear problem ``D_K z + Bᵀ F(B z) = f_g`` is solved by Newton together
with the air-spring levelling: one unknown static gauge pressure per levelling circuit and the
constraint "mean stroke of the circuit's bags = 0" (the levelling valves restore design ride
height). The longitudinal/lateral rods beyond a statically determinate set are zeroed, as a rig
zeroes its horizontal actuators on the vehicle at rest. Axle loads are the rod reactions; they
follow from statics, i.e. from the masses and CoGs of body and parts, and are checked against
the configured targets (:func:`required_body_mass_properties` gives the body mass and CoG the
structure model must be tuned to). :func:`system_modes` linearises about the static state
(sprung-mass bounce/pitch/roll, powertrain mount modes); :func:`vehicle_summary` prints both.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg
import scipy.sparse

from coach_rig_ros import config as cfgmod
from coach_rig_ros.channels import config_dir
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.structure.flexbody import FlexBody
from coach_rig_ros.vehicle.configtools import VehicleConfigError, from_dict
from coach_rig_ros.vehicle.force_elements import (
    KIND_AIRSPRING,
    KIND_DAMPER,
    KIND_LINEAR,
    LawPack,
    eval_laws,
    law_potential,
    pack_laws,
)
from coach_rig_ros.vehicle.powertrain import PowertrainConfig, build_powertrain
from coach_rig_ros.vehicle.suspension import (
    FrontSuspensionConfig,
    RearAxleConfig,
    build_front_suspension,
    build_rear_axle,
)
from coach_rig_ros.vehicle.topology import (
    BODY,
    GROUND,
    Attachment,
    RigidPart,
    Row,
    SpindleRod,
    Subsystem,
    TopologyError,
    Wheel,
    unit_vector,
)

DEFAULT_CONFIG = config_dir() / "vehicle.yaml"
AXES = ("x", "y", "z")


class AssemblyError(CoachRigError):
    """Assembly or static-equilibrium failure (message names the point/element/target)."""


@dataclass(frozen=True)
class RigConfig:
    """Actuator rods at the spindles: stiffness [N/m] and damping [N s/m] per rod; ``inputs``
    lists the driven spindle directions ``<wheel>_<axis>`` (wheels FL, FR, RL, RR; axes x, y, z);
    directions not listed are free (no rod)."""

    rod_stiffness: float = 1.0e8
    rod_damping: float = 2.0e4
    inputs: tuple[str, ...] = tuple(f"{w}_{a}" for w in ("FL", "FR", "RL", "RR") for a in AXES)


@dataclass(frozen=True)
class TargetsConfig:
    """Static axle loads [kg] (front, rear) and the relative tolerance of the check."""

    front_axle_load: float
    rear_axle_load: float
    tolerance: float = 0.005


@dataclass(frozen=True)
class VehicleConfig:
    """Complete multibody configuration (``config/vehicle.yaml``)."""

    gravity: float
    body_damping_ratio: float
    front: FrontSuspensionConfig
    rear: RearAxleConfig
    powertrain: PowertrainConfig
    rig: RigConfig
    targets: TargetsConfig


def load_vehicle_config(path: str | Path | None = None,
                        overrides: dict[str, Any] | None = None) -> VehicleConfig:
    """Read and validate the vehicle config (default ``config/vehicle.yaml``); ``overrides`` is a
    nested dict merged over the file contents before validation."""
    p = Path(path) if path is not None else DEFAULT_CONFIG
    try:
        data = cfgmod.load_yaml(p)
    except cfgmod.ConfigError as exc:
        raise VehicleConfigError(str(exc)) from None
    if not isinstance(data, dict):
        raise VehicleConfigError(f"{p}: top level must be a mapping")

    def merge(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
        out = dict(a)
        for k, v in b.items():
            out[k] = merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k),
                                                                            dict) else v
        return out

    if overrides:
        data = merge(data, overrides)
    try:
        return from_dict(VehicleConfig, data)
    except VehicleConfigError as exc:
        raise VehicleConfigError(f"{p}: {exc}") from exc


@dataclass(frozen=True)
class BodyMassTarget:
    """Body (FlexBody) mass [kg] and CoG x [m] that give the configured axle loads with the
    configured multibody masses, and the multibody mass [kg] and its CoG [m]."""

    body_mass: float
    body_cog_x: float
    parts_mass: float
    parts_cog: np.ndarray


def required_body_mass_properties(cfg: VehicleConfig) -> BodyMassTarget:
    """Statics: total mass = front + rear axle load, moment about the front axle (x = 0)
    = rear load x wheelbase; subtract the rigid parts (coordinate with the structure model)."""
    parts = coach_subsystem(cfg).parts
    m_p = float(sum(p.mass for p in parts))
    c_p = sum((p.mass * np.asarray(p.cog, dtype=np.float64) for p in parts), np.zeros(3)) / m_p
    x_rear = cfg.rear.wheel_centre[0]
    total = cfg.targets.front_axle_load + cfg.targets.rear_axle_load
    moment = cfg.targets.rear_axle_load * x_rear
    m_b = total - m_p
    return BodyMassTarget(m_b, (moment - m_p * c_p[0]) / m_b, m_p, c_p)


def coach_subsystem(cfg: VehicleConfig) -> Subsystem:
    """Front suspension + rear axle + powertrain of the default coach."""
    return (build_front_suspension(cfg.front) + build_rear_axle(cfg.rear)
            + build_powertrain(cfg.powertrain))


def _skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


@dataclass(frozen=True)
class Assembly:
    """Numerical assembly (module docstring). Build with :func:`build_assembly` or
    :func:`build_coach`.

    Attributes:
        body: the flexible body; parts: rigid parts (dof blocks after q, in this order).
        rows: element rows; laws: their packed force laws.
        B: (m, n) CSR row matrix, s = B z.
        mass, damping, stiffness: (n,) diagonals M, D_C, D_K.
        gravity_force: (n,) f_g [N, generalised].
        input_names: prescribed spindle motions (columns of the rig input).
        input_index: (m,) index into input_names of each row's prescribed motion, -1 for none.
        wheels: wheel centres; levelling: (circuit name, row indices) of air springs.
        zeta: (n_q,) modal damping ratios of the body.
    """

    body: FlexBody
    parts: tuple[RigidPart, ...]
    rows: tuple[Row, ...]
    laws: LawPack
    B: scipy.sparse.csr_matrix
    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    gravity_force: np.ndarray
    input_names: tuple[str, ...]
    input_index: np.ndarray
    wheels: tuple[Wheel, ...]
    levelling: tuple[tuple[str, tuple[int, ...]], ...]
    zeta: np.ndarray
    gravity: float

    @property
    def n_q(self) -> int:
        return self.body.n_modes

    @property
    def n_dof(self) -> int:
        return int(self.mass.shape[0])

    @property
    def n_rows(self) -> int:
        return len(self.rows)

    @property
    def row_names(self) -> tuple[str, ...]:
        return tuple(r.name for r in self.rows)

    def row_index(self, name: str) -> int:
        for i, r in enumerate(self.rows):
            if r.name == name:
                return i
        raise AssemblyError(f"assembly has no element row {name!r}")

    def part_dofs(self, name: str) -> slice:
        for i, p in enumerate(self.parts):
            if p.name == name:
                start = self.n_q + 6 * i
                return slice(start, start + 6)
        raise AssemblyError(f"assembly has no part {name!r}")

    def point_operator(self, at: Attachment, rotation: bool = False) -> np.ndarray:
        """(3, n) matrix: translation (or rotation) of attachment ``at`` per unit z."""
        T = np.zeros((3, self.n_dof))
        if at.owner == GROUND:
            return T
        if at.owner == BODY:
            if not isinstance(at.point, str):
                raise AssemblyError(f"body attachment needs a point name, got {at.point!r}")
            try:
                ip = self.body.point_index(at.point)
            except KeyError:
                raise AssemblyError(
                    f"flex body has no point {at.point!r} (needed by the assembly)") from None
            rows = slice(3, 6) if rotation else slice(0, 3)
            T[:, :self.n_q] = self.body.point_modes[ip, rows, :]
            return T
        sl = self.part_dofs(at.owner)
        part = self.parts[(sl.start - self.n_q) // 6]
        if isinstance(at.point, str):
            raise AssemblyError(f"part {at.owner}: attachment needs a position, got {at.point!r}")
        r = np.asarray(at.point, dtype=float) - np.asarray(part.cog, dtype=float)
        if rotation:
            T[:, sl.start + 3:sl.stop] = np.eye(3)
        else:
            T[:, sl.start:sl.start + 3] = np.eye(3)
            T[:, sl.start + 3:sl.stop] = -_skew(r)
        return T

    def position(self, at: Attachment) -> np.ndarray:
        """Design position [m] of an attachment."""
        if at.owner == BODY:
            if not isinstance(at.point, str):
                raise AssemblyError(f"body attachment needs a point name, got {at.point!r}")
            try:
                return np.asarray(self.body.point_xyz[self.body.point_index(at.point)], float)
            except KeyError:
                raise AssemblyError(
                    f"flex body has no point {at.point!r} (needed by the assembly)") from None
        if isinstance(at.point, str):
            raise AssemblyError(f"{at.owner}: attachment needs a position, got {at.point!r}")
        return np.asarray(at.point, dtype=float)

    def wheel_operator(self, wheel: str) -> np.ndarray:
        """(3, n) translation operator of the wheel centre ``wheel``."""
        for w in self.wheels:
            if w.name == wheel:
                return self.point_operator(Attachment(w.part, w.centre))
        raise AssemblyError(f"assembly has no wheel {wheel!r}")

    def with_laws(self, laws: LawPack) -> Assembly:
        return dataclasses.replace(self, laws=laws)

    def row_strokes(self, z: np.ndarray, d: np.ndarray | None = None) -> np.ndarray:
        """Row coordinates s = B z − d (prescribed input subtracted on rod rows)."""
        s = self.B @ z
        if d is not None:
            on = self.input_index >= 0
            s[on] -= d[self.input_index[on]]
        return s

    def row_forces(self, z: np.ndarray, zd: np.ndarray, d: np.ndarray | None = None,
                   dd: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Row forces F [N] and tangents dF/ds, dF/dṡ at state (z, ż) and input (d, ḋ)."""
        s = self.row_strokes(z, d)
        sd = self.row_strokes(zd, dd)
        m = self.n_rows
        f, kt, ct = np.zeros(m), np.zeros(m), np.zeros(m)
        lp = self.laws
        eval_laws(lp.kind, lp.par, lp.tab_x, lp.tab_y, lp.tab_m, s, sd, f, kt, ct)
        return f, kt, ct

    def acceleration(self, z: np.ndarray, zd: np.ndarray, d: np.ndarray | None = None,
                     dd: np.ndarray | None = None,
                     f_ext: np.ndarray | None = None) -> np.ndarray:
        """z̈ from the equations of motion (reference right-hand side, e.g. for solve_ivp)."""
        f, _, _ = self.row_forces(z, zd, d, dd)
        rhs = self.gravity_force - self.damping * zd - self.stiffness * z - self.B.T @ f
        if f_ext is not None:
            rhs = rhs + f_ext
        return rhs / self.mass

    def energy(self, z: np.ndarray, zd: np.ndarray, d: np.ndarray | None = None) -> float:
        """Kinetic + modal strain + element potential − gravity work [J] (constant for an
        undamped, unforced motion)."""
        s = self.row_strokes(z, d)
        return float(0.5 * np.sum(self.mass * zd * zd) + 0.5 * np.sum(self.stiffness * z * z)
                     + np.sum(law_potential(self.laws, s)) - self.gravity_force @ z)

    def without_rods(self) -> Assembly:
        """The same assembly with the actuator rods removed (road/tyre input mode)."""
        par = self.laws.par.copy()
        rods = self.input_index >= 0
        par[rods, :3] = 0.0
        return self.with_laws(dataclasses.replace(self.laws, par=par))


def build_assembly(body: FlexBody, subsystem: Subsystem, rig: RigConfig | None = None,
                   zeta: np.ndarray | float = 0.01, gravity: float = 9.81) -> Assembly:
    """Numerical assembly of ``body`` and ``subsystem`` (plus actuator rods from ``rig`` at the
    wheel centres). ``zeta``: modal damping ratio(s) of the body's flexible modes (the damping
    law of the structure package; rigid-body modes get none)."""
    n_q = body.n_modes
    parts = subsystem.parts
    names = [p.name for p in parts]
    if len(set(names)) != len(names):
        raise AssemblyError(f"duplicate part names {names}")
    n = n_q + 6 * len(parts)
    elements = list(subsystem.elements)
    input_names: list[str] = []
    if rig is not None:
        wheel_names = {w.name: w for w in subsystem.wheels}
        for inp in rig.inputs:
            wname, _, axis = inp.partition("_")
            if wname not in wheel_names or axis not in AXES:
                raise AssemblyError(f"rig.inputs: unknown spindle input {inp!r} (wheels "
                                    f"{sorted(wheel_names)}, axes x/y/z)")
            w = wheel_names[wname]
            elements.append(SpindleRod(f"rod_{inp}", Attachment(w.part, w.centre),
                                       unit_vector(AXES.index(axis)), rig.rod_stiffness,
                                       rig.rod_damping, inp))
            input_names.append(inp)

    zeta_arr = np.broadcast_to(np.asarray(zeta, dtype=float), (n_q,)).copy()
    omega = 2.0 * np.pi * np.asarray(body.frequencies_hz, dtype=float)
    omega[:body.n_rigid] = 0.0
    zeta_arr[:body.n_rigid] = 0.0
    mass = np.ones(n)
    for i, p in enumerate(parts):
        mass[n_q + 6 * i:n_q + 6 * i + 6] = [p.mass] * 3 + list(p.inertia)
    damping = np.zeros(n)
    damping[:n_q] = 2.0 * zeta_arr * omega
    stiffness = np.zeros(n)
    stiffness[:n_q] = omega ** 2
    g = np.zeros(n)
    g[:n_q] = np.asarray(body.gravity_modes, dtype=float).T @ np.array([0.0, 0.0, -gravity])
    for i, p in enumerate(parts):
        g[n_q + 6 * i + 2] = -p.mass * gravity

    proto = Assembly(body, tuple(parts), (), pack_laws([]), scipy.sparse.csr_matrix((0, n)),
                     mass, damping, stiffness, g, tuple(input_names), np.zeros(0, np.int64),
                     subsystem.wheels, (), zeta_arr, gravity)
    rows: list[Row] = []
    for el in elements:
        try:
            rows += el.rows(proto.position)
        except TopologyError as exc:
            raise AssemblyError(str(exc)) from exc
    Bd = np.zeros((len(rows), n))
    for i, r in enumerate(rows):
        for t in r.terms:
            Bd[i] += np.asarray(t.vector) @ proto.point_operator(t.at, t.rotation)
    input_index = np.array([input_names.index(r.input) if r.input else -1 for r in rows],
                           dtype=np.int64)
    row_names = [r.name for r in rows]
    if len(set(row_names)) != len(row_names):
        raise AssemblyError("duplicate element names in the assembly")
    levelling = []
    for circuit, struts in subsystem.levelling:
        idx = []
        for s in struts:
            if s not in row_names:
                raise AssemblyError(f"levelling circuit {circuit}: no air spring {s!r}")
            i = row_names.index(s)
            if rows[i].law.__class__.__name__ != "AirSpringLaw":
                raise AssemblyError(f"levelling circuit {circuit}: {s!r} is not an air spring")
            idx.append(i)
        levelling.append((circuit, tuple(idx)))
    return dataclasses.replace(proto, rows=tuple(rows),
                               laws=pack_laws([r.law for r in rows], [r.stop for r in rows]),
                               B=scipy.sparse.csr_matrix(Bd), input_index=input_index,
                               levelling=tuple(levelling))


def build_coach(body: FlexBody, cfg: VehicleConfig,
                zeta: np.ndarray | float | None = None) -> Assembly:
    """The default coach: ``body`` + front suspension + rear axle + powertrain + rig rods.
    ``zeta`` defaults to ``cfg.body_damping_ratio`` for every flexible mode."""
    return build_assembly(body, coach_subsystem(cfg), cfg.rig,
                          cfg.body_damping_ratio if zeta is None else zeta, cfg.gravity)


@dataclass(frozen=True)
class StaticSolution:
    """Static equilibrium under gravity with the spindles held.

    Attributes:
        assembly: the assembly with the levelled air-spring pressures (use this one).
        z: (n,) static state; strokes, forces: (m,) row coordinates and forces.
        pressures: (circuit, static gauge pressure [Pa]).
        wheel_loads: (wheel, (3,) force of the spindle support on the wheel [N]).
        axle_loads: (front, rear) vertical loads [kg] (= N / g).
        total_mass [kg], cog (3,) [m] of the whole vehicle (design positions).
        iterations: Newton iterations used.
    """

    assembly: Assembly
    z: np.ndarray
    strokes: np.ndarray
    forces: np.ndarray
    pressures: tuple[tuple[str, float], ...]
    wheel_loads: tuple[tuple[str, np.ndarray], ...]
    axle_loads: tuple[float, float]
    total_mass: float
    cog: np.ndarray
    iterations: int

    def axle_load_errors(self, targets: TargetsConfig) -> tuple[float, float]:
        """Relative errors (front, rear) against the configured axle loads."""
        return (self.axle_loads[0] / targets.front_axle_load - 1.0,
                self.axle_loads[1] / targets.rear_axle_load - 1.0)

    def check(self, targets: TargetsConfig) -> None:
        """Raise :class:`AssemblyError` when an axle load misses its target by > tolerance."""
        ef, er = self.axle_load_errors(targets)
        if max(abs(ef), abs(er)) > targets.tolerance:
            raise AssemblyError(
                f"static axle loads {self.axle_loads[0]:.1f}/{self.axle_loads[1]:.1f} kg miss "
                f"targets.front_axle_load/rear_axle_load {targets.front_axle_load:.1f}/"
                f"{targets.rear_axle_load:.1f} kg by {100 * ef:+.2f}/{100 * er:+.2f} % "
                f"(tolerance {100 * targets.tolerance:.2f} %); body mass "
                f"{self.assembly.body.mass:.1f} kg, vehicle CoG x {self.cog[0]:.3f} m")


def _rod_loads(a: Assembly, forces: np.ndarray) -> dict[str, np.ndarray]:
    loads = {w.name: np.zeros(3) for w in a.wheels}
    for i in np.flatnonzero(a.input_index >= 0):
        w, _, axis = a.input_names[a.input_index[i]].partition("_")
        loads[w][AXES.index(axis)] += -forces[i]
    return loads


def _released_rods(a: Assembly) -> list[int]:
    """Horizontal rods released in the static solve: all x/y rods except a statically
    determinate set holding fore-aft, lateral and yaw: the first x rod plus two y rods at
    different x (e.g. one per axle), else one y rod plus a second x rod at a different y."""
    rods = [int(i) for i in np.flatnonzero(a.input_index >= 0)]
    centre = {w.name: np.asarray(w.centre, dtype=float) for w in a.wheels}
    info = {}
    for i in rods:
        wheel, _, axis = a.input_names[a.input_index[i]].partition("_")
        info[i] = (axis, centre[wheel])
    xs = [i for i in rods if info[i][0] == "x"]
    ys = [i for i in rods if info[i][0] == "y"]
    keep: set[int] = set(xs[:1])
    pair = next(((p, q) for k, p in enumerate(ys) for q in ys[k + 1:]
                 if abs(info[p][1][0] - info[q][1][0]) > 1e-6), None)
    if pair is not None:
        keep |= set(pair)
    else:
        keep |= set(ys[:1])
        if xs:
            second = next((q for q in xs[1:]
                           if abs(info[q][1][1] - info[xs[0]][1][1]) > 1e-6), None)
            if second is not None:
                keep.add(second)
    return [i for i in xs + ys if i not in keep]


def static_equilibrium(a: Assembly, levelling: bool = True, tol: float = 1e-9,
                       max_iter: int = 60, zero_horizontal: bool = True) -> StaticSolution:
    """Newton solution of the static problem with the spindles held (module docstring).

    ``zero_horizontal``: as a rig zeroes its longitudinal/lateral actuators on the vehicle at
    rest, the x/y rods beyond a statically determinate set are released during the solve and
    then get a preload ``F0 = -k s_static`` (reference position = static spindle position), so
    they carry no static force; the vertical rods carry the wheel loads.
    """
    n, m = a.n_dof, a.n_rows
    laws = a.laws
    par = laws.par.copy()
    released = _released_rods(a) if zero_horizontal else []
    saved = par[released, :3].copy()
    par[released, :3] = 0.0
    circuits = a.levelling if levelling else ()
    nc = len(circuits)
    for _, idx in circuits:
        for i in idx:
            if laws.kind[i] != KIND_AIRSPRING:
                raise AssemblyError(f"levelling row {a.rows[i].name} is not an air spring")
    p = np.array([par[idx[0], 0] - par[idx[0], 1] for _, idx in circuits])
    Bd = a.B.toarray()
    z = np.zeros(n)
    zero = np.zeros(m)
    scale = float(np.max(np.abs(a.gravity_force)))
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007
        for c, (_, idx) in enumerate(circuits):
            for i in idx:
                par[i, 0] = p[c] + par[i, 1]
        s = Bd @ z
        f, kt, ct = np.zeros(m), np.zeros(m), np.zeros(m)
        eval_laws(laws.kind, par, laws.tab_x, laws.tab_y, laws.tab_m, s, zero, f, kt, ct)
        R = np.concatenate([a.stiffness * z + Bd.T @ f - a.gravity_force,
                            [np.mean(s[list(idx)]) for _, idx in circuits]])
        J = np.zeros((n + nc, n + nc))
        J[:n, :n] = np.diag(a.stiffness) + Bd.T @ (kt[:, None] * Bd)
        for c, (_, idx) in enumerate(circuits):
            for i in idx:
                pp = par[i]
                vol = pp[2] + pp[3] * s[i] - 0.5 * pp[4] * s[i] ** 2
                dfdp = -((pp[2] / vol) ** pp[5]) * (pp[3] - pp[4] * s[i])
                J[:n, n + c] += Bd[i] * dfdp
                J[n + c, :n] += Bd[i] / len(idx)
        try:
            dx = np.linalg.solve(J, -R)
        except np.linalg.LinAlgError as exc:
            raise AssemblyError("static equilibrium: singular tangent stiffness (a part is not "
                                "held by its elements)") from exc
        z += dx[:n]
        p += dx[n:]
        if np.max(np.abs(R[:n])) < tol * scale and np.max(np.abs(dx[:n])) < 1e-9 * (
                1.0 + np.max(np.abs(z))):
            break
    else:
        raise AssemblyError(f"static equilibrium did not converge in {max_iter} iterations "
                            f"(residual {np.max(np.abs(R[:n])):.3g} N)")
    s = Bd @ z
    par[released, :3] = saved
    par[released, 2] = -par[released, 0] * s[released]
    new_laws = dataclasses.replace(laws, par=par)
    aa = a.with_laws(new_laws)
    f, _, _ = aa.row_forces(z, np.zeros(n))
    loads = _rod_loads(aa, f)
    front = sum(v[2] for k, v in loads.items() if k.startswith("F")) / a.gravity
    rear = sum(v[2] for k, v in loads.items() if k.startswith("R")) / a.gravity
    masses = [a.body.mass] + [pt.mass for pt in a.parts]
    cogs = [np.asarray(a.body.cog, float)] + [np.asarray(pt.cog, float) for pt in a.parts]
    mt = float(sum(masses))
    cog = sum(mm * cc for mm, cc in zip(masses, cogs, strict=True)) / mt
    return StaticSolution(aa, z, s, f, tuple((c, float(pc)) for (c, _), pc in
                                               zip(circuits, p, strict=True)),
                          tuple(loads.items()), (float(front), float(rear)), mt,
                          np.asarray(cog), it)


@dataclass(frozen=True)
class LinearModel:
    """Linearisation about the static state: M z̈ + C ż + K z = 0 (dense (n, n))."""

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray


def linearise(st: StaticSolution) -> LinearModel:
    """Tangent stiffness and damping at the static state (damper slopes at v = 0)."""
    a = st.assembly
    _, kt, ct = a.row_forces(st.z, np.zeros(a.n_dof))
    Bd = a.B.toarray()
    K = np.diag(a.stiffness) + Bd.T @ (kt[:, None] * Bd)
    C = np.diag(a.damping) + Bd.T @ (ct[:, None] * Bd)
    return LinearModel(np.diag(a.mass), C, K)


@dataclass(frozen=True)
class SystemModes:
    """Undamped modes of the linearised assembly (spindles held).

    Attributes:
        frequencies_hz: (n,) ascending. shapes: (n, n) mass-normalised columns.
        energy: (n, k) kinetic-energy fraction of each mode in each group of ``groups``:
            body rigid motion in x, y, z, roll, pitch, yaw (about the body CoG), body flexible
            modes, and each rigid part.
    """

    frequencies_hz: np.ndarray
    shapes: np.ndarray
    energy: np.ndarray
    groups: tuple[str, ...]

    def dominant(self, group: str) -> int:
        """Index of the mode with the largest energy fraction in ``group``."""
        return int(np.argmax(self.energy[:, self.groups.index(group)]))

    def frequency_of(self, group: str) -> float:
        return float(self.frequencies_hz[self.dominant(group)])


def body_rigid_operator(body: FlexBody) -> np.ndarray:
    """(6, n_q) map q → (translation of the body CoG, rotation) of the rigid-body part."""
    nr = body.n_rigid
    phi = np.asarray(body.point_modes[0], dtype=float)
    p0 = np.asarray(body.point_xyz[0], dtype=float)
    R = np.zeros((6, body.n_modes))
    rot = phi[3:6, :nr]
    R[3:6, :nr] = rot
    R[0:3, :nr] = phi[0:3, :nr] - _skew(np.asarray(body.cog, float) - p0) @ rot
    return R


def modal_energy(a: Assembly, shapes: np.ndarray) -> tuple[np.ndarray, tuple[str, ...]]:
    """(n, k) kinetic-energy fraction of each (real or complex) shape column of ``shapes``
    (assembly dofs) in each group: body rigid motion in x, y, z, roll, pitch, yaw (about the
    body CoG), body flexible modes, and each rigid part (:class:`SystemModes`). The body's
    rigid share uses the diagonal of its inertia tensor (products of inertia neglected), so
    the shares of a mode add to one within about 1 %."""
    body = a.body
    V = np.asarray(shapes)
    rig = body_rigid_operator(body) @ V[:a.n_q]
    Mb = np.array([body.mass] * 3 + list(np.diag(np.asarray(body.inertia, float))))
    groups = ["body_x", "body_y", "body_z", "body_roll", "body_pitch", "body_yaw"]
    cols = [Mb[k] * np.abs(rig[k]) ** 2 for k in range(6)]
    groups.append("body_flex")
    cols.append(np.sum(np.abs(V[body.n_rigid:a.n_q]) ** 2, axis=0))
    for p in a.parts:
        sl = a.part_dofs(p.name)
        groups.append(p.name)
        cols.append(np.sum(a.mass[sl, None] * np.abs(V[sl]) ** 2, axis=0))
    E = np.stack(cols, axis=1)
    E /= np.sum(a.mass[:, None] * np.abs(V) ** 2, axis=0)[:, None]
    return E, tuple(groups)


def system_modes(st: StaticSolution) -> SystemModes:
    """Eigenmodes of the linearised coach on the rig (module docstring of :class:`SystemModes`)."""
    lin = linearise(st)
    w2, V = scipy.linalg.eigh(lin.K, lin.M)
    f = np.sqrt(np.clip(w2, 0.0, None)) / (2.0 * np.pi)
    E, groups = modal_energy(st.assembly, V)
    return SystemModes(f, V, E, groups)


def vehicle_summary(st: StaticSolution, targets: TargetsConfig | None = None) -> str:
    """Human-readable static and modal summary (``coach-rig model info``, vehicle part)."""
    a = st.assembly
    lines = [f"vehicle mass {st.total_mass:9.1f} kg   CoG ({st.cog[0]:.3f}, {st.cog[1]:.3f}, "
             f"{st.cog[2]:.3f}) m   body {a.body.mass:.1f} kg + parts "
             f"{sum(p.mass for p in a.parts):.1f} kg",
             f"axle loads front {st.axle_loads[0]:8.1f} kg   rear {st.axle_loads[1]:8.1f} kg"]
    if targets is not None:
        ef, er = st.axle_load_errors(targets)
        lines[-1] += (f"   (targets {targets.front_axle_load:.1f} / {targets.rear_axle_load:.1f}"
                      f" kg: {100 * ef:+.2f} / {100 * er:+.2f} %)")
    lines.append("levelled air-spring pressures: " + ", ".join(
        f"{c} {p / 1e5:.2f} bar" for c, p in st.pressures))
    for w, f in st.wheel_loads:
        lines.append(f"  wheel {w}: Fx {f[0]:9.1f}  Fy {f[1]:9.1f}  Fz {f[2]:9.1f} N")
    modes = system_modes(st)
    for g, label in (("body_z", "bounce"), ("body_pitch", "pitch"), ("body_roll", "roll")):
        i = modes.dominant(g)
        lines.append(f"sprung-mass {label:6s} {modes.frequencies_hz[i]:6.2f} Hz "
                     f"({100 * modes.energy[i, modes.groups.index(g)]:.0f} % of its energy)")
    pt = modes.energy[:, modes.groups.index("powertrain")] > 0.5
    lines.append("powertrain-dominated modes: " + ", ".join(
        f"{f:.2f}" for f in modes.frequencies_hz[pt]) + " Hz")
    return "\n".join(lines)


__all__ = [
    "KIND_DAMPER", "KIND_LINEAR", "Assembly", "AssemblyError", "BodyMassTarget",
    "LinearModel", "RigConfig", "StaticSolution", "SystemModes", "TargetsConfig",
    "VehicleConfig", "body_rigid_operator", "build_assembly", "build_coach", "coach_subsystem",
    "linearise", "load_vehicle_config", "modal_energy", "required_body_mass_properties",
    "static_equilibrium",
    "system_modes", "vehicle_summary",
]
