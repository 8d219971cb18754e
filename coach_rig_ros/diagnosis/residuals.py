r"""The residual vector of a hypothesis fit: weighted log band-energy ratios on fixed cells.

**Residual vector** (:func:`band_residuals`): the log band-energy ratio :math:`\rho_{cb}`
(:mod:`.discrepancy`, with its masks) over the unmasked cells,
channel-major (channels in result order, bands in order), times :math:`\sqrt{w_{cb}}`, so that a
hypothesis fit minimising :math:`\sum w \rho^2` matches the band energies. Weights
``band_dof`` (default): :math:`w_{cb} = B_b T / 2` with band width :math:`B_b` [Hz] and duration
:math:`T` [s] -- the inverse variance of the difference of two log band-energy estimates of
Gaussian signals (:math:`\operatorname{var}\ln \hat E \approx 1/(B T)` each), which makes the
residuals of a correct model roughly unit-variance and comparable across bands (the premise of
:mod:`.selection`), divided by :math:`\pi/2` for the window median of :mod:`.discrepancy`
(the median's variance against the mean's); ``quantity``: every quantity (accelerations,
strokes, forces, strains) weighs the same in total, channels equally within it; ``equal``: all
1. Optional per-channel factors multiply either.

:class:`BandResidualEvaluator` turns a simulate function into the residual function of a fit,
on the reference run's cells (so every evaluation sees the same cells), whitened by the
model-form budget when there is one (:mod:`.budget`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from coach_rig_ros.channels import ChannelCatalog, load_catalog
from coach_rig_ros.diagnosis.discrepancy import (
    DiscrepancyConfig,
    DiscrepancyError,
    cell_log_ratios,
)
from coach_rig_ros.signals.bands import band_label
from coach_rig_ros.signals.correlation import CorrelationResult


@dataclass(frozen=True, eq=False)  # holds arrays: no elementwise ==
class ResidualVector:
    """Weighted log band-energy ratios for fitting (module docstring).

    Attributes:
        values: ``(n,)`` :math:`\\sqrt{w}\\,\\rho` -- what a fit minimises the squares of.
        log_ratio: ``(n,)`` :math:`\\rho`; weights: ``(n,)`` :math:`w`.
        labels: ``(channel, band label)`` of each entry.
    """

    values: np.ndarray
    log_ratio: np.ndarray
    weights: np.ndarray
    labels: tuple[tuple[str, str], ...]

    @property
    def n(self) -> int:
        return int(self.values.size)

    @property
    def rss(self) -> float:
        return float(self.values @ self.values)


def band_residuals(result: CorrelationResult, catalog: ChannelCatalog | None = None,
                   config: DiscrepancyConfig | None = None,
                   channels: Sequence[str] | None = None,
                   channel_weights: Mapping[str, float] | None = None,
                   reference: CorrelationResult | None = None) -> ResidualVector:
    """The residual vector of ``result`` (module docstring).

    Args:
        channels: subset of channels (default all of ``result``, in its order).
        channel_weights: extra factor per channel (default 1).
        reference: take the cell mask from this result (e.g. the nominal run's), so that
            every evaluation of a hypothesis yields residuals on the same cells; its measured
            energies must be those of ``result``.
    """
    cfg = config or DiscrepancyConfig()
    cat = catalog or load_catalog()
    names = tuple(channels) if channels is not None else result.names
    missing = [n for n in names if n not in result.names]
    if missing:
        raise DiscrepancyError(f"band residuals: channels {missing} not in the correlation "
                               "result")
    cw = dict(channel_weights or {})
    bad = sorted(set(cw) - set(names))
    if bad:
        raise DiscrepancyError(f"band residuals: weights for channels {bad} not selected")
    rho_all = cell_log_ratios(result, cfg, cat)
    mask_src = cell_log_ratios(reference, cfg, cat) if reference is not None else rho_all
    if reference is not None and reference.names != result.names:
        raise DiscrepancyError("band residuals: reference result has different channels")
    idx = [result.names.index(n) for n in names]
    qcount: dict[str, int] = {}
    for n in names:
        q = cat[n].quantity if n in cat else "other"
        qcount[q] = qcount.get(q, 0) + 1
    duration = result.n_samples / result.sample_rate
    dof_factor = 2.0 / math.pi if cfg.band_ratio == "window_median" else 1.0
    labels = tuple(band_label(b) for b in result.bands)
    vals, rhos, ws, labs = [], [], [], []
    for i, n in zip(idx, names, strict=True):
        if cfg.weighting == "quantity":
            base = 1.0 / qcount[cat[n].quantity if n in cat else "other"]
        else:
            base = 1.0
        for b, band in enumerate(result.bands):
            if not np.isfinite(mask_src[i, b]):
                continue
            if cfg.weighting == "band_dof":
                w = 0.5 * (band[1] - band[0]) * duration * dof_factor
            else:
                w = base
            w *= float(cw.get(n, 1.0))
            r = float(rho_all[i, b])
            if not math.isfinite(r):
                raise DiscrepancyError(f"band residuals: {n} {labels[b]} has no finite energy "
                                       "ratio but the reference mask keeps it")
            rhos.append(r)
            ws.append(w)
            vals.append(math.sqrt(w) * r)
            labs.append((n, labels[b]))
    if not vals:
        raise DiscrepancyError("band residuals: no usable channel/band cell")
    return ResidualVector(np.array(vals), np.array(rhos), np.array(ws), tuple(labs))



@dataclass(frozen=True, eq=False)
class BandResidualEvaluator:
    """An :data:`~coach_rig_ros.diagnosis.sensitivity.Evaluator` built on a correlation:
    ``params -> band_residuals(simulate(params), mask of reference).values``.

    Attributes:
        simulate: physical parameters ``{name: value}`` -> correlation of the extended model's
            response against the measured data (the simulator + rig + :func:`correlate`); only
            :meth:`__call__` uses it (an evaluator made for :meth:`residual_vector` alone may
            hold any simulate).
        reference: the nominal model's correlation; fixes the residual cells and the measured
            energies every evaluation must share.
        catalog, config, channels, channel_weights: as in :func:`band_residuals`.
        budget: a :class:`~coach_rig_ros.diagnosis.budget.ModelFormBudget` on the reference
            cells: the residuals are whitened by its covariance instead of the noise-only
            weights (None: noise-only).
    """

    simulate: Callable[[Any], CorrelationResult]
    reference: CorrelationResult
    catalog: ChannelCatalog | None = None
    config: DiscrepancyConfig | None = None
    channels: tuple[str, ...] | None = None
    channel_weights: Mapping[str, float] | None = None
    budget: Any = None

    def residual_vector(self, result: CorrelationResult) -> ResidualVector:
        """Residuals of ``result`` on the reference cells (checks the measured side)."""
        em_ref = np.array([c.energy_meas for c in self.reference.channels])
        em = np.array([c.energy_meas for c in result.channels])
        if em.shape != em_ref.shape or not np.allclose(em, em_ref, rtol=1e-9, equal_nan=True):
            raise DiscrepancyError(
                f"band residual evaluator: {result.simulated_source or 'simulation'} was "
                f"correlated against other measured data than the reference "
                f"({self.reference.measured_source or 'measured'})")
        rv = band_residuals(result, self.catalog, self.config, self.channels,
                            self.channel_weights, reference=self.reference)
        if self.budget is None:
            return rv
        if rv.labels != self.budget.labels:
            raise DiscrepancyError("band residual evaluator: the model-form budget was built "
                                   "on other cells than the residuals")
        return ResidualVector(self.budget.whiten(rv.log_ratio), rv.log_ratio, rv.weights,
                              rv.labels)

    def nominal(self) -> ResidualVector:
        """The nominal model's residual vector (the ``"none"`` candidate)."""
        return self.residual_vector(self.reference)

    def __call__(self, params: Mapping[str, float]) -> np.ndarray:
        return self.residual_vector(self.simulate(params)).values
