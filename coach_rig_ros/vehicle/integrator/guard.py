"""The divergence guard of the integrator (:class:`DivergenceGuard`): a run that blows up stops
with a :class:`~coach_rig_ros.vehicle.integrator.config.SimulationDivergence` naming the block,
the sample and the dof / row, instead of returning garbage.

Checked after every block, before the simulator returns anything; the simulator then refuses
to step again until it is reset:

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

from __future__ import annotations

import numpy as np

from coach_rig_ros.vehicle.assembly import Assembly
from coach_rig_ros.vehicle.integrator.config import IntegratorConfig, SimulationDivergence


class DivergenceGuard:
    """The energy budget and Newton-miss count of one run (module docstring); the simulator
    makes one afresh at every start state (``Simulator.set_state``)."""

    def __init__(self, config: IntegratorConfig, assembly: Assembly, dyn: np.ndarray,
                 static_z: np.ndarray, z: np.ndarray, zd: np.ndarray, d: np.ndarray,
                 f: np.ndarray) -> None:
        """The guard of a run starting from state (z, ż) with input ``d`` and row forces
        ``f``: the energy budget of the start state E_0, W_in = 0 (module docstring);
        ``static_z`` the static equilibrium, ``dyn`` the dynamic dofs."""
        self.config = config
        self.assembly = assembly
        self._dyn = dyn
        a = assembly
        zst = static_z
        f_st, _, _ = a.row_forces(zst, np.zeros(a.n_dof), np.zeros_like(d), np.zeros_like(d))
        ds = a.row_strokes(z, d) - a.row_strokes(zst, np.zeros_like(d))
        elem = float(np.sum(np.abs(f - f_st) * np.abs(ds)))
        self._e_m = a.mass[dyn]
        self._e_k = a.stiffness[dyn]
        self._e_zst = zst[dyn]
        e0 = self.energy(z[dyn][None, :], zd[dyn][None, :])[0]
        self._e_budget = elem + float(e0) if np.isfinite(e0) and np.isfinite(elem) else 0.0
        self._w_in = 0.0
        self._prev_input = np.array(d, dtype=float)
        self._rod_rows = np.flatnonzero(a.input_index >= 0)
        self._rod_cols = a.input_index[self._rod_rows]
        self._substeps_done = 0
        self._misses = 0
        self.diverged = ""
        """The divergence message once a check failed ("" before): the run is refused."""

    def energy(self, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        """E per sample [J] of the dynamic dofs (samples x n_dyn states)."""
        return 0.5 * (v ** 2 @ self._e_m + (x - self._e_zst) ** 2 @ self._e_k)

    def dof_label(self, j: int) -> str:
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

    def diverge(self, k: int, what: str, start: int, block: int) -> SimulationDivergence:
        """The error for row ``k`` of block number ``block`` (first sample ``start``); refuse
        further steps."""
        i = start + k
        self.diverged = (f"simulation diverged in block {block} at sample {i} "
                          f"(row {k} of the block, t = {(i + 1) / self.config.sample_rate:.4f} "
                          f"s): {what}")
        return SimulationDivergence(self.diverged)

    def check(self, rec_x: np.ndarray, rec_v: np.ndarray, rec_a: np.ndarray,
              rec_s: np.ndarray, rec_f: np.ndarray, inputs: np.ndarray, fext_d: np.ndarray,
              nf: np.ndarray, nrow: np.ndarray, start: int, block: int) -> None:
        """Raise :class:`SimulationDivergence` if block number ``block`` (first sample
        ``start``; its records as the kernel wrote them: dynamic z, ż, z̈, row strokes and
        forces, the inputs, the external forces on the dynamic dofs, the Newton misses and
        worst rows per sample) blew up (module docstring); else book it."""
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
                    label = self.dof_label(c) if kind in ("z", "velocity", "acceleration") \
                        else f"row {names[c]}"
                    first = (k, f"non-finite {kind} ({arr[k, c]}) of {label}")
        if first is not None:
            raise self.diverge(*first, start, block)
        if nf.any():
            allowed = cfg.newton_miss_grace + cfg.newton_miss_fraction * (
                self._substeps_done + (np.arange(nf.size) + 1) * cfg.substeps)
            over = np.flatnonzero(self._misses + np.cumsum(nf) > allowed)
            if over.size:
                k = int(over[0])
                r = int(nrow[k])  # nf[k] > 0 where the count crosses the allowance
                raise self.diverge(
                    k, start=start, block=block,
                    what=f"Newton did not converge to newton_tol {cfg.newton_tol:g} in "
                         f"{cfg.newton_max_iter} iterations in "
                         f"{self._misses + int(nf[:k + 1].sum())} sub-steps (tolerated: "
                         f"{cfg.newton_miss_grace} + {cfg.newton_miss_fraction:g} x "
                         f"sub-steps), worst row {names[r]}")
        # energy: work of the input up to each sample, then the bounds
        prev = np.vstack([self._prev_input[None, :], inputs[:-1]])
        step = np.abs(inputs - prev)[:, self._rod_cols]
        w = (np.abs(rec_f[:, self._rod_rows]) * step).sum(axis=1)
        w = w + np.abs((fext_d * rec_v).sum(axis=1)) / cfg.sample_rate
        w_in = self._w_in + np.cumsum(w)
        e = self.energy(rec_x, rec_v)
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
            raise self.diverge(k, start=start, block=block,
                                what=f"runaway energy {e[k]:.4g} J > {bound[k]:.4g} J "
                                     f"({which}); largest share {parts[j]:.4g} J in "
                                     f"{self.dof_label(j)}")
        self._w_in = float(w_in[-1])
        self._prev_input = inputs[-1].copy()
        self._substeps_done += nf.size * cfg.substeps
        self._misses += int(nf.sum())
