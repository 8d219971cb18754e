from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.rig.limits import (
    ActuatorLimits,
    LimitEnforcer,
    RigLimitError,
    enforce_limits,
)

FS = 100.0
LIM = ActuatorLimits(stroke=(-0.05, 0.05), max_velocity=0.5, max_acceleration=20.0)
NAMES = ("FL_Z", "FR_Z")


def _sine(amp: float, f: float, n: int = 400) -> np.ndarray:
    t = np.arange(n) / FS
    return amp * np.sin(2 * np.pi * f * t)


def test_clean_command_passes_unchanged() -> None:
    x = np.column_stack([_sine(0.02, 1.0), _sine(0.01, 2.0)])
    res = enforce_limits(x, NAMES, [LIM, LIM], FS)
    assert res.report.ok
    np.testing.assert_array_equal(res.signal, x)
    assert res.report.summary() == "no actuator limit violations"


def test_stroke_violation_clipped_and_reported_with_channel_and_time() -> None:
    clean = _sine(0.02, 1.0)
    over = clean.copy()
    over[100:120] = 0.08  # 20 samples above the stroke from t = 1.00 s to 1.19 s
    x = np.column_stack([clean, over])
    res = enforce_limits(x, NAMES, [LIM, LIM], FS)
    stroke = [v for v in res.report.violations if v.kind == "stroke"]
    assert len(stroke) == 1
    v = stroke[0]
    assert v.channel == "FR_Z"
    assert (v.t_start, v.t_end, v.n_samples) == (pytest.approx(1.0), pytest.approx(1.19), 20)
    assert v.peak == pytest.approx(0.08)
    assert v.limit == pytest.approx(0.05)
    assert "FR_Z: stroke" in res.report.summary()
    # the jump into and out of the plateau is also a velocity/acceleration violation
    assert {w.kind for w in res.report.violations} == {"stroke", "velocity", "acceleration"}
    out = res.signal
    np.testing.assert_array_equal(out[:, 0], clean)  # the clean channel is untouched
    assert out[:, 1].max() <= 0.05 + 1e-15
    vel = np.diff(np.concatenate([[0.0], out[:, 1]])) * FS
    assert np.abs(vel).max() <= 0.5 + 1e-9
    assert res.report.max_correction[1] > 0
    assert res.report.max_correction[0] == 0


def test_velocity_and_acceleration_limited_then_catches_up() -> None:
    x = np.zeros((300, 1))
    x[50:] = 0.03  # a step: infinite velocity demand
    res = enforce_limits(x, ("RR_X",), [LIM], FS)
    kinds = [v.kind for v in res.report.violations]
    assert kinds.count("velocity") == 1
    v = next(v for v in res.report.violations if v.kind == "velocity")
    assert v.t_start == pytest.approx(0.5)
    y = res.signal[:, 0]
    vel = np.diff(np.concatenate([[0.0], y])) * FS
    acc = np.diff(np.concatenate([[0.0], vel])) * FS
    assert np.abs(vel).max() <= 0.5 + 1e-9
    assert np.abs(acc).max() <= 20.0 + 1e-6
    assert y.max() <= 0.03 + 20.0 / FS**2  # braking: overshoot below one a_max dt^2 quantum
    assert y[-1] == pytest.approx(0.03, abs=1e-9)  # caught up


def test_block_wise_equals_whole_and_reports_merge() -> None:
    rng = np.random.default_rng(3)
    x = np.column_stack([_sine(0.06, 0.5, 1000), np.cumsum(rng.standard_normal(1000)) * 2e-3])
    whole = enforce_limits(x, NAMES, [LIM, LIM], FS)
    enf = LimitEnforcer(NAMES, [LIM, LIM], FS)
    parts, report = [], None
    for s in range(0, 1000, 137):
        r = enf.process(x[s:s + 137])
        parts.append(r.signal)
        report = r.report if report is None else report.merge(r.report)
    np.testing.assert_array_equal(np.vstack(parts), whole.signal)
    assert report is not None
    assert report.violations == whole.report.violations


def test_strict_mode_raises_naming_channel_and_time() -> None:
    x = np.column_stack([_sine(0.02, 1.0), _sine(0.07, 0.5)])
    with pytest.raises(RigLimitError, match=r"FR_Z: stroke .* at t = 0\.\d+"):
        enforce_limits(x, NAMES, [LIM, LIM], FS, strict=True)


def test_bad_input() -> None:
    with pytest.raises(RigLimitError, match="min < 0 < max"):
        ActuatorLimits(stroke=(0.1, 0.2))
    with pytest.raises(RigLimitError, match="samples x 2"):
        enforce_limits(np.zeros((5, 3)), NAMES, [LIM, LIM], FS)
    bad = np.zeros((5, 2))
    bad[2, 1] = np.nan
    with pytest.raises(RigLimitError, match="non-finite command samples in FR_Z"):
        enforce_limits(bad, NAMES, [LIM, LIM], FS)
