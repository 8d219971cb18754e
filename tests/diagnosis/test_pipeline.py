"""diagnose() end to end on the small coach (element 1 m, 60 modes), 20 s proving-ground bags.

Tolerances (documented): the hidden damping level is recovered within 10 % and the mount
stiffness within 5 % (fits on log band energies of a noisy bag; the truth lies inside the
extension, so the bias is the noise's); the gain thresholds are the issue's: mean TDDI of the
accelerations and median |ln Drel| of the non-targets both improve by >= 30 % relative.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from coach_rig_ros.diagnosis.config import DiagnosisConfig, load_diagnosis_config
from coach_rig_ros.diagnosis.discrepancy import Cell
from coach_rig_ros.diagnosis.pipeline import (
    Diagnosis,
    PipelineError,
    ProvingGroundRuns,
    RunSetup,
    diagnose,
    extensions,
    plausible_families,
    validate_diagnosis_dict,
)
from coach_rig_ros.simulation import ModelSpec
from coach_rig_ros.synth.synthesize import synthesize

SPEC = ModelSpec(element_length=1.0, cb_modes=60)
DURATION = 20.0
HIDDEN_LEVEL = 0.04   # uniform 4 % modal damping below 200 Hz (nominal 1 %)


def _config() -> DiagnosisConfig:
    """The bundled config with a looser LM tolerance (a 1-parameter fit converges in a few
    runs; 1e-3 relative RSS is far below the AICc margin) and two sequential CCF refinements
    (one 3-point CCF over the damping range's 2.2 decades is too coarse for a quadratic)."""
    cfg = load_diagnosis_config()
    return dataclasses.replace(cfg, lsq=dataclasses.replace(cfg.lsq, ftol=1e-3, max_iter=10),
                               ccf=dataclasses.replace(cfg.ccf, refinements=2))


@pytest.fixture(scope="module")
def damping_case(tmp_path_factory: pytest.TempPathFactory) -> Diagnosis:
    out = tmp_path_factory.mktemp("diag") / "damped"
    z = HIDDEN_LEVEL
    bag = synthesize(out, duration_s=DURATION, seed=11, model_spec=SPEC,
                     effects=[f"damping:r1={z},r2={z},r3={z},r4={z}"])
    return diagnose(bag, SPEC, _config(), families=("damping", "mounts"),
                    methods={"damping": "ccf"})


@pytest.fixture(scope="module")
def noise_case(tmp_path_factory: pytest.TempPathFactory) -> Diagnosis:
    out = tmp_path_factory.mktemp("diag") / "nominal"
    bag = synthesize(out, duration_s=DURATION, seed=12, model_spec=SPEC)
    return diagnose(bag, SPEC, _config())


@pytest.mark.slow
def test_hidden_damping_is_named_fitted_and_gains(damping_case: Diagnosis) -> None:
    d = damping_case
    assert d.cause == "damping", d.explanation.selection.reason
    assert set(d.hypotheses) == {"damping", "mounts"}
    assert d.explanation.fit_of("damping").method == "ccf"   # the thesis's route (3.4)
    level = d.parameter("scale").value * 0.01
    assert abs(level / HIDDEN_LEVEL - 1) < 0.10, level
    assert 0 < d.parameter("scale").std < 0.1 * d.parameter("scale").value
    assert d.effect is not None and d.effect.family == "damping"
    b, a = d.before, d.after
    assert (b.targets.mean_tddi - a.targets.mean_tddi) / b.targets.mean_tddi >= 0.30
    assert ((b.non_targets.median_abs_log_drel - a.non_targets.median_abs_log_drel)
            / b.non_targets.median_abs_log_drel) >= 0.30
    assert d.gain["targets"]["mean_tddi"] == pytest.approx(
        (b.targets.mean_tddi - a.targets.mean_tddi) / b.targets.mean_tddi)
    assert a.targets.n_drel_in_band > b.targets.n_drel_in_band
    assert a.targets.band_energy_error < 0.5 * b.targets.band_energy_error
    # the nominal model over-predicts the structural bands of the accelerations
    assert any(c.verdict == "over" and c.group == "accelerations" for c in d.picture.findings)
    assert d.setup.source == "sidecar" and d.setup.duration_s == DURATION
    table = d.table_text()
    assert table.startswith("cause: damping (scale = ") and "median |ln Drel|" in table
    print("\n" + table + f"\n{d.n_runs} simulations, {d.seconds:.0f} s")


@pytest.mark.slow
def test_hidden_soft_mounts_are_named_not_damping(tmp_path: Path) -> None:
    """The other direction of the damping case: the same two hypotheses, mounts hidden."""
    bag = synthesize(tmp_path / "mounts", duration_s=DURATION, seed=13, model_spec=SPEC,
                     effects=["mounts:scale=0.5"])
    d = diagnose(bag, SPEC, _config(), families=("damping", "mounts"))
    assert d.cause == "mounts", d.explanation.selection.reason
    assert d.parameter("scale").value == pytest.approx(0.5, rel=0.05)
    assert d.gain["targets"]["mean_tddi"] >= 0.30
    assert d.gain["non_targets"]["median_abs_log_drel"] >= 0.30
    print("\n" + d.table_text() + f"\n{d.n_runs} simulations, {d.seconds:.0f} s")


@pytest.mark.slow
def test_diagnosis_json_follows_the_schema(damping_case: Diagnosis, noise_case: Diagnosis,
                                           tmp_path: Path) -> None:
    for d in (damping_case, noise_case):
        doc = json.loads(json.dumps(d.to_dict(), allow_nan=False))
        validate_diagnosis_dict(doc)
        assert doc["cause"] == d.cause
        assert doc["candidates"][0]["name"] == "none"
    doc = damping_case.to_dict()
    assert set(doc["parameters"]) == {"scale"}
    assert doc["effect"]["family"] == "damping"
    bad = dict(doc, cause=3)
    with pytest.raises(PipelineError, match="cause"):
        validate_diagnosis_dict(bad)


@pytest.mark.slow
def test_noise_only_bag_gives_none(noise_case: Diagnosis) -> None:
    d = noise_case
    assert d.cause == "none", d.explanation.selection.reason
    assert not d.picture.findings
    assert d.families == ("damping",)      # the rule: damping is always tried
    assert d.parameters == () and d.effect is None
    assert d.after == d.before


def test_extensions_and_plausibility_rule() -> None:
    names = [e.name for e in extensions(("damping", "joint"), ("rear_overhang", "roof"))]
    assert names == ["damping", "joint:rear_overhang", "joint:roof"]
    damping = extensions(("damping",))[0]
    e = damping.effect({"scale": 4.0})
    assert [e[r] for r in ("r1", "r2", "r3", "r4")] == pytest.approx([0.04] * 4)
    assert e["above"] == 0.1
    assert extensions(("damper",))[0].effect({"rebound": 0.5, "compression": 0.7})[
        "rebound"] == 0.5
    with pytest.raises(PipelineError, match="modes"):
        extensions(("modes",))
    with pytest.raises(PipelineError, match="nowhere"):
        extensions(("joint",), ("nowhere",))



def _cell(group: str, facet: str, band: str, verdict: str = "over") -> Cell:
    kind = "rigid" if band == "0-3 Hz" else "structural"
    return Cell(group, facet, band, kind, 4, 0.7, 0.1, 0.5, 0.9, 1.0, verdict)  # type: ignore


def test_plausibility_rule_follows_the_findings() -> None:
    def fams(*cells: Cell) -> tuple[str, ...]:
        return plausible_families(SimpleNamespace(findings=cells))  # type: ignore[arg-type]

    assert fams() == ("damping",)
    assert fams(_cell("acc Z", "acc_direction", "8-12 Hz")) == ("damping", "mounts")
    assert fams(_cell("accelerations", "accelerations", "3-8 Hz")) == (
        "damping", "mounts", "joint")
    assert fams(_cell("strains", "strains", "20-45 Hz")) == ("damping", "joint")
    assert fams(_cell("strains", "strains", "12-20 Hz")) == ("damping", "joint", "payload")
    assert fams(_cell("damper strokes", "strokes", "0-3 Hz", "under")) == (
        "damping", "damper")
    assert fams(_cell("forces X", "forces_direction", "3-8 Hz")) == (
        "damping", "payload", "tyre_long")


@pytest.mark.slow
def test_nested_extensions_are_the_nominal_model_at_their_nominal_parameters() -> None:
    """The premise of the nested F-test: bit-identical responses (2 s runs); damping is the
    documented non-nested one."""
    runs = ProvingGroundRuns(None, SPEC, RunSetup(None, None, 2.0, "arguments"),  # type: ignore
                             None)  # type: ignore[arg-type]
    h0 = runs.simulate(())
    exts = extensions(("mounts", "joint", "damper", "payload", "tyre_long"),
                      ("rear_overhang",))
    for e in exts:
        assert e.nominal is not None
        h = runs.simulate((e.effect(dict(zip(e.parameter_names, e.nominal, strict=True))),))
        assert np.array_equal(h.data, h0.data), e.name
    assert extensions(("damping",))[0].nominal is None
