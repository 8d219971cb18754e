r"""The numerical assembly: state vector, element rows, equations of motion.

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
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.sparse

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.structure.flexbody import FlexBody
from coach_rig_ros.vehicle.assembly.config import AXES, RigConfig, VehicleConfig, coach_subsystem
from coach_rig_ros.vehicle.force_elements import LawPack, eval_laws, law_potential, pack_laws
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


class AssemblyError(CoachRigError):
    """Assembly or static-equilibrium failure (message names the point/element/target)."""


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
