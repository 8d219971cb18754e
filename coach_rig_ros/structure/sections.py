"""Thin-walled rectangular steel tube sections and the isotropic material they are made of.

Section axes (beam-local): x along the member, y across the tube width ``b``, z across the tube
height ``h`` (the element orientation vector fixes where local z points, see
:mod:`coach_rig_ros.structure.beam`). All lengths in m, wall thickness ``t`` uniform.

Formulas (exact for the sharp-cornered rectangular hollow section unless noted)::

    A   = b h - (b - 2t)(h - 2t)                                   [m²]
    I_y = (b h³ - (b - 2t)(h - 2t)³) / 12      bending about local y (curvature in x-z) [m⁴]
    I_z = (h b³ - (h - 2t)(b - 2t)³) / 12      bending about local z (curvature in x-y) [m⁴]
    J   = 4 A_m² / ∮ ds/t = 4 A_m² t / p_m,    A_m = (b - t)(h - t), p_m = 2 (b - t) + 2 (h - t)

``J`` is the Saint-Venant torsion constant of the closed thin-walled cell by Bredt-Batho
(mid-line area ``A_m`` and perimeter ``p_m``). Shear areas (Timoshenko) take the walls parallel
to the shear force: ``A_sy = 2 t (b - t)`` (shear along local y carried by the two flanges of width
b), ``A_sz = 2 t (h - t)`` (shear along z carried by the two webs). Outer-fibre distances for
strain recovery are ``c_y = b / 2`` and ``c_z = h / 2``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError


class SectionError(CoachRigError):
    """Invalid section or material data; the message names the section."""


@dataclass(frozen=True)
class Material(ConfigModel):
    """Linear-elastic isotropic material (defaults: structural steel).

    Attributes:
        E: Young's modulus [Pa]. nu: Poisson's ratio [-]. rho: density [kg/m³].
    """

    E: float = 210e9
    nu: float = 0.3
    rho: float = 7850.0

    def validate(self) -> None:
        if not self.E > 0:
            raise ValueError(f"E must be > 0, got {self.E}")
        if not -1.0 < self.nu < 0.5:
            raise ValueError(f"nu must lie in (-1, 0.5), got {self.nu}")
        if not self.rho > 0:
            raise ValueError(f"rho must be > 0, got {self.rho}")

    @property
    def G(self) -> float:
        """Shear modulus ``G = E / (2 (1 + ν))`` [Pa]."""
        return self.E / (2.0 * (1.0 + self.nu))


@dataclass(frozen=True)
class RectTube(ConfigModel):
    """Thin-walled rectangular hollow section: outer width ``b``, height ``h``, wall ``t`` [m].

    ``b`` lies along the beam-local y axis and ``h`` along the local z axis.
    """

    invalid: ClassVar[type[Exception]] = SectionError

    b: float
    h: float
    t: float

    def validate(self) -> None:
        if not (self.b > 0 and self.h > 0 and self.t > 0):
            raise ValueError(f"tube b, h, t must be > 0, got {self.b}, {self.h}, {self.t}")
        if not 2.0 * self.t < min(self.b, self.h):
            raise ValueError(f"tube wall t={self.t} m too thick for b={self.b} m, h={self.h} m "
                             "(need 2 t < min(b, h))")

    @property
    def area(self) -> float:
        """Cross-section area ``A`` [m²]."""
        return self.b * self.h - (self.b - 2 * self.t) * (self.h - 2 * self.t)

    @property
    def Iy(self) -> float:
        """Second moment about local y, ``∫ z² dA`` [m⁴]."""
        bi, hi = self.b - 2 * self.t, self.h - 2 * self.t
        return (self.b * self.h**3 - bi * hi**3) / 12.0

    @property
    def Iz(self) -> float:
        """Second moment about local z, ``∫ y² dA`` [m⁴]."""
        bi, hi = self.b - 2 * self.t, self.h - 2 * self.t
        return (self.h * self.b**3 - hi * bi**3) / 12.0

    @property
    def Ip(self) -> float:
        """Polar second moment ``I_y + I_z`` [m⁴] (rotary inertia of torsion)."""
        return self.Iy + self.Iz

    @property
    def J(self) -> float:
        """Saint-Venant torsion constant by Bredt-Batho, ``4 A_m² t / p_m`` [m⁴]."""
        am = (self.b - self.t) * (self.h - self.t)
        pm = 2.0 * (self.b - self.t) + 2.0 * (self.h - self.t)
        return 4.0 * am**2 * self.t / pm

    @property
    def shear_area_y(self) -> float:
        """Shear area for shear along local y (two flanges), ``2 t (b - t)`` [m²]."""
        return 2.0 * self.t * (self.b - self.t)

    @property
    def shear_area_z(self) -> float:
        """Shear area for shear along local z (two webs), ``2 t (h - t)`` [m²]."""
        return 2.0 * self.t * (self.h - self.t)

    @property
    def c_y(self) -> float:
        """Outer-fibre distance along local y, ``b / 2`` [m]."""
        return 0.5 * self.b

    @property
    def c_z(self) -> float:
        """Outer-fibre distance along local z, ``h / 2`` [m]."""
        return 0.5 * self.h

    def mass_per_length(self, material: Material) -> float:
        """Structural mass per unit length ``ρ A`` [kg/m]."""
        return material.rho * self.area
