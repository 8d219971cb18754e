"""The pipeline's pieces: the extensions, the plausibility rule, nesting of the extensions.

diagnose() end to end -- every family hidden, two magnitudes, the no-effect case, the gains --
is ``test_hidden_effects.py``; on a DDS pool, ``tests/ros/test_diagnose_pool.py``.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from coach_rig_ros.diagnosis.discrepancy import Cell
from coach_rig_ros.diagnosis.pipeline import (
    EXTENSION_FAMILIES,
    PipelineError,
    ProvingGroundRuns,
    RunSetup,
    extensions,
    plausible_families,
)
from coach_rig_ros.simulation import ModelSpec

SPEC = ModelSpec(element_length=1.0, cb_modes=60)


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

    assert fams() == EXTENSION_FAMILIES     # no finding: every family is tried
    assert fams(_cell("acc Z", "acc_direction", "8-12 Hz")) == ("damping", "mounts")
    assert fams(_cell("accelerations", "accelerations", "3-8 Hz")) == (
        "damping", "mounts", "joint")
    assert fams(_cell("strains", "strains", "20-45 Hz")) == ("damping", "joint")
    assert fams(_cell("strains", "strains", "12-20 Hz")) == ("damping", "joint", "payload")
    assert fams(_cell("damper strokes", "strokes", "0-3 Hz", "under")) == (
        "damping", "damper")
    assert fams(_cell("acc Y lower D", "acc_direction_level_section", "12-20 Hz")) == (
        "damping", "payload")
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


def test_banded_damping_refinement_rule() -> None:
    from coach_rig_ros.diagnosis.pipeline import BANDED_DAMPING, _lacks_fit, banded_damping

    ext = banded_damping()
    assert ext.name == BANDED_DAMPING and ext.parameter_names == ("r1", "r2", "r3", "r4")
    e = ext.effect({"r1": 0.034, "r2": 0.092, "r3": 0.27, "r4": 0.211})   # thesis expression #2
    assert (e["r3"], e["above"]) == (0.27, 0.1) and e.family == "damping"

    def expl(name: str, rss: float) -> SimpleNamespace:
        return SimpleNamespace(cause_fit=SimpleNamespace(name=name, rss=rss, n=270))

    assert _lacks_fit(expl("damping", 5613.0), 1.0)            # the demo: RSS/n 20.8
    assert not _lacks_fit(expl("damping", 60.0), 1.0)          # at the noise level
    assert not _lacks_fit(expl("mounts", 5613.0), 1.0)         # only damping is refined
    assert not _lacks_fit(expl("damping", 5613.0), 0.0)        # 0 = never
    assert not _lacks_fit(SimpleNamespace(cause_fit=None), 1.0)
