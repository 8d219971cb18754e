r"""The reachable limit of a drive iteration: the best drive a rig layout can play.

An iteration can only be as good as the rig allows. With ``m`` drives and ``n > m`` target
responses (the coach on the 10-channel rig: 10 drives, 32 accelerations; the free coach on the
road moves all 24 spindle directions) part of the target lies outside what any drive can
produce. This module computes that floor, so that the TDDI an iteration reaches splits into
the iteration's fault (its distance to the limit) and the rig's (the limit's distance to 0).

**Linear limit.** Per line :math:`f_k` of the record's own DFT grid (``rfftfreq(N)``, ``H``
interpolated from the Welch grid) the least-squares drive with the iteration's response weights
:math:`W = \mathrm{diag}(w_r)` is

.. math::

    U^*(f_k) = \arg\min_U \lVert W^{1/2}\,(A(f_k) - H(f_k)\,U)\rVert^2
             = (W^{1/2} H)^{+}\,W^{1/2} A(f_k),

:math:`A` the target spectrum, :math:`(\cdot)^+` the Moore-Penrose pseudo-inverse (truncated SVD
with the relative cut-off ``rcond``, inside the iteration band; 0 outside). The predicted
response is :math:`Y^* = H U^* = P A` with the weighted projection
:math:`P = H (W^{1/2}H)^+ W^{1/2}` onto the reachable subspace, the residual
:math:`(I - P) A` is what no drive can remove. Back in the time domain (band-limited as the
iteration evaluates), the **TDDI floor** per channel ``r`` is

.. math::

    G_r^{lin} = \sqrt{\frac{\sum_t (a_r - y^*_r)^2}{\sum_t (a_r - \bar a_r)^2}}.

By Parseval :math:`u^*` minimises :math:`\sum_r w_r \sum_t (a_r - y_r)^2` over every drive of
the record *for the linear model taken periodic in the record*: no drive the rig plays does
better through ``H`` except by record-end transients. It is a floor, not a playable drive:
the weak singular directions of ``H`` get gains :math:`1/\sigma_{min}` (lightly damped poles
of the inverse, ringing across the record end), so :math:`u^*` is large, wraps around and
the plant clips it. The ``plant`` TDDI of :math:`u^*` played from rest shows how far that is
from what the plant does with it.

**Nonlinear limit.** The plant is a model, so its own best is computed by iterating on it to
convergence with no cap on the iterations, starting from the better (on the plant) of
:math:`u^*` and :math:`J w`: the RPC loop of
:class:`~coach_rig_ros.iteration.rpc.RPCIteration` with the FRF re-estimated from every record
(H1 over the stacked records: the best linear approximation about the current drive), gain
and regularisation :data:`NONLINEAR_SOLVER` (gain 0.8, :math:`\varepsilon = 10^{-4}`) and its
divergence guard (a worse run is reverted, the gain halved). Its fixed point does not depend
on the gain or on :math:`\varepsilon`: :math:`J e = (H^HWH + \lambda I)^{-1}H^HW e = 0` iff
:math:`H^H W e = 0`, the first-order condition of
:math:`\min_u \Phi(u) = \sum_r w_r \sum_t (a_r - \mathcal P(u)_r)^2` with the local FRF as the
Jacobian (Gauss-Newton); gain and :math:`\varepsilon` only set the speed. It stops when the
best mean TDDI has improved by less than ``rel_tol`` (relative) plus ``abs_tol`` over
``patience`` runs, or the guard has reduced the gain below ``min_gain`` (no step improves) --
converged -- or when ``max_runs`` is reached (then ``converged`` is False and the floor is an
upper bound). Weak directions with :math:`\sigma^2 \ll \lambda` contract by only
:math:`1 - \sigma^2/\lambda` per run, so "converged" means: no further progress at the
resolution the FRF allows.

Functional core: no ROS. TDDI is dimensionless; drives in the plant's drive units (m, N).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.fft

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.iteration.frf import FRFResult
from coach_rig_ros.iteration.inverse import (
    InverseConfig,
    band_limit,
    interpolate_lines,
    inverse_frf,
)
from coach_rig_ros.iteration.rpc import IterationConfig, Plant, RPCIteration
from coach_rig_ros.signals.tddi import tddi


class LimitError(CoachRigError, ValueError):
    """The reachable limit cannot be computed for these targets, FRF or plant."""


NONLINEAR_SOLVER: Mapping[str, Any] = {"gain": 0.8, "inverse": {"epsilon": 1e-4}}
"""Settings of the nonlinear solve over the iteration's (module docstring)."""


@dataclass(frozen=True)
class ReachableLimit:
    """TDDI floors per target channel (module docstring for the definitions).

    Attributes:
        channels: target channel names.
        weighted: ``True`` for the channels with response weight > 0 (the ones averaged).
        linear: TDDI of the least-squares drive through the linear model ``H``.
        plant: TDDI of the least-squares drive played through the plant (``None`` without one).
        nonlinear: TDDI of the best drive of the nonlinear solve on the plant, or of
            :math:`u^*` when that played better (``None`` when not computed).
        nonlinear_history: mean TDDI of every run of the nonlinear solve (the first: ``J w``).
        nonlinear_runs: plant runs of the nonlinear solve.
        converged: whether the nonlinear solve met its stopping tolerance.
        drive: the least-squares drive :math:`u^*` (samples x m, drive units).
        nonlinear_drive: the best drive of the nonlinear solve (``None`` when not computed).
        rcond: relative singular-value cut-off of the pseudo-inverse.
    """

    channels: tuple[str, ...]
    weighted: tuple[bool, ...]
    linear: tuple[float, ...]
    plant: tuple[float, ...] | None
    nonlinear: tuple[float, ...] | None
    nonlinear_history: tuple[float, ...]
    nonlinear_runs: int
    converged: bool | None
    drive: np.ndarray = dataclasses.field(repr=False)
    nonlinear_drive: np.ndarray | None = dataclasses.field(repr=False, default=None)
    rcond: float = 1e-9

    def _mean(self, g: tuple[float, ...] | None) -> float | None:
        if g is None:
            return None
        sel = np.asarray(g)[np.asarray(self.weighted)]
        return float(np.mean(sel))

    def _max(self, g: tuple[float, ...] | None) -> float | None:
        if g is None:
            return None
        return float(np.max(np.asarray(g)[np.asarray(self.weighted)]))

    @property
    def mean_linear(self) -> float:
        """Mean linear floor over the weighted channels."""
        v = self._mean(self.linear)
        assert v is not None
        return v

    @property
    def mean_plant(self) -> float | None:
        """Mean TDDI of :math:`u^*` through the plant over the weighted channels."""
        return self._mean(self.plant)

    @property
    def mean_nonlinear(self) -> float | None:
        """Mean nonlinear floor over the weighted channels."""
        return self._mean(self.nonlinear)

    def summary(self) -> dict[str, float | None]:
        """Mean and max of each floor over the weighted channels."""
        return {"mean_linear": self.mean_linear, "max_linear": self._max(self.linear),
                "mean_plant": self.mean_plant, "max_plant": self._max(self.plant),
                "mean_nonlinear": self.mean_nonlinear,
                "max_nonlinear": self._max(self.nonlinear)}

    def to_dict(self) -> dict[str, Any]:
        """JSON-able mapping (the ``limit`` entry of ``iteration.json``; no drives)."""
        def fl(g: tuple[float, ...] | None) -> list[float | None] | None:
            return None if g is None else [float(v) if math.isfinite(v) else None for v in g]

        return {"channels": list(self.channels), "weighted": list(self.weighted),
                "linear": fl(self.linear), "plant": fl(self.plant),
                "nonlinear": fl(self.nonlinear),
                "nonlinear_history": fl(self.nonlinear_history),
                "nonlinear_runs": self.nonlinear_runs, "converged": self.converged,
                "rcond": self.rcond, **self.summary()}

    def table(self) -> str:
        """Per-channel text table of the floors (what ``coach-rig iterate --limit`` prints)."""
        head = f"{'channel':12s} {'linear':>8s} {'plant':>8s} {'nonlin':>8s}"
        rows = [head]

        def cell(g: tuple[float, ...] | None, i: int) -> str:
            return f"{'-':>8s}" if g is None else f"{g[i]:8.4f}"

        for i, c in enumerate(self.channels):
            mark = "" if self.weighted[i] else "  (weight 0)"
            rows.append(f"{c:12s} {cell(self.linear, i)} {cell(self.plant, i)} "
                        f"{cell(self.nonlinear, i)}{mark}")
        s = self.summary()

        def num(v: float | None) -> str:
            return f"{'-':>8s}" if v is None else f"{v:8.4f}"

        rows.append(f"{'mean':12s} {num(s['mean_linear'])} {num(s['mean_plant'])} "
                    f"{num(s['mean_nonlinear'])}")
        rows.append(f"{'max':12s} {num(s['max_linear'])} {num(s['max_plant'])} "
                    f"{num(s['max_nonlinear'])}")
        return "\n".join(rows)


def least_squares_drive(frf: FRFResult, target: np.ndarray, config: IterationConfig,
                        weights: np.ndarray, drive_scale: np.ndarray | None = None,
                        rcond: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    r"""The weighted least-squares drive :math:`u^* = \mathcal F^{-1}\{(W^{1/2}H)^+W^{1/2}A\}`
    and its linear response :math:`y^* = \mathcal F^{-1}\{H U^*\} = \mathcal F^{-1}\{PA\}`
    on the record's own DFT grid (module docstring).

    Args:
        frf: identified FRF (Welch grid, ``nf x n x m``).
        target: target responses ``a``, samples x n (response units).
        config: the iteration settings (band, sample rate).
        weights: ``(n,)`` response weights :math:`w_r \ge 0` (as the iteration uses them).
        drive_scale: ``(m,)`` drive scales (only change which directions ``rcond`` drops).
        rcond: singular values below ``rcond`` x the line's largest are dropped (0 keeps all
            non-zero ones).

    Returns:
        ``(u_star, y_star)``: samples x m [drive units], samples x n [response units]; both
        periodic in the record length and without content outside ``config.inverse.band``.
    """
    a = np.asarray(target, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != frf.n_responses:
        raise LimitError(f"least_squares_drive: target {a.shape} does not fit the FRF's "
                         f"{frf.n_responses} responses")
    if not (rcond >= 0):
        raise LimitError(f"least_squares_drive: rcond must be >= 0, got {rcond}")
    n = a.shape[0]
    freq = np.fft.rfftfreq(n, 1.0 / config.sample_rate)
    h = interpolate_lines(frf.H, frf.freq, freq)
    j = inverse_frf(h, freq, InverseConfig(method="tsvd", epsilon=rcond,
                                           band=config.inverse.band), weights, drive_scale)
    spec = scipy.fft.rfft(a, axis=0)
    u_spec = np.matmul(j, spec[:, :, None])
    y_spec = np.matmul(h, u_spec)[:, :, 0]
    return (scipy.fft.irfft(u_spec[:, :, 0], n=n, axis=0),
            scipy.fft.irfft(y_spec, n=n, axis=0))


def _tddi_eval(it: RPCIteration, y: np.ndarray) -> np.ndarray:
    cfg = it.config
    y_eval = band_limit(y, cfg.sample_rate, cfg.inverse.band) if cfg.evaluate_in_band else y
    return tddi(it.evaluation_target, y_eval)


def reachable_limit(target: np.ndarray, config: IterationConfig, frf: FRFResult, *,
                    plant: Plant | None = None, channels: tuple[str, ...] | None = None,
                    nonlinear: bool = True, rcond: float = 1e-9,
                    solver: Mapping[str, Any] | None = None, rel_tol: float = 2e-3,
                    abs_tol: float = 5e-4, patience: int = 5, max_runs: int = 80,
                    callback: Callable[[int, float], None] | None = None) -> ReachableLimit:
    """Linear and (with a plant) nonlinear TDDI floors of ``target`` (module docstring).

    The target is prepared exactly as :class:`~coach_rig_ros.iteration.rpc.RPCIteration`
    prepares it (``target_fade``, evaluation band, response weights and ``target_rms``
    scaling), so the floors are in the iteration's own metric.

    Args:
        target: target responses, samples x n.
        config: iteration settings (band, weights, scaling, Welch, noise RMS as drive scale).
        frf: identified FRF (e.g. the iteration's, after its updates).
        plant: the plant; ``None`` gives the linear floor only.
        channels: channel names (errors and table; default ``r0..``).
        nonlinear: run the nonlinear solve on the plant (needs ``plant``).
        rcond: pseudo-inverse cut-off of :func:`least_squares_drive`.
        solver: iteration settings of the nonlinear solve merged over ``config``
            (default :data:`NONLINEAR_SOLVER`); FRF update, no stop on a target TDDI and
            ``max_runs`` are always set.
        rel_tol: convergence: best mean TDDI improved by less than this fraction of it plus
            ``abs_tol`` (TDDI differences that small do not matter) ...
        patience: ... over this many consecutive runs.
        max_runs: most plant runs of the nonlinear solve (safety bound, reported).
        callback: ``callback(run, mean_tddi)`` after every run of the nonlinear solve.
    """
    if not (rel_tol > 0) or patience < 1 or max_runs < 1:
        raise LimitError(f"reachable_limit: need rel_tol > 0, patience >= 1, max_runs >= 1; "
                         f"got {rel_tol}, {patience}, {max_runs}")
    if nonlinear and plant is None:
        raise LimitError("reachable_limit: the nonlinear limit needs a plant")
    settings = deep_merge(config.to_dict(), dict(NONLINEAR_SOLVER if solver is None else solver))
    settings.update(frf_update=True, max_iterations=max_runs - 1, target_tddi=0.0)
    settings["min_gain"] = min(settings["min_gain"], settings["gain"])
    try:
        nl_cfg = IterationConfig.from_dict(settings, source="reachable_limit solver")
    except Exception as exc:  # config errors name the key
        raise LimitError(f"reachable_limit: invalid solver settings: {exc}") from None
    names = channels if channels is not None else tuple(
        f"r{i}" for i in range(np.shape(target)[1]))
    it = RPCIteration(_NoPlant() if plant is None else plant, target, nl_cfg, frf=frf,
                      channels=names, drel=None)
    w = it.weights
    sel = w > 0
    u_star, y_star = least_squares_drive(frf, it.target, nl_cfg, w, it.drive_scale, rcond)
    g_lin = _tddi_eval(it, y_star)
    bad = [names[i] for i in np.flatnonzero(sel & ~np.isfinite(g_lin))]
    if bad:
        raise LimitError(f"reachable_limit: linear floor not finite for channel(s) {bad} "
                         "(flat target or non-finite FRF)")
    g_plant: tuple[float, ...] | None = None
    g_nl: tuple[float, ...] | None = None
    hist: list[float] = []
    nl_drive: np.ndarray | None = None
    converged: bool | None = None
    y_ls: np.ndarray | None = None
    if plant is not None:
        try:
            y = np.asarray(plant(u_star), dtype=np.float64)
            ok = y.shape == it.target.shape and bool(np.isfinite(y).all())
        except CoachRigError:  # e.g. the simulator's divergence guard on a wild drive
            ok = False
        if ok:
            y_ls = y
        g_plant = (tuple(float(v) for v in _tddi_eval(it, y)) if ok
                   else (math.inf,) * len(names))
    if plant is not None and nonlinear:
        best = math.inf
        stale = 0
        converged = False
        while not it.done:
            rec = it.step()
            hist.append(rec.mean_tddi)
            if rec.iteration == 0 and y_ls is not None:
                # start from the better of J w and the least-squares drive (both played)
                it.rebase(u_star, y_ls)
            if callback is not None:
                callback(rec.iteration, rec.mean_tddi)
            if rec.accepted and rec.mean_tddi < best * (1.0 - rel_tol) - abs_tol:
                stale = 0
            else:
                stale += 1
            best = min(best, it.state.best_mean_tddi)
            if stale >= patience:
                converged = True
                break
        st = it.state
        converged = converged or st.status == "stalled"  # no gain >= min_gain improves
        best_rec = min((r for r in st.history.records if r.accepted),
                       key=lambda r: r.mean_tddi)
        g_nl = best_rec.tddi
        assert g_plant is not None
        if best_rec.mean_tddi > float(np.mean(np.asarray(g_plant)[sel])):
            g_nl = g_plant  # the least-squares drive itself was the best the plant played
        nl_drive = st.best_drive
    return ReachableLimit(
        channels=names, weighted=tuple(bool(v) for v in sel),
        linear=tuple(float(v) for v in g_lin), plant=g_plant, nonlinear=g_nl,
        nonlinear_history=tuple(hist), nonlinear_runs=len(hist), converged=converged,
        drive=u_star, nonlinear_drive=nl_drive, rcond=rcond)


def deep_merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``over`` merged in, nested mappings key by key."""
    out = dict(base)
    for k, v in over.items():
        out[k] = (deep_merge(out[k], v) if isinstance(v, Mapping) and isinstance(out.get(k),
                                                                                 Mapping)
                  else v)
    return out


class _NoPlant:
    """Placeholder plant of the linear-only limit (never called)."""

    def __call__(self, drive: np.ndarray) -> np.ndarray:
        raise LimitError("reachable_limit: no plant given (linear limit only)")
