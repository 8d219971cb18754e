"""Modal evidence in the diagnosis (coach_rig_ros/diagnosis/modal_evidence.py): the statistic
of a model against the identified modes, the judgement of a hypothesis, and what the verdict
becomes -- on evidence whose numbers are set by hand, so every rule is checked against a value
worked out here."""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import stats

from coach_rig_ros.diagnosis.modal_evidence import ModalEvidence, ModeResidual, modal_verdict
from coach_rig_ros.diagnosis.result import Outcome

# two paired modes: torsion measured 2 % below its prediction (std 1 %), a bending mode on
# its prediction (std 0.5 %); the torsion's damping 20 % above (std 25 %)
TEST_F = np.array([6.5, 13.0])
PRED_F = np.array([6.5 / math.exp(-0.02), 13.0])
LIN_F = np.array([6.6, 13.2])          # the nominal model's linearised modes
STD_F = np.array([0.01, 0.005])
TEST_Z = np.array([0.024, 0.015])
PRED_Z = np.array([0.02, 0.015])
STD_Z = np.array([0.25, math.nan])     # the bending mode's damping not used


def _evidence(alpha: float = 0.01) -> ModalEvidence:
    residuals = tuple(
        ModeResidual(float(TEST_F[i]), float(PRED_F[i]), 0.95, "body_flex",
                     math.log(TEST_F[i] / PRED_F[i]), float(STD_F[i]), float(TEST_Z[i]),
                     float(PRED_Z[i]), math.log(TEST_Z[i] / PRED_Z[i]), float(STD_Z[i]))
        for i in range(2))
    model = SimpleNamespace(frequency_hz=LIN_F, damping=np.array([0.021, 0.016]))
    ev = ModalEvidence(SimpleNamespace(), model, SimpleNamespace(), residuals, (0, 1),  # type: ignore[arg-type]
                       PRED_F, PRED_Z, STD_F ** 2, STD_Z ** 2, 0.0, 0, 1.0, alpha, 16)
    chi2 = ev.statistic(LIN_F, model.damping)
    return ModalEvidence(ev.bag, ev.model, ev.pairing, residuals, (0, 1), PRED_F, PRED_Z,
                         STD_F ** 2, STD_Z ** 2, chi2, ev.terms(),
                         float(stats.chi2.sf(chi2, ev.terms())), alpha, 16)


def test_statistic_sums_the_used_terms_and_shifts_by_the_linearised_change() -> None:
    ev = _evidence()
    expected = (-0.02 / 0.01) ** 2 + 0.0 + (math.log(1.2) / 0.25) ** 2
    assert ev.chi2 == pytest.approx(expected, rel=1e-12)
    assert ev.terms() == 3
    # a hypothesis whose linearised torsion is 2 % lower (and damping 20 % higher) than the
    # nominal model's explains the torsion entirely
    shifted_f = LIN_F * np.array([math.exp(-0.02), 1.0])
    shifted_z = np.array([0.021 * 1.2, 0.016])
    assert ev.statistic(shifted_f, shifted_z) == pytest.approx(0.0, abs=1e-20)
    # the opposite shift doubles the torsion residual: (4 %/1 %)^2 = 16
    assert ev.statistic(LIN_F * np.array([math.exp(0.02), 1.0]), ev.model.damping) == \
        pytest.approx(16.0 + (math.log(1.2) / 0.25) ** 2, rel=1e-12)


def test_judgement_of_a_hypothesis() -> None:
    ev = _evidence()
    crit = stats.chi2.ppf(0.99, 1)
    ev.hypotheses.update({"soft": ev.chi2 - crit - 0.1, "stiff": 30.0, "small": ev.chi2 + 1.0})
    assert ev.judgement("soft") == "supported"
    assert ev.judgement("stiff") == "contradicted"   # worse by > crit and p(30, 3 dof) < 1 %
    assert ev.judgement("small") == "neutral"
    assert ev.judgement("never") == "unknown"
    # worse by more than a parameter's worth, but still consistent with the test: neutral
    ev.hypotheses["worse_but_fine"] = ev.chi2 + crit + 0.1
    assert stats.chi2.sf(ev.hypotheses["worse_but_fine"], 3) > 0.01
    assert ev.judgement("worse_but_fine") == "neutral"


def test_the_verdict_follows_the_modes() -> None:
    ev = _evidence()
    ev.hypotheses.update({"mounts": 30.0, "joint:roof": 0.1, "damper": ev.chi2})
    cause = Outcome("cause", "mounts explains 60 %", 0.6, ("mounts",), (0.6,))
    out = modal_verdict(ev, cause)
    assert out.kind == "unexplained" and out.candidates == ("mounts",)
    assert "contradicts the identified modes" in out.reason and out.where
    kept = modal_verdict(ev, Outcome("cause", "damper explains 40 %", 0.4, ("damper",),
                                     (0.4,)))
    assert kept.kind == "cause" and "damper neutral by the identified modes" in kept.reason
    # at 25 % one parameter's worth is chi2_1(0.75) = 1.32: 0.1 against 4.46 is support
    loose = _evidence(alpha=0.25)
    loose.hypotheses.update(ev.hypotheses)
    assert loose.judgement("joint:roof") == "supported" and ev.judgement("joint:roof") == \
        "neutral"
    amb = Outcome("ambiguous", "2 extensions explain it", None, ("mounts", "joint:roof"),
                  (0.5, 0.55))
    out = modal_verdict(loose, amb)
    assert out.kind == "cause" and out.candidates == ("joint:roof",) and out.share == 0.55
    assert modal_verdict(ev, amb).kind == "ambiguous"      # at 1 %: joint only neutral
    both = Outcome("ambiguous", "2 extensions", None, ("damper", "joint:roof"), (0.5, 0.5))
    assert modal_verdict(loose, both).kind == "ambiguous"  # damper not contradicted
    # none: the nominal modes are consistent at 1 % (chi2 ~ 4.5 on 3 terms) ...
    assert not ev.inconsistent and modal_verdict(ev, Outcome("none", "within")).kind == "none"
    # ... but not at 25 %: then the modes say there is something beyond the budget
    assert loose.inconsistent
    out = modal_verdict(loose, Outcome("none", "within the budget"))
    assert out.kind == "unexplained" and out.where[0].startswith("mode 6.50 Hz")


@pytest.mark.slow
def test_identify_modes_on_a_realistic_bag(tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """The pipeline's modal stage on a 20 s no-effect bag of the small coach in the realistic
    world, with four nuisance draws of the budget as the ensemble: the measured modes pair with
    the model's, the prediction comes from the members' records (each identified once per
    process), the nominal model judged as a hypothesis has exactly its own statistic, and the
    nominal model is consistent with the test."""
    import dataclasses

    from coach_rig_ros.analysis import load_correlation_config
    from coach_rig_ros.bags import read_bag
    from coach_rig_ros.diagnosis import modal_evidence as me
    from coach_rig_ros.diagnosis.config import load_diagnosis_config
    from coach_rig_ros.diagnosis.run import ENSEMBLE_SEED0
    from coach_rig_ros.diagnosis.runs import ExtendedRuns
    from coach_rig_ros.diagnosis.setup import NuisanceSetup, resolve_setup, setup_conditions
    from coach_rig_ros.simulation import ModelSpec
    from coach_rig_ros.synth.synthesize import synthesize

    spec = ModelSpec(element_length=1.0, cb_modes=60, cache_dir=str(tmp_path / "cb"))
    bag = synthesize(tmp_path / "m", duration_s=20.0, seed=300, model_spec=spec,
                     fidelity="realistic")
    measured = read_bag(bag)
    runs = ExtendedRuns(measured, spec, resolve_setup(bag, measured), load_correlation_config())
    cfg = load_diagnosis_config()
    members = tuple(runs.in_setup(NuisanceSetup(runs.setup, cfg.budget.world,
                                                ENSEMBLE_SEED0 + k)) for k in range(4))
    simulated = []
    plain = ExtendedRuns.simulate

    def counting(self: ExtendedRuns, effects: tuple = ()) -> object:  # type: ignore[type-arg]
        simulated.append(self.setup.key())
        return plain(self, effects)

    me._MEMBER_MODES.clear()
    monkeypatch.setattr(ExtendedRuns, "simulate", counting)
    ev, note = me.identify_modes(measured, spec, runs.setup, cfg, members)
    assert ev is not None, note
    again, _ = me.identify_modes(measured, spec, runs.setup, cfg, members)
    assert len(simulated) == 4          # the second diagnosis reused the members' modes
    assert ev.members == 4 and again is not None and again.chi2 == ev.chi2
    assert ev.residuals and all(0.7 <= r.mac <= 1.0 for r in ev.residuals)
    # a paired mode is a term where at least max(4, half) of the members' records found it
    member_bags = [me._MEMBER_MODES[k] for k in me._MEMBER_MODES]
    f_members, _ = me._paired_values(member_bags, ev.model)
    found = np.isfinite(f_members[:, list(ev.keys)]).sum(axis=0)
    assert np.array_equal(np.isfinite(ev.var_f), found >= 4)
    assert ev.dof == ev.terms() and np.all(ev.var_f[found >= 4] > 0)
    cond = setup_conditions(runs.setup)
    assert me.hypothesis_statistic(ev, cond, spec, []) == pytest.approx(ev.chi2, abs=1e-9)
    assert not ev.inconsistent, ev.worst()
    d = ev.to_dict()
    assert d["members"] == 4 and len(d["pairs"]) == len(ev.residuals)
    assert dataclasses.is_dataclass(ev)


def test_modes_without_a_term_cannot_tell() -> None:
    """No paired mode with a variance: the modes do not call the model consistent, and judge no
    hypothesis."""
    ev = _evidence()
    blind = dataclasses.replace(ev, bag=SimpleNamespace(oma=SimpleNamespace(modes=[0, 1, 2])),
                                var_f=np.full_like(ev.var_f, np.nan),
                                var_zeta=np.full_like(ev.var_zeta, np.nan), chi2=0.0, dof=0,
                                p_value=1.0, hypotheses={"mounts": 0.0})
    assert blind.judgement("mounts") == "unjudged"
    none = modal_verdict(blind, Outcome("none", "within the budget", None, (), ()))
    assert none.kind == "none" and "cannot tell: 2 of 3 test modes pair" in none.reason
    assert "at least 8 of the 16 members" in none.reason
    assert "agree" not in none.reason
    cause = modal_verdict(blind, Outcome("cause", "mounts explains 60 %", 0.6, ("mounts",),
                                         (0.6,)))
    assert cause.kind == "cause" and "mounts not judged by the modes" in cause.reason
