from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pytest
from asammdf import MDF, Signal

from coach_rig_ros.formats.mdf import MdfError, read_mdf


def _write(path: Path, groups: list[list[tuple[str, str, float, np.ndarray]]],
           t0: float = 0.0) -> Path:
    mdf = MDF(version="4.10")
    mdf.header.start_time = datetime(2012, 5, 3, 10, 0, 0, tzinfo=UTC)
    for group in groups:
        sigs = []
        for name, unit, rate, x in group:
            t = t0 + np.arange(x.size) / rate
            sigs.append(Signal(x, t, name=name, unit=unit))
        mdf.append(sigs)
    mdf.save(path, overwrite=True)
    mdf.close()
    return path


def test_names_units_values(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=1000), rng.normal(size=1000) * 10
    p = _write(tmp_path / "run.mf4", [[("ACFNHX", "m/s^2", 512.0, a), ("DFAHZ", "mm", 512.0, b)]],
               t0=2.0)
    th = read_mdf(p)
    assert th.names == ("ACFNHX", "DFAHZ")
    assert th.units == ("m/s^2", "mm")
    assert th.sample_rate == 512.0
    np.testing.assert_array_equal(th.data, np.column_stack([a, b]))
    start = datetime(2012, 5, 3, 10, 0, 0, tzinfo=UTC).timestamp()
    assert th.start_time_ns == round(start * 1e9) + 2_000_000_000
    sub = read_mdf(p, ["DFAHZ"])
    assert sub.names == ("DFAHZ",)


def test_missing_channel_names_file_and_channel(tmp_path: Path) -> None:
    p = _write(tmp_path / "m.mf4", [[("A", "g", 100.0, np.zeros(50))]])
    with pytest.raises(MdfError, match=r"m\.mf4: no channel\(s\) \['FFAVZ'\]"):
        read_mdf(p, ["A", "FFAVZ"])


def test_mixed_rasters_need_rate(tmp_path: Path) -> None:
    t_fast = np.arange(2000) / 1000.0
    t_slow = np.arange(200) / 100.0
    p = _write(tmp_path / "mix.mf4", [[("F", "N", 1000.0, np.sin(2 * np.pi * 2 * t_fast))],
                                      [("S", "kN", 100.0, np.cos(2 * np.pi * 1 * t_slow))]])
    with pytest.raises(MdfError, match=r"mix\.mf4: channels have different .*'F': 1000\.0.*"
                                       r"'S': 100\.0.*give a common rate"):
        read_mdf(p)
    th = read_mdf(p, rate=200.0)
    assert th.sample_rate == 200.0
    grid = np.arange(th.n_samples) / 200.0
    assert grid[-1] <= 1.99 + 1e-12
    # 2 Hz and 1 Hz sines survive anti-aliasing and interpolation
    np.testing.assert_allclose(th.channel("F"), np.sin(2 * np.pi * 2 * grid), atol=0.02)
    np.testing.assert_allclose(th.channel("S"), np.cos(2 * np.pi * 1 * grid), atol=0.01)


def test_downsampling_removes_content_above_nyquist(tmp_path: Path) -> None:
    t = np.arange(4000) / 1000.0
    x = np.sin(2 * np.pi * 3 * t) + np.sin(2 * np.pi * 180 * t)  # 180 Hz aliases at 100 Hz
    p = _write(tmp_path / "aa.mf4", [[("X", "g", 1000.0, x)]])
    th = read_mdf(p, rate=100.0)
    grid = np.arange(th.n_samples) / 100.0
    core = slice(20, -20)
    np.testing.assert_allclose(th.channel("X")[core], np.sin(2 * np.pi * 3 * grid)[core],
                               atol=0.05)


def test_not_an_mdf(tmp_path: Path) -> None:
    p = tmp_path / "x.mf4"
    p.write_bytes(b"\0" * 100)
    with pytest.raises(MdfError, match=r"x\.mf4: not a readable MDF file"):
        read_mdf(p)
    with pytest.raises(MdfError, match=r"nope\.mf4: no such file"):
        read_mdf(tmp_path / "nope.mf4")
