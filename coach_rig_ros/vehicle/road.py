r"""Virtual proving-ground roads: ISO 8608 random profiles, left/right coherence, obstacles.

A road is a **sampled height grid** ``z[i, j]`` [m] over the track coordinates ``s`` (distance
along the track centre line, [m], ``s_i = s0 + i ds``) and ``y`` (lateral position, [m],
rightwards positive like the vehicle y axis, ``y_j = y0 + j dy``), stored as one C-contiguous
float64 array of shape ``(n_s, n_y)`` (samples along axis 0). Heights between nodes are bilinear:

.. math::

    z(s, y) = (1-t_s)(1-t_y) z_{i,j} + t_s (1-t_y) z_{i+1,j} + (1-t_s) t_y z_{i,j+1}
              + t_s t_y z_{i+1,j+1}

with :math:`i = \lfloor (s-s_0)/\Delta s \rfloor`, :math:`t_s = (s-s_0)/\Delta s - i` (same for y);
outside the grid the edge values continue (clamped). :func:`bilinear` is the numba kernel the
vehicle integration loop calls; :meth:`RoadGrid.height` is its vectorised form.

**Random profile (ISO 8608:2016).** One-sided displacement PSD in spatial frequency n [cycles/m]

.. math::  G_d(n) = G_d(n_0)\,(n/n_0)^{-w},\qquad n_0 = 0.1\ \mathrm{cycles/m},\ w = 2

with the class geometric-mean values :data:`ISO8608_GD_N0` (A = 16e-6 m³ ... H = 262144e-6 m³,
each class a factor 4 above the previous). A section of class ``c`` has this PSD in its generation
band ``[n_min, n_max]`` (default 0.011-10 cycles/m: the ISO band 0.011-2.83 extended to the short
wavelengths the tyre still feels; the tyre's enveloping filter removes what it does not).
Generation is FFT shaping: for every FFT bin ``k`` of the one-sided spectrum
(:math:`n_k = k/(N\Delta s)`, :math:`\Delta n = 1/(N \Delta s)`) the vector of complex amplitudes of
all lanes is

.. math::  X_k = N \sqrt{G_d(n_k)\,\Delta n / 2}\; L(n_k)\, \xi_k,\qquad L L^T = \Gamma(n_k)

with :math:`\xi_k` iid complex standard normal (:math:`E|\xi|^2 = 1`) and ``z = irfft(X)``, so each
lane is a stationary Gaussian process with :math:`E[\hat G(n)] = G_d(n)` and the cross-spectral
density between lanes ``i`` and ``j`` is :math:`\Gamma_{ij}(n) G_d(n)`; :math:`\Gamma_{ij} =
\gamma(n, |y_i - y_j|)` is the (real) **coherency** of :class:`Coherence`, and the measured
magnitude-squared coherence is :math:`\gamma^2`. ``L`` comes from the eigendecomposition of
:math:`\Gamma` (clipped at 0, so the rank-1 limit :math:`\gamma \to 1` works), evaluated at 48
log-spaced nodes per decade and shared by the bins nearest each node (frequency error < 2.5 %).
The field is generated once per track with :math:`G_d(n_0) = 1` m³ and scaled per section by
:math:`\sqrt{G_d(n_0)}` of its class, cross-faded linearly over ``blend`` metres at section
boundaries (no steps).

**Coherence models** (:class:`Coherence`), ``b`` = lateral separation [m]:

* ``isotropic`` — a homogeneous isotropic surface whose every parallel line has the 1-D PSD
  :math:`C n^{-w}`: its 2-D spectrum is :math:`\propto \kappa^{-(w+1)}` and integrating it along the
  wavenumber across gives (the isotropic road of Dodds & Robson 1973, J. Sound Vib. 31(2))

  .. math:: \gamma(n, b) = \frac{2^{1-\nu}}{\Gamma(\nu)}\,x^{\nu} K_{\nu}(x),\quad
            x = 2\pi n b,\ \nu = w/2

  i.e. :math:`x K_1(x)` for w = 2 (``K`` the modified Bessel function of the 2nd kind). At a track
  of 2.05 m the wheel paths are coherent below ≈0.03 cycles/m and independent above ≈0.5.
* ``exponential`` — :math:`\gamma = \exp(-\alpha\, n\, b)` (``alpha`` dimensionless; a valid
  positive-definite model across any lane set, one parameter to tune roll excitation).
* ``full`` — :math:`\gamma = 1` (left = right: pure bounce/pitch); ``independent`` —
  :math:`\gamma = 0` for b > 0.

**Obstacles** (added to the section's random profile, positions relative to the section start):
:class:`Pave` (Belgian blocks: random heights on a staggered block grid with sunk joints),
:class:`Pothole` (cosine bowl or sharp-edged), :class:`Bump` (cosine or trapezoid cleat, optionally
one-sided), :class:`Washboard` (sinusoidal corrugation / long undulation). A :class:`Track` is the
composed grid plus its config; :func:`load_tracks` reads ``config/tracks.yaml``. A track with
``loop: true`` is a closed loop (:attr:`RoadGrid.period` = its length): lookups wrap, the random
profile is generated periodic and the roughness cross-fade wraps, so any duration can be driven
without a step at the lap joint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numba
import numpy as np
from scipy import special

from coach_rig_ros import config as cfgmod
from coach_rig_ros.channels import config_dir
from coach_rig_ros.errors import CoachRigError

N0: float = 0.1
"""ISO 8608 reference spatial frequency n0 [cycles/m]."""

ISO_BAND: tuple[float, float] = (0.011, 2.83)
"""ISO 8608 standard spatial-frequency band [cycles/m] (wavelengths 90 m ... 0.35 m)."""

ISO8608_GD_N0: dict[str, float] = {
    c: 16e-6 * 4.0**k for k, c in enumerate("ABCDEFGH")
}
"""Geometric-mean Gd(n0) [m³] of the ISO 8608 classes: A 16e-6, B 64e-6, C 256e-6, ..., H."""

IsoClass = Literal["A", "B", "C", "D", "E", "F", "G", "H"]

DEFAULT_TRACKS_FILE = config_dir() / "tracks.yaml"


class RoadError(CoachRigError):
    """Invalid road/track definition or road lookup; the message names the track/key at fault."""


def iso8608_psd(n: np.ndarray | float, gd_n0: float, waviness: float = 2.0) -> np.ndarray:
    """ISO 8608 displacement PSD :math:`G_d(n) = G_d(n_0)(n/n_0)^{-w}` [m³] at n [cycles/m]."""
    n = np.asarray(n, dtype=float)
    with np.errstate(divide="ignore"):
        return gd_n0 * (n / N0) ** (-waviness)


# --------------------------------------------------------------------------------------------
# configuration
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Coherence:
    """Left/right coherency model :math:`\\gamma(n, b)` (see module docstring).

    Attributes:
        model: ``isotropic`` | ``exponential`` | ``full`` | ``independent``.
        alpha: decay constant of the ``exponential`` model [-] (ignored otherwise).
    """

    model: Literal["isotropic", "exponential", "full", "independent"] = "isotropic"
    alpha: float = 4.0

    def validate(self) -> None:
        if not self.alpha > 0:
            raise ValueError(f"alpha must be > 0, got {self.alpha}")

    def gamma(self, n: np.ndarray | float, b: np.ndarray | float, waviness: float = 2.0
              ) -> np.ndarray:
        """Coherency γ(n, b) [-] at spatial frequency n [cycles/m] and separation b [m]."""
        n_arr, b_arr = np.broadcast_arrays(np.asarray(n, float), np.abs(np.asarray(b, float)))
        if self.model == "full":
            return np.ones(n_arr.shape)
        if self.model == "independent":
            return (b_arr == 0).astype(float)
        x = 2.0 * math.pi * n_arr * b_arr
        if self.model == "exponential":
            return np.exp(-self.alpha * n_arr * b_arr)
        nu = waviness / 2.0
        out = np.ones(x.shape)
        pos = x > 0
        xp = x[pos]
        out[pos] = 2.0 ** (1.0 - nu) / special.gamma(nu) * xp**nu * special.kv(nu, xp)
        return np.nan_to_num(out, nan=0.0)


@dataclass(frozen=True)
class Pave:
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
class Pothole:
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
class Bump:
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
class Washboard:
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
_OBSTACLE_TYPES: dict[str, type] = {"pave": Pave, "pothole": Pothole, "bump": Bump,
                                    "washboard": Washboard}


@dataclass(frozen=True)
class Section:
    """One section of a track.

    Attributes:
        name: label (reports).
        length: section length [m] (> 0).
        iso_class: ISO 8608 class letter of the random profile, or ``None`` for none (flat).
        gd_n0: explicit Gd(n0) [m³] overriding the class value (``None``: class value).
        obstacles: obstacles, positions relative to the section start.
    """

    length: float
    name: str = ""
    iso_class: IsoClass | None = None
    gd_n0: float | None = None
    obstacles: tuple[Obstacle, ...] = ()

    def validate(self) -> None:
        _positive(self, "length")
        if self.gd_n0 is not None and self.gd_n0 < 0:
            raise ValueError("gd_n0 must be >= 0")
        for k, ob in enumerate(self.obstacles):
            if ob.at > self.length:
                raise ValueError(f"obstacles[{k}].at = {ob.at} beyond section length "
                                 f"{self.length}")

    @property
    def roughness(self) -> float:
        """Gd(n0) [m³] of the random profile (0 for a smooth section)."""
        if self.gd_n0 is not None:
            return self.gd_n0
        return 0.0 if self.iso_class is None else ISO8608_GD_N0[self.iso_class]


    @property
    def periodic_surfaces(self) -> tuple[tuple[float, float], ...]:
        """(wavelength, length) [m] of the section's periodic surfaces: each washboard (its
        wavelength as laid) and each pave (its block length)."""
        out: list[tuple[float, float]] = []
        for ob in self.obstacles:
            if isinstance(ob, Washboard):
                out.append((ob.laid_wavelength, ob.length))
            elif isinstance(ob, Pave):
                out.append((ob.block_length,
                            ob.length if ob.length is not None else self.length - ob.at))
        return tuple(out)

@dataclass(frozen=True)
class TrackConfig:
    """A track: sections in sequence on a sampled grid (see module docstring).

    Attributes:
        name: track name.
        sections: the sections, in driving order (s = 0 at the start of the first).
        ds: grid spacing along s [m]; dy: across [m]; width: grid width [m], centred on y = 0.
        seed: random seed (profile and pavé heights).
        band: generation band [n_min, n_max] of the random profile [cycles/m].
        waviness: ISO 8608 waviness w (2 for the classes).
        blend: length of the linear roughness cross-fade at section boundaries [m].
        coherence: left/right coherence model.
        speed_kmh: recommended driving speed [km/h] (the synthesizer's default).
        loop: the track is a closed loop: the road repeats with period = track length, the
            random profile is generated periodic so that the lap joint is seamless (obstacles
            must not cross s = 0 / s = length).
    """

    name: str
    sections: tuple[Section, ...]
    ds: float = 0.01
    dy: float = 0.1
    width: float = 3.2
    seed: int = 0
    band: tuple[float, float] = (0.011, 10.0)
    waviness: float = 2.0
    blend: float = 2.0
    coherence: Coherence = field(default_factory=Coherence)
    speed_kmh: float = 40.0
    loop: bool = False

    def validate(self) -> None:
        _positive(self, "ds", "dy", "width", "waviness", "speed_kmh")
        _nonneg(self, "blend")
        if not self.sections:
            raise ValueError("sections must not be empty")
        lo, hi = self.band
        if not 0 < lo < hi:
            raise ValueError(f"band must satisfy 0 < n_min < n_max, got {self.band}")
        if hi > 0.5 / self.ds:
            raise ValueError(f"band n_max = {hi} above the grid Nyquist 1/(2 ds) = "
                             f"{0.5 / self.ds}")
        if self.width < self.dy:
            raise ValueError("width must be >= dy")

    @property
    def length(self) -> float:
        """Total track length [m]."""
        return float(sum(sec.length for sec in self.sections))

    @property
    def periodic_surfaces(self) -> tuple[tuple[float, float], ...]:
        """(wavelength, length) [m] of every section's periodic surfaces (ascending)."""
        return tuple(sorted({w for sec in self.sections for w in sec.periodic_surfaces}))

    @classmethod
    def from_dict(cls, data: Any, source: str = "<config>", key: str = "") -> TrackConfig:
        """Build from a plain mapping (parsed YAML); errors name ``source`` and the key path.

        Obstacles are dispatched on their ``type`` key (``pave``, ``pothole``, ``bump``,
        ``washboard``); everything else follows :func:`coach_rig_ros.config.build`.
        """
        where = key or "track"
        if not isinstance(data, dict):
            raise cfgmod.ConfigError(f"{source}: {where} expected a mapping")
        data = dict(data)
        raw_sections = data.pop("sections", None)
        if not isinstance(raw_sections, list) or not raw_sections:
            raise cfgmod.ConfigError(f"{source}: {where}.sections must be a non-empty list")
        sections = []
        for i, sec in enumerate(raw_sections):
            skey = f"{where}.sections[{i}]"
            if not isinstance(sec, dict):
                raise cfgmod.ConfigError(f"{source}: {skey} expected a mapping")
            sec = dict(sec)
            obstacles: list[Any] = []
            for j, ob in enumerate(sec.pop("obstacles", None) or []):
                okey = f"{skey}.obstacles[{j}]"
                typ = ob.get("type") if isinstance(ob, dict) else None
                if typ not in _OBSTACLE_TYPES:
                    raise cfgmod.ConfigError(
                        f"{source}: {okey}.type must be one of "
                        f"{', '.join(_OBSTACLE_TYPES)}; got {typ!r}")
                obstacles.append(cfgmod.build(_OBSTACLE_TYPES[typ], ob, source, okey))
            base = cfgmod.build(Section, sec, source, skey)
            try:
                sections.append(Section(base.length, base.name, base.iso_class, base.gd_n0,
                                        tuple(obstacles)))
                sections[-1].validate()
            except ValueError as exc:
                raise cfgmod.ConfigError(f"{source}: {skey} {exc}") from None
        data["sections"] = []
        shell = _build_shell(data, source, where)
        try:
            out = TrackConfig(**{**shell.__dict__, "sections": tuple(sections)})
            out.validate()
        except ValueError as exc:
            raise cfgmod.ConfigError(f"{source}: {where} {exc}") from None
        return out


@dataclass(frozen=True)
class _TrackShell:
    """TrackConfig without sections, so that :func:`config.build` checks the scalar keys."""

    name: str
    sections: tuple[int, ...] = ()
    ds: float = 0.01
    dy: float = 0.1
    width: float = 3.2
    seed: int = 0
    band: tuple[float, float] = (0.011, 10.0)
    waviness: float = 2.0
    blend: float = 2.0
    coherence: Coherence = field(default_factory=Coherence)
    speed_kmh: float = 40.0
    loop: bool = False


def _build_shell(data: dict[str, Any], source: str, where: str) -> _TrackShell:
    return cfgmod.build(_TrackShell, data, source, where)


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


# --------------------------------------------------------------------------------------------
# grid and lookup kernels
# --------------------------------------------------------------------------------------------
@numba.njit(cache=True, nogil=True)
def bilinear(z: np.ndarray, s0: float, ds: float, y0: float, dy: float, period: float,
             s: float, y: float, out: np.ndarray) -> None:
    """Bilinear lookup of every channel of ``z`` (n_s, n_y, n_c) at (s, y) into ``out`` (n_c,).

    ``period`` > 0: the road repeats along s with that period (a closed loop; s is wrapped into
    [s0, s0 + period)); 0: clamped at the grid edges (edge values continue). Across y always
    clamped. The kernel of :meth:`RoadGrid.height` and of the tyre's contact grid; call it from a
    numba loop with the grid's flat arrays.
    """
    ns, ny, nc = z.shape
    if period > 0.0:
        s = s0 + (s - s0) % period
    fs = (s - s0) / ds
    fy = (y - y0) / dy
    fs = min(max(fs, 0.0), ns - 1.0)
    fy = min(max(fy, 0.0), ny - 1.0)
    i = min(int(fs), ns - 2) if ns > 1 else 0
    j = min(int(fy), ny - 2) if ny > 1 else 0
    ts = fs - i
    ty = fy - j
    i1 = min(i + 1, ns - 1)
    j1 = min(j + 1, ny - 1)
    for c in range(nc):
        out[c] = ((1.0 - ts) * ((1.0 - ty) * z[i, j, c] + ty * z[i, j1, c])
                  + ts * ((1.0 - ty) * z[i1, j, c] + ty * z[i1, j1, c]))


@numba.njit(cache=True, nogil=True)
def bilinear_many(z: np.ndarray, s0: float, ds: float, y0: float, dy: float, period: float,
                  s: np.ndarray, y: np.ndarray, out: np.ndarray) -> None:
    """:func:`bilinear` at every (s[k], y[k]) into ``out[k, :]``."""
    for k in range(s.shape[0]):
        bilinear(z, s0, ds, y0, dy, period, s[k], y[k], out[k])


@dataclass(frozen=True)
class RoadGrid:
    """Sampled road heights ``z`` (n_s, n_y) [m] at ``s_i = s0 + i ds``, ``y_j = y0 + j dy``.

    Attributes:
        z: heights [m], C-contiguous float64, samples along s on axis 0.
        s0, ds: first s [m] and spacing along the track [m].
        y0, dy: first y (rightmost is the last; y rightwards positive) [m] and spacing [m].
        curvature: (n_s,) path curvature [1/m] (left turn positive), zeros for a straight track.
        name: label.
        period: 0 for an open road (clamped beyond the ends), or the loop length [m] of a closed
            loop, ``ds (n_s - 1)``: lookups wrap and the last row equals the first.
    """

    z: np.ndarray
    s0: float
    ds: float
    y0: float
    dy: float
    curvature: np.ndarray
    name: str = ""
    period: float = 0.0

    def __post_init__(self) -> None:
        z = np.ascontiguousarray(self.z, dtype=np.float64)
        if z.ndim != 2 or z.shape[0] < 2 or z.shape[1] < 1:
            raise RoadError(f"road {self.name!r}: z must be (n_s >= 2, n_y >= 1), got {z.shape}")
        if not (self.ds > 0 and self.dy > 0):
            raise RoadError(f"road {self.name!r}: ds and dy must be > 0")
        if not np.all(np.isfinite(z)):
            raise RoadError(f"road {self.name!r}: z contains NaN/inf")
        curv = np.ascontiguousarray(self.curvature, dtype=np.float64)
        if curv.shape != (z.shape[0],):
            raise RoadError(f"road {self.name!r}: curvature must have shape ({z.shape[0]},)")
        if self.period != 0.0 and not math.isclose(self.period, self.ds * (z.shape[0] - 1),
                                                    rel_tol=1e-9):
            raise RoadError(f"road {self.name!r}: period must be 0 or ds (n_s - 1) = "
                            f"{self.ds * (z.shape[0] - 1)}, got {self.period}")
        object.__setattr__(self, "z", z)
        object.__setattr__(self, "curvature", curv)

    @property
    def s(self) -> np.ndarray:
        """(n_s,) s coordinates [m]."""
        return self.s0 + self.ds * np.arange(self.z.shape[0])

    @property
    def y(self) -> np.ndarray:
        """(n_y,) y coordinates [m] (ascending, rightwards)."""
        return self.y0 + self.dy * np.arange(self.z.shape[1])

    @property
    def length(self) -> float:
        """Length covered along s [m]."""
        return self.ds * (self.z.shape[0] - 1)

    def height(self, s: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Bilinear height z(s, y) [m], vectorised (broadcasts s and y)."""
        sb, yb = np.broadcast_arrays(np.asarray(s, float), np.asarray(y, float))
        shape = sb.shape
        sf = np.ascontiguousarray(sb.ravel())
        yf = np.ascontiguousarray(yb.ravel())
        out = np.empty((sf.shape[0], 1))
        bilinear_many(self.z[:, :, None], self.s0, self.ds, self.y0, self.dy, self.period, sf,
                      yf, out)
        return out[:, 0].reshape(shape)

    def profile(self, y: float) -> np.ndarray:
        """(n_s,) height along the wheel path at lateral position ``y`` [m] (linear across y)."""
        fy = min(max((y - self.y0) / self.dy, 0.0), self.z.shape[1] - 1.0)
        j = min(int(fy), max(self.z.shape[1] - 2, 0))
        t = fy - j
        j1 = min(j + 1, self.z.shape[1] - 1)
        return (1.0 - t) * self.z[:, j] + t * self.z[:, j1]


@dataclass(frozen=True)
class Track:
    """A composed track: its config, the road grid and where each section starts.

    Attributes:
        config: the :class:`TrackConfig` it was built from.
        grid: the road heights.
        section_start: (n_sections,) s at the start of each section [m]; section_end likewise.
    """

    config: TrackConfig
    grid: RoadGrid
    section_start: np.ndarray
    section_end: np.ndarray

    @property
    def name(self) -> str:
        return self.config.name

    def section_at(self, s: float) -> str:
        """Name of the section at distance ``s`` [m] (wrapped on a loop, else first/last
        beyond the ends)."""
        if self.grid.period > 0:
            s = s % self.grid.period
        k = int(np.searchsorted(self.section_end, s, side="right"))
        sec = self.config.sections[min(k, len(self.config.sections) - 1)]
        return sec.name


# --------------------------------------------------------------------------------------------
# generation
# --------------------------------------------------------------------------------------------
_NODES_PER_DECADE = 48


def random_field(n_s: int, ds: float, y: np.ndarray, band: tuple[float, float],
                 coherence: Coherence, rng: np.random.Generator, waviness: float = 2.0,
                 gd_n0: float = 1.0, periodic: bool = False) -> np.ndarray:
    """(n_s, n_y) Gaussian ISO 8608-shaped field with Gd(n0) = ``gd_n0`` and the coherence model.

    See the module docstring for the construction. ``y`` are the lane positions [m].
    ``periodic``: period ``(n_s - 1) ds`` (the last row equals the first), else an FFT length of
    the next power of two is used and truncated.
    """
    n_fft = n_s - 1 if periodic else int(2 ** math.ceil(math.log2(max(n_s, 16))))
    freqs = np.fft.rfftfreq(n_fft, d=ds)
    dn = 1.0 / (n_fft * ds)
    lo, hi = band
    kk = np.nonzero((freqs >= lo) & (freqs <= hi))[0]
    ny = y.shape[0]
    spec = np.zeros((freqs.shape[0], ny), dtype=np.complex128)
    if kk.size == 0:
        raise RoadError(f"band {band} contains no FFT bin (track too short for n_min)")
    amp = n_fft * np.sqrt(iso8608_psd(freqs[kk], gd_n0, waviness) * dn / 2.0)
    xi = (rng.standard_normal((kk.size, ny)) + 1j * rng.standard_normal((kk.size, ny))) / math.sqrt(
        2.0)
    # coherence factor at log-spaced nodes; each bin uses its nearest node (log distance)
    n_nodes = max(2, math.ceil(_NODES_PER_DECADE * math.log10(hi / lo)) + 1)
    nodes = np.geomspace(lo, hi, n_nodes)
    idx = np.clip(np.rint((np.log(freqs[kk]) - math.log(lo)) / math.log(hi / lo) * (n_nodes - 1)),
                  0, n_nodes - 1).astype(int)
    sep = np.abs(y[:, None] - y[None, :])
    for m in np.unique(idx):
        gam = coherence.gamma(nodes[m], sep, waviness)
        lam, vec = np.linalg.eigh(gam)
        fac = vec * np.sqrt(np.clip(lam, 0.0, None))[None, :]
        sel = idx == m
        spec[kk[sel]] = amp[sel, None] * (xi[sel] @ fac.T)
    z = np.fft.irfft(spec, n=n_fft, axis=0)
    if periodic:
        return np.concatenate([z, z[:1]], axis=0)
    return z[:n_s]


def _section_edges(cfg: TrackConfig) -> tuple[np.ndarray, np.ndarray]:
    lengths = np.array([sec.length for sec in cfg.sections])
    end = np.cumsum(lengths)
    return end - lengths, end


def _roughness_envelope(cfg: TrackConfig, s: np.ndarray) -> np.ndarray:
    """sqrt(Gd(n0)) along s, linearly cross-faded over ``blend`` at section boundaries."""
    start, end = _section_edges(cfg)
    amp = np.zeros(s.shape)
    for sec, a, b in zip(cfg.sections, start, end, strict=True):
        amp[(s >= a) & (s < b)] = math.sqrt(sec.roughness)
    amp[s >= end[-1]] = math.sqrt(cfg.sections[-1].roughness)
    nb = round(cfg.blend / cfg.ds)
    if nb > 1:
        ker = np.ones(nb) / nb
        if cfg.loop:  # wrap: the last section blends into the first across the lap joint
            padded = np.concatenate([amp[-nb - 1:-1], amp, amp[1:nb + 1]])
        else:
            padded = np.concatenate([np.full(nb, amp[0]), amp, np.full(nb, amp[-1])])
        amp = np.convolve(padded, ker, mode="same")[nb:-nb]
    return amp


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


def build_track(cfg: TrackConfig) -> Track:
    """Compose the road grid of ``cfg``: random field x roughness envelope + obstacles."""
    n_s = round(cfg.length / cfg.ds) + 1
    n_y = round(cfg.width / cfg.dy) + 1
    s = cfg.ds * np.arange(n_s)
    y = -0.5 * (n_y - 1) * cfg.dy + cfg.dy * np.arange(n_y)
    seq = np.random.SeedSequence(cfg.seed)
    field_seed, obstacle_seed = seq.spawn(2)
    z = np.zeros((n_s, n_y))
    env = _roughness_envelope(cfg, s)
    if np.any(env > 0):
        try:
            unit = random_field(n_s, cfg.ds, y, cfg.band, cfg.coherence,
                                np.random.default_rng(field_seed), cfg.waviness, 1.0, cfg.loop)
        except RoadError as exc:
            raise RoadError(f"track {cfg.name!r}: {exc}") from None
        z += env[:, None] * unit
    start, end = _section_edges(cfg)
    ob_rngs = obstacle_seed.spawn(len(cfg.sections))
    for sec, a, b, sq in zip(cfg.sections, start, end, ob_rngs, strict=True):
        rng = np.random.default_rng(sq)
        for ob in sec.obstacles:
            add_obstacle(z, s, y, ob, float(a), float(b), rng)
    if cfg.loop:
        z[-1] = z[0]
    grid = RoadGrid(z=z, s0=0.0, ds=cfg.ds, y0=float(y[0]), dy=cfg.dy,
                    curvature=np.zeros(n_s), name=cfg.name,
                    period=cfg.ds * (n_s - 1) if cfg.loop else 0.0)
    return Track(config=cfg, grid=grid, section_start=start, section_end=end)


# --------------------------------------------------------------------------------------------
# config file
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TracksFile:
    """Contents of ``tracks.yaml``: the tracks by name and the default track's name."""

    tracks: dict[str, TrackConfig]
    default: str
    source: str = ""

    def get(self, name: str | None = None) -> TrackConfig:
        """The track config ``name`` (default track if ``None``); ``RoadError`` names the file."""
        key = self.default if name is None else name
        try:
            return self.tracks[key]
        except KeyError:
            raise RoadError(f"{self.source}: no track {key!r}; available: "
                            f"{', '.join(sorted(self.tracks))}") from None


def tracks_from_dict(data: Any, source: str = "<config>") -> TracksFile:
    """Parse a tracks mapping ``{default: NAME, tracks: {NAME: {...}}}`` (other keys allowed by
    other consumers of the file are listed in ``_OTHER_TOP_KEYS``)."""
    if not isinstance(data, dict):
        raise cfgmod.ConfigError(f"{source}: expected a mapping at the top level")
    unknown = [k for k in data if k not in ("default", "tracks", *_OTHER_TOP_KEYS)]
    if unknown:
        raise cfgmod.ConfigError(f"{source}: unknown key {unknown[0]}; allowed keys: "
                                 f"{', '.join(('default', 'tracks', *_OTHER_TOP_KEYS))}")
    raw = data.get("tracks")
    if not isinstance(raw, dict) or not raw:
        raise cfgmod.ConfigError(f"{source}: tracks must be a non-empty mapping")
    tracks = {}
    for name, tdata in raw.items():
        tdata = {"name": name, **(tdata or {})}
        tracks[name] = TrackConfig.from_dict(tdata, source, f"tracks.{name}")
    default = data.get("default", next(iter(tracks)))
    if default not in tracks:
        raise cfgmod.ConfigError(f"{source}: default track {default!r} is not in tracks")
    return TracksFile(tracks=tracks, default=default, source=source)


_OTHER_TOP_KEYS: tuple[str, ...] = ("driver", "schema_version", "vpg")


def load_tracks(path: str | Path = DEFAULT_TRACKS_FILE) -> TracksFile:
    """Read and validate a tracks YAML file (default: ``config/tracks.yaml``)."""
    return tracks_from_dict(cfgmod.load_yaml(path), source=str(path))


def load_track(name: str | None = None, path: str | Path = DEFAULT_TRACKS_FILE) -> Track:
    """Build the track ``name`` (default track if ``None``) from a tracks YAML file."""
    return build_track(load_tracks(path).get(name))
