r"""Virtual proving ground: the coach in road mode on its tyres over a track, with a driver.

The simulator (:class:`~coach_rig_ros.vehicle.integrator.Simulator`, ``mode='road'``: no rig
rods) is driven by the tyre forces of a wheel-force hook evaluated once per output sample
(explicit coupling, forces held over the sample). Everything the hook needs is one numba kernel
(:func:`_hook_kernel`): driver, contact kinematics, tyre forces and the integration of the tyre
states.

**Kinematics (small motion about a translating frame).** The vehicle axes (x rearwards, y
rightwards, z upwards) translate along the straight track at the set speed :math:`V_0`
[m/s]; the multibody states are deviations from that motion, so rigid-body translations of any
size are exact and only the rotations must stay small (the driver keeps the yaw small). Wheel
``w`` with design centre :math:`(x_w, y_w)` and displacement :math:`u_w` from its static
position (:class:`~coach_rig_ros.vehicle.integrator.WheelStates`, static deflection removed)
has its contact point at the track coordinates

.. math:: s_w(t) = s_{start} + V_0 t - x_w - u_{w,x},\qquad y_c = y_w + u_{w,y}

(``s`` forward along the track, ``x_w`` = 0 for the front axle), evaluated at the middle of the
sample interval with the predicted :math:`u + \tfrac h2 \dot u` (this removes the half-sample
lag of the held force to first order). The wheel heading :math:`\psi_w` (rotation about +z,
positive = pointing left) is the rear-axle yaw
:math:`\psi_r = -(u_{RR,x} - u_{RL,x})/(y_{RR} - y_{RL})` (the vehicle's yaw) on the rear and
:math:`\psi_r + \delta` on the front, with the driver's steer angle :math:`\delta`; with
``compliance_steer`` the front carriers' elastic steer (their rotation about z, static toe
removed, relative to :math:`\psi_r`) is added. It is off by default: in road mode the
steering-linkage mode of the front carriers (≈ 4 Hz on the coarse test mesh; in rig mode the
x rods hold it) is damped only by the tyres' longitudinal slip, and feeding its ±0.03 rad into
the cornering forces drives a yaw divergence on rough roads. Wheel-centre velocity
in the heading frame:

.. math:: v_{fwd} = (V_0 - \dot u_x)\cos\psi_w - \dot u_y \sin\psi_w,\qquad
          v_{lat} = (V_0 - \dot u_x)\sin\psi_w + \dot u_y\cos\psi_w

and the wheel-centre height above the road datum is :math:`z_w = r_0 - \rho_{st} + u_{w,z}`
with the static tyre deflection :math:`\rho_{st} = F_{z,st}/k` of the static wheel load
(``static.wheel_loads``), so the tyres carry exactly the static loads at rest. Likewise the
carriers' static compliance steer (toe under the static load) is the aligned straight-ahead
position: headings are measured from it.

**Tyre forces** (:mod:`~coach_rig_ros.vehicle.tyre`: enveloping contact grid, radial force
with lift-off, relaxed combined slip, rolling resistance) in the heading frame ``(f_x``
rearwards, ``f_y`` rightwards, ``f_z)`` go to vehicle axes as
:math:`F_x = f_x\cos\psi_w - f_y\sin\psi_w`, :math:`F_y = f_x\sin\psi_w + f_y\cos\psi_w`,
:math:`F_z = f_z`, applied at the wheel centre (the moment of the longitudinal force about the
wheel centre, carried by drive shafts and brakes, is not applied). Rear positions are twin
tyres when the tyre parameters say so (``count: 2``: stiffnesses add, enveloping lines cover
both tyres).

**Tyre states** per wheel position: spin :math:`\Omega` [rad/s] and the transient slips
:math:`\kappa', \alpha'`, integrated inside the hook over the sample interval with
``tyre_substeps`` explicit-midpoint sub-steps at the held wheel-centre state:

.. math:: I_w\dot\Omega = T_{spin}(\kappa', N) + T_{w},\qquad
          \sigma_\kappa\dot\kappa' + |v_{fwd}|\kappa' = \Omega r_e - v_{fwd},\qquad
          \sigma_\alpha\dot\alpha' + |v_{fwd}|\alpha' = v_{lat}

(spin-slip oscillation ≈ 15–20 Hz, so sub-steps of h/4 keep it accurate); the force handed to
the simulator is the mean over the sub-steps. ``T_w`` is the driver's wheel torque: drive
torque (> 0) split equally over the driven rear wheels (open differential), brake torque
(< 0) over all wheels in proportion to their static loads.

**Driver** (:mod:`~coach_rig_ros.vehicle.driver`), once per sample: speed
:math:`v = V_0 - \bar{\dot u}_{x,rear}`, lateral offset :math:`e_y = \bar u_{y,rear}` of the
rear-axle centre (the reference point of the kinematic single track), heading of the axle
line :math:`\psi_v = (e_y - \bar u_{y,front})/(x_{rear} - x_{front})` (a 6.1 m base: the
rear axle's own compliance yaw at wheel-hop frequencies would otherwise reach the steering
through the preview term), path curvature of the grid at the rear axle.

**Outputs**: all sensor channels of the simulator's sensor set, block by block; spindle forces
wheel-fixed (the forces handed to the sensors are pre-rotated by the driver's steer angle on
the front and by the axle yaw on the rear, so that the sensors' rotation by the carrier angle
gives the wheel-heading frame). :class:`VPGResult` also carries the driver activity (steering,
lateral offset), speed, distance, wheel loads (lift-off) and the real-time factor.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache, lru_cache
from pathlib import Path
from typing import Any

import numba
import numpy as np

from coach_rig_ros import config as cfgmod
from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.timehistory import TimeHistory
from coach_rig_ros.vehicle.driver import (
    DS_N,
    N_DRIVER_STATE,
    DriverActivity,
    DriverParams,
    activity_from_state,
    driver_step,
    load_driver,
)
from coach_rig_ros.vehicle.integrator import RoadRecord, road_sample, wheel_state
from coach_rig_ros.vehicle.integrator.hht import HHTSettings, HHTState, Operators
from coach_rig_ros.vehicle.road import (
    DEFAULT_TRACKS_FILE,
    Track,
    TrackConfig,
    bilinear,
    load_tracks,
)
from coach_rig_ros.vehicle.tyre import (
    N_OUT,
    OUT_FX,
    OUT_FY,
    OUT_FZ,
    OUT_LOAD,
    OUT_TSPIN,
    P_FE,
    P_K,
    P_R0,
    TyreParams,
    TyreSet,
    envelop,
    load_tyres,
    tyre_eval,
)


class VPGError(CoachRigError):
    """Invalid proving-ground set-up or an unstable run (message names the key/wheel)."""


@dataclass(frozen=True)
class VPGConfig(ConfigModel):
    """Proving-ground settings (``vpg:`` block of ``config/tracks.yaml``).

    Attributes:
        start_s: track position of the front axle at t = 0 [m].
        settle_s: simulated before recording starts [s] (start transient, tyre states).
        tyre_substeps: sub-steps of the tyre-state integration per output sample.
        spin_inertia_front: spin inertia of a front wheel (tyre, rim, hub, disc) [kg m²].
        spin_inertia_drive: spin inertia of a rear twin wheel incl. its share of the driveline
            reflected through the axle ratio [kg m²].
        front_tyre, drive_tyre: tyre positions of ``tyre.yaml`` on the front / rear wheels.
        max_lateral_offset: the run fails (VPGError) beyond this lateral offset [m].
        compliance_steer: feed the front carriers' elastic steer (rotation about z relative
            to the rear-axle yaw) into the tyre headings. Off by default: in road mode only
            the tyres' longitudinal slip damps the steering-linkage mode (≈ 4 Hz on the coarse
            test mesh, held in rig mode by the x rods), and with it fed back the lateral tyre
            forces drive a yaw divergence; see the module docstring.
    """

    start_s: float = 0.0
    settle_s: float = 2.0
    tyre_substeps: int = 4
    spin_inertia_front: float = 20.0
    spin_inertia_drive: float = 60.0
    front_tyre: str = "front"
    drive_tyre: str = "drive"
    max_lateral_offset: float = 1.0
    compliance_steer: bool = False

    def validate(self) -> None:
        if self.settle_s < 0:
            raise ValueError(f"settle_s must be >= 0, got {self.settle_s}")
        if self.tyre_substeps < 1:
            raise ValueError(f"tyre_substeps must be >= 1, got {self.tyre_substeps}")
        for n in ("spin_inertia_front", "spin_inertia_drive", "max_lateral_offset"):
            if not getattr(self, n) > 0:
                raise ValueError(f"{n} must be > 0, got {getattr(self, n)}")


def load_vpg_config(path: str | Path = DEFAULT_TRACKS_FILE) -> VPGConfig:
    """The ``vpg:`` block of a tracks YAML file (defaults if absent)."""
    data = cfgmod.load_yaml(path)
    block = data.get("vpg") if isinstance(data, dict) else None
    return cfgmod.build(VPGConfig, block or {}, str(path), "vpg")


@dataclass(frozen=True, eq=False)
class VPGResult:
    """One proving-ground run (recorded part, after ``settle_s``).

    Attributes:
        history: all sensor channels (samples x channels) in channel units.
        activity: driver activity over the recorded part (steering, lateral offset).
        time: (n,) [s] from the start of the recording; distance: (n,) rear-axle distance
            travelled along the track [m]; speed: (n,) [m/s]; lateral_offset: (n,) e_y [m];
            yaw: (n,) vehicle heading ψ_v [rad]; steer: (n,) driver steer angle [rad];
            torque: (n,) wheel torque request [N m]; wheel_load: (n, 4) tyre loads [N].
        lift_off_fraction: fraction of samples with a tyre off the ground (per wheel).
        wall_time_s: wall-clock time of the run [s]; real_time_factor: simulated / wall time.
        newton_failures: integrator steps that missed the Newton tolerance.
        track, speed_kmh: what was driven.
    """

    history: TimeHistory
    activity: DriverActivity
    time: np.ndarray
    distance: np.ndarray
    speed: np.ndarray
    lateral_offset: np.ndarray
    yaw: np.ndarray
    steer: np.ndarray
    torque: np.ndarray
    wheel_load: np.ndarray
    lift_off_fraction: np.ndarray
    wall_time_s: float
    real_time_factor: float
    newton_failures: int
    track: str
    speed_kmh: float

    def summary(self) -> str:
        """One paragraph for logs and the CLI."""
        a = self.activity
        return (f"VPG {self.track} at {self.speed_kmh:g} km/h, {self.history.duration:.1f} s: "
                f"lateral offset rms {a.rms_lateral_offset * 1e3:.1f} mm, max "
                f"{a.max_lateral_offset * 1e3:.1f} mm; steer rms {math.degrees(a.rms_steer):.3f}"
                f" deg, rate rms {math.degrees(a.rms_steer_rate):.3f} deg/s (max "
                f"{math.degrees(a.max_steer_rate):.2f}); speed {np.mean(self.speed) * 3.6:.2f} "
                f"km/h mean; lift-off {100 * float(np.max(self.lift_off_fraction)):.2f} % of "
                f"samples (worst wheel); real-time factor {self.real_time_factor:.1f}x")


# record columns of the hook kernel
R_DIST, R_SPEED, R_EY, R_PSI, R_STEER, R_TORQUE = range(6)
N_REC = 6


@numba.njit(cache=True, nogil=True)
def _hook_kernel(t: float, h: float, v0: float, s_start: float, pos: np.ndarray,
                 vel: np.ndarray, steer: np.ndarray, steer0: np.ndarray, p0: np.ndarray,
                 xdes: np.ndarray,
                 ydes: np.ndarray, z0: np.ndarray, steered: np.ndarray, driven: np.ndarray,
                 brake_share: np.ndarray, inertia: np.ndarray,
                 contacts: tuple[np.ndarray, np.ndarray], grid_index: np.ndarray,
                 g0: np.ndarray, curvature: np.ndarray, params: np.ndarray,
                 omega: np.ndarray, slip: np.ndarray, dparams: np.ndarray,
                 dstate: np.ndarray, nsub: int, compliance: float, rear: np.ndarray,
                 forces: np.ndarray,
                 sensor_forces: np.ndarray, load: np.ndarray, rec: np.ndarray) -> None:
    """Driver + tyres for one sample interval (module docstring). ``g0`` = (s0, ds, y0, dy,
    period) of the road grid; ``rear`` = indices (left, right) of the rear wheels."""
    nw = pos.shape[0]
    il, ir = rear[0], rear[1]
    # rear-axle reference point: yaw, lateral offset, speed (start of the interval)
    dxl = pos[il, 0] - p0[il, 0]
    dxr = pos[ir, 0] - p0[ir, 0]
    psi_r = -(dxr - dxl) / (ydes[ir] - ydes[il])
    e_y = 0.5 * (pos[il, 1] - p0[il, 1] + pos[ir, 1] - p0[ir, 1])
    v = v0 - 0.5 * (vel[il, 0] + vel[ir, 0])
    dist = v0 * (t - h) - 0.5 * (dxl + dxr)
    s0, ds, y0, dy, period = g0[0], g0[1], g0[2], g0[3], g0[4]
    s_rear = s_start + v0 * (t - h) - xdes[il] - 0.5 * (dxl + dxr)
    if period > 0.0:
        s_rear = s0 + (s_rear - s0) % period
    ic = min(max(int((s_rear - s0) / ds), 0), curvature.shape[0] - 1)
    dout = np.empty(2)
    # vehicle heading for the driver: front-to-rear axle line (a long base, insensitive to
    # the axle's compliance yaw)
    yf = 0.0
    xf = 0.0
    nf = 0
    for w in range(nw):
        if steered[w]:
            yf += pos[w, 1] - p0[w, 1]
            xf += xdes[w]
            nf += 1
    psi_v = psi_r
    if nf > 0:
        psi_v = (e_y - yf / nf) / (0.5 * (xdes[il] + xdes[ir]) - xf / nf)
    driver_step(dparams, dstate, v, v0, e_y, psi_v, curvature[ic], h, dout)
    torque = dout[0]
    delta = dout[1]
    rec[R_DIST] = dist
    rec[R_SPEED] = v
    rec[R_EY] = e_y
    rec[R_PSI] = psi_v
    rec[R_STEER] = delta
    rec[R_TORQUE] = torque
    road = np.empty(3)
    out = np.empty(N_OUT)
    ds_ = np.empty(2)
    hs = h / nsub
    tm = t - 0.5 * h
    for w in range(nw):
        # mid-interval prediction of the wheel-centre state
        ux = pos[w, 0] + 0.5 * h * vel[w, 0] - p0[w, 0]
        uy = pos[w, 1] + 0.5 * h * vel[w, 1] - p0[w, 1]
        uz = pos[w, 2] + 0.5 * h * vel[w, 2] - p0[w, 2]
        if steered[w]:
            psi_w = psi_r + delta + (steer[w] - steer0[w] - psi_r) * compliance
        else:
            psi_w = psi_r
        cs = math.cos(psi_w)
        sn = math.sin(psi_w)
        vx = v0 - vel[w, 0]
        v_fwd = vx * cs - vel[w, 1] * sn
        v_lat = vx * sn + vel[w, 1] * cs
        s_c = s_start + v0 * tm - xdes[w] - ux
        y_c = ydes[w] + uy
        bilinear(contacts[grid_index[w]], s0, ds, y0, dy, period, s_c, y_c, road)
        z_w = z0[w] + uz
        zd = vel[w, 2]
        if torque > 0.0:
            tw = 0.5 * torque if driven[w] else 0.0
        else:
            tw = torque * brake_share[w]
        fx = 0.0
        fy = 0.0
        fz = 0.0
        lsum = 0.0
        p = params[w]
        for _j in range(nsub):
            om = omega[w]
            ka = slip[w, 0]
            al = slip[w, 1]
            tyre_eval(p, road[0], road[1], road[2], z_w, zd, om, v_fwd, v_lat, ka, al, out, ds_)
            om_h = om + 0.5 * hs * (out[OUT_TSPIN] + tw) / inertia[w]
            ka_h = ka + 0.5 * hs * ds_[0]
            al_h = al + 0.5 * hs * ds_[1]
            tyre_eval(p, road[0], road[1], road[2], z_w, zd, om_h, v_fwd, v_lat, ka_h, al_h,
                      out, ds_)
            omega[w] = om + hs * (out[OUT_TSPIN] + tw) / inertia[w]
            slip[w, 0] = ka + hs * ds_[0]
            slip[w, 1] = al + hs * ds_[1]
            fx += out[OUT_FX]
            fy += out[OUT_FY]
            fz += out[OUT_FZ]
            lsum += out[OUT_LOAD]
        fx /= nsub
        fy /= nsub
        fz /= nsub
        load[w] = lsum / nsub
        forces[w, 0] = fx * cs - fy * sn
        forces[w, 1] = fx * sn + fy * cs
        forces[w, 2] = fz
        # handed to the sensors, which rotate by the carrier angle (steered wheels) or not at
        # all: the heading-frame forces rotated by that angle come out in the heading frame
        seen = steer[w] if steered[w] else 0.0
        ce = math.cos(seen)
        se = math.sin(seen)
        sensor_forces[w, 0] = fx * ce - fy * se
        sensor_forces[w, 1] = fx * se + fy * ce
        sensor_forces[w, 2] = fz


_GRIDS: dict[tuple[object, ...], Any] = {}
_GRIDS_MAX = 8
_GRIDS_LOCK = threading.Lock()


def contact_grid(track: Track, tyre: TyreParams) -> Any:
    """The tyre's :class:`~coach_rig_ros.vehicle.tyre.ContactGrid` of ``track`` (cached per
    process for the last few track/tyre pairs, least recently used out: the enveloping filter
    runs once per road and tyre geometry). The key is what the filter reads -- the road grid
    and the tyre's enveloping parameters, tread width and twin layout -- so a tyre that differs
    in stiffness, slip or relaxation only (an extension of the tyre families) shares the
    grid."""
    key = (id(track.grid.z), tyre.envelope, tyre.width, tyre.count, tyre.twin_spacing)
    with _GRIDS_LOCK:   # simulations run on threads (the diagnosis's modal stage)
        hit = _GRIDS.pop(key, None)
    if hit is None or hit[0] is not track.grid.z:
        hit = (track.grid.z, envelop(track.grid, tyre))   # outside the lock: seconds
    with _GRIDS_LOCK:
        _GRIDS.pop(key, None)
        while len(_GRIDS) >= _GRIDS_MAX:
            _GRIDS.pop(next(iter(_GRIDS)))
        _GRIDS[key] = hit
    return hit[1]


SensorHook = Callable[[Any, np.ndarray], np.ndarray]
"""``f(raw_block, outputs) -> outputs``: a transform applied to each block's sensor outputs
(e.g. a rotated accelerometer of the synthesizer)."""



@numba.njit(cache=True, nogil=True)
def _road_loop(n: int, first_sample: int, fs: float, h: float, v0: float, s_start: float,
               tyres: tuple, forces: np.ndarray, sensor_forces: np.ndarray, load: np.ndarray,
               hook_rec: np.ndarray, x: np.ndarray, v: np.ndarray, wheel_ops: np.ndarray,
               steer_dof: np.ndarray, zero_inputs: np.ndarray,
               kernel_args: tuple[HHTSettings, Operators, HHTState], record: RoadRecord,
               rec: np.ndarray, loads: np.ndarray, sf: np.ndarray) -> tuple[int, int, int]:
    """``n`` output samples of the proving ground, compiled: per sample the wheel-centre
    states at its start, driver + tyres (:func:`_hook_kernel`, forces held over the sample),
    then the integrator (:func:`road_sample`; ``x``, ``v``: its dynamic state, updated in
    place). Stops after a sample that left z or ż
    non-finite (the guard of ``finish_road`` reports it). Returns (samples done, Newton
    failures, Newton iterations)."""
    nw = wheel_ops.shape[0]
    pos = np.empty((nw, 3))
    vel = np.empty((nw, 3))
    steer = np.empty(nw)
    fails = 0
    iters = 0
    for k in range(n):
        t = (first_sample + k + 1) / fs
        wheel_state(x, v, wheel_ops, steer_dof, pos, vel, steer)
        _hook_kernel(t, h, v0, s_start, pos, vel, steer, *tyres, forces, sensor_forces, load,
                     hook_rec)
        rec[k] = hook_rec
        loads[k] = load
        sf[k] = sensor_forces
        f, i = road_sample(k, forces, wheel_ops, zero_inputs, kernel_args, record)
        fails += f
        iters += i
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(v))):
            return k + 1, fails, iters
    return n, fails, iters

class ProvingGround:
    """The coach on its tyres over ``track`` at ``speed_kmh`` (module docstring).

    ``sim`` must be a road-mode simulator with a sensor set (e.g.
    ``build_simulator(spec, mode='road')``). Usage::

        vpg = ProvingGround(sim, load_track(), speed_kmh=40.0)
        res = vpg.run(20.0)              # VPGResult: res.history, res.activity, ...
    """

    def __init__(self, sim: Any, track: Track, speed_kmh: float | None = None,
                 tyres: TyreSet | None = None, driver: DriverParams | None = None,
                 config: VPGConfig | None = None) -> None:
        if getattr(sim, "mode", None) != "road":
            raise VPGError("ProvingGround needs a road-mode simulator (mode='road')")
        if sim.sensors is None:
            raise VPGError("ProvingGround needs a simulator with a sensor set")
        self.sim = sim
        self.track = track
        self.speed_kmh = float(track.config.speed_kmh if speed_kmh is None else speed_kmh)
        if not self.speed_kmh > 0:
            raise VPGError(f"speed_kmh must be > 0, got {self.speed_kmh}")
        self.config = config or load_vpg_config()
        self.tyres = tyres or load_tyres()
        self.driver = driver or load_driver()
        a = sim.assembly
        names = [w.name for w in a.wheels]
        if sorted(names) != ["FL", "FR", "RL", "RR"]:
            raise VPGError(f"ProvingGround needs wheels FL, FR, RL, RR; the assembly has {names}")
        cfg = self.config
        front, drive = self.tyres.get(cfg.front_tyre), self.tyres.get(cfg.drive_tyre)
        self._tyre_params = (front, drive)
        self._contacts = (contact_grid(track, front).data, contact_grid(track, drive).data)
        g = track.grid
        self._g0 = np.array([g.s0, g.ds, g.y0, g.dy, g.period])
        self._curv = np.ascontiguousarray(g.curvature)
        is_front = np.array([n.startswith("F") for n in names])
        self._gi = np.where(is_front, 0, 1).astype(np.int64)
        self._params = np.ascontiguousarray(np.stack([(front if f else drive).as_array()
                                                      for f in is_front]))
        self._steered = np.array([w.steered for w in a.wheels])
        self._driven = ~is_front
        loads = dict(sim.static.wheel_loads)
        fz = np.array([loads[n][2] for n in names])
        if np.any(fz <= 0):
            bad = dict(zip(names, fz, strict=True))
            raise VPGError(f"static wheel loads must be > 0, got {bad}")
        self._brake_share = fz / fz.sum()
        self._inertia = np.where(is_front, cfg.spin_inertia_front, cfg.spin_inertia_drive)
        centres = np.array([w.centre for w in a.wheels], dtype=float)
        self._xdes = centres[:, 0] - float(np.mean(centres[is_front, 0]))
        self._ydes = centres[:, 1].copy()
        rho = fz / self._params[:, P_K]
        self._z0 = self._params[:, P_R0] - rho
        self._re0 = self._params[:, P_R0] - self._params[:, P_FE] * rho
        self._rear = np.array([names.index("RL"), names.index("RR")], dtype=np.int64)
        self._dparams = self.driver.as_array()
        self._h = 1.0 / float(sim.config.sample_rate)
        self._v0 = self.speed_kmh / 3.6
        self.reset()

    def reset(self) -> None:
        """Back to the static state at ``start_s``, wheels free rolling, driver reset."""
        self.sim.reset()
        ws = self.sim.wheel_states()
        self._p0 = ws.position.copy()
        self._steer0 = ws.steer.copy()
        self._omega = self._v0 / self._re0
        self._slip = np.zeros((4, 2))
        self._dstate = np.zeros(N_DRIVER_STATE)
        self._forces = np.zeros((4, 3))
        self._sforces = np.zeros((4, 3))
        self._load = np.zeros(4)
        self._rec = np.zeros(N_REC)

    def _block(self, n: int, sensor_hook: SensorHook | None) -> tuple[np.ndarray, ...]:
        cfg = self.config
        rk = self.sim.road_kernel(n)
        tyres = (self._steer0, self._p0, self._xdes, self._ydes, self._z0, self._steered,
                 self._driven, self._brake_share, self._inertia, self._contacts, self._gi,
                 self._g0, self._curv, self._params, self._omega, self._slip, self._dparams,
                 self._dstate, cfg.tyre_substeps, float(cfg.compliance_steer), self._rear)
        rec = np.empty((n, N_REC))
        loads = np.empty((n, 4))
        sf = np.empty((n, 4, 3))
        done, fails, iters = _road_loop(
            n, rk.first_sample, rk.sample_rate, self._h, self._v0, cfg.start_s, tyres,
            self._forces, self._sforces, self._load, self._rec, rk.x, rk.v, rk.wheel_ops,
            rk.steer_dof, rk.zero_inputs, rk.args, rk.record, rec, loads, sf)
        raw = self.sim.finish_road(rk, done, fails, iters)
        y = self.sim.sensors.evaluate(raw, wheel_forces=sf[:done])
        if sensor_hook is not None:
            y = sensor_hook(raw, y)
        if not np.all(np.isfinite(y)):
            raise VPGError(f"proving ground: non-finite outputs at t = {self.sim.time:.3f} s "
                           "(unstable run)")
        return y, rec, loads

    def run(self, duration_s: float, block_size: int = 128,
            sensor_hook: SensorHook | None = None,
            start_time_ns: int = 0) -> VPGResult:
        """Reset, settle for ``config.settle_s``, then record ``duration_s`` seconds, block by
        block; raises :class:`VPGError` when the coach leaves the track (``max_lateral_offset``)
        or the run goes unstable."""
        if not duration_s > 0:
            raise VPGError(f"duration_s must be > 0, got {duration_s}")
        if block_size < 1:
            raise VPGError(f"block_size must be >= 1, got {block_size}")
        self.reset()
        fs = float(self.sim.config.sample_rate)
        t0 = time.perf_counter()
        n_settle = round(self.config.settle_s * fs)
        for i in range(0, n_settle, block_size):
            self._block(min(block_size, n_settle - i), sensor_hook)
        self._dstate[DS_N:] = 0.0  # activity accumulators: recorded part only
        n = round(duration_s * fs)
        ys, recs, loads = [], [], []
        for i in range(0, n, block_size):
            y, rec, ld = self._block(min(block_size, n - i), sensor_hook)
            ys.append(y)
            recs.append(rec)
            loads.append(ld)
            off = float(np.max(np.abs(rec[:, R_EY])))
            if off > self.config.max_lateral_offset:
                raise VPGError(f"proving ground: lateral offset {off:.2f} m exceeds "
                               f"vpg.max_lateral_offset = {self.config.max_lateral_offset} m "
                               f"at t = {self.sim.time:.2f} s (coach left the track)")
        wall = time.perf_counter() - t0
        rec = np.concatenate(recs)
        ld = np.concatenate(loads)
        sens = self.sim.sensors
        units = tuple(sens.units)
        hist = TimeHistory(tuple(sens.names), units, fs, np.concatenate(ys), start_time_ns,
                           source=f"vpg:{self.track.name}")
        return VPGResult(
            history=hist, activity=activity_from_state(self._dstate),
            time=np.arange(n) / fs, distance=rec[:, R_DIST], speed=rec[:, R_SPEED],
            lateral_offset=rec[:, R_EY], yaw=rec[:, R_PSI], steer=rec[:, R_STEER],
            torque=rec[:, R_TORQUE], wheel_load=ld,
            lift_off_fraction=np.mean(ld <= 0.0, axis=0), wall_time_s=wall,
            real_time_factor=(n + n_settle) / fs / max(wall, 1e-9),
            newton_failures=int(self.sim.newton_failures), track=self.track.name,
            speed_kmh=self.speed_kmh)


def load_default_track(name: str | None = None, path: str | Path = DEFAULT_TRACKS_FILE) -> Track:
    """Build a track of the tracks file (cached per process: road generation and the tyre
    envelopes are the expensive part of a short run)."""
    tf = load_tracks(path)
    return _track_cached(tf.get(name).name, str(path))


@cache
def _track_cached(name: str, path: str) -> Track:
    return track_from_config(load_tracks(path).get(name))


@lru_cache(maxsize=8)
def track_from_config(cfg: TrackConfig) -> Track:
    """The track of ``cfg`` (cached per process by the config: a realised road, e.g. another
    random seed, is built once)."""
    from coach_rig_ros.vehicle.road import build_track

    return build_track(cfg)
