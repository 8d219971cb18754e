r"""The coach on its tyres, linearised about straight running at constant speed: a first-order
state-space model whose eigenvalues are the vehicle's complex modes on the road.

State :math:`X = [z;\ \dot z;\ \kappa'_w;\ \alpha'_w;\ \delta\omega_w]` (the assembly's dofs
and rates, then per wheel ``w`` the relaxed longitudinal slip, the relaxed slip angle and the
spin-rate perturbation). About the static state (:mod:`~coach_rig_ros.vehicle.assembly`,
tyres carrying what the rig's rods carried), with the actuator rods removed and the tangent
stiffness ``K`` and damping ``C`` of :func:`~coach_rig_ros.vehicle.assembly.linearise`:

.. math::
   M \ddot z + C \dot z + K z = \sum_w T_w^T (F_{x,w}, F_{y,w}, F_{z,w}) + B_u u

with the wheel-centre translation operators :math:`T_w` (vehicle axes: x rearward, y, z up;
speed ``V`` forward, i.e. along -x) and the tyre forces of :mod:`~coach_rig_ros.vehicle.tyre`
linearised at zero slip (the load-dependent slip stiffnesses at the static wheel load; ``n``
tyres of a twin position in parallel):

* vertical: :math:`F_z = -k\,T_{w,z} z - c\,T_{w,z}\dot z` (radial spring and damper);
* longitudinal: slip :math:`\kappa = (T_{w,x}\dot z + r_e\,\delta\omega) / V`, relaxed over
  :math:`\sigma_\kappa`: :math:`\dot\kappa' = (V/\sigma_\kappa)(\kappa - \kappa')`,
  :math:`F_x = -C_\kappa \kappa'`, and the wheel spin :math:`I\,\delta\dot\omega =
  -r_e C_\kappa \kappa'` (free rolling: the driver's torque is slow);
* lateral: slip angle :math:`\alpha = T_{w,y}\dot z / V + \psi_r`, with the rear axle's yaw
  :math:`\psi_r = -(x_{RR} - x_{RL}) / (y_{RR} - y_{RL})` as every wheel's heading (the
  driver's steer is slow, compliance steer is not fed back, as in the proving-ground hook),
  relaxed over :math:`\sigma_\alpha`, :math:`F_y = -C_\alpha \alpha'`.

Well above :math:`V / (2\pi\sigma)` (3 Hz lateral at 40 km/h) the relaxed slips turn the
tyre's horizontal behaviour from a damper :math:`C/V` into a spring :math:`C/\sigma`, which is
why they are states here and not dampers. The tyre forces dissipate:
:math:`F_x \dot x + M_{spin}\delta\omega = -C_\kappa \kappa' V \kappa`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from coach_rig_ros.vehicle.assembly import StaticSolution, linearise
from coach_rig_ros.vehicle.tyre import TyreParams, TyreSet


@dataclass(frozen=True, eq=False)
class StateSpaceModel:
    """:math:`\\dot X = A X + B u` with the assembly's ``n_dof`` leading the state.

    Attributes:
        A: (N, N). B: (N, n_in) inputs: forces [N] at the wheel centres, ``input_names``
        (``FL_x`` ... ``RR_z``). n_dof: assembly dofs (z is ``X[:n_dof]``, ż the next n_dof).
        mass: (n_dof,) diagonal mass matrix (to read ż̇ = M⁻¹(...) for outputs).
    """

    A: np.ndarray
    B: np.ndarray
    n_dof: int
    input_names: tuple[str, ...]

    def modes(self) -> tuple[np.ndarray, np.ndarray]:
        """Eigenvalues μ (Im μ > 0 only, by |μ|) and eigenvectors (N, m)."""
        mu, psi = scipy.linalg.eig(self.A)
        keep = mu.imag > 0
        mu, psi = mu[keep], psi[:, keep]
        order = np.argsort(np.abs(mu))
        return mu[order], psi[:, order]

    def acceleration_output(self, ca: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(C, D) of the outputs ``ca @ z̈`` (e.g. the sensor set's acceleration operator)."""
        n = self.n_dof
        return ca @ self.A[n:2 * n], ca @ self.B[n:2 * n]

    def discretise(self, sample_rate: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact zero-order-hold (Ad, Bd) for inputs held over each sample."""
        nx, nu = self.B.shape
        big = np.zeros((nx + nu, nx + nu))
        big[:nx, :nx] = self.A
        big[:nx, nx:] = self.B
        e = scipy.linalg.expm(big / sample_rate)
        return e[:nx, :nx], e[:nx, nx:]


def _slip_stiffness(p: TyreParams, load: float) -> tuple[float, float]:
    """(C_κ, C_α) [N] of a tyre position (count folded in) at the static load ``load`` [N]."""
    n = float(p.count)
    ratio = max(load, 0.0) / (n * p.nominal_load)
    return (n * p.longitudinal_stiffness * ratio ** p.load_exponent_kappa,
            n * p.cornering_stiffness * ratio ** p.load_exponent_alpha)


def road_state_space(static: StaticSolution, speed_mps: float,
                     tyres: Sequence[TyreParams], spin_inertia: Sequence[float]) -> StateSpaceModel:
    """The linearised coach on its tyres at ``speed_mps`` (module docstring); ``tyres`` and
    ``spin_inertia`` [kg m²] per wheel of the assembly, in its order."""
    a = static.assembly.without_rods()
    if speed_mps <= 0:
        raise ValueError(f"road_state_space: speed must be > 0 m/s, got {speed_mps}")
    wheels = a.wheels
    if len(tyres) != len(wheels) or len(spin_inertia) != len(wheels):
        raise ValueError(f"road_state_space: {len(wheels)} wheels, {len(tyres)} tyres, "
                         f"{len(spin_inertia)} spin inertias")
    lin = linearise(dataclasses.replace(static, assembly=a))
    n, nw = a.n_dof, len(wheels)
    nx = 2 * n + 3 * nw
    ik, ia, iw = 2 * n, 2 * n + nw, 2 * n + 2 * nw
    minv = 1.0 / np.diag(lin.M)
    K = lin.K.copy()
    C = lin.C.copy()
    A = np.zeros((nx, nx))
    A[:n, n:2 * n] = np.eye(n)
    ops = [a.wheel_operator(w.name) for w in wheels]
    loads = dict(static.wheel_loads)
    names = [w.name for w in wheels]
    rl, rr = names.index("RL"), names.index("RR")
    yaw = -(ops[rr][0] - ops[rl][0]) / (wheels[rr].centre[1] - wheels[rl].centre[1])
    v = float(speed_mps)
    for w, (t, p) in enumerate(zip(ops, tyres, strict=True)):
        load = float(loads[wheels[w].name][2])
        ck, ca = _slip_stiffness(p, load)
        kz, cz = p.count * p.radial_stiffness, p.count * p.radial_damping
        rho = load / kz
        r_e = p.unloaded_radius - p.rolling_radius_factor * rho
        K += kz * np.outer(t[2], t[2])
        C += cz * np.outer(t[2], t[2])
        A[n:2 * n, ik + w] = -ck * t[0] * minv       # F_x = -C_k kappa'
        A[n:2 * n, ia + w] = -ca * t[1] * minv       # F_y = -C_a alpha'
        rate_k = v / p.relaxation_long
        rate_a = v / p.relaxation_lat
        A[ik + w, n:2 * n] = rate_k * t[0] / v
        A[ik + w, iw + w] = rate_k * r_e / v
        A[ik + w, ik + w] = -rate_k
        A[ia + w, n:2 * n] = rate_a * t[1] / v
        A[ia + w, :n] = rate_a * yaw
        A[ia + w, ia + w] = -rate_a
        A[iw + w, ik + w] = -r_e * ck / float(spin_inertia[w])
    A[n:2 * n, :n] = -minv[:, None] * K
    A[n:2 * n, n:2 * n] = -minv[:, None] * C
    B = np.zeros((nx, 3 * nw))
    for w, t in enumerate(ops):
        B[n:2 * n, 3 * w:3 * w + 3] = minv[:, None] * t.T
    inputs = tuple(f"{nm}_{ax}" for nm in names for ax in "xyz")
    return StateSpaceModel(A, B, n, inputs)


def rig_state_space(static: StaticSolution) -> StateSpaceModel:
    """The linearised coach on the rig, spindles held by the actuator rods (inputs: none; the
    modes are those of :func:`~coach_rig_ros.vehicle.assembly.system_modes`, damped)."""
    lin = linearise(static)
    n = static.assembly.n_dof
    minv = 1.0 / np.diag(lin.M)
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -minv[:, None] * lin.K
    A[n:, n:] = -minv[:, None] * lin.C
    return StateSpaceModel(A, np.zeros((2 * n, 0)), n, ())


def proving_ground_state_space(sim: object, speed_kmh: float,
                               tyres: TyreSet | None = None) -> StateSpaceModel:
    """:func:`road_state_space` with the tyres (``tyres``, default ``config/tyre.yaml``) and
    spin inertias the proving-ground run uses (the ``vpg:`` block of ``config/tracks.yaml``)
    for a simulator's static state (front wheels: the front tyre, others: the drive tyre)."""
    from coach_rig_ros.vehicle.tyre import load_tyres
    from coach_rig_ros.vehicle.vpg import load_vpg_config

    cfg = load_vpg_config()
    tyre_set = tyres or load_tyres()
    static: StaticSolution = sim.static  # type: ignore[attr-defined]
    front = [w.name.startswith("F") for w in static.assembly.wheels]
    return road_state_space(
        static, speed_kmh / 3.6,
        [tyre_set.get(cfg.front_tyre if f else cfg.drive_tyre) for f in front],
        [cfg.spin_inertia_front if f else cfg.spin_inertia_drive for f in front])


__all__ = ["StateSpaceModel", "proving_ground_state_space", "rig_state_space",
           "road_state_space"]
