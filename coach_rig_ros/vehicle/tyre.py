r"""Tyre model for the virtual proving ground: 295/80R22.5 at ≈ 8 bar (thesis 3.1.1).

The thesis drove its coach with FTire (of a 315/80R22.5, as no model of the real tyres existed);
this is a much simpler semi-empirical tyre with the effects that matter for durability loads:

**1. Enveloping (effective road).** A tyre does not follow the road at one point: it envelopes
obstacles shorter than its footprint. The road is filtered once per tyre type into a
:class:`ContactGrid` holding, on the road's (s, y) grid, the effective height ``w`` [m], its
derivative ``dw/ds`` [-] and the effective forward slope ``tan β`` [-]. The filter is the
*tandem elliptical cam* of Schmeitz (2004, "A semi-empirical three-dimensional model of the
pneumatic tyre rolling over arbitrarily uneven road surfaces", TU Delft; also Pacejka, *Tyre and
Vehicle Dynamics*, 3rd ed., §10.5): a cam whose lower contour is the super-ellipse

.. math:: z_c(\xi) = b_e\left(1 - \left(1 - |\xi/a_e|^{c_e}\right)^{1/c_e}\right),
          \quad |\xi| \le a_e

rests on the profile ``h`` along each lateral line; its lowest point is at

.. math:: w_{cam}(x) = \max_{|\xi| \le a_e}\left[h(x+\xi) - z_c(\xi)\right]

and two such cams ``l_s`` apart (front and rear of the footprint) give

.. math:: w(x) = \tfrac12\left[w_{cam}(x + l_s/2) + w_{cam}(x - l_s/2)\right],\qquad
          \tan\beta(x) = \left[w_{cam}(x + l_s/2) - w_{cam}(x - l_s/2)\right] / l_s

averaged over ``n_lines`` lateral lines spread over the tread (both tyres of a twin). Documented
behaviour (tested): a step of height H becomes a monotone ramp from 0 to H over
:math:`\approx l_s + \sqrt{2 b_e H}` (0.34 m for H = 20 mm with the defaults; finite slope
instead of an infinite one), and a cleat much shorter than the footprint is attenuated — for a
20 mm × 20 mm cleat the effective peak height is ≈ 12 mm spread over ≈ 0.5 m, and the peak
dynamic wheel load of a quarter car crossing it at 30 km/h is ≈ 23 kN against ≈ 118 kN for the
point follower (test_tyre.py). ``model: point`` switches the filter off
(``w = h``, ``tan β = dh/ds``: a point follower, for comparison).

**2. Vertical force** normal to the effective plane, with lift-off. Deflection and its rate:

.. math:: \rho = r_0 - (z_w - w)\cos\beta,\qquad
          \dot\rho = -(\dot z_w - V\,\mathrm{d}w/\mathrm{d}s)\cos\beta

.. math:: N = \max\left(0,\ k\rho + c\dot\rho\right)\ \text{if}\ \rho > 0,\ \text{else}\ 0

(no tensile force). The force acts along the plane normal: vertical component
:math:`F_z = N\cos\beta`, horizontal :math:`-N\sin\beta` (backwards when climbing: the
longitudinal spindle-force content of obstacles that the thesis's model under-predicted).

**3. Slip forces** (Magic-Formula-style, combined slip on a friction circle). Transient slips
:math:`\kappa'` (longitudinal) and :math:`\alpha'` (lateral, ≈ tan α) are states with first-order
relaxation (the first-order transient model of Pacejka, *Tyre and Vehicle Dynamics*, ch. 7):

.. math:: \sigma_\kappa \dot\kappa' + |V|\kappa' = V_{sx} = \Omega r_e - V,\qquad
          \sigma_\alpha \dot\alpha' + |V|\alpha' = V_{sy}

so in steady state :math:`\kappa' = (\Omega r_e - V)/|V|` and :math:`\alpha' = V_{sy}/|V|`, and a
slip step is followed with the spatial lag :math:`1 - e^{-x/\sigma}` (``x`` = distance rolled);
at standstill the states integrate slip velocity (tyre deflection, no singularity). With load-
dependent stiffnesses :math:`C_\kappa(N) = C_{\kappa 0}(N/F_{z0})^{q_\kappa}` [N per unit slip]
and :math:`C_\alpha(N) = C_{\alpha 0}(N/F_{z0})^{q_\alpha}` [N/rad], the normalised slips
:math:`s_x = C_\kappa\kappa'/(\mu N)`, :math:`s_y = C_\alpha\alpha'/(\mu N)`,
:math:`s = \sqrt{s_x^2 + s_y^2}` give

.. math:: F = \mu N \sin\left(C \arctan(s / C)\right),\qquad
          F_{long} = F s_x / s,\quad F_{lat} = -F s_y / s

so that :math:`\partial F_{long}/\partial\kappa = C_\kappa`, :math:`\partial F_{lat}/\partial\alpha
= -C_\alpha` at zero slip (the configured stiffnesses are the initial slopes exactly), the peak is
:math:`\mu N` and the sliding value :math:`\mu N \sin(C\pi/2)`. Rolling resistance is a moment
on the wheel, :math:`M_{rr} = -f_r N r_l \tanh(V / 0.1\,\mathrm{m/s})` (MF's :math:`M_y`), so
a free-rolling wheel settles at the small braking slip whose force is :math:`-f_r N`.

**4. Rolling radius** :math:`r_e = r_0 - f_e\rho` (``f_e`` ≈ 1/3 for radial tyres: the belt is
nearly inextensible, so the effective radius drops by about a third of the deflection).

**Axes and signs.** Inputs are in the wheel-heading frame: ``v_fwd`` [m/s] forward speed of the
wheel centre along the wheel heading (> 0 driving forwards), ``v_lat`` [m/s] its lateral velocity,
rightwards positive, ``omega`` [rad/s] spin, positive rolling forwards, ``z_w``/``zdot_w`` wheel
centre height above the road datum [m] and its rate. Outputs are in the project's vehicle axes
resolved in the wheel-heading frame: ``fx`` [N] **rearwards** positive, ``fy`` [N] rightwards,
``fz`` [N] upwards (forces *on the wheel*), ``t_spin`` [N m] torque on the wheel about its spin
axis, positive accelerating forward rolling (:math:`-F_{long} r_l + M_{rr}`, ``r_l = r0 - ρ``).

**Loop API.** :func:`tyre_step` (numba) evaluates all tyres of a vehicle in one call: bilinear
lookup of the contact grid at each contact point, forces and slip-state derivatives into
preallocated arrays; parameters are rows of :meth:`TyreParams.as_array` (columns ``P_*``), outputs
columns ``OUT_*``. :class:`Tyre` wraps it for single evaluations and tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numba
import numpy as np

from coach_rig_ros import config as cfgmod
from coach_rig_ros.channels import config_dir
from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.vehicle.road import RoadGrid, bilinear

DEFAULT_TYRE_FILE = config_dir() / "tyre.yaml"


class TyreError(CoachRigError):
    """Invalid tyre parameters or tyre evaluation input; the message names the key/tyre."""


# parameter-vector columns (per tyre position, count of twin tyres already folded in)
P_R0, P_K, P_C, P_FZ0, P_CK, P_CA, P_QK, P_QA, P_MU, P_SHAPE, P_SIGK, P_SIGA, P_FRR, P_FE = range(
    14)
N_PARAMS = 14
# output columns
OUT_FX, OUT_FY, OUT_FZ, OUT_TSPIN, OUT_DEFLECTION, OUT_RE, OUT_LOAD = range(7)
N_OUT = 7
# contact-grid channels
C_W, C_DWDS, C_TANB = range(3)


@dataclass(frozen=True)
class Enveloping(ConfigModel):
    """Enveloping filter parameters (module docstring, section 1).

    Attributes:
        model: ``tandem_cam`` or ``point`` (no enveloping).
        a_e: cam super-ellipse half-length [m]; b_e: its half-height [m]; c_e: exponent [-].
        l_s: distance between the two cams of the tandem [m].
        n_lines: lateral lines averaged across the tread (per tyre of a twin).
    """

    model: Literal["tandem_cam", "point"] = "tandem_cam"
    a_e: float = 0.522
    b_e: float = 0.522
    c_e: float = 2.0
    l_s: float = 0.20
    n_lines: int = 3

    def validate(self) -> None:
        for n in ("a_e", "b_e", "c_e", "l_s"):
            if not getattr(self, n) > 0:
                raise ValueError(f"{n} must be > 0, got {getattr(self, n)}")
        if self.n_lines < 1:
            raise ValueError(f"n_lines must be >= 1, got {self.n_lines}")


@dataclass(frozen=True)
class TyreParams(ConfigModel):
    """One tyre position (single or twin) — see ``config/tyre.yaml`` for values and reasoning.

    Attributes (per single tyre; ``count`` tyres side by side act in parallel):
        name: label.
        count: tyres at this position (1 single, 2 twin); twin_spacing: their centre distance [m].
        unloaded_radius r0 [m]; width: tread width [m].
        radial_stiffness k [N/m]; radial_damping c [N s/m].
        nominal_load Fz0 [N]: load at which the slip stiffnesses are given.
        longitudinal_stiffness C_κ0 [N per unit slip]; cornering_stiffness C_α0 [N/rad].
        load_exponent_kappa q_κ, load_exponent_alpha q_α [-]: C(N) = C0 (N/Fz0)^q.
        friction μ [-]; shape: Magic-Formula shape factor C [-] (1 < C < 2).
        relaxation_long σ_κ [m]; relaxation_lat σ_α [m].
        rolling_resistance f_r [-]; rolling_radius_factor f_e [-] (r_e = r0 - f_e ρ).
        envelope: :class:`Enveloping`.
    """

    name: str = "tyre"
    count: int = 1
    twin_spacing: float = 0.0
    unloaded_radius: float = 0.522
    width: float = 0.295
    radial_stiffness: float = 0.95e6
    radial_damping: float = 2.0e3
    nominal_load: float = 30.0e3
    longitudinal_stiffness: float = 3.0e5
    cornering_stiffness: float = 2.1e5
    load_exponent_kappa: float = 1.0
    load_exponent_alpha: float = 0.7
    friction: float = 0.8
    shape: float = 1.4
    relaxation_long: float = 0.3
    relaxation_lat: float = 0.6
    rolling_resistance: float = 0.006
    rolling_radius_factor: float = 1.0 / 3.0
    envelope: Enveloping = field(default_factory=Enveloping)

    def validate(self) -> None:
        for n in ("unloaded_radius", "width", "radial_stiffness", "nominal_load",
                  "longitudinal_stiffness", "cornering_stiffness", "friction",
                  "relaxation_long", "relaxation_lat"):
            if not getattr(self, n) > 0:
                raise ValueError(f"{n} must be > 0, got {getattr(self, n)}")
        for n in ("radial_damping", "rolling_resistance", "rolling_radius_factor",
                  "twin_spacing", "load_exponent_kappa", "load_exponent_alpha"):
            if not getattr(self, n) >= 0:
                raise ValueError(f"{n} must be >= 0, got {getattr(self, n)}")
        if self.count not in (1, 2):
            raise ValueError(f"count must be 1 or 2, got {self.count}")
        if self.count == 2 and self.twin_spacing < self.width:
            raise ValueError(f"twin_spacing {self.twin_spacing} must be >= width {self.width}")
        if not 1.0 < self.shape < 2.0:
            raise ValueError(f"shape must be in (1, 2), got {self.shape}")

    def static_deflection(self, load: float) -> float:
        """Static radial deflection ρ = Fz / (count k) [m] under ``load`` [N] on the position."""
        return load / (self.count * self.radial_stiffness)

    def as_array(self) -> np.ndarray:
        """(N_PARAMS,) float64 parameter row for the kernels (count folded into k, c, Fz0, C)."""
        n = float(self.count)
        p = np.zeros(N_PARAMS)
        p[P_R0] = self.unloaded_radius
        p[P_K] = n * self.radial_stiffness
        p[P_C] = n * self.radial_damping
        p[P_FZ0] = n * self.nominal_load
        p[P_CK] = n * self.longitudinal_stiffness
        p[P_CA] = n * self.cornering_stiffness
        p[P_QK] = self.load_exponent_kappa
        p[P_QA] = self.load_exponent_alpha
        p[P_MU] = self.friction
        p[P_SHAPE] = self.shape
        p[P_SIGK] = self.relaxation_long
        p[P_SIGA] = self.relaxation_lat
        p[P_FRR] = self.rolling_resistance
        p[P_FE] = self.rolling_radius_factor
        return p

    def lateral_lines(self) -> np.ndarray:
        """Lateral offsets [m] of the enveloping lines relative to the wheel-position centre."""
        n = self.envelope.n_lines
        one = (np.arange(n) + 0.5) / n * self.width - 0.5 * self.width
        if self.count == 1:
            return one
        h = 0.5 * self.twin_spacing
        return np.concatenate([one - h, one + h])


@dataclass(frozen=True)
class TyreSet:
    """Tyre positions from ``tyre.yaml`` by name (e.g. ``front``, ``drive``)."""

    tyres: dict[str, TyreParams]
    source: str = ""

    def get(self, name: str) -> TyreParams:
        try:
            return self.tyres[name]
        except KeyError:
            raise TyreError(f"{self.source}: no tyre position {name!r}; available: "
                            f"{', '.join(sorted(self.tyres))}") from None


def load_tyres(path: str | Path = DEFAULT_TYRE_FILE) -> TyreSet:
    """Read ``tyre.yaml``: ``{tyres: {POSITION: {TyreParams keys}}}`` (YAML merge keys allowed)."""
    data = cfgmod.load_yaml(path)
    src = str(path)
    if not isinstance(data, dict) or not isinstance(data.get("tyres"), dict):
        raise cfgmod.ConfigError(f"{src}: expected a top-level mapping 'tyres'")
    unknown = [k for k in data if k not in ("tyres", "schema_version", "templates")]
    if unknown:
        raise cfgmod.ConfigError(f"{src}: unknown key {unknown[0]}; allowed keys: "
                                 "schema_version, templates, tyres")
    tyres = {name: TyreParams.from_dict({"name": name, **(d or {})}, src, f"tyres.{name}")
             for name, d in data["tyres"].items()}
    return TyreSet(tyres=tyres, source=src)


# --------------------------------------------------------------------------------------------
# enveloping: contact grid
# --------------------------------------------------------------------------------------------
@numba.njit(cache=True, nogil=True)
def _cam_envelope(h: np.ndarray, ds: float, a_e: float, b_e: float, c_e: float,
                  periodic: bool) -> np.ndarray:
    """w_cam(x) = max_{|ξ|<=a_e} [h(x+ξ) - z_c(ξ)] on the samples of ``h`` (edges clamped, or
    wrapped when ``periodic``: then h[-1] is h[0] and the period is n - 1 samples)."""
    n = h.shape[0]
    m = int(a_e / ds)
    zc = np.empty(2 * m + 1)
    for k in range(-m, m + 1):
        r = min(abs(k * ds) / a_e, 1.0)
        zc[k + m] = b_e * (1.0 - (1.0 - r**c_e) ** (1.0 / c_e))
    out = np.empty(n)
    for i in range(n):
        best = -1e300
        for k in range(-m, m + 1):
            if periodic:
                j = (i + k) % (n - 1)
            else:
                j = min(max(i + k, 0), n - 1)
            v = h[j] - zc[k + m]
            if v > best:
                best = v
        out[i] = best
    return out


@dataclass(frozen=True)
class ContactGrid:
    """Effective road of one tyre type on the road grid: ``data`` (n_s, n_y, 3) with channels
    ``C_W`` (effective height [m]), ``C_DWDS`` (dw/ds [-]), ``C_TANB`` (tan β [-])."""

    data: np.ndarray
    s0: float
    ds: float
    y0: float
    dy: float
    model: str
    period: float = 0.0

    def lookup(self, s: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """(…, 3) bilinear lookup of (w, dw/ds, tan β) at contact points (s, y)."""
        sb, yb = np.broadcast_arrays(np.asarray(s, float), np.asarray(y, float))
        out = np.empty((sb.size, 3))
        for k, (sk, yk) in enumerate(zip(sb.ravel(), yb.ravel(), strict=True)):
            bilinear(self.data, self.s0, self.ds, self.y0, self.dy, self.period, float(sk),
                     float(yk), out[k])
        return out.reshape((*sb.shape, 3))


def envelop(grid: RoadGrid, tyre: TyreParams) -> ContactGrid:
    """Filter ``grid`` into the :class:`ContactGrid` of ``tyre`` (module docstring, section 1)."""
    env = tyre.envelope
    ds = grid.ds
    n_s, n_y = grid.z.shape
    periodic = grid.period > 0.0
    if env.model == "tandem_cam":
        if env.a_e < 2 * ds or env.l_s < 2 * ds:
            raise TyreError(f"tyre {tyre.name!r}: road spacing ds = {ds} m too coarse for the "
                            f"enveloping cam (a_e = {env.a_e}, l_s = {env.l_s})")
        s = grid.s
        w_lanes = np.empty((n_s, n_y))
        t_lanes = np.empty((n_s, n_y))
        half = 0.5 * env.l_s
        for j in range(n_y):
            cam = _cam_envelope(grid.z[:, j], ds, env.a_e, env.b_e, env.c_e, periodic)
            per = grid.period if periodic else None
            front = np.interp(s + half, s, cam, period=per)
            rear = np.interp(s - half, s, cam, period=per)
            w_lanes[:, j] = 0.5 * (front + rear)
            t_lanes[:, j] = (front - rear) / env.l_s
    else:
        w_lanes = grid.z.copy()
        t_lanes = _ds_derivative(grid.z, ds, periodic)
    # lateral average over the tread lines (linear across y, clamped at the grid edges)
    y = grid.y
    lines = tyre.lateral_lines()
    w = np.zeros((n_s, n_y))
    tb = np.zeros((n_s, n_y))
    for eta in lines:
        yq = np.clip(y + eta, y[0], y[-1])
        fy = (yq - y[0]) / grid.dy
        j0 = np.minimum(np.floor(fy).astype(int), max(n_y - 2, 0))
        j1 = np.minimum(j0 + 1, n_y - 1)
        t = fy - j0
        w += (1.0 - t) * w_lanes[:, j0] + t * w_lanes[:, j1]
        tb += (1.0 - t) * t_lanes[:, j0] + t * t_lanes[:, j1]
    w /= lines.size
    tb /= lines.size
    data = np.empty((n_s, n_y, 3))
    data[:, :, C_W] = w
    data[:, :, C_DWDS] = _ds_derivative(w, ds, periodic)
    data[:, :, C_TANB] = tb
    if periodic:
        data[-1] = data[0]  # exact (np.interp with a period rounds differently at the ends)
    return ContactGrid(data=np.ascontiguousarray(data), s0=grid.s0, ds=ds, y0=grid.y0,
                       dy=grid.dy, model=env.model, period=grid.period)


def _ds_derivative(z: np.ndarray, ds: float, periodic: bool) -> np.ndarray:
    """Central difference along axis 0 (wrapped for a loop whose last row is its first)."""
    if not periodic:
        return np.gradient(z, ds, axis=0)
    core = z[:-1]
    d = (np.roll(core, -1, axis=0) - np.roll(core, 1, axis=0)) / (2.0 * ds)
    return np.concatenate([d, d[:1]], axis=0)


# --------------------------------------------------------------------------------------------
# force kernels
# --------------------------------------------------------------------------------------------
@numba.njit(cache=True, nogil=True)
def slip_force(p: np.ndarray, load: float, kappa: float, alpha: float) -> tuple[float, float]:
    """Combined-slip (F_long forward +, F_lat rightwards +) [N] at normal load ``load`` [N]."""
    if load <= 0.0:
        return 0.0, 0.0
    ratio = load / p[P_FZ0]
    ck = p[P_CK] * ratio ** p[P_QK]
    ca = p[P_CA] * ratio ** p[P_QA]
    mun = p[P_MU] * load
    sx = ck * kappa / mun
    sy = ca * alpha / mun
    s = math.sqrt(sx * sx + sy * sy)
    if s < 1e-12:
        return ck * kappa, -ca * alpha
    c = p[P_SHAPE]
    f = mun * math.sin(c * math.atan(s / c))
    return f * sx / s, -f * sy / s


@numba.njit(cache=True, nogil=True)
def tyre_eval(p: np.ndarray, w: float, dwds: float, tanb: float, z_w: float, zdot_w: float,
              omega: float, v_fwd: float, v_lat: float, kappa: float, alpha: float,
              out: np.ndarray, dstate: np.ndarray) -> None:
    """Forces of one tyre position into ``out`` (N_OUT,), d(κ', α')/dt into ``dstate`` (2,).

    ``p``: parameter row (:meth:`TyreParams.as_array`); (w, dwds, tanb): effective road at the
    contact point; other arguments as in the module docstring.
    """
    cosb = 1.0 / math.sqrt(1.0 + tanb * tanb)
    sinb = tanb * cosb
    rho = p[P_R0] - (z_w - w) * cosb
    rhodot = -(zdot_w - v_fwd * dwds) * cosb
    load = 0.0
    if rho > 0.0:
        load = max(0.0, p[P_K] * rho + p[P_C] * rhodot)
    rho_c = min(max(rho, 0.0), p[P_R0])
    r_e = p[P_R0] - p[P_FE] * rho_c
    r_l = p[P_R0] - rho_c
    f_long, f_lat = slip_force(p, load, kappa, alpha)
    m_rr = -p[P_FRR] * load * r_l * math.tanh(v_fwd / 0.1)
    f_obst = -load * sinb
    out[OUT_FX] = -(f_long + f_obst)
    out[OUT_FY] = f_lat
    out[OUT_FZ] = load * cosb
    out[OUT_TSPIN] = -f_long * r_l + m_rr
    out[OUT_DEFLECTION] = rho
    out[OUT_RE] = r_e
    out[OUT_LOAD] = load
    speed = abs(v_fwd)
    dstate[0] = (omega * r_e - v_fwd - speed * kappa) / p[P_SIGK]
    dstate[1] = (v_lat - speed * alpha) / p[P_SIGA]


@numba.njit(cache=True, nogil=True)
def tyre_step(contacts: tuple[np.ndarray, ...], s0: float, ds: float, y0: float, dy: float,
              period: float, grid_index: np.ndarray, params: np.ndarray, s_c: np.ndarray,
              y_c: np.ndarray, z_w: np.ndarray, zdot_w: np.ndarray, omega: np.ndarray,
              v_fwd: np.ndarray, v_lat: np.ndarray, slip: np.ndarray, out: np.ndarray,
              dslip: np.ndarray) -> None:
    """All tyre positions of a vehicle in one call (the integration-loop kernel).

    ``contacts``: tuple of :attr:`ContactGrid.data` arrays (one per tyre type, all on the same
    road grid ``s0, ds, y0, dy, period``); tyre ``k`` reads ``contacts[grid_index[k]]``.
    Arrays of length n (tyre positions): contact-point track coordinates ``s_c``, ``y_c`` [m]
    (below the wheel centres), wheel-centre height ``z_w`` [m] and rate [m/s], spin ``omega``
    [rad/s], wheel-frame velocities ``v_fwd``, ``v_lat`` [m/s]; ``params`` (n, N_PARAMS);
    ``slip`` (n, 2) states (κ', α'). Writes ``out`` (n, N_OUT) and ``dslip`` (n, 2) =
    d(κ', α')/dt [1/s].
    """
    road = np.empty(3)
    for k in range(s_c.shape[0]):
        bilinear(contacts[grid_index[k]], s0, ds, y0, dy, period, s_c[k], y_c[k], road)
        tyre_eval(params[k], road[0], road[1], road[2], z_w[k], zdot_w[k], omega[k], v_fwd[k],
                  v_lat[k], slip[k, 0], slip[k, 1], out[k], dslip[k])


# --------------------------------------------------------------------------------------------
# convenience wrapper
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TyreOutput:
    """Forces and state derivatives of one evaluation (axes: module docstring).

    Attributes: fx (rearwards +), fy (rightwards +), fz (up) [N]; t_spin [N m]; deflection ρ [m];
    rolling_radius r_e [m]; load N normal to the effective plane [N]; dkappa, dalpha [1/s].
    """

    fx: float
    fy: float
    fz: float
    t_spin: float
    deflection: float
    rolling_radius: float
    load: float
    dkappa: float
    dalpha: float


class Tyre:
    """One tyre position with its parameters (a thin wrapper of :func:`tyre_eval`)."""

    def __init__(self, params: TyreParams) -> None:
        self.params = params
        self._p = params.as_array()
        self._out = np.zeros(N_OUT)
        self._ds = np.zeros(2)

    def evaluate(self, z_w: float, zdot_w: float = 0.0, omega: float = 0.0, v_fwd: float = 0.0,
                 v_lat: float = 0.0, kappa: float = 0.0, alpha: float = 0.0,
                 road: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> TyreOutput:
        """Evaluate at a wheel state; ``road`` = (w, dw/ds, tan β) of the effective road."""
        tyre_eval(self._p, road[0], road[1], road[2], z_w, zdot_w, omega, v_fwd, v_lat, kappa,
                  alpha, self._out, self._ds)
        o = self._out
        return TyreOutput(fx=float(o[OUT_FX]), fy=float(o[OUT_FY]), fz=float(o[OUT_FZ]),
                          t_spin=float(o[OUT_TSPIN]), deflection=float(o[OUT_DEFLECTION]),
                          rolling_radius=float(o[OUT_RE]), load=float(o[OUT_LOAD]),
                          dkappa=float(self._ds[0]), dalpha=float(self._ds[1]))

    def steady_slip_forces(self, kappa: np.ndarray | float, alpha: np.ndarray | float,
                           load: float) -> tuple[np.ndarray, np.ndarray]:
        """Steady-state (F_long forward +, F_lat rightwards +) [N] over slip arrays at ``load``."""
        kb, ab = np.broadcast_arrays(np.asarray(kappa, float), np.asarray(alpha, float))
        fl = np.empty(kb.shape)
        ft = np.empty(kb.shape)
        for idx in np.ndindex(kb.shape):
            fl[idx], ft[idx] = slip_force(self._p, load, float(kb[idx]), float(ab[idx]))
        return fl, ft

    def with_envelope(self, **changes: Any) -> Tyre:
        """A copy with changed :class:`Enveloping` fields (e.g. ``model="point"``)."""
        return Tyre(replace(self.params, envelope=replace(self.params.envelope, **changes)))
