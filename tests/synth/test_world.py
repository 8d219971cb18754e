"""The realistic measured world: draws within tolerance and recorded, the road realised, the
DAQ's skew and anti-alias filter, and the closed world bit-identical to no world at all."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.bags import read_bag
from coach_rig_ros.simulation import ModelSpec
from coach_rig_ros.synth.synthesize import read_truth, synthesize, truth_path
from coach_rig_ros.synth.world import (
    EXACT,
    WorldConfig,
    apply_daq,
    draw_world,
    fractional_delay,
    realise_track,
)
from coach_rig_ros.timehistory import TimeHistory
from coach_rig_ros.vehicle.road import load_tracks

SPEC = ModelSpec(element_length=1.0, cb_modes=60)


def test_a_drawn_world_is_reproducible_and_within_tolerance() -> None:
    tc = load_tracks().get("proving_ground")
    a = draw_world(WorldConfig(), 4, tc)
    assert a == draw_world(WorldConfig(), 4, tc) and a != draw_world(WorldConfig(), 5, tc)
    assert a.road_seed is not None and a.road_seed != tc.seed
    n_ob = sum(len(s.obstacles) for s in tc.sections)
    assert len(a.obstacle_shift_m) == n_ob and all(abs(x) <= 1.0 for x in a.obstacle_shift_m)
    assert all(abs(x - 1) <= 0.2 for x in a.obstacle_scale)
    assert abs(a.speed_factor - 1) <= 0.06
    fams = [e.family for e in a.effects]
    assert fams.count("scatter") == 1 and fams.count("body_scatter") == 1
    assert fams.count("sensor") == 12           # every accelerometer triad
    for e in a.effects:
        if e.family == "sensor":
            assert all(abs(float(e[k])) <= 2.0 for k in ("rx", "ry", "rz"))
            assert all(abs(float(e[k])) <= 0.02 for k in ("dx", "dy", "dz"))
    assert all(abs(t) <= 5e-4 for t in a.skew_s.values())
    assert a.truth_spec(SPEC).element_length == pytest.approx(0.7)
    assert a.truth_spec(SPEC).cb_modes == 90
    exact = draw_world(EXACT, 4, tc)
    assert exact.effects == () and exact.truth_spec(SPEC) == SPEC
    assert realise_track(tc, exact) is tc
    json.dumps(a.to_dict())


def test_the_realised_road_keeps_its_spectra_and_moves_its_obstacles() -> None:
    tc = load_tracks().get("proving_ground")
    w = draw_world(WorldConfig(), 9, tc)
    r = realise_track(tc, w)
    assert r.seed == w.road_seed and [s.iso_class for s in r.sections] == \
        [s.iso_class for s in tc.sections]
    ob0 = [o for s in tc.sections for o in s.obstacles]
    ob1 = [o for s in r.sections for o in s.obstacles]
    assert [type(o) for o in ob0] == [type(o) for o in ob1]
    assert any(abs(a.at - b.at) > 1e-3 for a, b in zip(ob0, ob1, strict=True))
    for sec in r.sections:            # every obstacle still inside its section
        for o in sec.obstacles:
            assert 0.0 <= o.at <= sec.length - (getattr(o, "length", None) or 0.0)


def test_fractional_delay_and_the_antialias_filter() -> None:
    fs, n = 512.0, 4096
    t = np.arange(n) / fs
    x = np.sin(2 * np.pi * 20.0 * t) * np.hanning(n)        # band-limited, quiet ends
    tau = 0.37 / fs
    y = fractional_delay(x[:, None], 0.37)[:, 0]
    td = t - tau                                 # the analytic signal at the delayed times
    expect = np.sin(2 * np.pi * 20.0 * td) * (0.5 - 0.5 * np.cos(2 * np.pi * td * fs / (n - 1)))
    assert np.max(np.abs(y[200:-200] - expect[200:-200])) < 1e-6
    h = TimeHistory(("ACFNHZ", "DFAVZ"), ("g", "mm"), fs,
                    np.column_stack([np.sin(2 * np.pi * 45.0 * t), np.sin(2 * np.pi * 215 * t)]))
    out = apply_daq(h, {"acceleration": 0.0, "stroke": 0.0}, 200.0, 6)
    tail = slice(n // 2, None)
    amp45 = np.sqrt(2) * np.std(out.data[tail, 0])
    amp215 = np.sqrt(2) * np.std(out.data[tail, 1])
    # digital Butterworth of order 6 by the bilinear transform, cut-off prewarped:
    # |H| = 1/sqrt(1 + (tan(pi f/fs) / tan(pi fc/fs))^12)
    def gain(f: float) -> float:
        return float(1 / np.sqrt(1 + (np.tan(np.pi * f / fs) / np.tan(np.pi * 200 / fs)) ** 12))

    assert amp45 == pytest.approx(gain(45.0), abs=2e-3) and gain(45.0) > 0.999
    assert amp215 == pytest.approx(gain(215.0), rel=0.02)


@pytest.mark.slow
def test_synthesize_in_the_realistic_world_records_every_draw(tmp_path: Path) -> None:
    real = synthesize(tmp_path / "real", duration_s=1.5, seed=3, model_spec=SPEC)
    exact = synthesize(tmp_path / "exact", duration_s=1.5, seed=3, model_spec=SPEC,
                       fidelity="exact")
    rec = json.loads(truth_path(real).read_text())["world"]
    assert rec["fidelity"] == "realistic" and rec["road_seed"] is not None
    assert set(rec["factors"]) == {"scatter", "body_scatter"}
    assert rec["truth_model"]["cb_modes"] == 90
    assert read_truth(real).speed_kmh == 40.0          # the intended speed; the driven one:
    assert json.loads(truth_path(real).read_text())["driven_speed_kmh"] != 40.0
    a, b = read_bag(real), read_bag(exact)
    assert a.names == b.names and not np.allclose(a.data, b.data)
    assert json.loads(truth_path(exact).read_text())["world"]["effects"] == []
