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
stop the run: divergence guard, :mod:`.guard`). Per step this costs two dense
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

The package: :mod:`.config` (settings, errors, :class:`RawBlock`), :mod:`.hht` (the compiled
step loop and its typed operator / state tuples), :mod:`.guard` (the divergence guard),
:mod:`.road` (the proving-ground coupling), :mod:`.simulator` (:class:`Simulator`: precompute,
state, stepping).
"""

from __future__ import annotations

from coach_rig_ros.vehicle.integrator.config import (
    IntegratorConfig,
    IntegratorError,
    RawBlock,
    SimulationDivergence,
)
from coach_rig_ros.vehicle.integrator.hht import rowwise_affine
from coach_rig_ros.vehicle.integrator.road import (
    RoadKernel,
    RoadRecord,
    WheelForceFn,
    WheelStates,
    road_sample,
    wheel_state,
)
from coach_rig_ros.vehicle.integrator.simulator import QS_FORCE_ERROR, ForceActuators, Simulator

__all__ = ["QS_FORCE_ERROR", "ForceActuators", "IntegratorConfig", "IntegratorError", "RawBlock",
           "RoadKernel", "RoadRecord", "SimulationDivergence", "Simulator", "WheelForceFn",
           "WheelStates", "road_sample", "rowwise_affine", "wheel_state"]
