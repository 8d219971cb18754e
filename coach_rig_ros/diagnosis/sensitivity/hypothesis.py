"""Hypotheses: parameterised model extensions and their residual vectors.

A **hypothesis** (:class:`Hypothesis`) is a parameterised model extension -- a hidden-effect
family such as ``damping`` -- with named parameters, their physical ranges and coding scales
(:class:`~coach_rig_ros.diagnosis.doe.Factor`), optionally the parameter values that reproduce
the nominal model (then the nominal model is nested in the extension), and
``residuals(theta) -> r`` for physical parameters ``theta``. The residual vector is weighted
so its entries are comparable (:mod:`~coach_rig_ros.diagnosis.discrepancy` builds log
band-energy ratios); in the project it is evaluated by an :data:`Evaluator`: a simulator (+ rig)
run with the extension, correlated against the measured data (:class:`EvaluatedHypothesis`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from coach_rig_ros.diagnosis.doe import Factor
from coach_rig_ros.diagnosis.sensitivity.config import SensitivityError

Evaluator = Callable[[Mapping[str, float]], np.ndarray]
"""Physical parameters ``{name: value}`` -> weighted residual vector (simulate, correlate)."""


@runtime_checkable
class Hypothesis(Protocol):
    """A parameterised model extension (module docstring)."""

    @property
    def name(self) -> str:
        """Family name, e.g. ``"damping"`` or ``"joint:door_portals"``."""
        ...

    @property
    def factors(self) -> tuple[Factor, ...]:
        """Parameters: names, physical ranges, coding scales."""
        ...

    @property
    def nominal(self) -> tuple[float, ...] | None:
        """Physical parameters reproducing the nominal model (nested), or None."""
        ...

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        """Weighted residual vector at physical parameters ``theta`` (``(k,)``)."""
        ...


@dataclass(frozen=True)
class EvaluatedHypothesis:
    """A :class:`Hypothesis` whose residuals come from an :data:`Evaluator`.

    Attributes:
        name: family name, e.g. ``"damping"`` or ``"joint:door_portals"``.
        factors: parameters with physical ranges and scales.
        evaluator: ``{name: value} -> residual vector``.
        nominal: physical parameters of the nominal model (None: not nested).
    """

    name: str
    factors: tuple[Factor, ...]
    evaluator: Evaluator = field(compare=False)
    nominal: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if not self.factors:
            raise SensitivityError(f"hypothesis {self.name!r}: needs at least one parameter")
        if self.nominal is not None:
            nom = tuple(float(v) for v in self.nominal)
            if len(nom) != len(self.factors):
                raise SensitivityError(f"hypothesis {self.name!r}: {len(nom)} nominal values "
                                       f"for {len(self.factors)} parameters")
            object.__setattr__(self, "nominal", nom)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.factors)

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        """The evaluator's residual vector at physical parameters ``theta``."""
        t = np.asarray(theta, dtype=np.float64).ravel()
        return np.asarray(self.evaluator(dict(zip(self.parameter_names, map(float, t),
                                                  strict=True))), dtype=np.float64)
