"""Data quality of measured channels (coach_rig_ros/signals/quality.py): instrument faults are
found, physics the model also has is not.

Unit cases on band-limited random signals (clipped, stuck, flat, NaN; a saturation both sides
share), then the real thing: bags of the small coach in the realistic world, one with a
channel clipped by the synthesizer's ``clipping`` effect (an amplifier range set too small),
against the nominal model's run of the same test -- with bump stops and tyres lifting off in
both.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from coach_rig_ros.signals.quality import (
    QualityConfig,
    channel_faults,
    constant_runs,
    faulty_channels,
    pile_up,
)
from coach_rig_ros.timehistory import TimeHistory

FS = 512.0


def _random(n: int, seed: int, channels: int = 4) -> np.ndarray:
    """Gaussian noise low-passed at 40 Hz: a random vibration response's amplitudes."""
    b, a = signal.butter(4, 40.0, fs=FS)
    return np.asarray(signal.lfilter(b, a, np.random.default_rng(seed).standard_normal(
        (n, channels)), axis=0))


def _history(data: np.ndarray) -> TimeHistory:
    names = tuple(f"CH{j}" for j in range(data.shape[1]))
    return TimeHistory(names, ("g",) * len(names), FS, data, source="test")


def test_pile_up_and_constant_runs() -> None:
    x = _random(20_000, 1)[:, 0]
    up, low = pile_up(x, 0.05)
    assert up < 0.002 and low < 0.002          # a thinning Gaussian tail
    c = 1.5 * np.std(x)
    up, low = pile_up(np.clip(x, -c, c), 0.05)
    # 6.7 % of a Gaussian lies beyond 1.5 sigma on each side, and the band reaches a little
    # below the clip
    assert 0.067 < up < 0.12 and 0.067 < low < 0.12
    y = np.array([1.0, 2, 2, 2, 3, 3, 4, 4, 4, 4])
    assert constant_runs(y, 3) == (4, 7)


def test_every_fault_kind_is_found_on_its_channel_only() -> None:
    model = _random(8192, 2, channels=7)
    meas = _random(8192, 3, channels=7)
    c = 1.5 * np.std(meas[:, 1])
    meas[:, 1] = np.clip(meas[:, 1], -c, c)                   # clipped
    meas[3000:3200, 2] = meas[2999, 2]                          # held for 0.39 s
    meas[:, 3] = 0.0                                            # dead
    meas[100, 4] = np.nan                                       # transmission error
    top = np.quantile(model[:, 5], 0.9)
    model[:, 5] = np.minimum(model[:, 5], top)                  # a bump stop ...
    meas[:, 5] = np.minimum(meas[:, 5], np.quantile(meas[:, 5], 0.9))   # ... in both
    # a tyre that lifts off far more often on the measured road (force at its bound, zero,
    # for 5 % of the samples, the model's for 0.2 %): the model reaches the same bound
    sd = np.std(model[:, 6])
    model[:, 6] = np.maximum(model[:, 6] + 3.3 * sd, 0.0)
    meas[:, 6] = np.maximum(meas[:, 6] + 1.64 * np.std(meas[:, 6]), 0.0)
    assert pile_up(meas[:, 6], 0.05)[1] > 20 * pile_up(model[:, 6], 0.05)[1]
    faults = channel_faults(_history(meas), _history(model))
    kinds = {(f.channel, f.kind) for f in faults}
    assert kinds == {("CH1", "clipped"), ("CH2", "stuck"), ("CH3", "flat"),
                     ("CH4", "non-finite")}, faults
    assert faulty_channels(faults) == ("CH1", "CH2", "CH3", "CH4")
    clip = [f for f in faults if f.kind == "clipped"]
    assert {f.detail.split()[0] for f in clip} == {"upper", "lower"}
    assert all(0.067 < f.fraction < 0.12 for f in clip)
    stuck = next(f for f in faults if f.kind == "stuck")
    assert stuck.fraction == pytest.approx(201 / 8192)
    # without the model, the shared bump stop and the lift-off are faults too
    alone = {(f.channel, f.kind) for f in channel_faults(_history(meas))}
    assert {("CH5", "clipped"), ("CH6", "clipped")} <= alone


def test_a_mild_clip_is_found_and_a_clean_record_is_not() -> None:
    model, meas = _random(16_384, 4), _random(16_384, 5)
    assert channel_faults(_history(meas), _history(model)) == ()
    c = 2.5 * np.std(meas[:, 0])                 # 1.2 % of a Gaussian beyond 2.5 sigma
    meas[:, 0] = np.clip(meas[:, 0], -c, c)
    faults = channel_faults(_history(meas), _history(model))
    assert faulty_channels(faults) == ("CH0",)
    strict = QualityConfig(clip_fraction=0.05)   # the threshold is what it says
    assert channel_faults(_history(meas), _history(model), strict) == ()


@pytest.mark.slow
def test_a_clipped_accelerometer_in_the_realistic_world(tmp_path: Path) -> None:
    """The small coach in the realistic world (another road, scatter, finer body, DAQ filter
    after the clip): the clipped channel is found and nothing else, against the nominal run;
    a bag without a fault (same test, another world) has none. 8 s."""
    from coach_rig_ros.analysis import load_correlation_config
    from coach_rig_ros.bags import read_bag
    from coach_rig_ros.diagnosis.runs import ExtendedRuns
    from coach_rig_ros.diagnosis.setup import resolve_setup
    from coach_rig_ros.simulation import ModelSpec
    from coach_rig_ros.synth.synthesize import synthesize

    spec = ModelSpec(element_length=1.0, cb_modes=60, cache_dir=str(tmp_path / "cb"))
    found = {}
    for name, effects, seed in (("clipped", ["clipping:channel=ACFNHZ,level=1.5"], 404),
                                ("clean", [], 302)):
        bag = synthesize(tmp_path / name, duration_s=8.0, seed=seed, model_spec=spec,
                         effects=effects, fidelity="realistic")
        measured = read_bag(bag)
        runs = ExtendedRuns(measured, spec, resolve_setup(bag, measured),
                            load_correlation_config(), cache=None)
        found[name] = channel_faults(measured, runs.simulate(()))
    assert [(f.channel, f.kind) for f in found["clipped"]] == [("ACFNHZ", "clipped")] * 2
    assert found["clean"] == ()
