"""Settings of the fitting routes (``lsq``, ``ccf``, ``ladder`` sections of
``config/diagnosis.yaml``), the route names and :class:`SensitivityError`.

Each settings dataclass validates itself on construction (a bad value raises
:class:`SensitivityError`, a :class:`ValueError`); the routes they configure:
:func:`~.fitting.fit` (Levenberg-Marquardt: :func:`~.lsq.levenberg_marquardt`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError

Method = Literal["ccf", "lsq", "ladder"]
FitMethod = Literal["ccf", "lsq", "ladder", "screen"]
"""Routes of a :class:`FitResult`: ``screen`` = kept from screening, not fitted
(:mod:`.screening`)."""


class SensitivityError(CoachRigError, ValueError):
    """Bad hypothesis definition, non-finite residuals, failed fit."""


@dataclass(frozen=True)
class LSQConfig(ConfigModel):
    """Settings of the least-squares route (``lsq`` section of ``config/diagnosis.yaml``).

    Attributes:
        step: finite-difference step in coded units (relative to the half-range).
        max_iter: maximum LM iterations.
        ftol: stop when the relative RSS decrease of an accepted step is below this.
        xtol: stop when the coded step norm is below this.
        lambda0: initial damping :math:`\\lambda`.
        n_starts: LM starts: the nominal point (or the centre) and, if > 1, the
            ``n_starts - 1`` CCF design points with the lowest RSS (their evaluations run
            through ``map_fn`` as one batch); the lowest final RSS wins. Guards against local
            minima of multimodal families (a frequency, a location).
    """

    invalid: ClassVar[type[Exception]] = SensitivityError

    step: float = 1e-3
    max_iter: int = 50
    ftol: float = 1e-6
    xtol: float = 1e-8
    lambda0: float = 1e-3
    n_starts: int = 1

    def validate(self) -> None:
        if not 0.0 < self.step < 0.5:
            raise ValueError(f"lsq.step must be in (0, 0.5), got {self.step}")
        if self.max_iter < 1:
            raise ValueError(f"lsq.max_iter must be >= 1, got {self.max_iter}")
        if self.n_starts < 1:
            raise ValueError(f"lsq.n_starts must be >= 1, got {self.n_starts}")
        for key in ("ftol", "xtol", "lambda0"):
            if not getattr(self, key) > 0.0:
                raise ValueError(f"lsq.{key} must be > 0, got {getattr(self, key)}")


@dataclass(frozen=True)
class CCFConfig(ConfigModel):
    """Settings of the CCF route (``ccf`` section of ``config/diagnosis.yaml``).

    Attributes:
        n_center: centre runs per design (1 for a deterministic simulator).
        fraction: ``full`` corners, or ``resv`` (resolution-V fraction, used for k >= 5).
        refinements: sequential stages after the first: each centres a new CCF on the previous
            optimum with its half-width multiplied by ``shrink`` (kept inside the box). 0 = the
            thesis's single design.
        shrink: half-width factor per refinement, in (0, 1).
    """

    invalid: ClassVar[type[Exception]] = SensitivityError

    n_center: int = 1
    fraction: Literal["full", "resv"] = "full"
    refinements: int = 0
    shrink: float = 0.5

    def validate(self) -> None:
        if self.n_center < 1:
            raise ValueError(f"ccf.n_center must be >= 1, got {self.n_center}")
        if self.fraction not in ("full", "resv"):
            raise ValueError(f"ccf.fraction must be 'full' or 'resv', got {self.fraction!r}")
        if self.refinements < 0:
            raise ValueError(f"ccf.refinements must be >= 0, got {self.refinements}")
        if not 0.0 < self.shrink < 1.0:
            raise ValueError(f"ccf.shrink must be in (0, 1), got {self.shrink}")


@dataclass(frozen=True)
class LadderConfig(ConfigModel):
    """Settings of the ladder route for one integer parameter (``ladder`` section of
    ``config/diagnosis.yaml``; :func:`~.fitting.fit`, the ladder route: :mod:`.fitting`).

    Attributes:
        levels: coarse design: the distinct integers at ``levels`` equally spaced coded points
            over the range (log-spaced counts for a log factor); 5 = the screening's levels
            (:mod:`.screening`), so the coarse stage reuses those runs.
        points: new integers per refinement stage, equally spaced inside the bracket of the
            best value so far (one ``map_fn`` batch per stage).
    """

    invalid: ClassVar[type[Exception]] = SensitivityError

    levels: int = 5
    points: int = 4

    def validate(self) -> None:
        if self.levels < 3:
            raise ValueError(f"ladder.levels must be >= 3, got {self.levels}")
        if self.points < 1:
            raise ValueError(f"ladder.points must be >= 1, got {self.points}")
