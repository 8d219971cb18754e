r"""The verdict: which answer a diagnosis gives -- a cause, ``none``, ``unexplained`` or
``ambiguous`` -- from the fits, the selection, the calibrated evidence (:mod:`.calibration`)
and the model-form budget (:mod:`.budget`), and why (:class:`~.result.Outcome`). It runs no
simulation: it reads what the stages of :mod:`.pipeline` computed.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from coach_rig_ros.diagnosis.result import Outcome
from coach_rig_ros.diagnosis.selection import NONE, Candidate

if TYPE_CHECKING:
    from coach_rig_ros.diagnosis.explain import Explanation
    from coach_rig_ros.diagnosis.run import DiagnosisRun as Run


def within_budget(run: Run, nominal: Candidate) -> bool:
    """With a model-form budget: the ``nominal`` model's whitened RSS per residual is within
    ``budget.consistency`` and no hypothesis has significant calibrated evidence
    (:mod:`.calibration`) -- nothing to fit, the answer is ``none``."""
    return (run.budget is not None and float(nominal.rss or 0.0) / nominal.n
            <= run.config.budget.consistency
            and not any(e.significant for e in run.evidence.values()))


def _where(run: Run, n_cells: int = 5) -> tuple[str, ...]:
    r"""Where the nominal model's discrepancy sits: the picture's findings (group, band,
    over/under, geometric-mean ratio), else the cells furthest outside the budget (marginal
    z-score :math:`(\rho_c - o_c) / \sqrt{\Sigma_{cc}}` against the budget's prediction)."""
    if run.picture.findings:
        return tuple(f"{c.group} {c.band}: {c.verdict} ({c.ratio:.2f}x)"
                     for c in run.picture.findings[:n_cells])
    if run.budget is None:
        return ()
    rv = run.evaluator(run.runs.correlation).nominal()
    rho = run.budget.centred(rv.log_ratio)
    z = rho / np.sqrt(np.diag(run.budget.covariance()))
    order = np.argsort(-np.abs(z))[:n_cells]
    return tuple(f"{rv.labels[i][0]} {rv.labels[i][1]}: {'over' if z[i] > 0 else 'under'} "
                 f"({math.exp(rho[i]):.2f}x, z = {z[i]:+.1f})" for i in order)


def significant(run: Run, sel: Any, name: str) -> bool:
    """Calibrated evidence and the criterion margin (:mod:`.calibration`); without evidence,
    the selection's guard."""
    ev = run.evidence_of(name)
    score = next(s for s in sel.scores if s.name == name)
    if ev is None:
        return bool(score.significant)
    return ev.significant and score.delta_vs_null >= sel.delta_min


def verdict(run: Run, explanation: Explanation) -> Outcome:
    """Stage 5: which answer (:class:`~.result.Outcome`). Without a budget (noise-only
    weights, the closed world) the selection's cause or ``none``. With the model-form budget
    (:mod:`.budget`; whitened residuals, RSS per degree of freedom about 1 for a correct
    model):

    * ``none`` -- the nominal model is within the budget (RSS/n <= ``budget.consistency``)
      and no hypothesis has significant calibrated evidence (:func:`within_budget`), or
      the ones that have it do not improve the criterion by the margin;
    * otherwise the candidates that pass the significance guard (with calibrated evidence:
      that evidence and the criterion margin ``selection.delta_min``; without, the
      selection's guard) **and** leave a misfit within
      the budget (RSS/(n - k) <= ``consistency``) explain it: none of them -> ``unexplained``
      (with where the discrepancy sits and the closest candidates and their shares); of the
      ones with the fewest families (a pair only when no single family explains it within the
      budget: parsimony), the best and every other one within ``ambiguity_delta`` of its
      criterion -> ``ambiguous``; the best and every fit as simple that leaves the misfit
      within the budget with a *lower* criterion but without significant evidence (a better
      fit the evidence cannot confirm) -> ``ambiguous``; else the best is the ``cause``, with
      the share of the excess misfit (RSS above its expected n) it explains.
    """
    sel = explanation.selection
    nominal = explanation.nominal
    n, rss0 = nominal.n, float(nominal.rss or 0.0)
    excess = rss0 - n

    def share(fit: Any) -> float:
        """Of the excess misfit (nan: none -- the nominal model is within the budget overall,
        the evidence is in the hypothesis's own directions)."""
        return (float(np.clip((rss0 - fit.rss) / excess, 0.0, 1.0)) if excess > 0
                else math.nan)

    if run.budget is None:
        if sel.cause == NONE:
            return Outcome("none", sel.reason)
        fit = explanation.fit_of(sel.cause)
        return Outcome("cause", sel.reason, share(fit), (sel.cause,), (share(fit),))
    b = run.config.budget

    def per_dof(rss: float, k: int) -> float:
        return rss / max(n - k, 1)

    loo = run.budget.loo
    null = ("" if loo is None else f"; the ensemble's own draws, each against the others' "
            f"budget, reach {np.median(loo):.2f} (median) to {loo.max():.2f}")
    strongest = max(run.evidence.values(), key=lambda e: e.statistic / e.threshold,
                    default=None)
    seen = ("" if strongest is None else
            f"; the strongest single-hypothesis evidence, {strongest.name}, drops the RSS by "
            f"{strongest.statistic:.1f} (threshold {strongest.threshold:.1f} at the "
            f"ensemble's scale {strongest.scale:.2f})")
    if within_budget(run, nominal):
        return Outcome("none", f"the nominal model is within the model-form budget (whitened "
                               f"RSS/n = {per_dof(rss0, 0):.2f} <= {b.consistency:g}{null}) "
                               f"and no hypothesis has significant evidence{seen}")
    scores = {s.name: s for s in sel.scores}
    own = run.own_rss

    def left(f: Any) -> float:
        """RSS/dof the fit leaves, under its own budget where that was estimated."""
        return per_dof(own.get(f.name, f.rss), f.k)

    ranked = sorted(explanation.fits, key=lambda f: scores[f.name].criterion)
    good = [f for f in ranked if significant(run, sel, f.name) and left(f) <= b.consistency]
    if not good and per_dof(rss0, 0) <= b.consistency:
        return Outcome("none", f"the nominal model is within the model-form budget (whitened "
                               f"RSS/n = {per_dof(rss0, 0):.2f} <= {b.consistency:g}{null}); "
                               f"evidence{seen}, but no fit improves the criterion by the "
                               f"margin {sel.delta_min:g}")
    if not good:
        closest = ranked[:3]
        best = ranked[0] if ranked else None
        tail = ("" if best is None else
                f"; the closest, {best.name}, leaves RSS/dof {per_dof(best.rss, best.k):.2f}"
                + (f" ({left(best):.2f} under its own budget)" if best.name in own else ""))
        return Outcome("unexplained",
                       f"the discrepancy exceeds the model-form budget (whitened RSS/n = "
                       f"{per_dof(rss0, 0):.2f} > {b.consistency:g}{null}) and no extension "
                       f"explains it within the budget{tail}",
                       None, tuple(f.name for f in closest),
                       tuple(share(f) for f in closest), _where(run))
    # the simplest explanation within the budget: a second family is named only when no single
    # one explains the discrepancy within it (what a pair adds beyond that is model-form
    # error the budget allows for, not a second cause)
    fewest = min(f.name.count("+") for f in good)
    good = [f for f in good if f.name.count("+") == fewest]
    best = good[0]
    tied = [f for f in good[1:]
            if scores[f.name].criterion - scores[best.name].criterion < b.ambiguity_delta]
    if tied:
        names = (best, *tied)
        return Outcome("ambiguous",
                       f"{len(names)} extensions explain the discrepancy within the budget "
                       f"and within {b.ambiguity_delta:g} {sel.criterion.upper()} of each "
                       f"other", None, tuple(f.name for f in names),
                       tuple(share(f) for f in names), _where(run))
    # a better-fitting rival: as simple, within the budget, a lower criterion than the best
    # significant one, but its evidence is within what the nuisances do along its directions
    # (a heavy-tailed member can put a hypothesis's null scale far out). The band energies
    # prefer it, the evidence cannot confirm it: the data do not tell the two apart.
    named = {g.name for g in good}
    rivals = [f for f in ranked if f.name.count("+") <= fewest and f.name not in named
              and left(f) <= b.consistency
              and scores[f.name].criterion < scores[best.name].criterion]
    if rivals:
        names = tuple(sorted((best, *rivals), key=lambda f: scores[f.name].criterion))
        said = ", ".join(
            f"{f.name} ({sel.criterion.upper()} "
            f"{scores[best.name].criterion - scores[f.name].criterion:.1f} better"
            + ("" if (e := run.evidence_of(f.name)) is None else
               f"; evidence {e.statistic:.1f} against {e.threshold:.1f}") + ")"
            for f in rivals)
        return Outcome("ambiguous",
                       f"{best.name} has significant evidence and explains the discrepancy "
                       f"within the budget, but {said} fits better without significant "
                       f"evidence of its own: the data do not tell them apart", None,
                       tuple(f.name for f in names), tuple(share(f) for f in names),
                       _where(run))
    gain = scores[best.name].delta_vs_null
    ev = run.evidence_of(best.name)
    how = (f"explains {100 * share(best):.0f} % of the excess misfit" if excess > 0 else
           "is significant in its own directions although the nominal model is within the "
           "budget overall")
    why = ("" if ev is None else f"; evidence {ev.statistic:.1f} > {ev.threshold:.1f} at the "
           f"ensemble's scale {ev.scale:.2f}")
    return Outcome("cause",
                   f"{best.name} {how} and leaves it within the budget (RSS/dof "
                   f"{left(best):.2f} <= {b.consistency:g}"
                   f"{' under its own budget' if best.name in own else ''}; "
                   f"{sel.criterion.upper()} {gain:.1f} better than the nominal model{why})",
                   share(best), (best.name,), (share(best),))


__all__ = ["significant", "verdict", "within_budget"]
