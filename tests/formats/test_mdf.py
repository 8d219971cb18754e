from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pytest
from asammdf import MDF, Signal, Source

from coach_rig_ros.formats.mdf import MdfError, read_mdf, read_mdf_report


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


# ---- what labs' files contain: aliases, unusable channels, raw bus logs ------------------

T100 = np.arange(100) / 100.0
CAN_FRAME = np.dtype([("CAN_DataFrame.BusChannel", "u1"), ("CAN_DataFrame.ID", "<u4"),
                      ("CAN_DataFrame.DLC", "u1"), ("CAN_DataFrame.DataBytes", "u1", (8,))])


def _can_frames(mdf: MDF, n: int = 20) -> None:
    """A CAN bus-event group laid out as CAN loggers write it (ASAM MDF4 bus logging)."""
    src = Source(name="CAN1", path="CAN1", comment="", source_type=Source.SOURCE_BUS,
                 bus_type=Source.BUS_TYPE_CAN)
    frames = np.zeros(n, dtype=CAN_FRAME)
    frames["CAN_DataFrame.ID"] = 0x18FEF100
    frames["CAN_DataFrame.DLC"] = 8
    frames["CAN_DataFrame.DataBytes"] = np.arange(8, dtype=np.uint8)
    mdf.append([Signal(frames, np.arange(n) / 10.0, name="CAN_DataFrame", source=src)],
               acq_name="CAN_DataFrame", acq_source=src)


def _lab_file(path: Path, *, bus: bool = False) -> Path:
    """Good channel with a display-name alias, a NaN channel, a text channel, an empty group."""
    mdf = MDF(version="4.10")
    with_nan = np.sin(T100)
    with_nan[[7, 8]] = np.nan
    mdf.append([Signal(np.sin(T100), T100, name="GOOD", unit="g",
                       display_names={"DI.GOOD": "display"}),
                Signal(with_nan, T100, name="HAS_NAN", unit="g"),
                Signal(np.array([b"on", b"off"] * 50), T100, name="STATE", encoding="latin-1"),
                Signal(2.0 * np.cos(T100), T100, name="OTHER", unit="mm")])
    mdf.append([Signal(np.array([], dtype=float), np.array([], dtype=float), name="EMPTY",
                       unit="mm")])
    if bus:
        _can_frames(mdf)
    mdf.save(path, overwrite=True)
    mdf.close()
    return path


def test_all_channels_mode_skips_and_reports_unusable(tmp_path: Path) -> None:
    p = _lab_file(tmp_path / "lab.mf4", bus=True)
    res = read_mdf_report(p)
    assert res.history is not None
    assert res.history.names == ("GOOD", "OTHER")  # no DI.GOOD alias, unusable ones left out
    np.testing.assert_array_equal(res.history.data, np.column_stack([np.sin(T100),
                                                                     2.0 * np.cos(T100)]))
    reasons = {s.channel: s.reason for s in res.skipped}
    assert set(reasons) == {"HAS_NAN", "STATE", "EMPTY", "CAN_DataFrame"}
    assert reasons["HAS_NAN"] == "2 of 100 samples are NaN/inf (first at t = 0.07 s)"
    assert reasons["STATE"].startswith("text, not numbers (dtype S3")
    assert reasons["EMPTY"] == "0 samples"
    assert reasons["CAN_DataFrame"] == "raw CAN bus frames, undecoded (needs a DBC file)"
    assert all(s.source == str(p) for s in res.skipped)
    assert read_mdf(p).names == ("GOOD", "OTHER")


@pytest.mark.parametrize(("channel", "match"), [
    ("HAS_NAN", r"lab\.mf4: channel 'HAS_NAN': 2 of 100 samples are NaN/inf \(first at "
                r"t = 0\.07 s\)"),
    ("STATE", r"lab\.mf4: channel 'STATE': text, not numbers \(dtype S3"),
    ("EMPTY", r"lab\.mf4: channel 'EMPTY': 0 samples"),
    ("CAN_DataFrame.ID", r"lab\.mf4: channel\(s\) \['CAN_DataFrame\.ID'\] are fields of raw "
                         r"bus frames \(undecoded bus log\)"),
    ("time", r"lab\.mf4: no channel\(s\) \['time'\] in the MDF file"),  # a master channel
])
def test_named_unusable_channel_is_an_error(tmp_path: Path, channel: str, match: str) -> None:
    p = _lab_file(tmp_path / "lab.mf4", bus=True)
    with pytest.raises(MdfError, match=match):
        read_mdf(p, ["GOOD", channel])


def test_display_name_alias_read_under_the_name_asked_for(tmp_path: Path) -> None:
    p = _lab_file(tmp_path / "lab.mf4")
    th = read_mdf(p, ["DI.GOOD"])
    assert th.names == ("DI.GOOD",)
    np.testing.assert_array_equal(th.data[:, 0], np.sin(T100))


def test_select_reads_only_the_accepted_channels(tmp_path: Path) -> None:
    p = _lab_file(tmp_path / "lab.mf4")
    res = read_mdf_report(p, select=lambda n: n == "OTHER")
    assert res.history is not None and res.history.names == ("OTHER",)
    assert res.unselected == ("GOOD", "HAS_NAN", "STATE", "EMPTY")
    assert res.skipped == ()  # unselected channels are not read, so not judged
    none = read_mdf_report(p, select=lambda n: False)
    assert none.history is None
    assert none.unselected == ("GOOD", "HAS_NAN", "STATE", "OTHER", "EMPTY")
    with pytest.raises(MdfError, match=r"lab\.mf4: channel 'HAS_NAN': 2 of 100 samples"):
        read_mdf_report(p, select=lambda n: n in ("GOOD", "HAS_NAN"))


def test_undecoded_bus_log_is_named_as_such(tmp_path: Path) -> None:
    mdf = MDF(version="4.10")
    _can_frames(mdf, 40)
    mdf.save(tmp_path / "00000001.mf4", overwrite=True)
    mdf.close()
    p = (tmp_path / "00000001.mf4").rename(tmp_path / "00000001.MF4")  # as loggers name them
    with pytest.raises(MdfError, match=r"00000001\.MF4: undecoded CAN bus log: it holds raw bus "
                                       r"frames \(channel groups CAN_DataFrame \(40 frames\)\), "
                                       r"no physical signals; decode it with the bus's DBC"):
        read_mdf(p)
    with pytest.raises(MdfError, match=r"00000001\.MF4: undecoded CAN bus log"):
        read_mdf(p, ["CAN_DataFrame.ID"])


def test_no_usable_channel_lists_the_reasons(tmp_path: Path) -> None:
    mdf = MDF(version="4.10")
    mdf.append([Signal(np.full(100, np.inf), T100, name="INF", unit="g")])
    mdf.save(tmp_path / "bad.mf4", overwrite=True)
    mdf.close()
    with pytest.raises(MdfError, match=r"bad\.mf4: no usable numeric channel \(skipped: INF: "
                                       r"100 of 100 samples are NaN/inf"):
        read_mdf(tmp_path / "bad.mf4")


def test_same_rate_different_groups_says_so(tmp_path: Path) -> None:
    mdf = MDF(version="4.10")
    mdf.append([Signal(np.sin(T100), T100, name="A", unit="g")])
    mdf.append([Signal(np.cos(T100), T100 + 0.004, name="B", unit="g")])
    mdf.save(tmp_path / "two.mf4", overwrite=True)
    mdf.close()
    with pytest.raises(MdfError, match=r"two\.mf4: channels are sampled at 100 Hz but at "
                                       r"different time stamps .*first samples at \{'A': 0\.0, "
                                       r"'B': 0\.004\} s\); give a common rate"):
        read_mdf(tmp_path / "two.mf4")
    th = read_mdf(tmp_path / "two.mf4", rate=100.0)
    assert th.n_samples == 99  # overlap 0.004 ... 0.99 s
