r"""Screening: a coarse design over every hypothesis before the expensive fits.

With many plausible hypotheses (``damping``, ``mounts``, four ``joint`` regions, ``damper``,
``payload``, ``tyre_long``) fitting each one to convergence costs most of a diagnosis. The
screening stage evaluates every hypothesis on a fixed design in its coded box -- ``levels``
equally spaced points for one parameter, the face-centred CCF (:func:`~.doe.ccf`, 3 levels)
for two or more -- plus its nominal point when it is nested (that run is the nominal model's,
already known) -- then one confirming run at the minimum of the sum of squared residuals
predicted by quadratic response surfaces through those points (:mod:`.response_surface`:
the thesis's route, one stage). Each hypothesis's *screened* score is the model-selection
criterion (:func:`~.selection.score`, AICc by default) at its best point among these, a real
evaluation: it bounds the fitted criterion from above.

Only the ``keep`` best-scoring hypotheses are then fitted (:func:`~.sensitivity.fit`, LM
starting at the best design point); the others enter the selection with their screened fit
(``method="screen"``, no uncertainty). Since a fit can only lower a hypothesis's criterion,
a screened-out hypothesis can never outscore the kept ones it lost to, and the selection
stays the same comparison of real evaluations. The risk is a true cause whose design points
all miss it so badly that ``keep`` others look better: the levels are chosen so that every
family's effect is visible between two neighbouring points (tested per family in
``tests/diagnosis/test_hidden_effects.py``).

The design points (not the confirming runs) do not depend on the measured data, so their
runs of one track, duration and model are the same for every measured bag: the simulation cache of
:class:`~.pipeline.ExtendedRuns` makes a second diagnosis on the same track cheap.
All screening evaluations of all hypotheses are independent and go through ``map_fn`` as one
batch (a worker pool runs them in parallel).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.diagnosis.doe import ccf, to_coded, to_physical
from coach_rig_ros.diagnosis.response_surface import (
    WeightedSumOfSquares,
    fit_response_surface,
    optimize_surface,
)
from coach_rig_ros.diagnosis.selection import Candidate, Criterion, score
from coach_rig_ros.diagnosis.sensitivity import (
    FitResult,
    Hypothesis,
    MapFn,
    SensitivityError,
    physical_derivative,
)


@dataclass(frozen=True)
class ScreenConfig(ConfigModel):
    """Settings of the screening stage (``screen`` section of ``config/diagnosis.yaml``).

    Attributes:
        keep: hypotheses fitted after screening (0 = no screening: every hypothesis fitted).
        levels: design points of a one-parameter hypothesis (coded -1 ... 1, equally spaced).
    """

    keep: int = 2
    levels: int = 5

    def validate(self) -> None:
        if self.keep < 0:
            raise ValueError(f"screen.keep must be >= 0, got {self.keep}")
        if self.levels < 3:
            raise ValueError(f"screen.levels must be >= 3, got {self.levels}")


def screening_design(k: int, levels: int) -> np.ndarray:
    """``(N, k)`` coded screening points: a line of ``levels`` points for ``k = 1``, the
    face-centred CCF (one centre point) for ``k >= 2``."""
    if k < 1:
        raise SensitivityError(f"screening design: k must be >= 1, got {k}")
    if k == 1:
        return np.linspace(-1.0, 1.0, levels)[:, None]
    return ccf(k, 1, "full").coded


@dataclass(frozen=True, eq=False)  # holds arrays
class Screened:
    """One hypothesis's screening: its points (coded; design points, then the confirming
    run at the surface optimum), their RSS and residuals."""

    name: str
    points: np.ndarray
    rss: np.ndarray
    residuals: tuple[np.ndarray, ...]

    @property
    def best(self) -> int:
        return int(np.argmin(self.rss))

    def score(self, k: int, criterion: Criterion) -> float:
        """The selection criterion at the best point (``k`` fitted parameters)."""
        return score(Candidate(self.name, k, int(self.residuals[0].size),
                               float(self.rss[self.best])), criterion)


def _points(h: Hypothesis, levels: int) -> np.ndarray:
    pts = screening_design(len(h.factors), levels)
    if h.nominal is not None:
        nom = to_coded(tuple(h.factors), np.asarray(h.nominal, dtype=np.float64))
        if not any(np.allclose(p, nom, rtol=0, atol=1e-12) for p in pts):
            pts = np.vstack([nom[None, :], pts])
    return pts


def screen(hypotheses: Sequence[Hypothesis], config: ScreenConfig,
           map_fn: MapFn = map) -> tuple[Screened, ...]:
    """Screen every hypothesis (module docstring): its design points, then one confirming
    run at the optimum of quadratic response surfaces fitted to them. Two ``map_fn`` batches
    (all design runs, then all confirming runs), in hypothesis order then point order."""
    def run(job: tuple[int, np.ndarray]) -> np.ndarray:
        i, c = job
        h = hypotheses[i]
        r = np.asarray(h.residuals(to_physical(tuple(h.factors), c)), dtype=np.float64)
        if not np.all(np.isfinite(r)):
            raise SensitivityError(f"hypothesis {h.name!r}: non-finite residuals at coded "
                                   f"{c.tolist()} (screening)")
        return r

    designs = [_points(h, config.levels) for h in hypotheses]
    jobs = [(i, p) for i, pts in enumerate(designs) for p in pts]
    flat = iter(list(map_fn(run, jobs)))
    runs = [[next(flat) for _ in pts] for pts in designs]
    optima = []
    for pts, rs in zip(designs, runs, strict=True):
        surf = fit_response_surface(pts, np.vstack(rs))
        optima.append(optimize_surface(surf, WeightedSumOfSquares.of(surf.m)).coded)
    confirm = list(map_fn(run, list(enumerate(optima))))
    out = []
    for h, pts, rs, c, r in zip(hypotheses, designs, runs, optima, confirm, strict=True):
        allp = np.vstack([pts, c[None, :]])
        allr = (*rs, r)
        out.append(Screened(h.name, allp, np.array([float(x @ x) for x in allr]), allr))
    return tuple(out)


def kept(screened: Sequence[Screened], hypotheses: Sequence[Hypothesis], keep: int,
         criterion: Criterion) -> tuple[str, ...]:
    """Names of the ``keep`` best screened hypotheses (ties: hypothesis order)."""
    scores = [s.score(len(h.factors), criterion) for s, h in zip(screened, hypotheses,
                                                                  strict=True)]
    order = sorted(range(len(scores)), key=lambda i: (scores[i], i))
    return tuple(screened[i].name for i in order[:keep])


def screened_fit(s: Screened, h: Hypothesis) -> FitResult:
    """The screening's best point as a :class:`FitResult` (``method="screen"``: a real
    evaluation, no uncertainty; ``details["screened_out"]``)."""
    fs = tuple(h.factors)
    c = s.points[s.best]
    k = len(fs)
    r = s.residuals[s.best]
    details = {"screened_out": True, "design_points": len(s.points),
               "design_rss": [float(v) for v in s.rss]}
    return FitResult(h.name, "screen", tuple(f.name for f in fs), to_physical(fs, c), c,
                     np.full(k, math.nan), np.full((k, k), math.nan),
                     tuple(bool(abs(v) > 1.0 - 1e-7) for v in c), float(s.rss[s.best]),
                     int(r.size), k, r, len(s.points), False, h.nominal is not None,
                     physical_derivative(fs, c), details)


__all__ = ["ScreenConfig", "Screened", "kept", "screen", "screened_fit", "screening_design"]
