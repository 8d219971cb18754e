from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from asammdf import MDF, Signal

from coach_rig_ros.formats.csvfile import write_csv
from coach_rig_ros.formats.importer import (
    ImporterError,
    export,
    import_mapped,
    merge,
    read_any,
    read_files,
    read_many,
)
from coach_rig_ros.formats.mapping import ChannelMapping
from coach_rig_ros.formats.mdf import MdfError
from coach_rig_ros.formats.resample import ResampleError, resample
from coach_rig_ros.formats.rpc3 import Rpc3Error, read_rpc3_header, write_rpc3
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


# ---- mapped import (coach-rig import) ------------------------------------------------------

CATALOG = {"ACFNHX": "g", "DFAVZ": "mm", "FFAVZ": "N"}


def _mdf(path: Path) -> Path:
    """1 kHz lab file: two good channels and the kinds of channel that used to stop an import."""
    t = np.arange(2000) / 1000.0
    inf = np.sin(t)
    inf[100] = np.inf
    mdf = MDF(version="4.10")
    mdf.append([Signal(np.sin(t), t, name="acc_fl", unit="m/s^2"),
                Signal(np.cos(t), t, name="DFAVZ", unit="mm"),
                Signal(inf, t, name="Hyperbolic", unit="km/h"),
                Signal(np.array([b"ok"] * t.size), t, name="Status", encoding="latin-1")])
    mdf.append([Signal(np.array([], dtype=float), np.array([], dtype=float), name="Empty")])
    mdf.save(path, overwrite=True)
    mdf.close()
    return path


def test_mapped_import_reads_only_what_maps(tmp_path: Path) -> None:
    p = _mdf(tmp_path / "lab.mf4")
    mapping = ChannelMapping.from_dict({"channels": {"acc_fl": "ACFNHX"}})
    res = import_mapped([p], mapping, CATALOG)
    assert res.history.names == ("ACFNHX", "DFAVZ")  # DFAVZ by passthrough
    t = np.arange(2000) / 1000.0
    np.testing.assert_allclose(res.history.channel("ACFNHX"), np.sin(t) / 9.80665, rtol=1e-12)
    assert res.unmapped == ("Hyperbolic", "Status", "Empty")
    # the same file in all-channels mode: unusable channels skipped, each with its reason
    whole = read_files([p])
    assert whole.history.names == ("acc_fl", "DFAVZ")
    assert [str(s) for s in whole.skipped] == [
        "Hyperbolic: 1 of 2000 samples are NaN/inf (first at t = 0.1 s)",
        "Status: text, not numbers (dtype S2; e.g. a value-to-text conversion)",
        "Empty: 0 samples"]


def test_mapped_unusable_channel_is_an_error(tmp_path: Path) -> None:
    p = _mdf(tmp_path / "lab.mf4")
    mapping = ChannelMapping.from_dict({"channels": {"Hyperbolic": {"to": "FFAVZ",
                                                                    "unit": "N"}}})
    with pytest.raises(MdfError, match=r"lab\.mf4: channel 'Hyperbolic': 1 of 2000 samples are "
                                       r"NaN/inf \(first at t = 0\.1 s\)"):
        import_mapped([p], mapping, CATALOG)


def test_nothing_maps_is_refused_naming_the_channels(tmp_path: Path) -> None:
    p = _mdf(tmp_path / "lab.mf4")
    mapping = ChannelMapping.from_dict({"passthrough": False, "channels": {"acc_rr": "ACFNHX"}})
    with pytest.raises(ImporterError, match=r"nothing to import: no channel of .*lab\.mf4 is "
                                            r"mapped \(unmapped source channels: acc_fl, DFAVZ, "
                                            r"Hyperbolic, Status, Empty\)"):
        import_mapped([p], mapping, CATALOG)
    rsp = write_rpc3(_sine("temp", 512.0, 600), tmp_path / "t.rsp")
    with pytest.raises(ImporterError, match=r"nothing to import: no channel of .*t\.rsp maps to "
                                            r"a catalog channel \(unmapped source channels: "
                                            r"temp\)"):
        import_mapped([rsp], None, CATALOG)


def test_required_channel_missing_names_all_unmapped(tmp_path: Path) -> None:
    p = _mdf(tmp_path / "lab.mf4")
    with pytest.raises(ImporterError, match=r"required catalog channels missing after mapping: "
                                            r"\['FFAVZ'\] \(unmapped source channels: acc_fl, "
                                            r"Hyperbolic, Status, Empty\)"):
        import_mapped([p], None, CATALOG, required=["DFAVZ", "FFAVZ"])


def test_long_channel_lists_are_cut(tmp_path: Path) -> None:
    names = tuple(f"c{i}" for i in range(45))
    th = TimeHistory(names, ("g",) * 45, 100.0, np.zeros((200, 45)))
    rsp = write_rpc3(th, tmp_path / "wide.rsp")
    with pytest.raises(ImporterError, match=r"c38, c39 \.\.\. and 5 more\)$"):
        import_mapped([rsp], None, CATALOG)
