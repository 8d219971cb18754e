r"""Fixed-step HHT-α integration of the assembled coach, block by block (numba inner loop).

Equations (:mod:`~coach_rig_ros.vehicle.assembly`)::

    M z̈ + D_C ż + D_K z + Bᵀ F(s, ṡ, t) = f_g + f_ext,     s = B z,

with diagonal ``M, D_C, D_K`` and ``m`` element rows. Scheme: Hilber–Hughes–Taylor α
(:math:`\alpha \in [-1/3, 0]`, :math:`\beta = (1-\alpha)^2/4`, :math:`\gamma = 1/2 - \alpha`)
applied to the *whole* nonlinear system, each step solved exactly (to a force tolerance), not
linearised:

.. math::
   M a_{n+1} + (1+\alpha)\,g_{n+1} - \alpha\,g_n = f,\quad
   g = D_C v + D_K z + B^T F,\quad
   z_{n+1} = \tilde z + \beta h^2 a_{n+1},\ v_{n+1} = \tilde v + \gamma h a_{n+1}.

Because ``M + (1+α)(γh D_C + βh² D_K) =: S_D`` is diagonal, the step reduces to the
*element space*: with :math:`\hat F = (1+\alpha)F_{n+1} - \alpha F_n`,
:math:`a = S_D^{-1}(r_0 - B^T \hat F)` and :math:`s_{n+1} = \bar s - \beta' W F_{n+1}`,
:math:`\dot s_{n+1} = \bar{\dot s} - \gamma' W F_{n+1}` with the precomputed compliance
:math:`W = B S_D^{-1} B^T` (m x m), :math:`\beta' = (1+\alpha)\beta h^2`,
:math:`\gamma' = (1+\alpha)\gamma h`. The linear rows (links, bushings, anti-roll bars,
mounts and the stiff actuator rods, :math:`F_L = k(s-d) + c(\dot s - \dot d) + F_0`) are
eliminated exactly with a precomputed factorisation :math:`A = (I + K_L W_{LL})^{-1}`; what is
left is a small system in the nonlinear rows (air springs, dampers, bump stops),
:math:`F_N = f(\hat s_N - \beta' \tilde W F_N, \hat{\dot s}_N - \gamma' \tilde W F_N)` with
the Schur complement :math:`\tilde W = W_{NN} - W_{NL} A K_L W_{LN}`, solved by Newton's
method with the exact Jacobian :math:`I + \mathrm{diag}(\beta' k_t + \gamma' c_t)\tilde W`
(12 x 12 for the coach, eliminated in place each iteration; quadratic convergence, 2–3
iterations per step, predictor = linear extrapolation of the force history; steps that miss
the tolerance are counted in :attr:`Simulator.newton_failures` and, beyond the tolerated share,
stop the run: divergence guard, :class:`Simulator`). Per step this costs two dense
products with ``B`` (O(m n)) and a few O(m²) products — the n x n system is never formed.

Stability: for the linear part HHT-α is unconditionally stable (A-stable, second-order
accurate; α < 0 damps modes with ωh ≫ 1 — rod/link modes at hundreds of Hz — spectral radius
(1+α)/(1−α) at infinity, and barely touches the 0–45 Hz band), so the 1e8 N/m rods are no
step-size limit. The nonlinear rows are implicit too (no explicit force lag), so stiff bump
stops and steep damper slopes do not limit the step either; only accuracy does. Default: 3
sub-steps per 512 Hz sample (h = 0.65 ms), α = −0.02, which stays within 1 % rms of a Radau
reference (tests). The energy test (α = 0, trapezoidal rule: energy-conserving for linear
undamped systems) verifies the scheme.

Quasi-static high modes: body modes above ``quasi_static_above_hz`` (default 200 Hz, 4.4x the
45 Hz evaluation band: dynamic amplification by 0–45 Hz forces < 5.3 %, and ωh ≥ 0.8 where
the trapezoidal rule is inaccurate anyway) are the massless, undamped limit of the same scheme,
:math:`S_{D,ii} = (1+\alpha)\beta h^2\omega_i^2`. Their contributions then live entirely in
the element space — compliance :math:`W_s = R/\beta'` with the residual flexibility
:math:`R = B_s \Omega_s^{-2} B_s^T`, gravity image :math:`s_g = B_s\Omega_s^{-2} g_s` and
:math:`e_s = (s_g + \alpha s_s - (1+\alpha)\tilde s_s)/\beta'` — so they cost O(m²), not
O(m n). Their displacement is reported as :math:`q_s = \Omega_s^{-2}(g_s - B_s^T F)`
(strains, strokes keep their local flexibility); their velocity and acceleration (inertia) are
neglected.

Sub-steps: ``substeps`` steps per output sample; the prescribed spindle motion is interpolated
linearly between samples (constant ḋ over a sample interval). At each sample instant the rod
damping forces and accelerations are moved to their right limits for the new ḋ, so that the
kink of the input does not degrade the trapezoidal rule to first order. Input row ``k`` is the
motion at ``t_k``; the state before the first row is the static equilibrium at ``d = 0``. The
result does not depend on how the samples are split into blocks (state carried
bit-identically).

Force-controlled inputs (pairwise rig control, :meth:`Simulator.set_force_control`): for the
listed inputs the input column is a *force command* [N] instead of a displacement. Their rods
are replaced by the actuator force: the rod row keeps only its static force :math:`F_{0}`
(so the static equilibrium is unchanged), and the achieved dynamic actuator force
:math:`F_a(t)` of the :class:`ForceActuators` object (force servo of those actuators, e.g.
:class:`coach_rig_ros.rig.chain.ForceActuators`) acts on the wheel centre along the actuator
axis, :math:`f_{ext} = T_w^T e\,F_a`, held over each output sample. Why not a displacement
servo behind the stiff rod with an outer PI force loop: with the rig's 50 Hz servo and
:math:`10^8` N/m rods the sampled loop cannot follow the moving spindle (measured on the
coarse coach: 130-170 kN rms force error and tens of mm spindle drift for every gain set,
pure compliance feed-forward included); a servo-hydraulic actuator in force control closes
its force loop at the valve at kHz rates, which the force servo model represents. The rod
row's recorded force is :math:`F_0 - F_a`, so spindle-force sensors see the actuator force,
``RawBlock.inputs`` records the spindle displacement along the axis (the force actuator's
stroke), which the actuator object checks against its limits (reported, not clipped: the
stroke of a force actuator is the specimen's motion). The servo state is carried between
blocks: block-size invariance holds.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple, Protocol

import numba
import numpy as np

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.vehicle.assembly import Assembly, StaticSolution, static_equilibrium
from coach_rig_ros.vehicle.force_elements import eval_law

if TYPE_CHECKING:
    from coach_rig_ros.vehicle.sensors import SensorSet


class IntegratorError(CoachRigError):
    """Invalid integrator settings or input block (message names the parameter)."""


class SimulationDivergence(IntegratorError):  # noqa: N818 (the name the nodes report)
    """The integration blew up (divergence guard, :class:`Simulator` docstring): NaN/Inf in the
    state, row forces or sensor outputs, Newton non-convergence beyond the tolerated share, or
    runaway energy. The message names the block, the sample and the dof / row / channel."""


@dataclass(frozen=True)
class IntegratorConfig:
    """Output sample rate [Hz], sub-steps per sample, HHT α ∈ [-1/3, 0], Newton relative force
    tolerance and iteration limit, and the frequency [Hz] above which body modes are handled
    quasi-statically (None: all modes dynamic).

    Divergence guard (:class:`Simulator`): ``newton_miss_fraction`` and ``newton_miss_grace``
    (sub-steps that missed the Newton tolerance since the last reset may number at most
    ``grace + fraction x sub-steps``), ``energy_factor`` and ``energy_floor`` [J] (the
    mechanical energy may reach at most ``factor x (floor + E_0 + W_in)``, with ``E_0`` the
    energy bound of the start state and ``W_in`` the work the input can have supplied) and
    ``max_energy`` [J] (absolute bound)."""

    sample_rate: float = 512.0
    substeps: int = 3
    alpha: float = -0.02
    newton_tol: float = 1e-6
    newton_max_iter: int = 30
    quasi_static_above_hz: float | None = 200.0
    newton_miss_fraction: float = 0.01
    newton_miss_grace: int = 30
    energy_factor: float = 100.0
    energy_floor: float = 1.0e4
    max_energy: float = 1.0e7

    def __post_init__(self) -> None:
        if not self.sample_rate > 0:
            raise IntegratorError(f"sample_rate must be > 0, got {self.sample_rate}")
        if self.substeps < 1:
            raise IntegratorError(f"substeps must be >= 1, got {self.substeps}")
        if not -1.0 / 3.0 <= self.alpha <= 0.0:
            raise IntegratorError(f"alpha must lie in [-1/3, 0], got {self.alpha}")
        if self.quasi_static_above_hz is not None and not self.quasi_static_above_hz > 0:
            raise IntegratorError("quasi_static_above_hz must be > 0 or None")
        if not self.newton_tol > 0 or self.newton_max_iter < 1:
            raise IntegratorError("newton_tol must be > 0 and newton_max_iter >= 1")
        if not 0.0 <= self.newton_miss_fraction <= 1.0 or self.newton_miss_grace < 0:
            raise IntegratorError("newton_miss_fraction must lie in [0, 1] and "
                                  "newton_miss_grace be >= 0")
        for name in ("energy_factor", "energy_floor", "max_energy"):
            if not getattr(self, name) > 0:
                raise IntegratorError(f"{name} must be > 0, got {getattr(self, name)}")


@dataclass(frozen=True)
class RawBlock:
    """Recorded states of one block, one row per output sample: z, ż, z̈ (samples x n), row
    coordinates s = B z (raw, prescribed input not subtracted), row forces F (samples x m),
    the input d (samples x n_inputs) and, in road mode, the wheel-centre forces of the tyre
    hook (samples x n_wheels x 3) [N] (``None`` in rig mode: the rod forces are the spindle
    forces). Quasi-static body modes: z from q_s = Ω_s⁻²(g_s − B_sᵀF), ż and z̈ zero."""

    z: np.ndarray
    zd: np.ndarray
    zdd: np.ndarray
    s: np.ndarray
    forces: np.ndarray
    inputs: np.ndarray
    wheel_forces: np.ndarray | None = None


@numba.njit(cache=True)
def _solve_small(J: np.ndarray, b: np.ndarray, x: np.ndarray) -> None:
    """x = J⁻¹ b by Gaussian elimination with partial pivoting (J, b overwritten; tiny n)."""
    n = b.shape[0]
    for k in range(n):
        piv = k
        big = abs(J[k, k])
        for i in range(k + 1, n):
            if abs(J[i, k]) > big:
                big = abs(J[i, k])
                piv = i
        if piv != k:
            for j in range(n):
                J[k, j], J[piv, j] = J[piv, j], J[k, j]
            b[k], b[piv] = b[piv], b[k]
        inv = 1.0 / J[k, k]
        for i in range(k + 1, n):
            f = J[i, k] * inv
            if f != 0.0:
                for j in range(k + 1, n):
                    J[i, j] -= f * J[k, j]
                b[i] -= f * b[k]
    for k in range(n - 1, -1, -1):
        acc = b[k]
        for j in range(k + 1, n):
            acc -= J[k, j] * x[j]
        x[k] = acc / J[k, k]


@numba.njit(cache=True, fastmath=True)
def _matvec(A: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    for i in range(A.shape[0]):
        acc = 0.0
        for j in range(A.shape[1]):
            acc += A[i, j] * x[j]
        out[i] = acc


@numba.njit(cache=True)
def _run(inputs: np.ndarray, fext: np.ndarray, nsub: int, fs: float, alpha: float,
         fg: np.ndarray, dc: np.ndarray, dk: np.ndarray, sinv: np.ndarray,
         Bd: np.ndarray, BdT: np.ndarray, W: np.ndarray, li: np.ndarray, ni: np.ndarray,
         kL: np.ndarray, cL: np.ndarray, f0L: np.ndarray, inpL: np.ndarray, A: np.ndarray,
         P: np.ndarray, Q: np.ndarray,
         Wt: np.ndarray, kindN: np.ndarray, parN: np.ndarray,
         tx: np.ndarray, ty: np.ndarray, tm: np.ndarray, tol: float, max_iter: int,
         x: np.ndarray, v: np.ndarray, a: np.ndarray, s: np.ndarray, sd: np.ndarray,
         sdd: np.ndarray, F: np.ndarray, Fold: np.ndarray, WF: np.ndarray,
         dprev: np.ndarray, ddprev: np.ndarray, WM: np.ndarray, MinvBT: np.ndarray,
         Ws: np.ndarray, sg: np.ndarray, ss: np.ndarray, ssd: np.ndarray, ssdd: np.ndarray,
         WFs: np.ndarray, rows_m: np.ndarray, rows_p: np.ndarray, Bm: np.ndarray,
         BmT: np.ndarray, Bp: np.ndarray, BpT: np.ndarray,
         rec_x: np.ndarray, rec_v: np.ndarray, rec_a: np.ndarray, rec_s: np.ndarray,
         rec_f: np.ndarray, rec_nf: np.ndarray, rec_nrow: np.ndarray) -> tuple[int, int]:
    n = x.shape[0]
    m = s.shape[0]
    mL = li.shape[0]
    mN = ni.shape[0]
    nin = dprev.shape[0]
    h = 1.0 / (fs * nsub)
    beta = 0.25 * (1.0 - alpha) ** 2
    gamma = 0.5 - alpha
    bp = (1.0 + alpha) * beta * h * h
    gp = (1.0 + alpha) * gamma * h
    fails = 0
    iters = 0
    has_qs = Ws.shape[0] == m
    es = np.zeros(m)
    sst = np.zeros(m)
    ssdt = np.zeros(m)
    WFns = np.zeros(m)
    kap = np.empty(mN)
    Jm = np.empty((mN, mN))
    r0 = np.empty(n)
    y = np.empty(n)
    e = np.empty(m)
    sbar = np.empty(m)
    sdbar = np.empty(m)
    st = np.empty(m)
    sdt = np.empty(m)
    bL = np.empty(mL)
    yL = np.empty(mL)
    Pb = np.empty(mN)
    sh = np.empty(mN)
    sdh = np.empty(mN)
    FN = np.empty(mN)
    WtF = np.empty(mN)
    G = np.empty(mN)
    dF = np.empty(mN)
    QF = np.empty(mL)
    WFn = np.empty(m)
    Fh = np.empty(m)
    bt = np.empty(n)
    d = np.empty(nin)
    dd = np.empty(nin)
    one_ext = fext.shape[0] == 1
    c0 = n - Bp.shape[1]
    em = np.empty(rows_m.shape[0])
    ep = np.empty(rows_p.shape[0])
    fm = np.empty(rows_m.shape[0])
    fpp = np.empty(rows_p.shape[0])
    btp = np.empty(n - c0)
    for k in range(inputs.shape[0]):
        fe = fext[0] if one_ext else fext[k]
        for c in range(nin):
            dd[c] = (inputs[k, c] - dprev[c]) * fs
        # the input velocity jumps at the sample instant (piecewise-linear motion): move the
        # left-end rod damping forces and accelerations to their right limits, so that the
        # trapezoidal average over the first sub-step sees the new ḋ on both ends
        for q in range(mL):
            c = inpL[q]
            if c >= 0 and cL[q] != 0.0:
                dF_r = -cL[q] * (dd[c] - ddprev[c])
                if dF_r != 0.0:
                    r = li[q]
                    F[r] += dF_r
                    for i in range(m):
                        WF[i] += W[i, r] * dF_r
                        sdd[i] -= WM[i, r] * dF_r
                    if has_qs:
                        for i in range(m):
                            WFs[i] += Ws[i, r] * dF_r
                    for i in range(n):
                        a[i] -= MinvBT[i, r] * dF_r
        for c in range(nin):
            ddprev[c] = dd[c]
        for j in range(1, nsub + 1):
            w = j / nsub
            for c in range(nin):
                d[c] = dprev[c] + w * (inputs[k, c] - dprev[c])
            # predictors and the diagonal part
            for i in range(n):
                xt = x[i] + h * v[i] + (0.5 - beta) * h * h * a[i]
                vt = v[i] + (1.0 - gamma) * h * a[i]
                r0[i] = (fg[i] + fe[i] + alpha * (dc[i] * v[i] + dk[i] * x[i])
                         - (1.0 + alpha) * (dc[i] * vt + dk[i] * xt))
                y[i] = r0[i] * sinv[i]
                x[i] = xt
                v[i] = vt
            # e = B y: body-coupled rows over all dofs, part-only rows over the part dofs
            _matvec(Bm, y, em)
            _matvec(Bp, y[c0:], ep)
            for q in range(rows_m.shape[0]):
                e[rows_m[q]] = em[q]
            for q in range(rows_p.shape[0]):
                e[rows_p[q]] = ep[q]
            if has_qs:
                # quasi-static modes (massless, undamped limit of the same scheme), in the
                # element space: e_s = (s_g + α s_s - (1+α) s̃_s) / ((1+α) β h²)
                for r in range(m):
                    sst[r] = ss[r] + h * ssd[r] + (0.5 - beta) * h * h * ssdd[r]
                    ssdt[r] = ssd[r] + (1.0 - gamma) * h * ssdd[r]
                    es[r] = (sg[r] + alpha * ss[r] - (1.0 + alpha) * sst[r]) / bp
            for r in range(m):
                st[r] = s[r] + h * sd[r] + (0.5 - beta) * h * h * sdd[r]
                sdt[r] = sd[r] + (1.0 - gamma) * h * sdd[r]
                g = e[r] + es[r] + alpha * (WF[r] + WFs[r])
                sbar[r] = st[r] + sst[r] + beta * h * h * g
                sdbar[r] = sdt[r] + ssdt[r] + gamma * h * g
            # linear rows: exact elimination
            for q in range(mL):
                r = li[q]
                if inpL[q] >= 0:
                    bL[q] = (kL[q] * (sbar[r] - d[inpL[q]]) + cL[q] * (sdbar[r] - dd[inpL[q]])
                             + f0L[q])
                else:
                    bL[q] = kL[q] * sbar[r] + cL[q] * sdbar[r] + f0L[q]
            _matvec(A, bL, yL)
            _matvec(P, bL, Pb)
            for q in range(mN):
                r = ni[q]
                sh[q] = sbar[r] - bp * Pb[q]
                sdh[q] = sdbar[r] - gp * Pb[q]
                # predictor: linear extrapolation of the force history
                FN[q] = 2.0 * F[r] - Fold[r]
            # nonlinear rows: Newton with the exact Jacobian J = I + diag(κ) W̃ (small, dense,
            # factorised in place each iteration), κ = β' k_t + γ' c_t
            conv = mN == 0
            worst = -1
            for _it in range(max_iter):
                iters += 1
                _matvec(Wt, FN, WtF)
                scale = 1.0
                for q in range(mN):
                    fq, ktq, ctq = eval_law(kindN[q], parN, q, tx, ty, tm,
                                            sh[q] - bp * WtF[q], sdh[q] - gp * WtF[q])
                    G[q] = FN[q] - fq
                    kap[q] = bp * ktq + gp * ctq
                    if abs(fq) > scale:
                        scale = abs(fq)
                for q in range(mN):
                    for p in range(mN):
                        Jm[q, p] = kap[q] * Wt[q, p]
                    Jm[q, q] += 1.0
                _solve_small(Jm, G, dF)
                big = 0.0
                worst = -1
                for q in range(mN):
                    FN[q] -= dF[q]
                    if abs(dF[q]) > big or worst < 0:
                        big = abs(dF[q])
                        worst = q
                if big <= tol * scale:
                    conv = True
                    break
            if not conv:
                fails += 1
                # divergence guard: missed sub-steps per sample and the worst nonlinear row
                # (NaN corrections compare false: the row stays the first one)
                rec_nf[k] += 1
                if rec_nrow[k] < 0 and worst >= 0:
                    rec_nrow[k] = ni[worst]
            for r in range(m):
                Fold[r] = F[r]
            _matvec(Q, FN, QF)
            for q in range(mL):
                F[li[q]] = yL[q] - QF[q]
            for q in range(mN):
                F[ni[q]] = FN[q]
            _matvec(W, F, WFn)
            if has_qs:
                _matvec(Ws, F, WFns)
                for r in range(m):
                    ssdd_r = es[r] - ((1.0 + alpha) * WFns[r] - alpha * WFs[r])
                    ss[r] = sst[r] + beta * h * h * ssdd_r
                    ssd[r] = ssdt[r] + gamma * h * ssdd_r
                    ssdd[r] = ssdd_r
                    WFs[r] = WFns[r]
            for r in range(m):
                Fh[r] = (1.0 + alpha) * F[r] - alpha * Fold[r]
                sdd_r = e[r] - ((1.0 + alpha) * WFn[r] - alpha * WF[r])
                s[r] = st[r] + beta * h * h * sdd_r
                sd[r] = sdt[r] + gamma * h * sdd_r
                sdd[r] = sdd_r
            for q in range(rows_m.shape[0]):
                fm[q] = Fh[rows_m[q]]
            for q in range(rows_p.shape[0]):
                fpp[q] = Fh[rows_p[q]]
            _matvec(BmT, fm, bt)
            _matvec(BpT, fpp, btp)
            for i in range(n - c0):
                bt[c0 + i] += btp[i]
            for i in range(n):
                a[i] = y[i] - sinv[i] * bt[i]
                x[i] += beta * h * h * a[i]
                v[i] += gamma * h * a[i]
            for r in range(m):
                WF[r] = WFn[r]
        for c in range(nin):
            dprev[c] = inputs[k, c]
        for i in range(n):
            rec_x[k, i] = x[i]
            rec_v[k, i] = v[i]
            rec_a[k, i] = a[i]
        for r in range(m):
            rec_s[k, r] = s[r] + ss[r]
            rec_f[k, r] = F[r]
    return fails, iters



QS_FORCE_ERROR = ("external forces on quasi-static body modes are not supported (apply them at "
                  "rigid parts, e.g. the wheel centres)")


class RoadRecord(NamedTuple):
    """Record arrays of a compiled road loop, one row per output sample: dynamic z, ż, z̈,
    row strokes and forces, Newton misses and worst row (the kernel's ``rec_*``), the external
    forces on the dynamic dofs and the wheel-centre forces (samples x wheels x 3) [N]."""

    x: np.ndarray
    v: np.ndarray
    a: np.ndarray
    s: np.ndarray
    forces: np.ndarray
    misses: np.ndarray
    worst_row: np.ndarray
    fext: np.ndarray
    wheel_forces: np.ndarray


class RoadKernel(NamedTuple):
    """:meth:`Simulator.road_kernel`: wheel operators on the dynamic dofs (wheels x 3 x
    n_dyn), the steer dof of each wheel in the dynamic dofs (-1: none), the (zero) rod input of
    one sample, the arguments of :func:`_run` between ``fext`` and its record arrays, the
    record, the simulator's sample count at the start, its sample rate [Hz] and the dynamic
    state z, ż (the arrays the kernel updates in place)."""

    wheel_ops: np.ndarray
    steer_dof: np.ndarray
    zero_inputs: np.ndarray
    args: tuple[object, ...]
    record: RoadRecord
    first_sample: int
    sample_rate: float
    x: np.ndarray
    v: np.ndarray


@numba.njit(cache=True)
def wheel_state(x: np.ndarray, v: np.ndarray, wheel_ops: np.ndarray, steer_dof: np.ndarray,
                pos: np.ndarray, vel: np.ndarray, steer: np.ndarray) -> None:
    """Wheel-centre states of :class:`WheelStates` from the dynamic state: pos = W x,
    vel = W ż per wheel [m, m/s], steer = the steer dof's displacement [rad] (0: none)."""
    nd = wheel_ops.shape[2]
    for w in range(wheel_ops.shape[0]):
        for c in range(3):
            p = 0.0
            q = 0.0
            for i in range(nd):
                p += wheel_ops[w, c, i] * x[i]
                q += wheel_ops[w, c, i] * v[i]
            pos[w, c] = p
            vel[w, c] = q
        j = steer_dof[w]
        steer[w] = x[j] if j >= 0 else 0.0


@numba.njit(cache=True)
def road_sample(k: int, wheel_forces: np.ndarray, wheel_ops: np.ndarray,
                zero_inputs: np.ndarray, args: tuple, rec: RoadRecord) -> tuple[int, int]:
    """Advance one output sample (row ``k`` of ``rec``) in road mode with the wheel-centre
    forces (wheels x 3) [N] held over it: f_ext = Σ_w W_wᵀ f_w, then :func:`_run`. Returns
    (Newton failures, iterations)."""
    fext = rec.fext[k:k + 1]
    nd = wheel_ops.shape[2]
    for i in range(nd):
        acc = 0.0
        for w in range(wheel_ops.shape[0]):
            for c in range(3):
                acc += wheel_ops[w, c, i] * wheel_forces[w, c]
        fext[0, i] = acc
    for w in range(wheel_ops.shape[0]):
        for c in range(3):
            rec.wheel_forces[k, w, c] = wheel_forces[w, c]
    return _run(zero_inputs, fext, *args, rec.x[k:k + 1], rec.v[k:k + 1], rec.a[k:k + 1],
                rec.s[k:k + 1], rec.forces[k:k + 1], rec.misses[k:k + 1],
                rec.worst_row[k:k + 1])

@numba.njit(cache=True, fastmath=True)
def rowwise_affine(X: np.ndarray, C: np.ndarray, offset: np.ndarray, scale: np.ndarray,
                   out: np.ndarray) -> None:
    """out[k, c] = (offset[c] + Σ_j X[k, j] C[c, j]) * scale[c], row by row in a fixed order,
    so that a sample's result does not depend on how many samples are processed together
    (BLAS may block differently by batch size; the vectorised reduction order here depends on
    the row length only)."""
    for k in range(X.shape[0]):
        for c in range(C.shape[0]):
            acc = 0.0
            for j in range(C.shape[1]):
                acc += X[k, j] * C[c, j]
            out[k, c] = (offset[c] + acc) * scale[c]


@dataclass(frozen=True)
class WheelStates:
    """Wheel-centre states handed to a road/tyre force function: displacement from the design
    position (static deflection included) [m] and velocity [m/s], (n_wheels, 3) in vehicle
    axes, and steer angle (rotation of the wheel carrier about z) [rad], (n_wheels,)."""

    names: tuple[str, ...]
    position: np.ndarray
    velocity: np.ndarray
    steer: np.ndarray


class ForceActuators(Protocol):
    """Force-controlled actuators as the integrator sees them (module docstring)."""

    def reset(self) -> None:
        """Servo at rest, limit report emptied."""
        ...

    def force(self, force_command: np.ndarray) -> np.ndarray:
        """Achieved dynamic actuator forces on the spindles along their axes [N] for a block
        of commands (samples x actuators) [N]."""
        ...

    def observe(self, stroke: np.ndarray) -> None:
        """The resulting actuator strokes (spindle displacement along the axes, samples x
        actuators) [m], e.g. for the limit report."""
        ...


WheelForceFn = Callable[[float, WheelStates], np.ndarray]
"""Road/tyre hook: ``f(t, states) -> (n_wheels, 3)`` forces on the wheel centres [N], vehicle
axes (e.g. tyre contact forces transferred to the wheel centre)."""


class Simulator:
    """Block-by-block simulation of an assembly from its static equilibrium.

    Rig mode: ``step_block(spindle_motion)`` with ``spindle_motion`` (samples x n_inputs), the
    prescribed wheel-centre displacements [m] from the static position in the order
    ``assembly.input_names``; returns the sensor outputs (samples x channels) of ``sensors``.
    Road mode (``mode='road'``: rods removed): ``step_road(n, wheel_force_fn)`` applies the
    tyre forces of the hook at the wheel centres, evaluated at the start of each output sample
    and held over it (explicit coupling; tyre modes ≪ 1/h). A compiled tyre model runs the same
    scheme without a Python call per sample: :meth:`road_kernel` hands it the kernel's
    arguments and record arrays, it calls :func:`wheel_state` and :func:`road_sample` per
    sample, and :meth:`finish_road` books the block (guard, counters, quasi-static modes) --
    the proving ground does this, with numbers bit-identical to ``step_road``.

    Divergence guard (checked after every block, before anything is returned; a failure
    raises :class:`SimulationDivergence` naming block, sample and dof / row / channel, and the
    simulator refuses to step again until :meth:`reset` / :meth:`set_state`):

    * NaN/Inf in z, ż, z̈ (dynamic dofs), row strokes and forces, or (``step_block``) the
      sensor outputs;
    * Newton: sub-steps that missed ``newton_tol`` within ``newton_max_iter`` iterations are
      tolerated up to ``newton_miss_grace + newton_miss_fraction x sub-steps`` since the last
      reset (isolated misses near a bump-stop contact are harmless, a persistent miss is not);
    * runaway energy: E = ½ Σ_i m_i ż_i² + ½ Σ_i k_i (z_i − z_st,i)² over the dynamic dofs
      (kinetic energy of body and parts plus body modal strain energy above the static state)
      must stay below ``max_energy`` and below ``energy_factor x (energy_floor + E_0 +
      W_in)``. For a passive specimen E is at most the energy of the start state plus the work
      of the input, so the bound uses upper estimates: E_0 = E(z_0, ż_0) + Σ_r |F_r − F_st,r|
      |s_r − s_st,r| (element energy of a displaced start, ≥ ½ k Δs² for linear rows) and
      W_in = Σ_k Σ_r |F_r,k| |d_c(r),k − d_c(r),k−1| + Σ_k |f_ext,k · ż_k| / f_s (rod rows
      times input increments; external forces — tyres, force actuators — times velocity).
    """

    def __init__(self, assembly: Assembly, config: IntegratorConfig | None = None,
                 sensors: SensorSet | None = None, static: StaticSolution | None = None,
                 mode: str = "rig") -> None:
        if mode not in ("rig", "road"):
            raise IntegratorError(f"mode must be 'rig' or 'road', got {mode!r}")
        self.config = config or IntegratorConfig()
        self.static = static if static is not None else static_equilibrium(assembly)
        a = self.static.assembly
        if mode == "road":
            a = a.without_rods()
        self.assembly = a
        self.mode = mode
        self.sensors = sensors
        self._force_inputs: tuple[str, ...] = ()
        self._force_loop: ForceActuators | None = None
        self._rig_assembly = self.assembly
        self._precompute()
        if sensors is not None and self._qs.size:
            self.sensors = sensors.with_zero_rates(self._qs)
        self.reset()

    # ----------------------------------------------------------------- set-up
    def _precompute(self) -> None:
        a, cfg = self.assembly, self.config
        h = 1.0 / (cfg.sample_rate * cfg.substeps)
        al = cfg.alpha
        beta = 0.25 * (1.0 - al) ** 2
        gamma = 0.5 - al
        body = a.body
        omega = 2.0 * np.pi * np.asarray(body.frequencies_hz, dtype=float)
        qs = np.zeros(a.n_dof, dtype=bool)
        if cfg.quasi_static_above_hz is not None:
            qs[body.n_rigid:a.n_q] = omega[body.n_rigid:] >= 2.0 * np.pi * cfg.quasi_static_above_hz
        self._dyn = np.flatnonzero(~qs)
        self._qs = np.flatnonzero(qs)
        dyn, qsi = self._dyn, self._qs
        Bfull = a.B.toarray()
        Bd = Bfull[:, dyn]
        Bs = Bfull[:, qsi]
        sd = (a.mass + (1.0 + al) * (gamma * h * a.damping + beta * h * h * a.stiffness))[dyn]
        self._sinv = 1.0 / sd
        W = (Bd * self._sinv) @ Bd.T
        bp = (1.0 + al) * beta * h * h
        w2s = a.stiffness[qsi]
        Ws = (Bs / w2s) @ Bs.T / bp if qsi.size else np.zeros((0, 0))
        sg = Bs @ (a.gravity_force[qsi] / w2s) if qsi.size else np.zeros(a.n_rows)
        Wtot = W + Ws if qsi.size else W
        kind = a.laws.kind
        lin = a.laws.is_linear()
        li = np.flatnonzero(lin)
        ni = np.flatnonzero(~lin)
        par = a.laws.par
        kL, cL, f0L = par[li, 0].copy(), par[li, 1].copy(), par[li, 2].copy()
        KL = (1.0 + al) * (beta * h * h * kL + gamma * h * cL)
        A = np.linalg.inv(np.eye(li.size) + KL[:, None] * Wtot[np.ix_(li, li)])
        P = Wtot[np.ix_(ni, li)] @ A
        Q = A @ (KL[:, None] * Wtot[np.ix_(li, ni)])
        Wt = Wtot[np.ix_(ni, ni)] - Wtot[np.ix_(ni, li)] @ Q
        c = np.ascontiguousarray
        mass = a.mass[dyn]
        self._k = {
            "fg": c(a.gravity_force[dyn]), "dc": c(a.damping[dyn]), "dk": c(a.stiffness[dyn]),
            "sinv": c(self._sinv), "Bd": c(Bd), "BdT": c(Bd.T), "W": c(W),
            "WM": c((Bd / mass) @ Bd.T), "MinvBT": c(Bd.T / mass[:, None]),
            "li": c(li.astype(np.int64)),
            "ni": c(ni.astype(np.int64)), "kL": c(kL), "cL": c(cL), "f0L": c(f0L),
            "inpL": c(a.input_index[li].astype(np.int64)), "A": c(A), "P": c(P), "Q": c(Q),
            "Wt": c(Wt), "kindN": c(kind[ni].astype(np.int64)),
            "parN": c(par[ni]), "tx": c(a.laws.tab_x), "ty": c(a.laws.tab_y),
            "tm": c(a.laws.tab_m), "Ws": c(Ws), "sg": c(sg)}
        # rows touching only rigid parts (actuator rods, track rod) use the part columns only
        c0 = int(np.sum(dyn < a.n_q))
        part_only = ~np.any(Bd[:, :c0] != 0.0, axis=1)
        rows_m, rows_p = np.flatnonzero(~part_only), np.flatnonzero(part_only)
        self._k.update({
            "rows_m": c(rows_m.astype(np.int64)), "rows_p": c(rows_p.astype(np.int64)),
            "Bm": c(Bd[rows_m]), "BmT": c(Bd[rows_m].T), "Bp": c(Bd[np.ix_(rows_p, np.arange(
                c0, dyn.size))]), "BpT": c(Bd[np.ix_(rows_p, np.arange(c0, dyn.size))].T)})
        self._W = W
        self._Bd = Bd
        self._Bs = Bs
        self._w2s = w2s
        wheel_ops = np.stack([a.wheel_operator(w.name) for w in a.wheels]) \
            if a.wheels else np.zeros((0, 3, a.n_dof))
        self._wheel_ops = wheel_ops
        self._wheel_ops_dyn = c(wheel_ops[:, :, dyn])
        self._steer_dof = np.array([a.part_dofs(w.part).start + 5 if w.steered else -1
                                    for w in a.wheels], dtype=np.int64)
        pos_in_dyn = {int(j): i for i, j in enumerate(dyn)}
        self._steer_dyn = np.array([pos_in_dyn[int(i)] if i >= 0 else -1
                                    for i in self._steer_dof], dtype=np.int64)

    @property
    def n_quasi_static(self) -> int:
        """Body modes above ``quasi_static_above_hz`` handled quasi-statically."""
        return int(self._qs.size)

    def reset(self) -> None:
        """Back to the static equilibrium at t = 0 with zero input."""
        self.newton_failures = 0
        self.newton_iterations = 0
        self.n_samples = 0
        self.n_blocks = 0
        f_ext: np.ndarray | None = None
        if self.mode == "road":
            # the tyres carry the static wheel loads the rods carried
            loads = dict(self.static.wheel_loads)
            f_ext = sum((self._wheel_ops[i].T @ loads[w.name]
                         for i, w in enumerate(self.assembly.wheels)),
                        np.zeros(self.assembly.n_dof))
        self.set_state(self.static.z, np.zeros(self.assembly.n_dof), f_ext=f_ext)
        if self._force_loop is not None:
            self._force_loop.reset()

    # ------------------------------------------------------------ force control
    @property
    def force_inputs(self) -> tuple[str, ...]:
        """Inputs under force control (their input columns are force commands [N])."""
        return self._force_inputs

    def set_force_control(self, inputs: tuple[str, ...], loop: ForceActuators | None) -> None:
        """Force-control ``inputs`` (names of ``assembly.input_names``; ``()`` / None for pure
        displacement input) through ``loop`` and reset to the static state (module
        docstring)."""
        if self.mode != "rig":
            raise IntegratorError("set_force_control needs rig mode")
        inputs = tuple(inputs)
        base = self._rig_assembly
        names = tuple(base.input_names)
        unknown = [i for i in inputs if i not in names]
        if unknown:
            raise IntegratorError(f"set_force_control: unknown inputs {unknown}; inputs "
                                  f"{list(names)}")
        if inputs and loop is None:
            raise IntegratorError("set_force_control: force inputs need a loop")
        cols = np.array([names.index(i) for i in inputs], dtype=np.int64)
        rows = []
        for c, name in zip(cols, inputs, strict=True):
            r = np.flatnonzero(base.input_index == c)
            if r.size != 1:
                raise IntegratorError(f"set_force_control: input {name} has {r.size} rod rows "
                                      "(need exactly one)")
            rows.append(int(r[0]))
        rows_a = np.array(rows, dtype=np.int64)
        par = base.laws.par.copy()
        f0 = self.static.forces[rows_a].copy()
        par[rows_a, :3] = 0.0
        par[rows_a, 2] = f0  # the row keeps its static force; the actuator adds F_a
        self.assembly = base.with_laws(dataclasses.replace(base.laws, par=par)) if inputs \
            else base
        self._precompute()
        ops = []
        for c in cols:
            wheel, _, axis = names[c].partition("_")
            ops.append(self.assembly.wheel_operator(wheel)["xyz".index(axis)])
        self._force_ops = np.array(ops).reshape(len(ops), self.assembly.n_dof)
        self._force_inputs = inputs
        self._force_cols = cols
        self._force_rows = rows_a
        self._force_f0 = f0
        self._force_s0 = self.static.strokes[rows_a].copy()
        self._force_loop = loop if inputs else None
        self.reset()

    def set_state(self, z: np.ndarray, zd: np.ndarray, d: np.ndarray | None = None,
                  f_ext: np.ndarray | None = None) -> None:
        """Start from state (z, ż) with input d (default 0); z̈ from the equations of motion
        (quasi-static modes: their displacement enters through their element-space image)."""
        a = self.assembly
        nin = len(a.input_names)
        dd = np.zeros(nin) if d is None else np.asarray(d, dtype=float).copy()
        z = np.array(z, dtype=float)
        zd = np.array(zd, dtype=float)
        f, _, _ = a.row_forces(z, zd, dd, np.zeros(nin))
        acc = a.acceleration(z, zd, dd, np.zeros(nin), f_ext)
        dyn, qsi = self._dyn, self._qs
        self._x = z[dyn].copy()
        self._v = zd[dyn].copy()
        self._a = acc[dyn].copy()
        self._s = self._Bd @ self._x
        self._sd = self._Bd @ self._v
        self._sdd = self._Bd @ self._a
        self._ss = self._Bs @ z[qsi] if qsi.size else np.zeros(a.n_rows)
        self._ssd = self._Bs @ zd[qsi] if qsi.size else np.zeros(a.n_rows)
        self._ssdd = np.zeros(a.n_rows)
        self._F = f
        self._Fold = f.copy()
        self._WF = self._W @ f
        self._WFs = self._k["Ws"] @ f if qsi.size else np.zeros(a.n_rows)
        self._dprev = dd
        self._ddprev = np.zeros(nin)
        self._guard_start(z, zd, dd, f)

    # ------------------------------------------------------- divergence guard
    def _guard_start(self, z: np.ndarray, zd: np.ndarray, d: np.ndarray, f: np.ndarray) -> None:
        """Energy budget of a start state (class docstring): E_0, W_in = 0."""
        a, dyn = self.assembly, self._dyn
        zst = self.static.z
        f_st, _, _ = a.row_forces(zst, np.zeros(a.n_dof), np.zeros_like(d), np.zeros_like(d))
        ds = a.row_strokes(z, d) - a.row_strokes(zst, np.zeros_like(d))
        elem = float(np.sum(np.abs(f - f_st) * np.abs(ds)))
        self._e_m = a.mass[dyn]
        self._e_k = a.stiffness[dyn]
        self._e_zst = zst[dyn]
        e0 = self._energy(z[dyn][None, :], zd[dyn][None, :])[0]
        self._e_budget = elem + float(e0) if np.isfinite(e0) and np.isfinite(elem) else 0.0
        self._w_in = 0.0
        self._guard_prev_in = np.array(d, dtype=float)
        self._rod_rows = np.flatnonzero(a.input_index >= 0)
        self._rod_cols = a.input_index[self._rod_rows]
        self._substeps_done = 0
        self._misses = 0
        self._diverged = ""

    def _energy(self, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        """E per sample [J] of the dynamic dofs (samples x n_dyn states)."""
        return 0.5 * (v ** 2 @ self._e_m + (x - self._e_zst) ** 2 @ self._e_k)

    def _dof_label(self, j: int) -> str:
        """Name of dynamic dof ``j`` (body mode or rigid-part dof)."""
        a = self.assembly
        i = int(self._dyn[j])
        if i < a.n_q:
            return f"body mode {i} ({float(a.body.frequencies_hz[i]):.1f} Hz)"
        for p in a.parts:
            sl = a.part_dofs(p.name)
            if sl.start <= i < sl.stop:
                return f"part {p.name} dof {i - sl.start}"
        return f"dof {i}"

    def _diverge(self, k: int, what: str, start: int) -> SimulationDivergence:
        """The error for row ``k`` of the current block (first sample ``start``); refuse
        further steps."""
        i = start + k
        self._diverged = (f"simulation diverged in block {self.n_blocks} at sample {i} "
                          f"(row {k} of the block, t = {(i + 1) / self.config.sample_rate:.4f} "
                          f"s): {what}")
        return SimulationDivergence(self._diverged)

    def _check_block(self, rec_x: np.ndarray, rec_v: np.ndarray, rec_a: np.ndarray,
                     rec_s: np.ndarray, rec_f: np.ndarray, inputs: np.ndarray,
                     fext_d: np.ndarray, nf: np.ndarray, nrow: np.ndarray, start: int) -> None:
        """Raise :class:`SimulationDivergence` if this block (first sample ``start``) blew up
        (class docstring)."""
        cfg, a = self.config, self.assembly
        names = a.row_names
        first: tuple[int, str] | None = None
        for arr, kind in ((rec_x, "z"), (rec_v, "velocity"), (rec_a, "acceleration"),
                          (rec_s, "stroke"), (rec_f, "force")):
            bad = ~np.isfinite(arr)
            if bad.any():
                k = int(np.flatnonzero(bad.any(axis=1))[0])
                if first is None or k < first[0]:
                    c = int(np.flatnonzero(bad[k])[0])
                    label = self._dof_label(c) if kind in ("z", "velocity", "acceleration") \
                        else f"row {names[c]}"
                    first = (k, f"non-finite {kind} ({arr[k, c]}) of {label}")
        if first is not None:
            raise self._diverge(*first, start=start)
        if nf.any():
            allowed = cfg.newton_miss_grace + cfg.newton_miss_fraction * (
                self._substeps_done + (np.arange(nf.size) + 1) * cfg.substeps)
            over = np.flatnonzero(self._misses + np.cumsum(nf) > allowed)
            if over.size:
                k = int(over[0])
                r = int(nrow[k])  # nf[k] > 0 where the count crosses the allowance
                raise self._diverge(
                    k, start=start,
                    what=f"Newton did not converge to newton_tol {cfg.newton_tol:g} in "
                         f"{cfg.newton_max_iter} iterations in "
                         f"{self._misses + int(nf[:k + 1].sum())} sub-steps (tolerated: "
                         f"{cfg.newton_miss_grace} + {cfg.newton_miss_fraction:g} x "
                         f"sub-steps), worst row {names[r]}")
        # energy: work of the input up to each sample, then the bounds
        prev = np.vstack([self._guard_prev_in[None, :], inputs[:-1]])
        step = np.abs(inputs - prev)[:, self._rod_cols]
        w = (np.abs(rec_f[:, self._rod_rows]) * step).sum(axis=1)
        w = w + np.abs((fext_d * rec_v).sum(axis=1)) / cfg.sample_rate
        w_in = self._w_in + np.cumsum(w)
        e = self._energy(rec_x, rec_v)
        bound = np.minimum(cfg.max_energy, cfg.energy_factor * (
            cfg.energy_floor + self._e_budget + w_in))
        over = np.flatnonzero(e > bound)
        if over.size:
            k = int(over[0])
            parts = 0.5 * (self._e_m * rec_v[k] ** 2 + self._e_k * (rec_x[k] - self._e_zst) ** 2)
            j = int(np.argmax(parts))
            which = ("max_energy" if e[k] > cfg.max_energy else
                     f"energy_factor {cfg.energy_factor:g} x (floor {cfg.energy_floor:g} J + "
                     f"start {self._e_budget:.3g} J + input work {w_in[k]:.3g} J)")
            raise self._diverge(k, start=start,
                                what=f"runaway energy {e[k]:.4g} J > {bound[k]:.4g} J "
                                     f"({which}); largest share {parts[j]:.4g} J in "
                                     f"{self._dof_label(j)}")
        self._w_in = float(w_in[-1])
        self._guard_prev_in = inputs[-1].copy()
        self._substeps_done += nf.size * cfg.substeps
        self._misses += int(nf.sum())

    @property
    def time(self) -> float:
        """Time of the last output sample [s] (0 = static state)."""
        return self.n_samples / self.config.sample_rate

    def _full(self, xd: np.ndarray, forces: np.ndarray, quasi_static: bool) -> np.ndarray:
        """Full-size (samples x n) array from the dynamic part; quasi-static modes from
        q_s = Ω_s⁻² (g_s − B_sᵀ F) (``quasi_static``) or 0 (their rates)."""
        out = np.zeros((xd.shape[0], self.assembly.n_dof))
        out[:, self._dyn] = xd
        if quasi_static and self._qs.size:
            g = self.assembly.gravity_force[self._qs]
            qs = np.empty((xd.shape[0], self._qs.size))
            rowwise_affine(np.ascontiguousarray(forces), np.ascontiguousarray(-self._Bs.T), g,
                           1.0 / self._w2s, qs)
            out[:, self._qs] = qs
        return out

    @property
    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Copies of (z, ż, z̈) now (quasi-static modes: displacement only)."""
        f = self._F[None, :]
        return (self._full(self._x[None, :], f, True)[0],
                self._full(self._v[None, :], f, False)[0],
                self._full(self._a[None, :], f, False)[0])

    # -------------------------------------------------------------- stepping
    def _advance(self, inputs: np.ndarray, fext: np.ndarray,
                 defer: list[tuple[np.ndarray, ...]] | None = None) -> RawBlock:
        """Integrate one block; the divergence guard checks it now, or (``defer``: a list)
        later over several calls (:meth:`_check_deferred`)."""
        if self._diverged:
            raise SimulationDivergence(f"{self._diverged} (reset the simulator first)")
        a = self.assembly
        ns = inputs.shape[0]
        nd = self._dyn.size
        rec_x = np.empty((ns, nd))
        rec_v = np.empty((ns, nd))
        rec_a = np.empty((ns, nd))
        rec_s = np.empty((ns, a.n_rows))
        rec_f = np.empty((ns, a.n_rows))
        fext = np.asarray(fext, dtype=np.float64)
        if self._qs.size and np.any(fext[:, self._qs] != 0.0):
            raise IntegratorError(QS_FORCE_ERROR)
        fext_d = np.ascontiguousarray(fext[:, self._dyn])
        inputs = np.array(inputs, dtype=np.float64)
        loop = self._force_loop
        if loop is not None:
            cols = self._force_cols
            fa = np.asarray(loop.force(inputs[:, cols]), dtype=np.float64)
            fext = fext + fa @ self._force_ops
            if self._qs.size and np.any(fext[:, self._qs] != 0.0):
                raise IntegratorError("force actuators act on quasi-static body modes")
            fext_d = np.ascontiguousarray(fext[:, self._dyn])
            inputs[:, cols] = 0.0
        nf = np.zeros(ns, dtype=np.int64)
        nrow = np.full(ns, -1, dtype=np.int64)
        fails, iters = self._kernel(inputs, fext_d, rec_x, rec_v, rec_a, rec_s, rec_f, nf, nrow)
        if loop is not None:
            rows = self._force_rows
            rec_f[:, rows] = self._force_f0 - fa
            inputs[:, cols] = rec_s[:, rows] - self._force_s0
        if defer is None:
            self._check_block(rec_x, rec_v, rec_a, rec_s, rec_f, inputs, fext_d, nf, nrow,
                              self.n_samples)
        else:
            defer.append((rec_x, rec_v, rec_a, rec_s, rec_f, inputs, fext_d, nf, nrow))
        if loop is not None:
            loop.observe(inputs[:, cols])
        self.newton_failures += int(fails)
        self.newton_iterations += int(iters)
        self.n_samples += ns
        return RawBlock(self._full(rec_x, rec_f, True), self._full(rec_v, rec_f, False),
                        self._full(rec_a, rec_f, False), rec_s, rec_f, inputs)

    def _kernel_args(self) -> tuple[object, ...]:
        """The arguments of :func:`_run` between ``fext`` and the record arrays: the
        configuration, the precomputed operators and the state arrays (updated in place)."""
        cfg, k = self.config, self._k
        return (cfg.substeps, cfg.sample_rate,
                cfg.alpha, k["fg"], k["dc"], k["dk"], k["sinv"], k["Bd"], k["BdT"], k["W"],
                k["li"], k["ni"], k["kL"], k["cL"], k["f0L"], k["inpL"], k["A"], k["P"], k["Q"],
                k["Wt"], k["kindN"], k["parN"], k["tx"], k["ty"], k["tm"], cfg.newton_tol,
                cfg.newton_max_iter, self._x, self._v, self._a, self._s,
                self._sd, self._sdd, self._F, self._Fold, self._WF, self._dprev, self._ddprev,
                k["WM"], k["MinvBT"], k["Ws"], k["sg"], self._ss, self._ssd, self._ssdd,
                self._WFs, k["rows_m"], k["rows_p"], k["Bm"], k["BmT"], k["Bp"], k["BpT"])

    def _kernel(self, inputs: np.ndarray, fext_d: np.ndarray, rec_x: np.ndarray,
                rec_v: np.ndarray, rec_a: np.ndarray, rec_s: np.ndarray,
                rec_f: np.ndarray, rec_nf: np.ndarray, rec_nrow: np.ndarray) -> tuple[int, int]:
        return _run(np.ascontiguousarray(inputs, dtype=np.float64), fext_d,
                    *self._kernel_args(), rec_x, rec_v, rec_a, rec_s, rec_f, rec_nf, rec_nrow)

    def _check_deferred(self, defer: list[tuple[np.ndarray, ...]]) -> None:
        """Divergence guard over the blocks collected by :meth:`_advance` (``defer``)."""
        if defer:
            x, v, a, s, f, u, fe, nf, nrow = (np.concatenate([b[i] for b in defer])
                                              for i in range(len(defer[0])))
            self._check_block(x, v, a, s, f, u, fe, nf, nrow, start=self.n_samples - x.shape[0])

    def step_raw(self, spindle_motion: np.ndarray) -> RawBlock:
        """Advance by ``len(spindle_motion)`` samples (rig mode); recorded states."""
        raw = self._step_rig(spindle_motion)
        self.n_blocks += 1
        return raw

    def _step_rig(self, spindle_motion: np.ndarray) -> RawBlock:
        d = np.asarray(spindle_motion, dtype=float)
        nin = len(self.assembly.input_names)
        if d.ndim != 2 or d.shape[1] != nin:
            raise IntegratorError(
                f"spindle_motion: expected (samples x {nin}) for inputs "
                f"{list(self.assembly.input_names)}, got shape {d.shape}")
        if not np.all(np.isfinite(d)):
            bad = np.argwhere(~np.isfinite(d))[0]
            raise IntegratorError(f"spindle_motion: contains NaN/inf (first: row {bad[0]}, "
                                  f"input {self.assembly.input_names[bad[1]]})")
        return self._advance(d, np.zeros((1, self.assembly.n_dof)))

    def step_block(self, spindle_motion: np.ndarray) -> np.ndarray:
        """Advance one block in rig mode and return the sensor outputs (samples x channels)."""
        if self.sensors is None:
            raise IntegratorError("step_block needs a SensorSet (sensors=...); use step_raw")
        raw = self._step_rig(spindle_motion)
        y = np.asarray(self.sensors.evaluate(raw))
        bad = ~np.isfinite(y)
        if bad.any():
            k, c = (int(i) for i in np.argwhere(bad)[0])
            raise self._diverge(k, f"non-finite sensor output ({y[k, c]}) on channel "
                                   f"{self.sensors.names[c]}",
                                start=self.n_samples - y.shape[0])
        self.n_blocks += 1
        return y

    def wheel_states(self) -> WheelStates:
        """Current wheel-centre states (road hook input)."""
        nw = len(self.assembly.wheels)
        pos, vel, steer = np.empty((nw, 3)), np.empty((nw, 3)), np.empty(nw)
        wheel_state(self._x, self._v, self._wheel_ops_dyn, self._steer_dyn, pos, vel, steer)
        return WheelStates(tuple(w.name for w in self.assembly.wheels), pos, vel, steer)

    def road_kernel(self, n_samples: int) -> RoadKernel:
        """What a compiled road loop (:func:`road_sample`) needs to advance ``n_samples``
        output samples: the wheel operators, the kernel arguments (state updated in place) and
        empty record arrays. Hand it back to :meth:`finish_road` with the number of samples
        done (the tyre model stays with the caller: this module knows no tyres)."""
        nin = len(self.assembly.input_names)
        if self.mode != "road" and nin:
            raise IntegratorError("step_road needs mode='road' (rods removed)")
        if self._diverged:
            raise SimulationDivergence(f"{self._diverged} (reset the simulator first)")
        if self._qs.size and np.any(self._wheel_ops[:, :, self._qs] != 0.0):
            raise IntegratorError(QS_FORCE_ERROR)
        if self._force_loop is not None:
            raise IntegratorError("force actuators are a rig-mode feature (road mode has no "
                                  "rods)")
        ns, nd, m = int(n_samples), self._dyn.size, self.assembly.n_rows
        rec = RoadRecord(np.empty((ns, nd)), np.empty((ns, nd)), np.empty((ns, nd)),
                         np.empty((ns, m)), np.empty((ns, m)), np.zeros(ns, dtype=np.int64),
                         np.full(ns, -1, dtype=np.int64), np.zeros((ns, nd)),
                         np.empty((ns, len(self.assembly.wheels), 3)))
        return RoadKernel(self._wheel_ops_dyn, self._steer_dyn, np.zeros((1, nin)),
                          self._kernel_args(), rec, self.n_samples,
                          float(self.config.sample_rate), self._x, self._v)

    def finish_road(self, kernel: RoadKernel, done: int, fails: int, iters: int) -> RawBlock:
        """Book ``done`` samples advanced by a compiled road loop (:meth:`road_kernel`): the
        divergence guard over them (class docstring), the counters, the recorded states with
        the quasi-static modes filled in."""
        r = kernel.record
        parts = tuple(a[:done] for a in r[:7])
        x, v, acc, s, f, nf, nrow = parts
        inputs = np.zeros((done, kernel.zero_inputs.shape[1]))
        self.newton_failures += int(fails)
        self.newton_iterations += int(iters)
        self.n_samples += done
        self._check_block(x, v, acc, s, f, inputs, r.fext[:done], nf, nrow,
                          self.n_samples - done)
        self.n_blocks += 1
        return RawBlock(self._full(x, f, True), self._full(v, f, False),
                        self._full(acc, f, False), s, f, inputs, r.wheel_forces[:done])

    def step_road(self, n_samples: int, wheel_force_fn: WheelForceFn) -> RawBlock:
        """Advance ``n_samples`` in road mode with tyre forces from ``wheel_force_fn`` (the
        divergence guard checks the whole call at its end; the tyre hook is never called with
        a non-finite state)."""
        nin = len(self.assembly.input_names)
        if self.mode != "road" and nin:
            raise IntegratorError("step_road needs mode='road' (rods removed)")
        blocks = []
        fws = []
        zero_in = np.zeros((1, nin))
        defer: list[tuple[np.ndarray, ...]] = []
        for _ in range(int(n_samples)):
            t = (self.n_samples + 1) / self.config.sample_rate
            fw = np.asarray(wheel_force_fn(t, self.wheel_states()), dtype=float)
            if fw.shape != (len(self.assembly.wheels), 3):
                raise IntegratorError(f"wheel_force_fn returned shape {fw.shape}, expected "
                                      f"({len(self.assembly.wheels)}, 3)")
            fext = np.einsum("wkn,wk->n", self._wheel_ops, fw)[None, :]
            blocks.append(self._advance(zero_in, fext, defer))
            fws.append(fw)
            if not (np.isfinite(self._x).all() and np.isfinite(self._v).all()):
                break  # reported by the guard below
        self._check_deferred(defer)
        self.n_blocks += 1

        def cat(name: str) -> np.ndarray:
            return np.concatenate([getattr(b, name) for b in blocks])

        return RawBlock(cat("z"), cat("zd"), cat("zdd"), cat("s"), cat("forces"), cat("inputs"),
                        np.array(fws).reshape(-1, len(self.assembly.wheels), 3))

