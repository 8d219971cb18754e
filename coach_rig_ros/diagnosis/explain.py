"""Which model extension explains the discrepancy: fit every hypothesis, then select.

:func:`explain` is the composition the analyzer runs once the residual vector of the nominal
model is known (:func:`~.residuals.band_residuals` of the nominal correlation):

1. the nominal model is the candidate ``"none"`` with :math:`k = 0` and the RSS of that vector;
2. with more hypotheses than ``screen.keep`` (:class:`~.screening.ScreenConfig`), all are
   first screened on a fixed design (:mod:`.screening`) and only the ``keep`` best are fitted,
   starting from their best design point; the others keep their screened fit;
   every (kept) single-family hypothesis is fitted (:func:`~.sensitivity.fit`, by the
   configured route or a per-family override, e.g. ``{"damping": "ccf"}`` as in the thesis);
3. :func:`~.selection.select` (or :func:`~.selection.select_combination` when two-family
   hypotheses are given) names the cause or ``"none"``.

Every hypothesis must return residuals on the same cells as the nominal vector (same length;
build them with the nominal result as ``reference`` mask), and its ``residuals`` at its nominal
parameters must equal the nominal vector -- that is what makes the nested F-test valid.
Fits run one after another; inside each fit the independent evaluations go through ``map_fn``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from coach_rig_ros.diagnosis.config import DiagnosisConfig
from coach_rig_ros.diagnosis.doe import to_physical
from coach_rig_ros.diagnosis.screening import Screened, kept, screen, screened_fit
from coach_rig_ros.diagnosis.selection import (
    NONE,
    Candidate,
    SelectionResult,
    select,
    select_combination,
)
from coach_rig_ros.diagnosis.sensitivity import (
    FitResult,
    Hypothesis,
    MapFn,
    Method,
    SensitivityError,
    fit,
)


@dataclass(frozen=True, eq=False)  # holds arrays: no elementwise ==
class Explanation:
    """Outcome of :func:`explain`: the nominal candidate, every fit (singles, then pairs) and
    the selection."""

    nominal: Candidate
    fits: tuple[FitResult, ...]
    selection: SelectionResult

    @property
    def cause(self) -> str:
        return self.selection.cause

    def fit_of(self, name: str) -> FitResult:
        """The fit of hypothesis ``name``."""
        for f in self.fits:
            if f.name == name:
                return f
        raise SensitivityError(f"explanation: no fit named {name!r}")

    @property
    def cause_fit(self) -> FitResult | None:
        """The fit of the named cause (None for ``"none"``)."""
        return None if self.cause == NONE else self.fit_of(self.cause)

    def to_dict(self) -> dict[str, Any]:
        return {"cause": self.cause,
                "nominal": {"rss": self.nominal.rss, "n": self.nominal.n},
                "selection": self.selection.to_dict(),
                "fits": [f.to_dict() for f in self.fits]}


def explain(nominal_residuals: np.ndarray, hypotheses: Sequence[Hypothesis],
            pairs: Sequence[Hypothesis] = (), config: DiagnosisConfig | None = None,
            methods: Mapping[str, Method] | None = None, map_fn: MapFn = map,
            screened: Sequence[Screened] | None = None) -> Explanation:
    """Fit ``hypotheses`` (and two-family ``pairs``, named ``"a+b"``) and select the cause.

    Args:
        nominal_residuals: the weighted residual vector of the unextended model.
        hypotheses: single-family extensions.
        pairs: two-family extensions (optional).
        config: method, route settings and selection guard (default :class:`DiagnosisConfig`).
        methods: per-hypothesis route override ``{name: "ccf" | "lsq" | "ladder"}`` (over the
            config's ``methods``).
        map_fn: evaluator of independent runs inside each fit.
        screened: the hypotheses' screening when it is already done (:func:`~.screening.screen`
            of ``hypotheses``, same order); the fits start at its best points.
    """
    cfg = config or DiagnosisConfig()
    r0 = np.asarray(nominal_residuals, dtype=np.float64).ravel()
    if r0.size == 0 or not np.all(np.isfinite(r0)):
        raise SensitivityError("explain: the nominal residual vector is empty or not finite")
    known = {h.name for h in (*hypotheses, *pairs)}
    unknown = sorted(set(methods or {}) - known)
    over = {k: v for k, v in cfg.methods.items() if k in known} | dict(methods or {})
    if unknown:
        raise SensitivityError(f"explain: methods given for unknown hypotheses {unknown}")
    bad_pairs = [p.name for p in pairs if len(p.name.split("+")) != 2]
    if bad_pairs:
        raise SensitivityError(f"explain: two-family hypotheses must be named 'a+b', "
                               f"got {bad_pairs}")
    nominal = Candidate(NONE, 0, int(r0.size), float(r0 @ r0))

    def run(h: Hypothesis, start: np.ndarray | None = None) -> FitResult:
        res = fit(h, over.get(h.name, cfg.method), map_fn, cfg.lsq, cfg.ccf, start=start,
                  ladder=cfg.ladder)
        if res.n != nominal.n:
            raise SensitivityError(f"explain: hypothesis {h.name!r} returns {res.n} residuals, "
                                   f"the nominal vector has {nominal.n}")
        return res

    keep = cfg.screen.keep
    if screened is None and 0 < keep < len(hypotheses):
        screened = screen(hypotheses, cfg.screen, map_fn)
    if screened is not None:
        if [s.name for s in screened] != [h.name for h in hypotheses]:
            raise SensitivityError("explain: the screening is not of these hypotheses")
        chosen = (set(kept(screened, hypotheses, keep, cfg.selection.criterion)) if keep > 0
                  else {h.name for h in hypotheses})
        singles = tuple(
            run(h, to_physical(tuple(h.factors), s.points[s.best])) if h.name in chosen
            else screened_fit(s, h) for h, s in zip(hypotheses, screened, strict=True))
    else:
        singles = tuple(run(h) for h in hypotheses)
    doubles = tuple(run(h) for h in pairs)
    cs = [f.candidate() for f in singles]
    if doubles:
        sel = select_combination(nominal, cs, [f.candidate() for f in doubles], cfg.selection)
    else:
        sel = select(nominal, cs, cfg.selection)
    return Explanation(nominal, singles + doubles, sel)
