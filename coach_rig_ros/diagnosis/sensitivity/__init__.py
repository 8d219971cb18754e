r"""Fitting a model extension to a residual vector: sensitivities (LM) or CCF + response surface.

A **hypothesis** (:class:`Hypothesis`, :mod:`.hypothesis`) is a parameterised model extension
-- a hidden-effect family such as ``damping`` -- with named parameters, their physical ranges
and coding scales, and ``residuals(theta) -> r``; in the project its residuals come from an
:data:`Evaluator`: a simulator (+ rig) run with the extension, correlated against the measured
data.

:func:`fit` minimises :math:`\mathrm{RSS}(\theta) = \|r(\theta)\|^2` by one of three routes
(:mod:`.fitting`): ``lsq`` -- Levenberg-Marquardt with a finite-difference Jacobian, the
sensitivities (:mod:`.lsq`); ``ccf`` -- the thesis's route (3.4), a CCF design and quadratic
response surfaces, optionally refined sequentially; ``ladder`` -- a discrete search over one
integer parameter. Every route reports the Gauss-Newton uncertainty at the optimum. All
evaluations of a step go through a pluggable ``map_fn`` in a fixed order, so a worker pool gives
results identical to serial (:mod:`.lsq`).

**Modules** (each public name below is re-exported here):

* :mod:`.config` — the route settings :class:`LSQConfig`, :class:`CCFConfig`,
  :class:`LadderConfig`; the route names :data:`Method`, :data:`FitMethod`;
  :class:`SensitivityError`.
* :mod:`.hypothesis` — :class:`Hypothesis`, :class:`EvaluatedHypothesis`, :data:`Evaluator`.
* :mod:`.lsq` — :func:`levenberg_marquardt`, :class:`LSQResult`, :func:`fd_jacobian`,
  :func:`gauss_newton_cov`, :data:`MapFn`; the counted and memoised residual functions.
* :mod:`.fitting` — :func:`fit` (the three routes), :class:`FitResult`,
  :func:`physical_derivative`, :func:`nominal_candidate`.
"""

from __future__ import annotations

from coach_rig_ros.diagnosis.sensitivity.config import (
    CCFConfig,
    FitMethod,
    LadderConfig,
    LSQConfig,
    Method,
    SensitivityError,
)
from coach_rig_ros.diagnosis.sensitivity.fitting import (
    FitResult,
    at_bounds,
    fit,
    nominal_candidate,
    physical_derivative,
)
from coach_rig_ros.diagnosis.sensitivity.hypothesis import (
    EvaluatedHypothesis,
    Evaluator,
    Hypothesis,
)
from coach_rig_ros.diagnosis.sensitivity.lsq import (
    LSQResult,
    MapFn,
    fd_jacobian,
    gauss_newton_cov,
    levenberg_marquardt,
)

__all__ = [
    "CCFConfig",
    "EvaluatedHypothesis",
    "Evaluator",
    "FitMethod",
    "FitResult",
    "Hypothesis",
    "LSQConfig",
    "LSQResult",
    "LadderConfig",
    "MapFn",
    "Method",
    "SensitivityError",
    "at_bounds",
    "fd_jacobian",
    "fit",
    "gauss_newton_cov",
    "levenberg_marquardt",
    "nominal_candidate",
    "physical_derivative",
]
