r"""Obstacles added to a section's random profile (positions relative to the section start).

:class:`Pave` (Belgian blocks: random heights on a staggered block grid with sunk joints),
:class:`Pothole` (cosine bowl or sharp-edged), :class:`Bump` (cosine or trapezoid cleat, optionally
one-sided), :class:`Washboard` (sinusoidal corrugation / long undulation); :func:`add_obstacle`
adds one to a height grid. Also the field validators the track config shares.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.vehicle.road.grid import RoadError


@dataclass(frozen=True)
class Pave(ConfigModel):
    """Pavé / Belgian blocks on a staggered block grid, added over ``[at, at + length]``.

    Block ``(r, c)`` (row r along s, column c across y, every other row shifted by half a block
    when ``stagger``) gets a height ~ N(0, ``height_std``) clipped at ±2.5 σ; inside a joint band
    of width ``joint_width`` along every block edge the surface is ``joint_depth`` lower. Blocks
    are flat-topped; their edges are steps (the tyre enveloping smooths them).

    Attributes (lengths in m): at, length (``None``: to the section end), block_length (along s),
    block_width (across), height_std, joint_width, joint_depth, stagger.
    """

    type: Literal["pave"] = "pave"
    at: float = 0.0
    length: float | None = None
    block_length: float = 0.20
    block_width: float = 0.15
    height_std: float = 0.008
    joint_width: float = 0.015
    joint_depth: float = 0.010
    stagger: bool = True

    def validate(self) -> None:
        _positive(self, "block_length", "block_width")
        _nonneg(self, "at", "height_std", "joint_width", "joint_depth")
        if self.length is not None and self.length <= 0:
            raise ValueError("length must be > 0")
        if self.joint_width >= min(self.block_length, self.block_width):
            raise ValueError("joint_width must be smaller than the blocks")


@dataclass(frozen=True)
class Pothole(ConfigModel):
    """A pothole of depth ``depth`` centred at (``at`` + length/2, ``y``).

    ``cosine``: :math:`-D\\,\\tfrac14(1+\\cos(2\\pi\\xi/\\ell))(1+\\cos(2\\pi\\eta/b))` for
    :math:`|\\xi| < \\ell/2, |\\eta| < b/2` (smooth bowl); ``flat``: -D inside the rectangle
    (sharp edges). Attributes [m]: at (start along s), y, length ℓ, width b, depth D.
    """

    type: Literal["pothole"] = "pothole"
    at: float = 0.0
    y: float = 0.0
    length: float = 0.6
    width: float = 0.5
    depth: float = 0.04
    shape: Literal["cosine", "flat"] = "cosine"

    def validate(self) -> None:
        _positive(self, "length", "width", "depth")
        _nonneg(self, "at")


@dataclass(frozen=True)
class Bump(ConfigModel):
    """A bump / cleat of ``height`` over ``[at, at + length]`` and lateral ``[y_min, y_max]``.

    ``cosine``: :math:`h(\\xi) = \\tfrac{H}{2}(1 - \\cos(2\\pi\\xi/\\ell))`; ``trapezoid``: linear
    ramps of length ``ramp`` up and down and a flat top (``ramp = 0``: rectangular cleat).
    ``y_min``/``y_max`` ``None`` = road edge (full width); a one-sided bump excites roll/torsion.
    """

    type: Literal["bump"] = "bump"
    at: float = 0.0
    length: float = 0.3
    height: float = 0.03
    shape: Literal["cosine", "trapezoid"] = "cosine"
    ramp: float = 0.05
    y_min: float | None = None
    y_max: float | None = None

    def validate(self) -> None:
        _positive(self, "length")
        _nonneg(self, "at", "ramp")
        if self.shape == "trapezoid" and 2 * self.ramp > self.length:
            raise ValueError("ramp must be <= length / 2")
        _check_y_range(self.y_min, self.y_max)


@dataclass(frozen=True)
class Washboard(ConfigModel):
    """Sinusoidal corrugation :math:`A \\sin(2\\pi \\xi / \\lambda)` over a whole number of waves.

    The number of waves is ``max(1, round(length / wavelength))``, so the surface is continuous.
    Short wavelengths (≈1 m at 40 km/h → ≈11 Hz) make washboard, long ones (≈8 m → ≈1.4 Hz)
    make undulation. ``phase_right`` [rad] shifts the waves on y > 0 (π: anti-phase → roll).
    """

    type: Literal["washboard"] = "washboard"
    at: float = 0.0
    length: float = 20.0
    wavelength: float = 1.0
    amplitude: float = 0.005
    phase_right: float = 0.0
    y_min: float | None = None
    y_max: float | None = None

    def validate(self) -> None:
        _positive(self, "length", "wavelength", "amplitude")
        _nonneg(self, "at")
        _check_y_range(self.y_min, self.y_max)

    @property
    def laid_wavelength(self) -> float:
        """The wavelength as laid [m]: ``length`` over the whole number of waves."""
        return self.length / max(1, round(self.length / self.wavelength))


Obstacle = Pave | Pothole | Bump | Washboard
"""An obstacle of a section: a tagged union on its ``type`` key (:mod:`coach_rig_ros.config`)."""


def _positive(obj: object, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        if not v > 0:
            raise ValueError(f"{n} must be > 0, got {v}")


def _nonneg(obj: object, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        if not v >= 0:
            raise ValueError(f"{n} must be >= 0, got {v}")


def _check_y_range(y_min: float | None, y_max: float | None) -> None:
    if y_min is not None and y_max is not None and not y_min < y_max:
        raise ValueError(f"y_min must be < y_max, got {y_min} >= {y_max}")


def _span(s: np.ndarray, a: float, b: float) -> slice:
    i0 = int(np.searchsorted(s, a, side="left"))
    i1 = int(np.searchsorted(s, b, side="right"))
    return slice(i0, i1)


def _lateral_mask(y: np.ndarray, y_min: float | None, y_max: float | None) -> np.ndarray:
    lo = -np.inf if y_min is None else y_min
    hi = np.inf if y_max is None else y_max
    return ((y >= lo) & (y <= hi)).astype(float)


def add_obstacle(z: np.ndarray, s: np.ndarray, y: np.ndarray, ob: Obstacle, s_start: float,
                 s_end: float, rng: np.random.Generator) -> None:
    """Add obstacle ``ob`` (positions relative to ``s_start``) to ``z`` (n_s, n_y) in place."""
    a = s_start + ob.at
    if isinstance(ob, Pave):
        b = s_end if ob.length is None else min(a + ob.length, s_end)
        sl = _span(s, a, b)
        xi = s[sl] - a
        row = np.floor(xi / ob.block_length).astype(int)
        shift = np.where(row % 2 == 1, 0.5 * ob.block_width, 0.0) if ob.stagger else 0.0 * xi
        eta = y[None, :] - y[0] + shift[:, None]
        col = np.floor(eta / ob.block_width).astype(int)
        n_rows = int(row.max()) + 1 if row.size else 0
        n_cols = int(col.max()) + 1 if col.size else 0
        if n_rows == 0:
            return
        heights = np.clip(rng.standard_normal((n_rows, n_cols)) * ob.height_std,
                          -2.5 * ob.height_std, 2.5 * ob.height_std)
        surf = heights[row[:, None], col]
        us = xi - row * ob.block_length
        uy = eta - col * ob.block_width
        hw = 0.5 * ob.joint_width
        joint = ((us[:, None] < hw) | (us[:, None] > ob.block_length - hw)
                 | (uy < hw) | (uy > ob.block_width - hw))
        z[sl] += surf - ob.joint_depth * joint
    elif isinstance(ob, Pothole):
        sl = _span(s, a, a + ob.length)
        xi = s[sl] - (a + 0.5 * ob.length)
        eta = y - ob.y
        inside_y = np.abs(eta) <= 0.5 * ob.width
        if ob.shape == "cosine":
            fs = 0.5 * (1.0 + np.cos(2.0 * math.pi * xi / ob.length))
            fy = np.where(inside_y, 0.5 * (1.0 + np.cos(2.0 * math.pi * eta / ob.width)), 0.0)
        else:
            fs = (np.abs(xi) <= 0.5 * ob.length).astype(float)
            fy = inside_y.astype(float)
        z[sl] -= ob.depth * fs[:, None] * fy[None, :]
    elif isinstance(ob, Bump):
        sl = _span(s, a, a + ob.length)
        xi = s[sl] - a
        if ob.shape == "cosine":
            h = 0.5 * ob.height * (1.0 - np.cos(2.0 * math.pi * xi / ob.length))
        else:
            r = ob.ramp
            if r > 0:
                h = ob.height * np.clip(np.minimum(xi, ob.length - xi) / r, 0.0, 1.0)
            else:
                h = np.full(xi.shape, ob.height)
        z[sl] += h[:, None] * _lateral_mask(y, ob.y_min, ob.y_max)[None, :]
    elif isinstance(ob, Washboard):
        lam = ob.laid_wavelength
        sl = _span(s, a, a + ob.length)
        xi = s[sl] - a
        phase = np.where(y > 0, ob.phase_right, 0.0)
        wave = ob.amplitude * np.sin(2.0 * math.pi * xi[:, None] / lam + phase[None, :])
        z[sl] += wave * _lateral_mask(y, ob.y_min, ob.y_max)[None, :]
    else:  # pragma: no cover - config dispatch guarantees the type
        raise RoadError(f"unknown obstacle {ob!r}")


