"""The demo's last step scores the outcome against the hidden effects, and the table says where
an unexplained discrepancy sits (the demo runs ~15 min, so its pieces are tested here)."""

from __future__ import annotations

from typing import Any

from coach_rig_ros.demo import expected_hypothesis, score_text
from coach_rig_ros.diagnosis.result import TABLE_ROWS, before_after_table
from coach_rig_ros.families import parse_effect


def _outcome(kind: str, *names: str, where: tuple[str, ...] = ()) -> dict[str, Any]:
    return {"outcome": {"kind": kind, "reason": "why", "share": None,
                        "candidates": [{"name": n, "share": 0.5} for n in names],
                        "where": list(where)}}


def test_the_hypothesis_that_names_an_effect_carries_its_region_or_triad() -> None:
    assert expected_hypothesis(parse_effect("damping")) == "damping"
    assert expected_hypothesis(parse_effect("joint:region=rear_overhang")) == \
        "joint:rear_overhang"
    assert expected_hypothesis(parse_effect("sensor:location=ACFNH")) == "sensor:ACFNH"


def test_a_refinement_names_its_family_but_another_region_does_not() -> None:
    hidden = (parse_effect("damping"),)
    assert "named rightly: damping" in score_text(_outcome("cause", "damping:banded"), hidden)
    joint = (parse_effect("joint:region=rear_overhang"),)
    text = score_text(_outcome("cause", "joint:front_overhang"), joint)
    assert "not named: joint:rear_overhang" in text
    assert "named but not hidden: joint:front_overhang" in text
    assert "named rightly" not in text


def test_pairs_ambiguity_and_the_honest_outcomes() -> None:
    two = (parse_effect("damper"), parse_effect("sensor:location=ACDOV"))
    text = score_text(_outcome("cause", "damper+sensor:ACDOV"), two)
    assert "named rightly: damper, sensor:ACDOV" in text and "not named" not in text
    # ambiguous counts where the hidden one is among its names, and blames nothing
    text = score_text(_outcome("ambiguous", "payload", "damper"), (parse_effect("payload"),))
    assert "named rightly: payload" in text and "named but not hidden" not in text
    text = score_text(_outcome("unexplained", "damper", where=("accelerations 3-8 Hz",)),
                      (parse_effect("damper"),))
    assert "not named: damper" in text and "left unexplained" in text
    assert "outcome none" in score_text(_outcome("none"), ())


def test_the_table_says_where_an_unexplained_discrepancy_sits() -> None:
    metrics = {k: 1.0 for k, _ in TABLE_ROWS} | {"n_drel_in_band": 3, "n_channels": 4}
    doc = {**_outcome("unexplained", "damper", "tyre_long",
                      where=("accelerations, 3-8 Hz: under 0.5x", "strains, 0-3 Hz: over 2x")),
           "cause": "unexplained", "reason": "sel",
           "before": {"targets": metrics, "non_targets": metrics},
           "after": {"targets": metrics, "non_targets": metrics},
           "gain": {"targets": {}, "non_targets": {}}}
    lines = before_after_table(doc, markdown=False).splitlines()
    assert lines[0].startswith("outcome: unexplained (why); candidates: damper (explains 50 %)")
    assert lines[1] == ("where it sits: accelerations, 3-8 Hz: under 0.5x; strains, 0-3 Hz: "
                        "over 2x")


def test_the_fitted_parameters_are_scored_against_the_hidden_values() -> None:
    doc = {**_outcome("cause", "damping:banded"), "cause": "damping:banded",
           "parameters": {"r1": {"value": 0.042, "std": 0.0049, "interval": "model-form"},
                          "r4": {"value": 0.12, "std": 0.02, "interval": "model-form"}}}
    hidden = (parse_effect("damping:r1=0.034,r2=0.092,r3=0.27,r4=0.211"),)
    text = score_text(doc, hidden)
    assert "r1 = 0.042, 95 % 0.0324 .. 0.0516 (model-form): hidden 0.034 covered" in text
    assert "r4 = 0.12, 95 % 0.0808 .. 0.1592 (model-form): hidden 0.211 NOT covered" in text


def test_the_rig_comparison_counts_strains_and_strokes_not_the_rigs_boundary_forces() -> None:
    """On the rig the spindle forces are the rig's reaction, not the tyre's force on the road:
    the table leaves them out; a strain the extension gets right gains 100 %."""
    import numpy as np

    from coach_rig_ros.demo import rig_table
    from coach_rig_ros.signals.correlation import correlate
    from coach_rig_ros.timehistory import TimeHistory

    rng = np.random.default_rng(3)
    names = ("ACFNHZ", "ACBOVZ", "TCX03_HB", "DFAHZ", "FDAVX")
    units = ("g", "g", "um/m", "mm", "N")
    meas = TimeHistory(names, units, 512.0, rng.standard_normal((512 * 8, 5)))

    def sim(scale: tuple[float, ...]) -> TimeHistory:
        return TimeHistory(names, units, 512.0, meas.data * np.array(scale))

    nominal = correlate(meas, sim((2.0, 2.0, 2.0, 1.0, 50.0)))
    extended = correlate(meas, sim((1.0, 1.0, 1.0, 1.0, 60.0)))
    text = rig_table(nominal, extended)
    rows = {(r[2:17].strip(), r[18:36].strip()): r[36:].split() for r in text.splitlines()[1:]}
    assert rows[("targets", "mean TDDI")] == ["1.000", "0.000", "100%"]
    assert rows[("strains", "mean TDDI")] == ["1.000", "0.000", "100%"]
    assert rows[("damper strokes", "mean TDDI")][:2] == ["0.000", "0.000"]   # the same both
    assert {label for label, _ in rows} == {"targets", "strains", "damper strokes"}
