from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.formats.csvfile import write_csv
from coach_rig_ros.formats.importer import ImporterError, export, merge, read_any, read_many
from coach_rig_ros.formats.resample import ResampleError, resample
from coach_rig_ros.formats.rpc3 import Rpc3Error, read_rpc3_header
from coach_rig_ros.timehistory import TimeHistory


def _sine(name: str, rate: float, n: int, f: float = 2.0, source: str = "",
          start_ns: int = 0) -> TimeHistory:
    t = start_ns * 1e-9 + np.arange(n) / rate
    return TimeHistory((name,), ("g",), rate, np.sin(2 * np.pi * f * t).reshape(-1, 1),
                       start_ns, source)


@pytest.mark.parametrize(("fmt", "ext"), [("rpc3", ".rsp"), ("rpc3", ".drv"), ("csv", ".csv"),
                                          ("mat", ".mat")])
def test_export_and_read_any(tmp_path: Path, history: TimeHistory, fmt: str, ext: str) -> None:
    path = export(history, tmp_path / f"out{ext}", fmt)
    back = read_any(path)
    assert back.names == history.names
    assert back.sample_rate == history.sample_rate
    tol = 0.5 * np.abs(history.data).max(axis=0) / 32752 + 1e-12 if fmt == "rpc3" else 0
    assert np.all(np.abs(back.data - history.data) <= tol)


def test_export_drv_is_drive(tmp_path: Path, history: TimeHistory) -> None:
    p = export(history, tmp_path / "it3.drv")
    assert read_rpc3_header(p).time_type == "DRIVE"


def test_unsupported(tmp_path: Path, history: TimeHistory) -> None:
    with pytest.raises(ImporterError, match=r"x\.txt: unsupported file type '\.txt'"):
        read_any(tmp_path / "x.txt")
    with pytest.raises(ImporterError, match=r"unsupported export format 'hdf'"):
        export(history, tmp_path / "x.h5", "hdf")
    assert list(tmp_path.iterdir()) == []


def test_export_failure_leaves_no_partial_file(tmp_path: Path, history: TimeHistory) -> None:
    data = history.data.copy()
    data[-1, 0] = np.inf
    bad = TimeHistory(history.names, history.units, 512.0, data)
    with pytest.raises(Rpc3Error, match="ACFNHX"):
        export(bad, tmp_path / "bad.rsp")
    assert list(tmp_path.iterdir()) == []


def test_merge_same_rate() -> None:
    a = _sine("A", 512.0, 1000, source="a.rsp")
    b = _sine("B", 512.0, 900, source="b.rsp")
    m = merge([a, b])
    assert m.names == ("A", "B")
    assert m.n_samples == 900
    assert m.source == "a.rsp + b.rsp"


def test_merge_aligns_start_times() -> None:
    a = _sine("A", 100.0, 500, source="a.csv")
    b = _sine("B", 100.0, 500, source="b.csv", start_ns=200_000_000)  # 20 samples later
    m = merge([a, b])
    assert m.start_time_ns == 200_000_000
    assert m.n_samples == 480
    np.testing.assert_allclose(m.channel("A"), m.channel("B"))
    c = _sine("C", 100.0, 500, source="c.csv", start_ns=205_000_000)
    with pytest.raises(ImporterError, match=r"a\.csv starts 20\.500 samples before c\.csv"):
        merge([a, c])


def test_merge_mixed_rates_without_rate_names_files() -> None:
    a = _sine("A", 512.0, 1000, source="front.rsp")
    b = _sine("B", 1000.0, 2000, source="rear.csv")
    with pytest.raises(ImporterError, match=r"mixed sample rates \(front\.rsp: 512 Hz, "
                                            r"rear\.csv: 1000 Hz\); give a common rate"):
        merge([a, b])
    m = merge([a, b], rate=512.0)
    assert m.sample_rate == 512.0
    assert m.n_samples == 1000
    t = np.arange(m.n_samples) / 512.0
    core = slice(50, -50)
    np.testing.assert_allclose(m.channel("B")[core], np.sin(2 * np.pi * 2 * t)[core], atol=1e-3)


def test_merge_duplicate_channel() -> None:
    with pytest.raises(ImporterError, match=r"channel 'A' is in both a\.rsp and b\.rsp"):
        merge([_sine("A", 10.0, 10, source="a.rsp"), _sine("A", 10.0, 10, source="b.rsp")])


def test_resample_rational_and_irrational() -> None:
    th = _sine("A", 1000.0, 3000, f=5.0)
    r = resample(th, 512.0)
    assert r.n_samples == 1536  # ceil(3000 * 64 / 125)
    t = np.arange(r.n_samples) / 512.0
    np.testing.assert_allclose(r.data[100:-100, 0], np.sin(2 * np.pi * 5 * t)[100:-100],
                               atol=1e-3)
    with pytest.raises(ResampleError, match=r"cannot resample 1000 Hz -> 314\.159 Hz"):
        resample(th, 314.159265358979)


def test_read_many(tmp_path: Path) -> None:
    export(_sine("A", 512.0, 1024), tmp_path / "a.rsp", data_type="FLOATING_POINT")
    write_csv(_sine("B", 256.0, 512), tmp_path / "b.csv")
    with pytest.raises(ImporterError, match=r"mixed sample rates \(.*a\.rsp: 512 Hz, "
                                            r".*b\.csv: 256 Hz\)"):
        read_many([tmp_path / "a.rsp", tmp_path / "b.csv"])
    m = read_many([tmp_path / "a.rsp", tmp_path / "b.csv"], rate=256.0, channels=["B", "A"])
    assert m.names == ("B", "A")
    assert m.sample_rate == 256.0
