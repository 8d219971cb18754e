r"""Powertrain (engine + gearbox) as a rigid part on four rubber mounts ``PT_mount_*``.

Inertia from a homogeneous box :math:`l \times w \times h`:
:math:`I_{xx} = m (w^2 + h^2)/12`, :math:`I_{yy} = m (l^2 + h^2)/12`,
:math:`I_{zz} = m (l^2 + w^2)/12` (principal, vehicle axes). Each mount is a linear bushing
with translational stiffness (kx, ky, kz) [N/m] and damping from a loss factor η at a reference
frequency, :math:`c = \eta k / (2\pi f_{ref})` (rubber, hysteretic damping replaced by the
equivalent viscous value at the mount-mode frequency).

:func:`mount_modes` solves the 6-dof eigenproblem of the powertrain on its mounts with a rigid
body, :math:`(K - \omega^2 M)\phi = 0`, the "mount modes" (thesis 2.5.1: the engine and gearbox
assembly has distinct eigenfrequencies in the 8–12 Hz region on its isolation mounts).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.vehicle.topology import BODY, Attachment, Bushing, RigidPart, Subsystem, Vec3

POWERTRAIN = "powertrain"
MOUNTS = ("PT_mount_FL", "PT_mount_FR", "PT_mount_RL", "PT_mount_RR")


class PowertrainError(CoachRigError):
    """Invalid powertrain data."""


@dataclass(frozen=True)
class MountConfig:
    """One mount: name (body point), design position [m], stiffness (kx, ky, kz) [N/m]."""

    name: str
    position: Vec3
    stiffness: Vec3


@dataclass(frozen=True)
class PowertrainConfig:
    """Powertrain: mass [kg], CoG [m], box dimensions (l, w, h) [m], mounts, loss factor η [-]
    and reference frequency [Hz] of the mount damping."""

    mass: float
    cog: Vec3
    box: Vec3
    mounts: tuple[MountConfig, ...]
    loss_factor: float = 0.1
    damping_reference_hz: float = 10.0

    def __post_init__(self) -> None:
        names = tuple(m.name for m in self.mounts)
        if sorted(names) != sorted(MOUNTS):
            raise PowertrainError(f"powertrain.mounts: need exactly {MOUNTS}, got {names}")

    def inertia(self) -> Vec3:
        l, w, h = self.box
        m = self.mass
        return (m * (w * w + h * h) / 12.0, m * (l * l + h * h) / 12.0,
                m * (l * l + w * w) / 12.0)


def build_powertrain(cfg: PowertrainConfig) -> Subsystem:
    """Powertrain part and its four mount bushings (body point → powertrain)."""
    part = RigidPart(POWERTRAIN, cfg.mass, cfg.cog, cfg.inertia())
    elements = []
    omega = 2.0 * np.pi * cfg.damping_reference_hz
    for m in cfg.mounts:
        k = (*m.stiffness, 0.0, 0.0, 0.0)
        c = (*(cfg.loss_factor * x / omega for x in m.stiffness), 0.0, 0.0, 0.0)
        elements.append(Bushing(m.name, Attachment(BODY, m.name),
                                Attachment(POWERTRAIN, m.position), k, c))  # type: ignore[arg-type]
    return Subsystem((part,), tuple(elements))


@dataclass(frozen=True)
class PowertrainModes:
    """Mount modes on a rigid body: frequencies [Hz] ascending and (6, 6) mode shapes
    (columns; dof ux, uy, uz [m], rx, ry, rz [rad] of the CoG), and the dominant dof label."""

    frequencies_hz: np.ndarray
    shapes: np.ndarray
    labels: tuple[str, ...]


def mount_modes(cfg: PowertrainConfig) -> PowertrainModes:
    """Eigenmodes of the powertrain on its mounts, body held rigid (see module docstring)."""
    c = np.asarray(cfg.cog, dtype=float)
    K = np.zeros((6, 6))
    for m in cfg.mounts:
        r = np.asarray(m.position, dtype=float) - c
        # u_point = u_c + θ × r = T @ [u_c, θ] with T = [I, -[r]x]
        T = np.hstack([np.eye(3), -np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]],
                                              [-r[1], r[0], 0]])])
        K += T.T @ np.diag(m.stiffness) @ T
    M = np.diag([cfg.mass] * 3 + list(cfg.inertia()))
    w2, V = scipy.linalg.eigh(K, M)
    f = np.sqrt(np.clip(w2, 0.0, None)) / (2.0 * np.pi)
    names = ("x", "y", "z", "roll", "pitch", "yaw")
    energy = V * (M @ V)
    labels = tuple(names[int(np.argmax(energy[:, j]))] for j in range(6))
    return PowertrainModes(f, V, labels)
