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
    accelerometer_triads,
    extensions,
    plausible_families,
    suspect_triads,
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
    (modes,) = extensions(("modes",), cb_modes=60)
    (f,) = modes.factors
    assert (f.low, f.high, f.scale, f.integer, modes.nominal) == (60, 240, "log", True, (60.0,))
    assert modes.effect({"n_modes": 120.0})["n_modes"] == 120.0
    assert [e.name for e in extensions(("sensor",))] == [f"sensor:{t}"
                                                         for t in accelerometer_triads()]
    (dov,) = extensions(("sensor",), sensor_locations=("ACDOV",))
    e = dov.effect({"rx": 15.0, "ry": 0.0, "rz": -2.0})
    assert (e["location"], e["rx"], e["rz"], e["dx"], dov.nominal) == ("ACDOV", 15.0, -2.0,
                                                                        0.0, (0.0, 0.0, 0.0))
    assert {"ACBNH", "ACDOV"} <= set(accelerometer_triads())  # ACBNHZ is simulated, unrecorded
    with pytest.raises(PipelineError, match="nowhere"):
        extensions(("joint",), ("nowhere",))
    with pytest.raises(PipelineError, match="ACXX"):
        extensions(("sensor",), sensor_locations=("ACXX",))
    with pytest.raises(PipelineError, match="gearbox"):
        extensions(("gearbox",))



def _cell(group: str, facet: str, band: str, verdict: str = "over") -> Cell:
    kind = "rigid" if band == "0-3 Hz" else "structural"
    return Cell(group, facet, band, kind, 4, 0.7, 0.1, 0.5, 0.9, 1.0, verdict)  # type: ignore


def _worst(name: str, ratio: float) -> SimpleNamespace:
    return SimpleNamespace(name=name, log_ratio=float(np.log(ratio)))


def test_plausibility_rule_follows_the_findings() -> None:
    def fams(*cells: Cell, worst: tuple[SimpleNamespace, ...] = ()) -> tuple[str, ...]:
        pic = SimpleNamespace(findings=cells, worst=worst, threshold=1.5)
        return plausible_families(pic)  # type: ignore[arg-type]

    # no finding: every family is tried; sensor only with a suspect triad
    assert fams() == tuple(f for f in EXTENSION_FAMILIES if f != "sensor")
    assert fams(worst=(_worst("ACDOVZ", 2.7),)) == EXTENSION_FAMILIES
    assert fams(_cell("acc Z", "acc_direction", "8-12 Hz")) == ("damping", "mounts")
    assert fams(_cell("accelerations", "accelerations", "3-8 Hz")) == (
        "damping", "mounts", "joint")
    assert fams(_cell("strains", "strains", "20-45 Hz")) == ("damping", "modes", "joint")
    assert fams(_cell("strains", "strains", "12-20 Hz")) == (
        "damping", "modes", "joint", "payload")
    assert fams(_cell("damper strokes", "strokes", "0-3 Hz", "under")) == (
        "damping", "damper")
    assert fams(_cell("acc Y lower D", "acc_direction_level_section", "12-20 Hz")) == (
        "damping", "modes", "payload")
    assert fams(_cell("forces X", "forces_direction", "3-8 Hz")) == (
        "damping", "payload", "tyre_long")
    assert fams(_cell("forces X", "forces_direction", "3-8 Hz"),
                worst=(_worst("ACFNHY", 0.5),)) == ("damping", "payload", "tyre_long",
                                                    "sensor")


def test_suspect_triads_are_single_channels_far_off() -> None:
    pic = SimpleNamespace(threshold=1.5, worst=(
        _worst("ACDOVZ", 2.66), _worst("TCX03_HB", 0.4), _worst("ACDOVY", 2.1),
        _worst("ACFNHX", 1.3), _worst("DDAHFZ", 3.0), _worst("ACFOVY", 0.6)))
    # ACDOV once, in worst order; ACFNH within the threshold; a stroke is no triad
    assert suspect_triads(pic) == ("ACDOV", "ACFOV")  # type: ignore[arg-type]


@pytest.mark.slow
def test_nested_extensions_are_the_nominal_model_at_their_nominal_parameters() -> None:
    """The premise of the nested F-test: bit-identical responses (2 s runs); damping is the
    documented non-nested one."""
    runs = ProvingGroundRuns(None, SPEC, RunSetup(None, None, 2.0, "arguments"),  # type: ignore
                             None)  # type: ignore[arg-type]
    h0 = runs.simulate(())
    exts = extensions(("modes", "mounts", "joint", "damper", "payload", "tyre_long", "sensor"),
                      ("rear_overhang",), cb_modes=SPEC.cb_modes, sensor_locations=("ACDOV",))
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
