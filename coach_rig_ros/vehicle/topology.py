r"""Multibody topology: rigid parts, attachments and force elements as *rows*.

Small-motion formulation (linearised about the design position, vehicle axes x rearwards,
y rightwards, z upwards). A rigid part has six dof: translation :math:`u_c` of its centre of
gravity [m] and small rotation vector :math:`\theta` [rad]; a point at design position
:math:`p` on it moves by :math:`u = u_c + \theta \times (p - c)`. A flexible-body point moves
by :math:`\Phi_p q` (:class:`~coach_rig_ros.structure.flexbody.FlexBody`). The ground does not
move. Gyroscopic and centripetal terms are neglected (non-rotating wheels on a rig, small
rotations), inertia tensors are principal in vehicle axes.

Every force element contributes one or more *rows* :math:`s = \sum_j w_j \cdot u_j` (or
rotations) with fixed design directions (link/strut axes do not rotate in the linearised
kinematics: a link is an axial spring along its design axis, so a pair of links meeting at a
ball joint constrains that joint to move normal to their plane, as a linearised A-arm does).
Each row carries a force law of :mod:`~coach_rig_ros.vehicle.force_elements`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.vehicle.force_elements import BumpStopLaw, Law, LinearLaw

BODY = "body"
GROUND = "ground"

Vec3 = tuple[float, float, float]


def unit_vector(axis: int, sign: float = 1.0) -> Vec3:
    """``sign`` times the unit vector of coordinate ``axis`` (0, 1, 2 = x, y, z)."""
    e = [0.0, 0.0, 0.0]
    e[axis] = 1.0
    return (sign * e[0], sign * e[1], sign * e[2])


class TopologyError(CoachRigError):
    """Inconsistent multibody topology (message names the element or point)."""


@dataclass(frozen=True)
class RigidPart:
    """Rigid part: mass [kg], centre of gravity [m], principal inertia about the CoG in vehicle
    axes (Ixx, Iyy, Izz) [kg m²]."""

    name: str
    mass: float
    cog: Vec3
    inertia: Vec3

    def __post_init__(self) -> None:
        if self.mass <= 0 or min(self.inertia) <= 0:
            raise TopologyError(f"part {self.name}: mass and inertia must be > 0")


@dataclass(frozen=True)
class Attachment:
    """A point of the body (``owner='body'``, ``point`` = flex-body point name), of a rigid part
    (``owner`` = part name, ``point`` = design position [m]) or of the ground."""

    owner: str
    point: str | Vec3


@dataclass(frozen=True)
class RowTerm:
    """``weight * direction · (translation or rotation of the attachment)``."""

    at: Attachment
    rotation: bool
    vector: Vec3


@dataclass(frozen=True)
class Row:
    """One scalar element coordinate with its law; ``input`` names a prescribed motion d(t)
    (actuator rods: the law sees ``s - d``)."""

    name: str
    element: str
    terms: tuple[RowTerm, ...]
    law: Law
    input: str | None = None
    stop: BumpStopLaw | None = None


Resolver = Callable[[Attachment], np.ndarray]


def _unit(a: np.ndarray, b: np.ndarray, name: str) -> np.ndarray:
    d = b - a
    n = float(np.linalg.norm(d))
    if n < 1e-6:
        raise TopologyError(f"element {name}: end points coincide, no axis")
    return d / n


@dataclass(frozen=True)
class Strut:
    """Axial element from ``a`` (usually the body) to ``b``: row ``s = n · (u_b - u_a)`` with
    ``n`` the design unit vector a→b. The first law is the row's law; a following
    :class:`BumpStopLaw` is attached to the same row (bump stop inside an air spring, rebound
    stop inside a damper); any further laws give rows ``name/<i>``."""

    name: str
    a: Attachment
    b: Attachment
    laws: tuple[Law, ...]

    def rows(self, resolve: Resolver) -> list[Row]:
        n = _unit(resolve(self.a), resolve(self.b), self.name)
        terms = (RowTerm(self.b, False, tuple(n)), RowTerm(self.a, False, tuple(-n)))
        if not self.laws:
            raise TopologyError(f"element {self.name}: no force law")
        laws = list(self.laws)
        stop: BumpStopLaw | None = None
        if len(laws) > 1 and isinstance(laws[1], BumpStopLaw) and not isinstance(
                laws[0], BumpStopLaw):
            stop = laws[1]
            del laws[1]
        rows = [Row(self.name, self.name, terms, laws[0], stop=stop)]
        rows += [Row(f"{self.name}/{i}", self.name, terms, law)
                 for i, law in enumerate(laws[1:], start=1)]
        return rows


@dataclass(frozen=True)
class Bushing:
    """Linear 6-dof bushing between ``a`` and ``b`` (same design point): translational
    stiffness/damping along x, y, z and rotational about x, y, z, relative motion b − a,
    stiffness [N/m, N m/rad], damping [N s/m, N m s/rad]. Zero rows are dropped."""

    name: str
    a: Attachment
    b: Attachment
    stiffness: tuple[float, float, float, float, float, float]
    damping: tuple[float, float, float, float, float, float] = (0.0,) * 6

    def rows(self, resolve: Resolver) -> list[Row]:
        del resolve
        out: list[Row] = []
        for i, label in enumerate(("x", "y", "z", "rx", "ry", "rz")):
            k, c = self.stiffness[i], self.damping[i]
            if k == 0.0 and c == 0.0:
                continue
            rot = i >= 3
            terms = (RowTerm(self.b, rot, unit_vector(i % 3)),
                     RowTerm(self.a, rot, unit_vector(i % 3, -1.0)))
            out.append(Row(f"{self.name}.{label}", self.name, terms, LinearLaw(k, c)))
        return out


@dataclass(frozen=True)
class AntiRollBar:
    r"""Torsion bar on the body with drop links to the wheel side: one row

    .. math:: s = n\cdot(u_{wL} - u_{bL}) - n\cdot(u_{wR} - u_{bR}),

    the difference of the drop-link strokes (``n`` = drop-link axis, body → wheel). With the bar
    torsional stiffness :math:`k_t` [N m/rad] and lever arm :math:`L` [m] the twist is
    :math:`s/L` and the row stiffness is :math:`k_t / L^2` [N/m] (drop links rigid, bar bearings
    on the body, bar bending neglected)."""

    name: str
    body_left: Attachment
    wheel_left: Attachment
    body_right: Attachment
    wheel_right: Attachment
    torsional_stiffness: float
    lever_arm: float
    damping: float = 0.0

    def rows(self, resolve: Resolver) -> list[Row]:
        n = _unit(resolve(self.body_left), resolve(self.wheel_left), self.name)
        nr = _unit(resolve(self.body_right), resolve(self.wheel_right), self.name)
        terms = (RowTerm(self.wheel_left, False, tuple(n)),
                 RowTerm(self.body_left, False, tuple(-n)),
                 RowTerm(self.wheel_right, False, tuple(-nr)),
                 RowTerm(self.body_right, False, tuple(nr)))
        k = self.torsional_stiffness / self.lever_arm ** 2
        return [Row(self.name, self.name, terms, LinearLaw(k, self.damping))]


@dataclass(frozen=True)
class SpindleRod:
    """Stiff actuator rod at a wheel centre along ``axis`` (ground → wheel centre): row
    ``s = axis · u_wc``, law ``k (s - d) + c (ṡ - ḋ)`` with the prescribed spindle motion
    ``d`` = input ``input``. The rod force F (tension) acts on the spindle as ``-F axis``."""

    name: str
    at: Attachment
    axis: Vec3
    stiffness: float
    damping: float
    input: str

    def rows(self, resolve: Resolver) -> list[Row]:
        del resolve
        terms = (RowTerm(self.at, False, self.axis),)
        return [Row(self.name, self.name, terms, LinearLaw(self.stiffness, self.damping),
                    self.input)]


Element = Strut | Bushing | AntiRollBar | SpindleRod


@dataclass(frozen=True)
class Wheel:
    """Wheel centre (spindle) ``centre`` [m] on ``part``; steer angle = rotation of the part
    about z when ``steered``."""

    name: str
    part: str
    centre: Vec3
    steered: bool = False


@dataclass(frozen=True)
class Subsystem:
    """Parts, force elements, wheels and air-spring levelling circuits (name → strut names)."""

    parts: tuple[RigidPart, ...] = ()
    elements: tuple[Element, ...] = ()
    wheels: tuple[Wheel, ...] = ()
    levelling: tuple[tuple[str, tuple[str, ...]], ...] = field(default=())

    def __add__(self, other: Subsystem) -> Subsystem:
        return Subsystem(self.parts + other.parts, self.elements + other.elements,
                         self.wheels + other.wheels, self.levelling + other.levelling)


def mirror(p: Vec3, side: str) -> Vec3:
    """Point given for the right side (y > 0) mirrored to ``side`` 'L' (y < 0) or kept ('R')."""
    if side not in ("L", "R"):
        raise TopologyError(f"side must be 'L' or 'R', got {side!r}")
    return (p[0], abs(p[1]) if side == "R" else -abs(p[1]), p[2])
