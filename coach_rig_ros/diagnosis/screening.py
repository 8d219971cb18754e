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
evaluation: it bounds the fitted criterion from above. A nested hypothesis also gets two
*slope points* per parameter (its nominal point :math:`\pm` ``slope_step``, run in the same
batch, kept out of the surfaces): their central difference is the local gradient the
calibrated evidence's score statistic needs (:func:`local_slope`, :mod:`.calibration`).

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
    at_bounds,
    physical_derivative,
)


@dataclass(frozen=True)
class ScreenConfig(ConfigModel):
    r"""Settings of the screening stage (``screen`` section of ``config/diagnosis.yaml``).

    Attributes:
        keep: hypotheses fitted after screening (0 = no screening: every hypothesis fitted).
        levels: design points of a one-parameter hypothesis (coded -1 ... 1, equally spaced).
        slope_step: coded step :math:`h` of the slope points of a nested hypothesis (its
            nominal point :math:`\pm h` along each parameter, one-sided at a bound: the local
            gradient of :func:`local_slope`); 0 = none (the calibrated evidence then takes
            the quadratic surfaces' gradient).
    """

    keep: int = 2
    levels: int = 5
    slope_step: float = 0.1

    def validate(self) -> None:
        if self.keep < 0:
            raise ValueError(f"screen.keep must be >= 0, got {self.keep}")
        if self.levels < 3:
            raise ValueError(f"screen.levels must be >= 3, got {self.levels}")
        if not 0.0 <= self.slope_step <= 0.5:
            raise ValueError(f"screen.slope_step must be in [0, 0.5] (coded units), got "
                             f"{self.slope_step}")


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
    """One hypothesis's screening: its points (coded; design points, slope points, then the
    confirming run at the surface optimum), their RSS and residuals, and the local gradient
    ``slope`` ``(n, k)`` of the residuals at the nominal point per coded unit
    (:func:`local_slope`; None: not nested, an integer parameter or ``slope_step`` 0)."""

    name: str
    points: np.ndarray
    rss: np.ndarray
    residuals: tuple[np.ndarray, ...]
    slope: np.ndarray | None = None

    @property
    def best(self) -> int:
        return int(np.argmin(self.rss))

    def score(self, k: int, criterion: Criterion) -> float:
        """The selection criterion at the best point (``k`` fitted parameters)."""
        return score(Candidate(self.name, k, int(self.residuals[0].size),
                               float(self.rss[self.best])), criterion)


def _nominal_coded(h: Hypothesis) -> np.ndarray | None:
    return (None if h.nominal is None
            else to_coded(tuple(h.factors), np.asarray(h.nominal, dtype=np.float64)))


def _points(h: Hypothesis, levels: int) -> np.ndarray:
    pts = screening_design(len(h.factors), levels)
    nom = _nominal_coded(h)
    if nom is not None and not any(np.allclose(p, nom, rtol=0, atol=1e-12) for p in pts):
        pts = np.vstack([nom[None, :], pts])
    return pts


def slope_points(h: Hypothesis, step: float) -> np.ndarray:
    r"""``(S, k)`` coded slope points of ``h``: its nominal point :math:`c_0` moved by
    :math:`\pm h` along each parameter, the side that would leave the box ``[-1, 1]``
    dropped (``(0, k)``: not nested, an integer parameter -- a count has no local slope -- or
    ``step`` 0)."""
    k = len(h.factors)
    nom = _nominal_coded(h)
    if nom is None or step <= 0.0 or any(f.integer for f in h.factors):
        return np.zeros((0, k))
    pts = [nom + s * step * np.eye(k)[i] for i in range(k) for s in (1.0, -1.0)
           if abs(nom[i] + s * step) <= 1.0 + 1e-12]
    return np.array(pts).reshape(-1, k)


def local_slope(nominal: np.ndarray, nominal_residuals: np.ndarray, points: np.ndarray,
                residuals: Sequence[np.ndarray]) -> np.ndarray | None:
    r"""The residuals' gradient at the nominal point ``(n, k)`` per coded unit, by central
    differences over the slope points (:func:`slope_points`),

    .. math:: \partial r / \partial c_i \approx \frac{r(c_0 + h e_i) - r(c_0 - h e_i)}{2h},

    one-sided against ``nominal_residuals`` :math:`r(c_0)` where one side is outside the box
    (first-order accurate there). None when a parameter has no slope point (the box's width
    is below the step on both sides)."""
    k = nominal.size
    cols = []
    for i in range(k):
        side = {}
        for p, r in zip(points, residuals, strict=True):
            d = p - nominal
            if abs(d[i]) > 0 and np.allclose(np.delete(d, i), 0.0, atol=1e-12):
                side[float(np.sign(d[i]))] = (float(d[i]), np.asarray(r, dtype=np.float64))
        if 1.0 in side and -1.0 in side:
            (hp, rp), (hm, rm) = side[1.0], side[-1.0]
            cols.append((rp - rm) / (hp - hm))
        elif side:
            ((h, r),) = side.values()
            cols.append((r - nominal_residuals) / h)
        else:
            return None
    return np.stack(cols, axis=1)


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
    slopes = [slope_points(h, config.slope_step) for h in hypotheses]
    jobs = [(i, p) for i, (pts, sl) in enumerate(zip(designs, slopes, strict=True))
            for p in (*pts, *sl)]
    flat = iter(list(map_fn(run, jobs)))
    runs, slope_runs = [], []
    for pts, sl in zip(designs, slopes, strict=True):    # the jobs' order
        runs.append([next(flat) for _ in pts])
        slope_runs.append([next(flat) for _ in sl])
    optima = []
    for pts, rs in zip(designs, runs, strict=True):   # the surfaces: design points only
        surf = fit_response_surface(pts, np.vstack(rs))
        optima.append(optimize_surface(surf, WeightedSumOfSquares.of(surf.m)).coded)
    confirm = list(map_fn(run, list(enumerate(optima))))
    out = []
    for h, pts, rs, sl, srs, c, r in zip(hypotheses, designs, runs, slopes, slope_runs, optima,
                                         confirm, strict=True):
        nom = _nominal_coded(h)
        slope = None
        if len(sl) and nom is not None:
            at_nominal = next(x for p, x in zip(pts, rs, strict=True)
                              if np.allclose(p, nom, rtol=0, atol=1e-12))
            slope = local_slope(nom, at_nominal, sl, srs)
        allp = np.vstack([pts, sl, c[None, :]])
        allr = (*rs, *srs, r)
        out.append(Screened(h.name, allp, np.array([float(x @ x) for x in allr]), allr, slope))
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
                     at_bounds(c), float(s.rss[s.best]),
                     int(r.size), k, r, len(s.points), False, h.nominal is not None,
                     physical_derivative(fs, c), details)


__all__ = ["ScreenConfig", "Screened", "kept", "local_slope", "screen", "screened_fit",
           "screening_design", "slope_points"]
