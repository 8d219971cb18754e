"""The extended coach a diagnosis names, as a simulator: the nominal build without effects, the
rig layout's inputs with them, and effects no simulator can carry refused by name."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from coach_rig_ros.families import make_effect
from coach_rig_ros.rig.layout import load_layout
from coach_rig_ros.simulation import ModelSpec, build_simulator, play_on_rig, rig_inputs_for
from coach_rig_ros.synth.truth import TruthError, extended_simulator

SPEC = ModelSpec(element_length=1.0, cb_modes=60)
SOFT_MOUNTS = make_effect("mounts", scale=0.5)


def _play(sim: object, layout_name: str = "10ch") -> np.ndarray:
    layout = load_layout(layout_name)
    t = np.arange(512) / 512.0
    drive = 0.002 * np.sin(2 * np.pi * 3.0 * t)[:, None] * np.linspace(0.5, 1.0, layout.n_channels)
    out, _ = play_on_rig(sim, layout, "displacement", drive, 512.0)  # type: ignore[arg-type]
    return out.data


def test_without_effects_it_is_the_nominal_simulator_to_the_last_bit() -> None:
    np.testing.assert_array_equal(_play(extended_simulator(SPEC, ())),
                                  _play(build_simulator(SPEC)))


def test_an_effect_changes_the_coach_and_the_11_channel_rigs_inputs_are_kept() -> None:
    nominal = _play(build_simulator(SPEC))
    assert not np.array_equal(_play(extended_simulator(SPEC, (SOFT_MOUNTS,))), nominal)
    spec11 = dataclasses.replace(SPEC, rig_inputs=rig_inputs_for("11ch"))
    sim = extended_simulator(spec11, (SOFT_MOUNTS,))
    assert sim.assembly.input_names == build_simulator(spec11).assembly.input_names
    assert "FL_y" in sim.assembly.input_names
    assert np.isfinite(_play(sim, "11ch")).all()


def test_effects_no_simulator_carries_are_refused_by_name() -> None:
    with pytest.raises(TruthError, match=r"clipping .*after the run"):
        extended_simulator(SPEC, (make_effect("clipping", channel="ACFNHZ"),))
    with pytest.raises(TruthError, match="tyre_long acts on the tyres"):
        extended_simulator(SPEC, (make_effect("tyre_long", stiffness_scale=2.0),))
