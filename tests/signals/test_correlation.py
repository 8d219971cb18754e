"""correlate(): per-channel numbers, summary, config, JSON round trip and schema."""

from __future__ import annotations

import copy
import dataclasses
import json
import math

import numpy as np
import pytest
import scipy.signal as ss

from coach_rig_ros.signals.conditioning import ConditioningError
from coach_rig_ros.signals.correlation import (
    FLAG_DREL_HIGH,
    FLAG_FLAT,
    FLAG_SHIFT,
    FLAG_TDDI,
    CorrelationConfig,
    CorrelationError,
    CorrelationResult,
    correlate,
    load_schema,
    prepare,
    validate_result_dict,
)
from coach_rig_ros.signals.rainflow import pseudo_damage
from coach_rig_ros.timehistory import TimeHistory

FS = 512.0
N = int(60 * FS)
NAMES = ("ACFNHX", "ACFNHZ", "DFAHZ", "TCX03_HB")
UNITS = ("g", "g", "mm", "um/m")


def _measured(seed: int = 0) -> TimeHistory:
    rng = np.random.default_rng(seed)
    sos = ss.butter(4, [0.5, 30.0], btype="bandpass", fs=FS, output="sos")
    x = ss.sosfilt(sos, rng.standard_normal((N + 4096, len(NAMES))), axis=0)[4096:]
    return TimeHistory(NAMES, UNITS, FS, x * np.array([0.3, 0.5, 8.0, 60.0]), source="m.bag")


def test_identical_gives_tddi_zero_drel_one() -> None:
    m = _measured()
    s = TimeHistory(m.names, m.units, FS, m.data.copy(), source="s.bag")
    r = correlate(m, s)
    np.testing.assert_array_equal(r.column("tddi"), 0.0)
    np.testing.assert_array_equal(r.column("drel"), 1.0)
    assert r.summary.mean_tddi == 0.0
    assert r.summary.mean_drel == 1.0
    assert r.summary.mean_abs_log_drel == 0.0
    assert r.summary.n_drel_in_band == r.summary.n_tddi_ok == 4
    for c in r.channels:
        assert c.flags == ()
        np.testing.assert_array_equal(c.band_ratio, 1.0)
        assert c.shift_s == pytest.approx(0.0, abs=1e-6)
        assert c.rms_meas == c.rms_sim > 0


def test_scaled_antiphase_shifted_and_flat_channels() -> None:
    m = _measured()
    d = m.data.copy()
    d[:, 0] *= 1.1               # Drel = 1.1**6, TDDI 0.1
    d[:, 1] *= -1.0              # antiphase: TDDI 2
    d[:, 2] = np.roll(d[:, 2], 5)  # late by 5 samples
    s = TimeHistory(m.names, m.units, FS, d)
    r = correlate(m, s)
    a = r.channel("ACFNHX")
    # conditioning is linear, so the factor survives it exactly
    assert a.drel == pytest.approx(1.1 ** 6, rel=1e-9)
    assert a.tddi == pytest.approx(0.1, rel=1e-9)
    np.testing.assert_allclose(a.band_ratio, 1.21, rtol=1e-9)
    assert a.drel_in_band
    assert a.flags == ()
    assert a.tddi_ok
    b = r.channel("ACFNHZ")
    assert b.tddi == pytest.approx(2.0, rel=1e-9)
    assert FLAG_TDDI in b.flags
    assert b.drel == pytest.approx(1.0, rel=1e-6)  # a sign flip keeps the ranges
    c = r.channel("DFAHZ")
    assert c.shift_s * FS == pytest.approx(5.0, abs=0.05)
    assert FLAG_SHIFT in c.flags
    assert r.summary.max_tddi_channel == "ACFNHZ"
    # 1.2 x amplitude leaves the band: flagged high
    d[:, 3] *= 1.2
    r_hi = correlate(m, TimeHistory(m.names, m.units, FS, d)).channel("TCX03_HB")
    assert FLAG_DREL_HIGH in r_hi.flags
    assert not r_hi.drel_in_band
    assert r.summary.mean_tddi == pytest.approx(np.mean(r.column("tddi")))

    # flat measured channel: undefined numbers are nan and flagged, JSON carries null
    md = m.data.copy()
    md[:, 3] = 0.0
    r2 = correlate(TimeHistory(m.names, m.units, FS, md), m)
    t = r2.channel("TCX03_HB")
    assert FLAG_FLAT in t.flags
    assert math.isinf(t.tddi)
    assert math.isinf(t.drel)
    assert r2.summary.n_channels == 4
    assert math.isfinite(r2.summary.mean_tddi)
    js = json.loads(r2.to_json())
    assert js["channels"][3]["tddi"] is None
    validate_result_dict(js)


def test_drel_equals_fused_damage_of_conditioned_signal() -> None:
    m = _measured(1)
    s = _measured(2)
    cfg = CorrelationConfig.from_dict({"conditioning": {"estimate_shift": False},
                                       "residue": "repeat", "knee_ranges": {"DFAHZ": 2.0}})
    r = correlate(m, s, cfg, channels=["DFAHZ", "ACFNHX"])
    assert r.names == ("DFAHZ", "ACFNHX")
    pair = prepare(m, s, cfg, ["DFAHZ"])
    dm = pseudo_damage(pair.measured[:, 0], cfg.sn_curve("DFAHZ"), "repeat")
    assert r.channel("DFAHZ").d_meas == dm
    assert cfg.sn_curve("DFAHZ").knee_range == 2.0
    assert cfg.sn_curve("ACFNHX").knee_range is None
    assert math.isnan(r.channel("DFAHZ").shift_s)


def test_config_from_dict_rejects_unknown_keys_and_bad_values() -> None:
    with pytest.raises(CorrelationError,
                       match=r"unknown key correlation\.slope; allowed keys: bands, beta"):
        CorrelationConfig.from_dict({"slope": 6})
    with pytest.raises(ConditioningError, match=r"unknown key correlation\.conditioning\.cut"):
        CorrelationConfig.from_dict({"conditioning": {"cut": 45}})
    with pytest.raises(CorrelationError, match="residue"):
        CorrelationConfig.from_dict({"residue": "full"})
    with pytest.raises(CorrelationError, match="drel_band"):
        CorrelationConfig(drel_band=(1.8, 0.53))
    with pytest.raises(CorrelationError, match="beta"):
        CorrelationConfig(beta=-1)
    cfg = CorrelationConfig.from_dict({"bands": [[0, 10], [10, 45]], "beta": 5})
    assert cfg.bands == ((0.0, 10.0), (10.0, 45.0))
    assert CorrelationConfig.from_dict(cfg.to_dict()) == cfg


def test_misaligned_inputs_raise_naming_the_difference() -> None:
    m = _measured()
    s = TimeHistory(m.names[:3], m.units[:3], FS, m.data[:, :3], source="s.bag")
    with pytest.raises(ConditioningError, match=r"missing in s.bag: \['TCX03_HB'\]"):
        correlate(m, s)


def test_json_round_trip_and_schema() -> None:
    m = _measured(3)
    s = _measured(4)
    r = correlate(m, s)
    d = r.to_dict()
    validate_result_dict(d)
    text = r.to_json()
    r2 = CorrelationResult.from_json(text)
    assert r2.to_dict() == d
    assert r2 == r  # all values finite here, so the dataclasses compare equal
    # every key the result writes is documented in the schema
    schema = load_schema()
    assert set(schema["properties"]) == set(d)
    assert set(schema["$defs"]["channel"]["properties"]) == set(d["channels"][0])
    assert set(schema["$defs"]["summary"]["properties"]) == set(d["summary"])
    assert set(schema["$defs"]["config"]["properties"]) == set(d["config"])
    for key, sub in schema["$defs"]["channel"]["properties"].items():
        assert sub.get("description"), key


@pytest.mark.parametrize(("mutate", "message"), [
    (lambda d: d.pop("summary"), "missing required key 'summary'"),
    (lambda d: d["channels"][0].update(tddi="x"), r"channels\[0\]\.tddi"),
    (lambda d: d["channels"][0].update(extra=1), "extra"),
    (lambda d: d["channels"][1]["band_ratio"].pop(), r"channels\[1\]\.band_ratio"),
    (lambda d: d["channels"][0]["flags"].append("bogus"), "bogus"),
    (lambda d: d.update(schema="other/1"), "schema"),
    (lambda d: d["summary"].update(n_channels=99), "n_channels"),
])
def test_validator_rejects_broken_dicts(mutate: object, message: str) -> None:
    d = correlate(_measured(5), _measured(6)).to_dict()
    bad = copy.deepcopy(d)
    mutate(bad)  # type: ignore[operator]
    with pytest.raises(CorrelationError, match=message):
        validate_result_dict(bad)


def test_band_energies_per_segment_round_trip_and_average_to_the_record() -> None:
    """``window_s``: every channel carries, per band, the band energies of each segment; they
    survive JSON, their mean is the Welch band energy over segments of that length, and a
    result without them (the default) writes empty lists."""
    m, s = _measured(7), _measured(8)
    cfg = CorrelationConfig(window_s=4.0)
    r = correlate(m, s, cfg)
    n_seg = int((N / FS - 4.0) / 2.0) + 1
    for c in r.channels:
        assert len(c.window_energy_meas) == len(c.window_energy_sim) == len(r.bands)
        assert all(len(row) == n_seg for row in c.window_energy_sim)
    same = correlate(m, s, CorrelationConfig(psd=dataclasses.replace(cfg.psd, segment_s=4.0)))
    for a, b in zip(r.channels, same.channels, strict=True):
        np.testing.assert_allclose(np.mean(a.window_energy_meas, axis=1), b.energy_meas,
                                   rtol=1e-9)
    d = r.to_dict()
    validate_result_dict(d)
    assert CorrelationResult.from_dict(d).to_dict() == d
    assert correlate(m, s).channels[0].window_energy_meas == ()
    bad = copy.deepcopy(d)
    bad["channels"][2]["window_energy_sim"].pop()
    with pytest.raises(CorrelationError, match=r"channels\[2\]\.window_energy_sim"):
        validate_result_dict(bad)
    with pytest.raises(CorrelationError, match="window_s"):
        CorrelationConfig(window_s=0.0)
