r"""The RPC iteration loop: :func:`identify`, :class:`RPCIteration` (thesis 2.9.1, Figure 10).

A *plant* is anything that plays a drive (samples x m, drive units: m or N) and returns the
responses (samples x n, response units) — the rig + coach simulation, or a test system.

1. **System identification** (:func:`identify`): play the noise drive
   :math:`u_{si}` of :mod:`~coach_rig_ros.iteration.noise`, record :math:`y_{si}`, estimate
   :math:`H = S_{yu}S_{uu}^{-1}` (eq. 49-51, :mod:`~coach_rig_ros.iteration.frf`).
2. **Inverse** :math:`J = (H^H W H + \lambda I)^{-1} H^H W` (eq. 52-54 regularised,
   :mod:`~coach_rig_ros.iteration.inverse`), with the drives scaled by their identification
   noise RMS for the regularisation (drives in m and N alike), computed on the target's own
   record grid and applied as a whole-record filter
   (:class:`~coach_rig_ros.iteration.inverse.InverseFilter`; a short FIR of ``J`` is
   time-aliased and made the coach iteration diverge).
3. **Initial drive** (iteration 0): :math:`u_0 = J\,w` (eq. 53), ``w`` the target responses.
4. **Iteration** ``i >= 1``: :math:`u_i = u_b + \alpha\,\mathrm{diag}(g)\,J\,(w - y_b)`, with
   :math:`(u_b, y_b)` the last accepted drive and its response, :math:`\alpha` the global gain
   and :math:`g` the per-drive gains (thesis :math:`[\alpha_i] = diag(\alpha_{i,1..m})`); the
   response weights enter through ``W`` in ``J`` ("weighting added before the error
   back-calculation"). For a linear plant with an exact FRF the error contracts per line by
   :math:`(1 - \alpha)`: geometric convergence.
4a. **Anderson acceleration** (``acceleration: anderson``, an option; the default is the
   classic update above). The runs already played hold exact information the FRF lacks: for
   the stored runs :math:`j` (drives :math:`u_j`, weighted in-band residuals
   :math:`r_j = W^{1/2}\mathcal B(w - y_j)`) the differences to the base,
   :math:`\Delta U = [u_j - u_b]` and :math:`\Delta R = [r_j - r_b]`, satisfy
   :math:`\Delta R \approx -W^{1/2}\mathcal B\,T\,\Delta U` with ``T`` the plant's true
   Jacobian (cross-frequency coupling of the nonlinear elements included, which no FRF has).
   The combination :math:`\gamma = \arg\min_\gamma \lVert r_b - \Delta R\,\gamma\rVert^2`
   (a k x k least-squares problem, Tikhonov-damped by :math:`10^{-6}` of its diagonal) gives
   the drive :math:`\bar u = u_b - \Delta U\gamma` whose residual is predicted as
   :math:`\bar r = r_b - \Delta R\gamma` (exact for a linear plant), and the next drive is
   the RPC step from there: :math:`u = \bar u + \alpha\,\mathrm{diag}(g)\,J\,W^{-1/2}\bar r`
   (channels of weight 0 keep their unweighted residual). Without stored runs (iteration 1)
   this is the classic step; on a linear plant with an exact FRF it is a Krylov (GMRES-like)
   acceleration of the Richardson iteration that RPC is, so slowly contracting directions
   (weak singular values under Tikhonov, nonlinear distortion that shifts with the drive) are
   removed by the combination instead of by ``1 - alpha phi`` per iteration.
5. **Metrics** per iteration: TDDI per response channel (thesis eq. 55-57, in the iteration band
   when ``evaluate_in_band``), RMS error, optional :math:`D_{rel}` (pass a ``drel`` function),
   and the mean TDDI over the weighted (``w_r > 0``) responses.
6. **Divergence guard**: if the mean TDDI exceeds ``divergence_factor`` times the best mean so
   far (or the response is not finite), the iteration is *reverted*: the base goes back to the
   best drive and the gain is multiplied by ``gain_reduction``; below ``min_gain`` the run stops
   as ``stalled``.
7. **Stop** when an accepted iteration has mean TDDI ``<= target_tddi`` (``converged``) or
   after iteration ``max_iterations`` (iterations are numbered 0..max_iterations, so at most
   ``max_iterations + 1`` plant runs after the identification).

**FRF update** (``frf_update``, thesis: "updating the system model ... to localize the
linearisation of the often non-linear vehicle behaviour"): after every accepted iteration the
Welch spectra of its record :math:`(u_i, y_i)` are averaged into the accumulated spectra
(noise record + earlier iterations, old segments down-weighted by ``frf_forgetting``) and H1 is
re-estimated from the stack, then ``J`` is recomputed. Why this and not a secant/Broyden rank-1
update per line: an iteration record carries one drive vector per fine DFT line, so a Broyden
update only corrects ``H`` in the one direction of the last drive change and is driven by the
line-to-line noise of a single record; re-estimating H1 from the stacked records uses every
Welch segment (many independent drive vectors per line), averages the nonlinear distortion like
noise, and so converges to the *best linear approximation at the operating level and spectrum
of the target* — exactly the localised linearisation that speeds up a nonlinear plant. It also
reduces to the plain estimate for a linear plant.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Callable, Mapping
from typing import Protocol

import numpy as np

from coach_rig_ros.iteration.frf import FRFResult, cross_spectra, estimate_frf, h1
from coach_rig_ros.iteration.inverse import InverseFilter, band_limit, inverse_frf
from coach_rig_ros.iteration.noise import fade_window, noise_drive
from coach_rig_ros.iteration.rpc.config import IterationConfig, IterationError
from coach_rig_ros.iteration.rpc.state import (
    IterationHistory,
    IterationRecord,
    IterationResult,
    IterationState,
    Status,
    target_digest,
)
from coach_rig_ros.signals.damage import relative_pseudo_damage
from coach_rig_ros.signals.rainflow import pseudo_damage
from coach_rig_ros.signals.tddi import tddi

ProgressCallback = Callable[[str, int, Mapping[str, float]], None]
"""``callback(phase, iteration, metrics)``; phases ``identification``, ``iteration``, ``done``."""
DrelFunction = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""``drel(target, response) -> (n,)`` relative pseudo-damage per channel (samples x n in)."""


class Plant(Protocol):
    """A system that plays a drive and returns its responses."""

    def __call__(self, drive: np.ndarray) -> np.ndarray:
        """Drive samples x m (drive units) -> responses samples x n (same number of samples)."""
        ...


def relative_damage(target: np.ndarray, response: np.ndarray) -> np.ndarray:
    """Default :data:`DrelFunction`: :math:`D_{rel} = D_{sim} / D_{meas}` per channel.

    Pseudo-damage by ASTM rainflow + Basquin (beta = 6, no knee) + Miner
    (:func:`coach_rig_ros.signals.rainflow.pseudo_damage`, thesis eq. 58-61).
    """
    d_meas = np.array([pseudo_damage(target[:, c], name=f"target[{c}]")
                       for c in range(target.shape[1])])
    d_sim = np.array([pseudo_damage(response[:, c], name=f"response[{c}]")
                      for c in range(response.shape[1])])
    return relative_pseudo_damage(d_sim, d_meas)


def _run_plant(plant: Plant, drive: np.ndarray, n_resp: int | None, what: str) -> np.ndarray:
    y = np.asarray(plant(drive), dtype=np.float64)
    if y.ndim == 1:
        y = y[:, None]
    if y.ndim != 2 or y.shape[0] != drive.shape[0] or (n_resp is not None
                                                       and y.shape[1] != n_resp):
        want = f"({drive.shape[0]}, {n_resp if n_resp is not None else 'n'})"
        raise IterationError(f"plant returned shape {y.shape} for the {what} drive "
                             f"{drive.shape}; expected {want}")
    return y


def identify(plant: Plant, config: IterationConfig) -> FRFResult:
    """System identification: play the noise drive, estimate H1 (thesis eq. 49-51)."""
    u = noise_drive(config.noise, config.n_drives, config.sample_rate)
    y = _run_plant(plant, u, None, "identification noise")
    report = getattr(plant, "limit_report", None)
    if report is not None and not report.ok:
        worst = max(report.max_correction) * 1e3
        warnings.warn(f"identification noise clipped by the actuator limits "
                      f"({len(report.violations)} violations; max correction {worst:.3g} mm): "
                      f"H is biased; lower noise.rms. {report.summary(3)}", RuntimeWarning,
                      stacklevel=2)
    if not np.isfinite(y).all():
        raise IterationError("plant returned non-finite responses to the identification noise")
    if y.shape[1] < config.n_drives:
        raise IterationError(f"{y.shape[1]} responses < {config.n_drives} drives: the inverse "
                             "is under-determined (thesis 2.9.1 requires m <= n)")
    return estimate_frf(u, y, config.sample_rate, config.welch)


class RPCIteration:
    """The iteration loop as a resumable object: :meth:`step` runs one plant evaluation.

    Args:
        plant: the system to drive.
        target: desired responses ``w``, samples x n.
        config: iteration settings.
        state: a state to continue from (e.g. from a checkpoint); default a fresh run.
        frf: an FRF from an earlier identification (skips the noise run); ignored with state.
        channels: response names for the history (default ``r0, r1, ...``).
        drel: :data:`DrelFunction` for the relative pseudo-damage per iteration (default
            :func:`relative_damage`; ``None`` to skip).
        callback: optional :data:`ProgressCallback`.
    """

    def __init__(self, plant: Plant, target: np.ndarray, config: IterationConfig, *,
                 state: IterationState | None = None, frf: FRFResult | None = None,
                 channels: tuple[str, ...] | None = None,
                 drel: DrelFunction | None = relative_damage,
                 callback: ProgressCallback | None = None) -> None:
        w = np.asarray(target, dtype=np.float64)
        if w.ndim != 2 or w.shape[0] < config.welch.nperseg:
            raise IterationError(f"target must be samples x channels with at least "
                                 f"{config.welch.nperseg} samples, got shape {w.shape}")
        if not np.isfinite(w).all():
            bad = np.flatnonzero(~np.isfinite(w).all(axis=0)).tolist()
            raise IterationError(f"target has non-finite samples in channel(s) {bad}")
        n = w.shape[1]
        if n < config.n_drives:
            raise IterationError(f"{n} target responses < {config.n_drives} drives: the inverse "
                                 "is under-determined (thesis 2.9.1 requires m <= n)")
        if config.response_weights is not None and len(config.response_weights) != n:
            raise IterationError(f"response_weights has {len(config.response_weights)} values "
                                 f"for {n} target channels")
        if channels is not None and len(channels) != n:
            raise IterationError(f"{len(channels)} channel names for {n} target channels")
        n_fade = round(config.target_fade * config.sample_rate)
        if n_fade:
            if 2 * n_fade >= w.shape[0]:
                raise IterationError(f"target_fade {config.target_fade:g} s: the target has only "
                                     f"{w.shape[0] / config.sample_rate:g} s")
            w = w * fade_window(w.shape[0], n_fade)[:, None]
        self.plant = plant
        self.config = config
        self.target = w
        self.drel = drel
        self.callback = callback
        self._gains = (np.ones(config.n_drives) if config.drive_gains is None
                       else np.asarray(config.drive_gains, dtype=np.float64))
        self._w_eval = (band_limit(w, config.sample_rate, config.inverse.band)
                        if config.evaluate_in_band else w)
        self._weights = (np.ones(n) if config.response_weights is None
                         else np.asarray(config.response_weights, dtype=np.float64))
        if config.response_scaling == "target_rms":
            rms = np.sqrt(np.mean(self._w_eval ** 2, axis=0))
            if not (rms[self._weights > 0] > 0).all():
                empty = np.flatnonzero((rms <= 0) & (self._weights > 0))
                flat = [channels[i] if channels else int(i) for i in empty]
                raise IterationError(f"response_scaling target_rms: target channel(s) {flat} "
                                     "have no content in the band (RMS 0); weight them 0")
            self._weights = np.divide(self._weights, rms ** 2, out=np.zeros(n),
                                      where=self._weights > 0)
        digest = target_digest(w)
        if state is None:
            names = channels if channels is not None else tuple(f"r{i}" for i in range(n))
            state = IterationState(
                next_iteration=0, gain=config.gain, status="identify", frf=None, drive=None,
                response=None, mean_tddi=math.inf, best_drive=None, best_response=None,
                best_mean_tddi=math.inf, history=IterationHistory(channels=names),
                target_digest=digest)
            if frf is not None:
                state = self._with_frf(state, frf)
        elif state.target_digest != digest:
            raise IterationError("cannot resume: the target responses differ from the ones "
                                 "the state was computed for (digest mismatch)")
        self._state = state
        self._J: np.ndarray | None = None
        self._inverse: InverseFilter | None = None
        # drives are regularised relative to their identification noise RMS (units m and N)
        self._drive_scale = np.broadcast_to(np.asarray(config.noise.rms, dtype=np.float64),
                                            (config.n_drives,)).copy()

    # -- state ---------------------------------------------------------------------------
    @property
    def state(self) -> IterationState:
        """Current immutable state (checkpoint it after every :meth:`step`)."""
        return self._state

    @property
    def done(self) -> bool:
        """True once the run has stopped."""
        return self._state.done

    @property
    def weights(self) -> np.ndarray:
        """Response weights ``(n,)`` as ``J`` uses them (``target_rms`` scaling applied)."""
        return self._weights.copy()

    @property
    def evaluation_target(self) -> np.ndarray:
        """The target the TDDI is computed against (faded; band-limited when
        ``evaluate_in_band``), samples x n."""
        return self._w_eval

    @property
    def drive_scale(self) -> np.ndarray:
        """Drive scales ``(m,)`` of the regularisation (identification noise RMS)."""
        return self._drive_scale.copy()

    @property
    def J(self) -> np.ndarray:
        """Current inverse ``(nf, m, n)``."""
        if self._state.frf is None:
            raise IterationError("no FRF yet: run identify() or step() first")
        if self._J is None:
            self._J = inverse_frf(self._state.frf.H, self._state.frf.freq, self.config.inverse,
                                  self._weights, self._drive_scale)
        return self._J

    @property
    def inverse(self) -> InverseFilter:
        """Current inverse as a filter on the target's record grid (applies ``J``)."""
        if self._state.frf is None:
            raise IterationError("no FRF yet: run identify() or step() first")
        if self._inverse is None:
            self._inverse = InverseFilter(self._state.frf.H, self._state.frf.freq,
                                          self.target.shape[0], self.config.sample_rate,
                                          self.config.inverse, self._weights,
                                          self._drive_scale)
        return self._inverse

    def _with_frf(self, state: IterationState, frf: FRFResult) -> IterationState:
        if frf.n_drives != self.config.n_drives or frf.n_responses != self.target.shape[1]:
            raise IterationError(f"FRF is {frf.n_responses} x {frf.n_drives} (responses x "
                                 f"drives); target/config need {self.target.shape[1]} x "
                                 f"{self.config.n_drives}")
        if frf.freq.size != self.config.welch.nperseg // 2 + 1:
            raise IterationError(f"FRF has {frf.freq.size} lines; welch.nperseg "
                                 f"{self.config.welch.nperseg} needs "
                                 f"{self.config.welch.nperseg // 2 + 1}")
        f = frf.freq
        band = (f >= self.config.inverse.band[0]) & (f <= self.config.inverse.band[1])
        coh = float(np.mean(frf.coherence[band])) if band.any() else math.nan
        history = dataclasses.replace(state.history, mean_coherence=coh)
        return dataclasses.replace(state, frf=frf, history=history,
                                   status="running" if state.status == "identify"
                                   else state.status)

    def _notify(self, phase: str, iteration: int, metrics: Mapping[str, float]) -> None:
        if self.callback is not None:
            self.callback(phase, iteration, metrics)

    # -- phases --------------------------------------------------------------------------
    def identify(self) -> FRFResult:
        """Run the identification (if not done yet) and return the FRF."""
        if self._state.frf is None:
            self._notify("identification", -1, {})
            frf = identify(self.plant, self.config)
            if frf.n_responses != self.target.shape[1]:
                raise IterationError(f"plant has {frf.n_responses} responses, target "
                                     f"{self.target.shape[1]} channels")
            self._state = self._with_frf(self._state, frf)
            self._J = None
            self._inverse = None
            coh = self._state.history.mean_coherence
            self._notify("identification", -1,
                         {"mean_coherence": math.nan if coh is None else float(coh)})
        assert self._state.frf is not None
        return self._state.frf

    def _metrics(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        y_eval = (band_limit(y, self.config.sample_rate, self.config.inverse.band)
                  if self.config.evaluate_in_band else y)
        g = tddi(self._w_eval, y_eval)
        rms = np.sqrt(np.mean((self._w_eval - y_eval) ** 2, axis=0))
        drel = None if self.drel is None else np.asarray(self.drel(self._w_eval, y_eval),
                                                         dtype=np.float64)
        return g, rms, drel

    def step(self) -> IterationRecord:
        """Play the next drive (identifying first if needed) and update the state."""
        if self.done:
            raise IterationError(f"iteration already finished ({self._state.status})")
        self.identify()
        st = self._state
        cfg = self.config
        i = st.next_iteration
        if i == 0:
            drive = self.inverse(self.target)
            gain_used: float | None = None
        else:
            assert st.drive is not None
            assert st.response is not None
            if cfg.acceleration == "anderson":
                base, err = self._anderson(st)
            else:
                base, err = st.drive, self.target - st.response
            corr = self.inverse(err)
            drive = base + st.gain * self._gains[None, :] * corr
            gain_used = st.gain
        t0 = time.perf_counter()
        y = _run_plant(self.plant, drive, self.target.shape[1], f"iteration {i}")
        plant_s = time.perf_counter() - t0
        finite = bool(np.isfinite(y).all())
        if finite:
            g, rms, drel = self._metrics(y)
            sel = g[self._weights > 0]
            mean_g, max_g = float(np.mean(sel)), float(np.max(sel))
        else:
            n = self.target.shape[1]
            g, rms, drel = np.full(n, np.nan), np.full(n, np.nan), None
            mean_g = max_g = math.inf
        if i == 0:
            if not (finite and math.isfinite(mean_g)):
                raise IterationError("plant returned non-finite responses (or TDDI) for the "
                                     "initial drive u0 = J w")
            accepted = True
        else:
            accepted = finite and mean_g <= cfg.divergence_factor * st.best_mean_tddi
        frf_updated = False
        frf_new = None
        if accepted:
            new = dataclasses.replace(st, drive=drive, response=y, mean_tddi=mean_g)
            if mean_g < st.best_mean_tddi:
                new = dataclasses.replace(new, best_drive=drive, best_response=y,
                                          best_mean_tddi=mean_g)
            if cfg.frf_update:
                assert st.frf is not None
                spectra = st.frf.spectra.combine(
                    cross_spectra(drive, y, cfg.sample_rate, cfg.welch), cfg.frf_forgetting)
                frf_new = h1(spectra)
            gain = st.gain
        else:
            new = dataclasses.replace(st, drive=st.best_drive, response=st.best_response,
                                      mean_tddi=st.best_mean_tddi)
            gain = st.gain * cfg.gain_reduction
        if cfg.acceleration == "anderson" and finite:
            new = self._remember(new, drive, y)
        if frf_new is not None:
            new = dataclasses.replace(new, frf=frf_new)
            self._J = None
            self._inverse = None
            frf_updated = True
        record = IterationRecord(
            iteration=i, tddi=tuple(float(v) for v in g), mean_tddi=mean_g, max_tddi=max_g,
            rms_error=tuple(float(v) for v in rms),
            drel=None if drel is None else tuple(float(v) for v in drel), gain=gain_used,
            accepted=accepted, frf_updated=frf_updated, plant_seconds=plant_s)
        if accepted and mean_g <= cfg.target_tddi:
            status: Status = "converged"
        elif i >= cfg.max_iterations:
            status = "max_iterations"
        elif gain < cfg.min_gain:
            status = "stalled"
        else:
            status = "running"
        self._state = dataclasses.replace(new, next_iteration=i + 1, gain=gain, status=status,
                                          history=st.history.append(record))
        self._notify("iteration", i, {"mean_tddi": mean_g, "max_tddi": max_g,
                                      "gain": float(gain_used or 0.0),
                                      "accepted": float(accepted)})
        if self.done:
            self._notify("done", i, {"best_mean_tddi": self._state.best_mean_tddi})
        return record

    def _residual(self, y: np.ndarray) -> np.ndarray:
        r"""Weighted evaluated residual :math:`W^{1/2}\mathcal B(w - y)`, samples x n."""
        e = self.target - y
        if self.config.evaluate_in_band:
            e = band_limit(e, self.config.sample_rate, self.config.inverse.band)
        return e * np.sqrt(self._weights)[None, :]

    def _remember(self, st: IterationState, drive: np.ndarray, y: np.ndarray,
                  ) -> IterationState:
        """``st`` with the run ``(drive, residual(y))`` appended to the Anderson memory."""
        keep = self.config.anderson_depth + 1
        r = self._residual(y)[None]
        if st.past_drives is None or st.past_residuals is None:
            pu, pr = drive[None], r
        else:
            pu = np.concatenate([st.past_drives, drive[None]])[-keep:]
            pr = np.concatenate([st.past_residuals, r])[-keep:]
        return dataclasses.replace(st, past_drives=pu, past_residuals=pr)

    def _anderson(self, st: IterationState) -> tuple[np.ndarray, np.ndarray]:
        r"""Base drive :math:`\bar u` and the error to correct (step 4a of the module
        docstring): the Anderson combination of the stored runs, or the classic
        ``(u_b, w - y_b)`` while fewer than two runs are stored."""
        assert st.drive is not None and st.response is not None
        u_b = st.drive
        e_raw = self.target - st.response
        if st.past_drives is None or st.past_residuals is None or len(st.past_drives) < 2:
            return u_b, e_raw
        r_b = self._residual(st.response)
        du = st.past_drives - u_b[None]
        keep = np.sqrt(np.einsum("kij,kij->k", du, du)) > 0  # the base itself is no step
        if not keep.any():
            return u_b, e_raw
        du = du[keep]
        dr = st.past_residuals[keep] - r_b[None]
        k = du.shape[0]
        g = np.einsum("aij,bij->ab", dr, dr)
        b = np.einsum("aij,ij->a", dr, r_b)
        g = g + 1e-6 * np.diag(np.diag(g)) + 1e-300 * np.eye(k)
        try:
            gamma = np.linalg.solve(g, b)
        except np.linalg.LinAlgError:
            return u_b, e_raw
        if not np.isfinite(gamma).all():
            return u_b, e_raw
        u_bar = u_b - np.einsum("a,aij->ij", gamma, du)
        r_bar = r_b - np.einsum("a,aij->ij", gamma, dr)
        sw = np.sqrt(self._weights)
        e_bar = np.divide(r_bar, sw[None, :], out=e_raw.copy(), where=sw[None, :] > 0)
        return u_bar, e_bar

    def rebase(self, drive: np.ndarray, response: np.ndarray) -> tuple[np.ndarray, float]:
        """Offer a drive played elsewhere (``response`` its plant response, samples x n) as the
        base: when its mean TDDI beats the best so far it becomes base and best (no history
        record, no FRF update). Returns its TDDI per channel and mean TDDI."""
        if self._state.frf is None or self._state.next_iteration == 0:
            raise IterationError("rebase: run the identification and iteration 0 first")
        y = np.asarray(response, dtype=np.float64)
        if y.shape != self.target.shape or not np.isfinite(y).all():
            raise IterationError(f"rebase: response shape {y.shape} (finite: "
                                 f"{bool(np.isfinite(y).all())}); need {self.target.shape}")
        g, _rms, _drel = self._metrics(y)
        mean_g = float(np.mean(g[self._weights > 0]))
        if mean_g < self._state.best_mean_tddi:
            d = np.asarray(drive, dtype=np.float64)
            self._state = dataclasses.replace(
                self._state, drive=d, response=y, mean_tddi=mean_g, best_drive=d,
                best_response=y, best_mean_tddi=mean_g)
        return g, mean_g

    def run(self, after_step: Callable[[RPCIteration], None] | None = None) -> IterationResult:
        """Step until done; ``after_step(self)`` runs after every iteration (e.g. checkpoint)."""
        while not self.done:
            self.step()
            if after_step is not None:
                after_step(self)
        return self.result()

    def result(self) -> IterationResult:
        """Best drive and response so far, the history and the status."""
        st = self._state
        if st.best_drive is None or st.best_response is None or st.frf is None:
            raise IterationError("no iteration has been run yet")
        return IterationResult(st.best_drive, st.best_response, st.history, st.status, st.frf)
