"""Discrepancy picture from a real correlation of synthetic histories."""

from __future__ import annotations

import dataclasses
import json
import math
import re

import numpy as np
import pytest

from coach_rig_ros.channels import load_catalog
from coach_rig_ros.diagnosis.discrepancy import (
    RECORD,
    DiscrepancyConfig,
    DiscrepancyError,
    channel_groups,
    discrepancy_picture,
)
from coach_rig_ros.diagnosis.doe import Factor
from coach_rig_ros.diagnosis.explain import explain
from coach_rig_ros.diagnosis.residuals import BandResidualEvaluator, band_residuals
from coach_rig_ros.diagnosis.sensitivity import EvaluatedHypothesis
from coach_rig_ros.signals.correlation import CorrelationConfig, CorrelationResult, correlate
from coach_rig_ros.timehistory import TimeHistory

FS = 512.0
N = 32 * 512


def _band_split(x: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """(part inside [lo, hi] Hz, rest) of each column, by FFT masking."""
    X = np.fft.rfft(x, axis=0)
    f = np.fft.rfftfreq(x.shape[0], 1.0 / FS)
    m = ((f >= lo) & (f < hi))[:, None]
    inside = np.fft.irfft(np.where(m, X, 0.0), n=x.shape[0], axis=0)
    return inside, x - inside


@pytest.fixture(scope="module")
def result() -> CorrelationResult:
    """Measured: coloured noise on all recorded channels. Simulated: the same, but vertical
    accelerations carry 2x the energy in 8-12 Hz and strains 0.6x in 0-3 Hz."""
    cat = load_catalog()
    names = cat.recorded_names()
    rng = np.random.default_rng(0)
    x = rng.standard_normal((N, len(names))) * np.array(
        [{"g": 0.05, "mm": 3.0, "N": 2e3, "um/m": 40.0}[cat[n].unit] for n in names])
    sim = x.copy()
    zacc = [i for i, n in enumerate(names)
            if cat[n].quantity == "acceleration" and cat[n].direction == "z"]
    strains = [i for i, n in enumerate(names) if cat[n].quantity == "strain"]
    inside, rest = _band_split(x[:, zacc], 8.0, 12.0)
    sim[:, zacc] = rest + math.sqrt(2.0) * inside
    inside, rest = _band_split(x[:, strains], 0.0, 3.0)
    sim[:, strains] = rest + math.sqrt(0.6) * inside
    units = cat.units_of(names)
    return correlate(TimeHistory(names, units, FS, x, source="measured"),
                     TimeHistory(names, units, FS, sim, source="simulated"))


def test_groups_from_catalog() -> None:
    cat = load_catalog()
    g = {x.name: x for x in channel_groups(cat.recorded_names(), cat)}
    assert len(g["acc Z"].channels) == 10          # 12 vertical, ACBNHZ and ACBOHZ unrecorded
    assert g["acc Z upper F"].channels == ("ACFOHZ", "ACFOVZ")
    assert g["acc B"].facet == "acc_section"
    assert len(g["damper strokes"].channels) == 6
    assert len(g["forces Z"].channels) == 4 and len(g["strains"].channels) == 4
    with pytest.raises(DiscrepancyError, match=r"\['NOPE'\] are not in the catalog"):
        channel_groups(["ACFNHZ", "NOPE"], cat)


def test_picture_names_vertical_accelerations_8_12_hz(result: CorrelationResult) -> None:
    pic = discrepancy_picture(result, config=RECORD)
    top = pic.dominant
    assert top is not None
    assert (top.group, top.band, top.verdict) == ("acc Z", "8-12 Hz", "over")
    assert top.ratio == pytest.approx(2.0, rel=0.1)
    assert top.n == 10 and top.sign_fraction == 1.0
    # the sub-groups of acc Z are explained by it, not repeated
    assert not any(f.group.startswith("acc Z ") and f.band == "8-12 Hz" for f in pic.findings)
    second = pic.findings[1]
    assert (second.group, second.band, second.verdict, second.band_kind) == (
        "strains", "0-3 Hz", "under", "rigid")
    assert len(pic.findings) == 2
    # mixed groups stay below the threshold: all accelerations, 8-12 Hz
    assert pic.cell("accelerations", "8-12 Hz").verdict == "ok"
    assert pic.cell("acc X", "8-12 Hz").ratio == pytest.approx(1.0, abs=0.05)
    # targets (recorded accelerations) vs non-targets
    b = pic.bands.index("8-12 Hz")
    assert pic.targets.mean_log_ratio[b] == pytest.approx(10 / 32 * math.log(2), rel=0.15)
    assert abs(pic.non_targets.mean_log_ratio[b]) < 0.05
    assert len(pic.targets.channels) == 32 and len(pic.non_targets.channels) == 22
    assert all(w.group in ("acceleration Z lower", "acceleration Z upper") or
               w.group == "strains" for w in pic.worst)
    assert pic.worst[0].band == "8-12 Hz" and pic.worst[0].target
    assert set(pic.kind_mean_abs) == {"rigid", "structural"}
    text = pic.summary_text()
    assert re.search(r"acc Z, 8-12 Hz \(structural\): over (1\.9\d|2\.0\d)x \(n=10", text), text
    assert "strains, 0-3 Hz (rigid): under" in text
    d = json.loads(json.dumps(pic.to_dict(), allow_nan=False))
    assert d["findings"][0]["group"] == "acc Z"


def test_threshold_config(result: CorrelationResult) -> None:
    pic = discrepancy_picture(result, config=dataclasses.replace(RECORD, ratio_threshold=2.5))
    assert pic.findings == ()
    assert "no channel group is over or under" in pic.summary_text()
    with pytest.raises(DiscrepancyError, match="ratio_threshold must be > 1"):
        DiscrepancyConfig(ratio_threshold=0.9)


def test_band_residuals(result: CorrelationResult) -> None:
    res = band_residuals(result, config=RECORD)
    assert res.n == len(result.channels) * 5
    T = result.n_samples / result.sample_rate
    i = res.labels.index(("ACFOHZ", "8-12 Hz"))
    assert res.weights[i] == pytest.approx(0.5 * 4.0 * T)
    assert res.log_ratio[i] == pytest.approx(math.log(2.0), rel=0.1)
    assert res.values[i] == pytest.approx(math.sqrt(res.weights[i]) * res.log_ratio[i])
    j = res.labels.index(("ACFOHX", "8-12 Hz"))
    assert abs(res.log_ratio[j]) < 0.05
    q = band_residuals(result, config=dataclasses.replace(RECORD, weighting="quantity"),
                       channels=["ACFOHZ", "ACFOVZ", "TCX09_BAK"],
                       channel_weights={"TCX09_BAK": 2.0})
    assert q.n == 15
    assert q.weights.tolist() == [0.5] * 10 + [2.0] * 5
    # the mask of a reference result fixes the cells
    assert band_residuals(result, config=RECORD, reference=result).labels == res.labels
    with pytest.raises(DiscrepancyError, match="weights for channels \\['X'\\]"):
        band_residuals(result, config=RECORD, channel_weights={"X": 1.0})


def test_evaluator_fits_band_gain_end_to_end() -> None:
    """Correlation -> residual vector -> hypothesis -> fit -> selection, on real correlations:
    the simulation has 2x energy in 8-12 Hz on vertical accelerations; a 'Z band gain'
    extension (amplitude factor g on that band) is fitted to g = 1/sqrt(2) and named, an
    'X band gain' extension is not."""
    cat = load_catalog()
    names = tuple(n for n in cat.recorded_names()
                  if cat[n].quantity == "acceleration" and cat[n].direction in "xz")
    rng = np.random.default_rng(1)
    n = 16 * 512
    x = 0.05 * rng.standard_normal((n, len(names)))
    z = [i for i, c in enumerate(names) if cat[c].direction == "z"]
    xs = [i for i, c in enumerate(names) if cat[c].direction == "x"]
    units = cat.units_of(names)
    meas = TimeHistory(names, units, FS, x, source="measured")
    inside_z, _ = _band_split(x[:, z], 8.0, 12.0)
    inside_x, _ = _band_split(x[:, xs], 8.0, 12.0)
    base = x.copy()
    base[:, z] += (math.sqrt(2.0) - 1.0) * inside_z           # the nominal model's error

    def simulate(zg: float, xg: float) -> CorrelationResult:
        s = base.copy()
        s[:, z] += (zg - 1.0) * math.sqrt(2.0) * inside_z
        s[:, xs] += (xg - 1.0) * inside_x
        return correlate(meas, TimeHistory(names, units, FS, s, source="sim"))

    nominal = simulate(1.0, 1.0)
    ev_z = BandResidualEvaluator(lambda p: simulate(p["g"], 1.0), nominal, config=RECORD)
    ev_x = BandResidualEvaluator(lambda p: simulate(1.0, p["g"]), nominal, config=RECORD)
    gain = (Factor("g", 0.25, 4.0, "log"),)
    hyps = [EvaluatedHypothesis("z_band_gain", gain, ev_z, nominal=(1.0,)),
            EvaluatedHypothesis("x_band_gain", gain, ev_x, nominal=(1.0,))]
    ex = explain(ev_z.nominal().values, hyps)
    assert ex.cause == "z_band_gain", ex.selection.reason
    assert ex.fit_of("z_band_gain").theta[0] == pytest.approx(1 / math.sqrt(2.0), rel=0.02)
    assert ex.fit_of("z_band_gain").rss < 1e-3 * ex.nominal.rss
    other = correlate(TimeHistory(names, units, FS, 2 * x), meas.select(names))
    with pytest.raises(DiscrepancyError, match="other measured data"):
        ev_z.residual_vector(other)


def test_identical_groups_reported_once(result: CorrelationResult) -> None:
    """Only vertical accelerations selected: 'accelerations' and 'acc Z' hold the same channels;
    the finding is reported once, under the broader facet."""
    cat = load_catalog()
    z = [n for n in result.names if cat[n].quantity == "acceleration" and cat[n].direction == "z"]
    sub = CorrelationResult(tuple(result.channel(n) for n in z), result.summary, result.bands,
                            result.sample_rate, result.n_samples, result.config)
    pic = discrepancy_picture(sub, config=RECORD)
    assert [(f.group, f.band) for f in pic.findings] == [("accelerations", "8-12 Hz")]
    assert [g.facet for g in pic.groups][:2] == ["accelerations", "acc_direction"]


def test_transducer_noise_floor_masks_and_unbiases_weak_cells() -> None:
    """Measured = response + white noise at the configured floors. A channel buried in the
    noise (a lateral spindle force without lateral actuator) is masked in every band; a weak
    one (band SNR ~ 16) reads ~0 once the simulated side carries the noise energy, where the
    plain ratio would read "under" by the noise's share."""
    from coach_rig_ros.diagnosis.discrepancy import noise_energy

    cat = load_catalog()
    names = cat.recorded_names()
    cfg = RECORD
    rng = np.random.default_rng(7)
    level = {"g": 0.05, "mm": 3.0, "N": 2e3, "um/m": 40.0}
    x = rng.standard_normal((N, len(names))) * np.array([level[cat[n].unit] for n in names])
    buried, weak = names.index("FDAVY"), names.index("FFAVY")
    x[:, buried] *= 2.0 / 2e3                       # 2 N rms against a 20 N floor
    x[:, weak] *= math.sqrt(16.0) * 20.0 / 2e3      # band SNR 16 (white against white)
    floor = np.array([cfg.noise_floor.get(cat[n].quantity, 0.0) for n in names])
    meas = x + rng.standard_normal(x.shape) * floor[None, :]
    units = cat.units_of(names)
    res = correlate(TimeHistory(names, units, FS, meas, source="measured"),
                    TimeHistory(names, units, FS, x, source="simulated"))
    en = noise_energy(res, cfg, cat)
    width = np.array([hi - lo for lo, hi in res.bands]) / (FS / 2)
    assert en[weak] == pytest.approx(20.0**2 * width)
    pic = discrepancy_picture(res, cat, cfg)
    assert np.all(np.isnan(pic.log_ratio[buried]))
    rho_weak = pic.log_ratio[weak]
    assert np.all(np.isfinite(rho_weak)) and abs(rho_weak.mean()) < 0.025, rho_weak
    em = np.array(res.channel("FFAVY").energy_meas)
    es = np.array(res.channel("FFAVY").energy_sim)
    plain = np.log(es / em)                         # what the uncorrected ratio would say
    assert plain.mean() == pytest.approx(math.log(16 / 17), abs=0.02) and plain.mean() < -0.04
    with pytest.raises(DiscrepancyError, match="noise_floor"):
        DiscrepancyConfig(noise_floor={"force": -1.0})


def test_window_median_follows_a_change_everywhere_not_a_burst() -> None:
    """``band_ratio: window_median``: a 3 s burst of 20-45 Hz energy in the measurement (a
    wheel lifting off, say) moves the whole record's 20-45 Hz ratio by far more than a
    factor of two and the window median by little; a change over the whole record (the
    simulated 8-12 Hz energy doubled) shows in both. Without segment energies in the
    result, the window median says what is missing."""
    cat = load_catalog()
    names = cat.recorded_names()
    scale = np.array([{"g": 0.05, "mm": 3.0, "N": 2e3, "um/m": 40.0}[cat[n].unit]
                      for n in names])
    rng = np.random.default_rng(4)
    x = rng.standard_normal((N, len(names))) * scale
    inside, rest = _band_split(x, 8.0, 12.0)
    sim = rest + math.sqrt(2.0) * inside
    burst, _ = _band_split(rng.standard_normal((N, len(names))) * scale, 20.0, 45.0)
    t = np.arange(N) / FS
    meas = x + np.where(((t >= 15.0) & (t < 18.0))[:, None], 6.0 * burst, 0.0)
    units = cat.units_of(names)
    m = TimeHistory(names, units, FS, meas, source="measured")
    s = TimeHistory(names, units, FS, sim, source="simulated")
    cfg = DiscrepancyConfig(band_ratio="window_median", window_s=4.0)
    windowed = correlate(m, s, CorrelationConfig(window_s=4.0))
    whole = band_residuals(windowed, cat, RECORD)
    robust = band_residuals(windowed, cat, cfg)
    assert whole.labels == robust.labels
    def cells(rv: object, band: str) -> np.ndarray:
        return np.array([r for r, (_, b) in zip(rv.log_ratio, rv.labels, strict=True)  # type: ignore[attr-defined]
                         if b == band])
    assert np.median(cells(whole, "20-45 Hz")) < -math.log(2.0)     # the burst dominates
    assert abs(np.median(cells(robust, "20-45 Hz"))) < 0.15
    for rv in (whole, robust):
        assert np.median(cells(rv, "8-12 Hz")) == pytest.approx(math.log(2.0), abs=0.15)
    # the median's variance is pi/2 that of the mean's: the band_dof weights follow
    np.testing.assert_allclose(robust.weights, whole.weights * 2.0 / math.pi)
    with pytest.raises(DiscrepancyError, match="window_median needs the correlation's band "
                                               "energies per segment of 4 s"):
        band_residuals(correlate(m, s), cat, cfg)
    with pytest.raises(ValueError, match="band_ratio"):
        DiscrepancyConfig(band_ratio="mean")  # type: ignore[arg-type]
