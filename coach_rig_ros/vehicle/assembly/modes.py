"""Linearisation about the static state and the system modes of the coach on the rig.

:func:`linearise` gives the tangent stiffness and damping at the static state
(:mod:`.statics`); :func:`system_modes` the undamped modes of the linearised assembly with the
spindles held (sprung-mass bounce/pitch/roll, powertrain mount modes) and each mode's
kinetic-energy fractions (:func:`modal_energy`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from coach_rig_ros.structure.flexbody import FlexBody
from coach_rig_ros.vehicle.assembly.model import Assembly, _skew
from coach_rig_ros.vehicle.assembly.statics import StaticSolution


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
