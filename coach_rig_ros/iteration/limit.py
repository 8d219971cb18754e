r"""The reachable limit of a drive iteration: the best drive a rig layout can play.

An iteration can only be as good as the rig allows. With ``m`` drives and ``n > m`` target
responses (the coach on the 10-channel rig: 10 drives, 32 accelerations; the free coach on the
road moves all 24 spindle directions) part of the target lies outside what any drive can
produce. This module computes that floor, so that the TDDI an iteration reaches splits into
the iteration's fault (its distance to the limit) and the rig's (the limit's distance to 0).

**Linear limit.** Per line :math:`f_k` of the record's fine grid (the grid of
:class:`~coach_rig_ros.iteration.inverse.InverseFilter`: the zero-padded record, ``H``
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

Since Parseval makes the time-domain sum of squares the sum over lines, :math:`u^*` minimises
:math:`\sum_r w_r \sum_t (a_r - y_r)^2` over all drives *for the linear model*; it is what the
iteration with an exact inverse (no regularisation) converges to on a linear plant. The same
drive is also played through the plant (``plant`` TDDI): the gap to ``linear`` is the plant's
nonlinearity (and the FRF's estimation error).

**Nonlinear limit.** The plant is a model, so its own best can be computed: Gauss-Newton on

.. math::

    \Phi(u) = \sum_r w_r \sum_t \big(a_r(t) - \mathcal P(u)_r(t)\big)^2,

with the FRF as the Jacobian, re-estimated from every record played (H1 over the stacked
records: the best linear approximation *about the current drive*, which is what the Jacobian
of a nonlinear plant averaged over the record is), the unregularised least-squares inverse as
the step, :math:`u_{k+1} = u_k + \alpha_k (W^{1/2}H_k)^+ W^{1/2} (a - \mathcal P(u_k))`, and
the divergence guard of the RPC loop (a worse run is reverted and :math:`\alpha` halved). It
starts from :math:`u^*` and stops when the best mean TDDI has improved by less than
``rel_tol`` (relative) plus ``abs_tol`` over ``patience`` runs, or the guard has reduced the
gain below ``min_gain`` (no step improves) -- converged -- or when ``max_runs`` is reached
(then ``converged`` is False and the floor is an upper bound). At convergence the weighted
residual is orthogonal to every reachable direction at the operating point,
:math:`H_k^H W (a - \mathcal P(u))\approx 0`: the first-order condition of the least-squares
problem on the plant.

Functional core: no ROS. TDDI is dimensionless; drives in the plant's drive units (m, N).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.iteration.frf import FRFResult
from coach_rig_ros.iteration.inverse import (
    InverseConfig,
    InverseFilter,
    apply_on_grid,
    band_limit,
    interpolate_lines,
)
from coach_rig_ros.iteration.rpc import IterationConfig, Plant, RPCIteration
from coach_rig_ros.signals.tddi import tddi


class LimitError(CoachRigError, ValueError):
    """The reachable limit cannot be computed for these targets, FRF or plant."""


@dataclass(frozen=True)
class ReachableLimit:
    """TDDI floors per target channel (module docstring for the definitions).

    Attributes:
        channels: target channel names.
        weighted: ``True`` for the channels with response weight > 0 (the ones averaged).
        linear: TDDI of the least-squares drive through the linear model ``H``.
        plant: TDDI of the least-squares drive played through the plant (``None`` without one).
        nonlinear: TDDI of the Gauss-Newton optimum on the plant (``None`` when not computed).
        nonlinear_history: mean TDDI of every Gauss-Newton run (the first is ``plant``).
        nonlinear_runs: plant runs of the Gauss-Newton solve.
        converged: whether the Gauss-Newton solve met its stopping tolerance.
        drive: the least-squares drive :math:`u^*` (samples x m, drive units).
        nonlinear_drive: the best drive of the Gauss-Newton solve (``None`` when not computed).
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
    and its linear response :math:`y^* = \mathcal F^{-1}\{H U^*\}` (module docstring).

    Args:
        frf: identified FRF (Welch grid, ``nf x n x m``).
        target: target responses ``a``, samples x n (response units).
        config: the iteration settings (band, sample rate).
        weights: ``(n,)`` response weights :math:`w_r \ge 0` (as the iteration uses them).
        drive_scale: ``(m,)`` drive scales (only change which directions ``rcond`` drops).
        rcond: singular values below ``rcond`` x the line's largest are dropped (0 keeps all
            non-zero ones).

    Returns:
        ``(u_star, y_star)``: samples x m [drive units], samples x n [response units].
    """
    a = np.asarray(target, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != frf.n_responses:
        raise LimitError(f"least_squares_drive: target {a.shape} does not fit the FRF's "
                         f"{frf.n_responses} responses")
    if not (rcond >= 0):
        raise LimitError(f"least_squares_drive: rcond must be >= 0, got {rcond}")
    inv = InverseFilter(frf.H, frf.freq, a.shape[0], config.sample_rate,
                        InverseConfig(method="tsvd", epsilon=rcond, band=config.inverse.band),
                        weights, drive_scale)
    u = inv(a)
    h_fine = interpolate_lines(frf.H, frf.freq, inv.freq)
    y = apply_on_grid(h_fine, u, inv.n_fft)
    return u, y


def _tddi_eval(it: RPCIteration, y: np.ndarray) -> np.ndarray:
    cfg = it.config
    y_eval = band_limit(y, cfg.sample_rate, cfg.inverse.band) if cfg.evaluate_in_band else y
    return tddi(it.evaluation_target, y_eval)


def reachable_limit(target: np.ndarray, config: IterationConfig, frf: FRFResult, *,
                    plant: Plant | None = None, channels: tuple[str, ...] | None = None,
                    nonlinear: bool = True, rcond: float = 1e-9, rel_tol: float = 2e-3,
                    abs_tol: float = 5e-4, patience: int = 3, max_runs: int = 40,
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
        nonlinear: run the Gauss-Newton solve on the plant (needs ``plant``).
        rcond: pseudo-inverse cut-off of :func:`least_squares_drive`.
        rel_tol: convergence: best mean TDDI improved by less than this fraction of it plus
            ``abs_tol`` (TDDI differences that small do not matter) ...
        patience: ... over this many consecutive runs.
        max_runs: most plant runs of the Gauss-Newton solve (safety bound, reported).
        callback: ``callback(run, mean_tddi)`` after every Gauss-Newton run.
    """
    if not (rel_tol > 0) or patience < 1 or max_runs < 1:
        raise LimitError(f"reachable_limit: need rel_tol > 0, patience >= 1, max_runs >= 1; "
                         f"got {rel_tol}, {patience}, {max_runs}")
    if nonlinear and plant is None:
        raise LimitError("reachable_limit: the nonlinear limit needs a plant")
    gn_cfg = dataclasses.replace(
        config, inverse=InverseConfig(method="tsvd", epsilon=rcond, band=config.inverse.band),
        gain=1.0, min_gain=min(config.min_gain, 1.0), frf_update=True, frf_forgetting=1.0,
        max_iterations=max_runs - 1, target_tddi=0.0, drive_gains=None)
    names = channels if channels is not None else tuple(
        f"r{i}" for i in range(np.shape(target)[1]))
    it = RPCIteration(_NoPlant() if plant is None else plant, target, gn_cfg, frf=frf,
                      channels=names, drel=None)
    w = it.weights
    sel = w > 0
    u_star, y_star = least_squares_drive(frf, it.target, gn_cfg, w, it.drive_scale, rcond)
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
    if plant is not None and not nonlinear:
        y = np.asarray(plant(u_star), dtype=np.float64)
        if y.shape != it.target.shape or not np.isfinite(y).all():
            raise LimitError(f"reachable_limit: the plant returned {y.shape} (finite: "
                             f"{bool(np.isfinite(y).all())}) for the least-squares drive")
        g_plant = tuple(float(v) for v in _tddi_eval(it, y))
    elif plant is not None:
        best = math.inf
        stale = 0
        converged = False
        while not it.done:
            rec = it.step()  # iteration 0 plays J w = u_star (same inverse, same grid)
            hist.append(rec.mean_tddi)
            if rec.iteration == 0:
                g_plant = rec.tddi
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
        nl_drive = st.best_drive
    return ReachableLimit(
        channels=names, weighted=tuple(bool(v) for v in sel),
        linear=tuple(float(v) for v in g_lin), plant=g_plant, nonlinear=g_nl,
        nonlinear_history=tuple(hist), nonlinear_runs=len(hist), converged=converged,
        drive=u_star, nonlinear_drive=nl_drive, rcond=rcond)


class _NoPlant:
    """Placeholder plant of the linear-only limit (never called)."""

    def __call__(self, drive: np.ndarray) -> np.ndarray:
        raise LimitError("reachable_limit: no plant given (linear limit only)")
