"""The verdict stage: which answer -- a cause, none, unexplained or ambiguous -- from the fits
and the model-form budget, with the share of the excess misfit a cause explains."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from coach_rig_ros.diagnosis.budget import BudgetConfig
from coach_rig_ros.diagnosis.calibration import Evidence
from coach_rig_ros.diagnosis.verdict import verdict

N = 200


def _run(budget: bool = True, evidence: dict[str, bool] | None = None) -> SimpleNamespace:
    """``evidence``: hypothesis -> significant (calibrated evidence; None: none computed)."""
    cfg = SimpleNamespace(budget=BudgetConfig(consistency=1.5, ambiguity_delta=2.0))
    picture = SimpleNamespace(findings=(SimpleNamespace(group="acc Z", band="0-3 Hz",
                                                        verdict="over", ratio=1.8),))
    ev = {name: Evidence(name, 1, 30.0 if sig else 5.0, 2.0, 2.0, 6.0, 16.0,
                         1e-4 if sig else 0.1, sig) for name, sig in (evidence or {}).items()}
    return SimpleNamespace(budget=SimpleNamespace(loo=np.array([0.8, 1.0, 1.3])) if budget
                           else None, config=cfg, picture=picture, evidence=ev, own_rss={},
                           evidence_of=lambda name: ev.get(name.split("+")[0]))


def _explanation(rss0: float, fits: dict[str, tuple[float, int, float, bool]],
                 cause: str = "none") -> SimpleNamespace:
    """fits: name -> (rss, k, criterion, significant); the nominal's criterion is 0."""
    scores = [SimpleNamespace(name="none", criterion=0.0, significant=False, delta_vs_null=0.0)]
    fit_objs = []
    for name, (rss, k, crit, sig) in fits.items():
        scores.append(SimpleNamespace(name=name, criterion=crit, significant=sig,
                                      delta_vs_null=-crit))
        fit_objs.append(SimpleNamespace(name=name, rss=rss, k=k))
    sel = SimpleNamespace(cause=cause, scores=tuple(scores), criterion="aicc",
                          reason="selection's reason", delta_min=6.0)
    by = {f.name: f for f in fit_objs}
    return SimpleNamespace(selection=sel, nominal=SimpleNamespace(n=N, rss=rss0),
                           fits=tuple(fit_objs), fit_of=lambda n: by[n])


def test_within_the_budget_is_none() -> None:
    o = verdict(_run(), _explanation(1.3 * N, {"damper": (1.0 * N, 2, -40.0, True)}))  # type: ignore[arg-type]
    assert o.kind == "none" and "within the model-form budget" in o.reason
    assert "reach 1.00 (median) to 1.30" in o.reason    # the budget's leave-one-out check


def test_a_cause_that_explains_within_the_budget_is_named_with_its_share() -> None:
    e = _explanation(5.0 * N, {"damper": (1.1 * N, 2, -300.0, True),
                               "mounts": (3.0 * N, 1, -100.0, True)})
    o = verdict(_run(), e)  # type: ignore[arg-type]
    assert o.kind == "cause" and o.candidates == ("damper",)
    # share of the excess misfit (RSS above its expected n) explained
    assert np.isclose(o.share, (5.0 - 1.1) / (5.0 - 1.0))


def test_beyond_the_budget_with_no_extension_explaining_it_is_unexplained() -> None:
    e = _explanation(5.0 * N, {"damper": (2.5 * N, 2, -300.0, True),      # helps, leaves too much
                               "mounts": (4.0 * N, 1, -100.0, True)})
    o = verdict(_run(), e)  # type: ignore[arg-type]
    assert o.kind == "unexplained" and o.candidates[0] == "damper"
    assert np.isclose(o.shares[0], (5.0 - 2.5) / 4.0)
    assert "exceeds the model-form budget" in o.reason
    assert o.where == ("acc Z 0-3 Hz: over (1.80x)",)


def test_insignificant_or_equal_candidates() -> None:
    e = _explanation(5.0 * N, {"damper": (1.1 * N, 2, -300.0, False)})    # fails the guard
    assert verdict(_run(), e).kind == "unexplained"  # type: ignore[arg-type]
    e = _explanation(5.0 * N, {"damper": (1.10 * N, 2, -300.0, True),
                               "joint:roof": (1.11 * N, 1, -299.0, True),
                               "mounts": (1.2 * N, 1, -280.0, True)})
    o = verdict(_run(), e)  # type: ignore[arg-type]
    assert o.kind == "ambiguous" and o.candidates == ("damper", "joint:roof")


def test_a_single_within_the_budget_is_preferred_to_a_better_pair() -> None:
    """Parsimony: a second family is named only when no single one explains the discrepancy
    within the budget (the demo of the open-world suite: damper 1.30, damper+joint 0.88)."""
    e = _explanation(1.78 * N, {"damper+joint:right_door_portals": (0.88 * N, 3, -182.0, True),
                                "damper": (1.30 * N, 2, -80.0, True),
                                "joint:right_door_portals": (1.49 * N, 1, -45.0, True)})
    o = verdict(_run(), e)  # type: ignore[arg-type]
    assert o.kind == "cause" and o.candidates == ("damper",)
    e = _explanation(1.78 * N, {"damper+joint:right_door_portals": (0.88 * N, 3, -182.0, True),
                                "damper": (1.60 * N, 2, -80.0, True)})
    assert verdict(_run(), e).candidates == ("damper+joint:right_door_portals",)  # type: ignore[arg-type]


def test_without_a_budget_the_selection_decides() -> None:
    e = _explanation(5.0 * N, {"damper": (2.5 * N, 2, -300.0, True)}, cause="damper")
    o = verdict(_run(budget=False), e)  # type: ignore[arg-type]
    assert o.kind == "cause" and o.candidates == ("damper",)
    e = _explanation(5.0 * N, {"damper": (2.5 * N, 2, -3.0, False)})
    assert verdict(_run(budget=False), e).kind == "none"  # type: ignore[arg-type]


def test_calibrated_evidence_decides_significance_with_the_budget() -> None:
    """Within the budget overall, a hypothesis with significant calibrated evidence (in its own
    directions) and the criterion margin is named -- with no share of an excess there is not;
    without significant evidence the answer is none; beyond the budget, a fit that leaves the
    misfit within it but lacks calibrated evidence explains nothing."""
    within = _explanation(0.95 * N, {"payload": (0.85 * N, 1, -25.0, False),
                                     "mounts": (0.93 * N, 1, -8.0, False)})
    o = verdict(_run(evidence={"payload": True, "mounts": False}), within)  # type: ignore[arg-type]
    assert o.kind == "cause" and o.candidates == ("payload",)
    assert np.isnan(o.share) and "significant in its own directions" in o.reason
    assert "evidence 30.0 > 16.0" in o.reason
    o = verdict(_run(evidence={"payload": False, "mounts": False}), within)  # type: ignore[arg-type]
    assert o.kind == "none" and "no hypothesis has significant evidence" in o.reason
    assert "the strongest single-hypothesis evidence" in o.reason
    beyond = _explanation(5.0 * N, {"damper": (1.1 * N, 2, -300.0, True)})
    o = verdict(_run(evidence={"damper": False}), beyond)  # type: ignore[arg-type]
    assert o.kind == "unexplained"
    # evidence without the criterion margin names nothing
    small = _explanation(1.2 * N, {"payload": (1.17 * N, 1, -4.0, False)})
    o = verdict(_run(evidence={"payload": True}), small)  # type: ignore[arg-type]
    assert o.kind == "none" and "margin" in o.reason
    # with an excess, the share of it the cause removes
    o = verdict(_run(evidence={"payload": True}),  # type: ignore[arg-type]
                _explanation(1.2 * N, {"payload": (1.05 * N, 1, -25.0, False)}))
    assert o.kind == "cause" and np.isclose(o.share, 0.15 / 0.2)


def test_a_fit_is_judged_against_its_own_budget_where_that_was_estimated() -> None:
    """The extended model's own scatter (stage own_budget) decides whether the misfit a
    significant fit leaves is within the budget."""
    e = _explanation(9.0 * N, {"joint:rear_overhang": (1.6 * N, 1, -900.0, True)})
    run = _run(evidence={"joint:rear_overhang": True})
    assert verdict(run, e).kind == "unexplained"  # type: ignore[arg-type]
    run.own_rss = {"joint:rear_overhang": 1.2 * N}
    o = verdict(run, e)  # type: ignore[arg-type]
    assert o.kind == "cause" and "under its own budget" in o.reason
    run.own_rss = {"joint:rear_overhang": 2.0 * N}
    o = verdict(run, e)  # type: ignore[arg-type]
    assert o.kind == "unexplained" and "2.01 under its own budget" in o.reason


def test_a_better_fit_without_evidence_leaves_the_significant_one_ambiguous() -> None:
    """A damper fit with the lowest criterion whose calibrated evidence is not significant (a
    heavy-tailed member puts its null far out) and a joint that is significant but fits
    worse: the data cannot tell them apart -- ambiguous, better fit first (a world the
    repository does not hold, rebound x 0.65: damper 832, rear overhang joint 840.5). A
    worse fit without evidence changes nothing, nor does a pair."""
    fits = {"damper": (1.28 * N, 2, -27.0, True),
            "joint:rear_overhang": (1.33 * N, 1, -18.4, True),
            "joint:right_door_portals": (1.36 * N, 1, -14.8, True)}
    e = _explanation(1.45 * N, fits)
    run = _run(evidence={"damper": False, "joint:rear_overhang": True,
                         "joint:right_door_portals": False})
    o = verdict(run, e)  # type: ignore[arg-type]
    assert o.kind == "ambiguous" and o.candidates == ("damper", "joint:rear_overhang")
    assert "damper (AICC 8.6 better; evidence 5.0 against 16.0)" in o.reason
    assert "do not tell them apart" in o.reason
    # the significant one fits best: named
    run = _run(evidence={"damper": True, "joint:rear_overhang": False,
                         "joint:right_door_portals": False})
    o = verdict(run, e)  # type: ignore[arg-type]
    assert o.kind == "cause" and o.candidates == ("damper",)
    # a better fit that leaves the misfit beyond the budget is no rival
    fits["damper"] = (1.60 * N, 2, -27.0, True)
    run = _run(evidence={"damper": False, "joint:rear_overhang": True})
    o = verdict(run, _explanation(1.45 * N, fits))  # type: ignore[arg-type]
    assert o.kind == "cause" and o.candidates == ("joint:rear_overhang",)
    # nor is a better pair (parsimony)
    pair = {"damper+joint:rear_overhang": (1.1 * N, 3, -40.0, True),
            "joint:rear_overhang": (1.33 * N, 1, -18.4, True)}
    run = _run(evidence={"joint:rear_overhang": True})
    run.evidence_of = lambda name: None if "+" in name else run.evidence.get(name)
    o = verdict(run, _explanation(1.45 * N, pair))  # type: ignore[arg-type]
    assert o.kind == "cause" and o.candidates == ("joint:rear_overhang",)
