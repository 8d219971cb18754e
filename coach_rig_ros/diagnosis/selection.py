r"""Model selection between candidate model extensions, with a guard against naming noise.

Each candidate (a fitted hypothesis family, or the nominal model with nothing fitted) is
described by its number of fitted parameters :math:`k`, number of residuals :math:`n` and its
residual sum of squares RSS of the (weighted) residual vector, or directly a Gaussian
log-likelihood. With residuals :math:`r_i \sim N(0, \sigma^2)` independent and :math:`\sigma^2`
estimated, the maximised log-likelihood is

.. math:: \ln L = -\tfrac{n}{2}\left(\ln(2\pi\,\mathrm{RSS}/n) + 1\right)

and with :math:`K = k + 1` estimated quantities (the :math:`k` parameters and :math:`\sigma^2`):

.. math::

    \mathrm{AIC_c} = -2\ln L + 2K + \frac{2K(K+1)}{n - K - 1}, \qquad
    \mathrm{BIC} = -2\ln L + K \ln n

**Default criterion: AICc.** Candidates are ranked by expected predictive accuracy
(Kullback-Leibler), AICc adding the small-sample correction that matters when :math:`n` is a few
dozen residuals (channel groups x bands); BIC assumes the true model is among the candidates and
charges :math:`\ln n` per parameter (5.6 at n = 270), which under-detects small but real effects.
False positives are not left to the ranking criterion: they are controlled by the separate
significance guard below, so the criterion can be the less conservative one.

**Akaike weights** :math:`w_i = e^{-\Delta_i/2} / \sum_l e^{-\Delta_l/2}` over the nominal model
and all candidates, :math:`\Delta_i` = criterion minus its minimum.

**Significance guard** (:func:`select`): the best-ranked candidate is named the cause only if

1. it improves the criterion over the nominal model by at least ``delta_min`` (default 6:
   Burnham & Anderson's "considerably less support" for the worse model begins at 4-7), and
2. for a candidate **nested** around the nominal model (the extension at its nominal parameters
   *is* the nominal model -- every hidden-effect family here), the F-test

   .. math:: F = \frac{(\mathrm{RSS}_0 - \mathrm{RSS}_1)/(k_1 - k_0)}{\mathrm{RSS}_1/(n - k_1)}
             \sim F(k_1 - k_0,\ n - k_1)

   rejects "no improvement" at the Bonferroni level :math:`\alpha / m` (family-wise
   :math:`\alpha`, default 0.05, over the :math:`m` candidates tested); with only a
   log-likelihood the likelihood-ratio test :math:`2(\ln L_1 - \ln L_0) \sim \chi^2_{k_1-k_0}`
   replaces it. Non-nested candidates rely on the :math:`\Delta`-threshold alone.

Otherwise the verdict is ``"none"`` -- *no significant model error*. Under pure noise the
Bonferroni F-test alone keeps the family-wise false-positive rate at or below :math:`\alpha`
(exactly for models linear in their parameters, approximately for nonlinear ones), and the
:math:`\Delta` margin lowers it further (tested over many seeds in ``tests/diagnosis``).

**Assumption to respect**: the residuals passed in must be (approximately) independent with a
common variance -- weight them so (e.g. log band-energy ratios weighted by the inverse of their
sampling variance). Correlated residuals (neighbouring channels seeing the same error) overstate
the evidence; pass an effective :math:`n` in :class:`Candidate` then.

**Two families** (:func:`select_combination`): a two-family extension is accepted only if it
passes the guard against the nominal model (Bonferroni over the pairs tested) and beats the
best-ranked single family by the same guard (margin + F-test, with the single as the null when
the single's family is part of the pair); otherwise the single-family verdict stands.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np
import scipy.stats

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError

NONE = "none"
Criterion = Literal["aicc", "bic"]


class SelectionError(CoachRigError, ValueError):
    """Inconsistent candidates (different n, missing RSS/log-likelihood, bad config)."""


@dataclass(frozen=True)
class SelectionConfig(ConfigModel):
    """Settings of :func:`select` (``selection`` section of ``config/diagnosis.yaml``).

    Attributes:
        criterion: ranking criterion, ``aicc`` (default, see module docstring) or ``bic``.
        alpha: family-wise significance level of the nested test (Bonferroni over candidates).
        delta_min: minimum criterion improvement over the null model to name a cause.
    """

    invalid: ClassVar[type[Exception]] = SelectionError

    criterion: Criterion = "aicc"
    alpha: float = 0.05
    delta_min: float = 6.0

    def validate(self) -> None:
        if self.criterion not in ("aicc", "bic"):
            raise ValueError(f"selection.criterion must be 'aicc' or 'bic', "
                             f"got {self.criterion!r}")
        if not 0.0 < self.alpha < 1.0:
            raise ValueError(f"selection.alpha must be in (0, 1), got {self.alpha}")
        if not (math.isfinite(self.delta_min) and self.delta_min >= 0.0):
            raise ValueError(f"selection.delta_min must be >= 0, got {self.delta_min}")


@dataclass(frozen=True)
class Candidate:
    """One model: ``k`` fitted parameters, ``n`` residuals, and ``rss`` or ``loglik``.

    Attributes:
        name: family name (``"damping"``, ``"damping+mounts"``; the nominal model: ``"none"``).
        k: number of fitted parameters (the residual variance is counted by the criteria).
        n: number of residuals (or an effective number of independent ones).
        rss: residual sum of squares of the weighted residual vector.
        loglik: maximised Gaussian log-likelihood (used when ``rss`` is None).
        nested: the nominal model is this model at particular parameter values (F/LR test
            applies); False: only the criterion margin.
        families: the hidden-effect families this candidate combines (default ``(name,)``).
    """

    name: str
    k: int
    n: int
    rss: float | None = None
    loglik: float | None = None
    nested: bool = True
    families: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        if self.k < 0 or self.n < 1:
            raise SelectionError(f"candidate {self.name!r}: need k >= 0 and n >= 1, "
                                 f"got k={self.k}, n={self.n}")
        if self.rss is None and self.loglik is None:
            raise SelectionError(f"candidate {self.name!r}: give rss or loglik")
        if self.rss is not None and not (math.isfinite(self.rss) and self.rss >= 0.0):
            raise SelectionError(f"candidate {self.name!r}: rss must be finite >= 0, "
                                 f"got {self.rss}")
        if self.loglik is not None and not math.isfinite(self.loglik):
            raise SelectionError(f"candidate {self.name!r}: loglik must be finite")
        if not self.families:
            object.__setattr__(self, "families",
                               () if self.name == NONE else tuple(self.name.split("+")))

    @property
    def log_likelihood(self) -> float:
        return float(self.loglik) if self.loglik is not None else gaussian_loglik(
            float(self.rss), self.n)  # type: ignore[arg-type]


def gaussian_loglik(rss: float, n: int) -> float:
    """Maximised Gaussian log-likelihood :math:`-\\frac n2(\\ln(2\\pi RSS/n) + 1)`.

    An exact fit (RSS = 0) is capped at RSS/n = 1e-300 to stay finite.
    """
    s2 = max(rss / n, 1e-300)
    return -0.5 * n * (math.log(2.0 * math.pi * s2) + 1.0)


def aicc(loglik: float, k: int, n: int) -> float:
    """:math:`-2\\ln L + 2K + 2K(K+1)/(n-K-1)`, :math:`K = k + 1`; ``inf`` if
    :math:`n \\le K + 1`."""
    K = k + 1
    if n - K - 1 <= 0:
        return math.inf
    return -2.0 * loglik + 2.0 * K + 2.0 * K * (K + 1) / (n - K - 1)


def bic(loglik: float, k: int, n: int) -> float:
    """:math:`-2\\ln L + K\\ln n`, :math:`K = k + 1`."""
    return -2.0 * loglik + (k + 1) * math.log(n)


def akaike_weights(values: Sequence[float] | np.ndarray) -> np.ndarray:
    """:math:`e^{-\\Delta_i/2}` normalised (``inf`` values get weight 0)."""
    v = np.asarray(values, dtype=np.float64)
    fin = np.isfinite(v)
    w = np.zeros_like(v)
    if fin.any():
        w[fin] = np.exp(-0.5 * (v[fin] - v[fin].min()))
        w /= w.sum()
    return w


def f_test(rss0: float, k0: int, rss1: float, k1: int, n: int) -> float:
    """p-value of the nested F-test (model 1 has ``k1 > k0`` parameters, module docstring)."""
    dk, dof = k1 - k0, n - k1
    if dk <= 0 or dof <= 0:
        raise SelectionError(f"F-test needs k1 > k0 and n > k1 (k0={k0}, k1={k1}, n={n})")
    if rss1 <= 0.0:
        return 0.0 if rss0 > 0.0 else 1.0
    F = ((rss0 - rss1) / dk) / (rss1 / dof)
    return float(scipy.stats.f.sf(max(F, 0.0), dk, dof))


def lr_test(loglik0: float, k0: int, loglik1: float, k1: int) -> float:
    """p-value of the likelihood-ratio test
    :math:`2(\\ln L_1 - \\ln L_0) \\sim \\chi^2_{k_1-k_0}`."""
    dk = k1 - k0
    if dk <= 0:
        raise SelectionError(f"LR test needs k1 > k0 (k0={k0}, k1={k1})")
    return float(scipy.stats.chi2.sf(max(2.0 * (loglik1 - loglik0), 0.0), dk))


def score(c: Candidate, criterion: Criterion) -> float:
    """AICc or BIC of a candidate (lower is better)."""
    ll = c.log_likelihood
    return aicc(ll, c.k, c.n) if criterion == "aicc" else bic(ll, c.k, c.n)


def nested_p_value(null: Candidate, alt: Candidate) -> float:
    """F-test when both have an RSS, else the LR test; ``nan`` if ``alt`` has no more
    parameters than ``null``."""
    if alt.k <= null.k:
        return math.nan
    if null.rss is not None and alt.rss is not None:
        return f_test(null.rss, null.k, alt.rss, alt.k, alt.n)
    return lr_test(null.log_likelihood, null.k, alt.log_likelihood, alt.k)


@dataclass(frozen=True)
class CandidateScore:
    """A candidate's score: criterion value, its improvement over the null model
    (``delta_vs_null`` > 0 = better), Akaike weight, nested-test p-value (``nan`` if not
    applicable) and whether it passed the significance guard."""

    name: str
    k: int
    n: int
    rss: float
    loglik: float
    criterion: float
    delta_vs_null: float
    weight: float
    p_value: float
    significant: bool

    def to_dict(self) -> dict[str, Any]:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in vars(self).items()}


@dataclass(frozen=True)
class SelectionResult:
    """Outcome of :func:`select` / :func:`select_combination`.

    Attributes:
        cause: the named candidate, or ``"none"`` (no significant model error).
        best: best-ranked candidate (may differ from ``cause`` when it failed the guard).
        scores: nominal first, then candidates in the order given.
        criterion, alpha, delta_min: the settings used; alpha_each: per-test level.
        reason: one sentence on why this verdict.
    """

    cause: str
    best: str
    scores: tuple[CandidateScore, ...]
    criterion: Criterion
    alpha: float
    alpha_each: float
    delta_min: float
    reason: str

    def score_of(self, name: str) -> CandidateScore:
        """The score of candidate ``name``."""
        for s in self.scores:
            if s.name == name:
                return s
        raise SelectionError(f"selection: no candidate {name!r}")

    @property
    def families(self) -> tuple[str, ...]:
        return () if self.cause == NONE else tuple(self.cause.split("+"))

    def to_dict(self) -> dict[str, Any]:
        return {"cause": self.cause, "best": self.best, "criterion": self.criterion,
                "alpha": self.alpha, "alpha_each": self.alpha_each,
                "delta_min": self.delta_min, "reason": self.reason,
                "candidates": [s.to_dict() for s in self.scores]}


def _check(nominal: Candidate, cands: Sequence[Candidate]) -> None:
    names = [nominal.name, *(c.name for c in cands)]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise SelectionError(f"selection: duplicate candidate names {dup}")
    bad = [c.name for c in cands if c.n != nominal.n]
    if bad:
        raise SelectionError(f"selection: candidates {bad} have n different from the nominal "
                             f"model's n={nominal.n} (they must share the residual vector)")


def _guard(null: Candidate, alt: Candidate, crit_null: float, crit_alt: float,
           alpha_each: float, delta_min: float) -> tuple[bool, float, str]:
    """(passes, p, why not) of ``alt`` against ``null``."""
    delta = crit_null - crit_alt
    p = nested_p_value(null, alt) if alt.nested else math.nan
    if not delta >= delta_min:
        return False, p, (f"{alt.name} improves the criterion over {null.name} by "
                          f"{delta:.2f} < margin {delta_min:g}")
    if alt.nested and not (p < alpha_each):
        return False, p, (f"{alt.name} vs {null.name}: nested test p = {p:.3g} "
                          f">= {alpha_each:.3g}")
    return True, p, ""


def select(nominal: Candidate, candidates: Sequence[Candidate],
           config: SelectionConfig | None = None, n_tests: int | None = None) -> SelectionResult:
    """Rank ``candidates`` against ``nominal`` and apply the significance guard.

    Args:
        nominal: the unextended model (``k`` usually 0).
        candidates: fitted extensions, all on the nominal model's residual vector.
        n_tests: Bonferroni count, default ``len(candidates)``.
    """
    cfg = config or SelectionConfig()
    cands = list(candidates)
    _check(nominal, cands)
    crit = [score(c, cfg.criterion) for c in [nominal, *cands]]
    weights = akaike_weights(crit)
    alpha_each = cfg.alpha / max(n_tests if n_tests is not None else len(cands), 1)
    scores = []
    verdicts: list[tuple[bool, str]] = []
    for i, c in enumerate([nominal, *cands]):
        if i == 0:
            ok, p, why = False, math.nan, ""
        else:
            ok, p, why = _guard(nominal, c, crit[0], crit[i], alpha_each, cfg.delta_min)
        verdicts.append((ok, why))
        scores.append(CandidateScore(c.name, c.k, c.n, math.nan if c.rss is None else c.rss,
                                     c.log_likelihood, crit[i], crit[0] - crit[i],
                                     float(weights[i]), p, ok))
    if not cands:
        return SelectionResult(NONE, nominal.name, tuple(scores), cfg.criterion, cfg.alpha,
                               alpha_each, cfg.delta_min, "no candidates were tested")
    ib = 1 + int(np.argmin(crit[1:]))  # first best on ties: deterministic
    best = cands[ib - 1]
    ok, why = verdicts[ib]
    if ok:
        reason = (f"{best.name} improves {cfg.criterion.upper()} by "
                  f"{crit[0] - crit[ib]:.1f} >= {cfg.delta_min:g}"
                  + (f" and p = {scores[ib].p_value:.2g} < {alpha_each:.2g}"
                     if best.nested else ""))
        cause = best.name
    else:
        reason = f"no significant model error: {why}"
        cause = NONE
    return SelectionResult(cause, best.name, tuple(scores), cfg.criterion, cfg.alpha,
                           alpha_each, cfg.delta_min, reason)


def select_combination(nominal: Candidate, singles: Sequence[Candidate],
                       pairs: Sequence[Candidate],
                       config: SelectionConfig | None = None) -> SelectionResult:
    """Single families first (:func:`select`); the best two-family candidate is accepted only
    if it passes the guard against the nominal model (Bonferroni over the pairs) **and**
    beats the best-ranked single family by the same guard (module docstring).

    Against the single the pair is nested when the single's families are a subset of the
    pair's (then the F-test of pair vs single applies), else only the margin counts. Scores
    list every candidate (singles, then pairs) against the nominal model, Bonferroni over all.
    """
    cfg = config or SelectionConfig()
    first = select(nominal, singles, cfg)
    all_scores = select(nominal, [*singles, *pairs], cfg, n_tests=len(singles) + len(pairs))
    if not pairs:
        return SelectionResult(first.cause, first.best, all_scores.scores, cfg.criterion,
                               cfg.alpha, first.alpha_each, cfg.delta_min, first.reason)
    crit_pairs = [score(p, cfg.criterion) for p in pairs]
    bp = pairs[int(np.argmin(crit_pairs))]
    crit_bp = min(crit_pairs)
    alpha_pairs = cfg.alpha / len(pairs)
    ok, p, why = _guard(nominal, bp, score(nominal, cfg.criterion), crit_bp, alpha_pairs,
                        cfg.delta_min)
    single = next((c for c in singles if c.name == first.best), None)
    crit_single = score(single, cfg.criterion) if single is not None else math.inf
    if ok and single is not None:
        alt = Candidate(bp.name, bp.k, bp.n, bp.rss, bp.loglik,
                        nested=set(single.families) <= set(bp.families), families=bp.families)
        ok, p, why = _guard(single, alt, crit_single, crit_bp, alpha_pairs, cfg.delta_min)
    if ok:
        vs = single.name if single is not None else nominal.name
        reason = (f"{bp.name} beats the best single family {vs} by "
                  f"{crit_single - crit_bp:.1f} >= {cfg.delta_min:g}"
                  + (f" (p = {p:.2g})" if math.isfinite(p) else ""))
        cause = bp.name
    else:
        reason = f"{first.reason}; two families not accepted: {why}"
        cause = first.cause
    best = bp.name if crit_bp < crit_single else first.best
    return SelectionResult(cause, best, all_scores.scores, cfg.criterion, cfg.alpha,
                           first.alpha_each, cfg.delta_min, reason)
