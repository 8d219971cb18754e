from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.io

from coach_rig_ros.formats.csvfile import CsvError, read_csv, write_csv
from coach_rig_ros.formats.matfile import MatError, read_mat, write_mat
from coach_rig_ros.timehistory import TimeHistory


@pytest.mark.parametrize("rate", [512.0, 1000.0, 204.8])
def test_csv_round_trip_exact(tmp_path: Path, history: TimeHistory, rate: float) -> None:
    th = TimeHistory(history.names, history.units, rate, history.data, 250_000_000)
    back = read_csv(write_csv(th, tmp_path / "x.csv"))
    assert back.names == th.names
    assert back.units == th.units
    assert back.sample_rate == rate
    assert back.start_time_ns == 250_000_000
    assert np.array_equal(back.data, th.data)


def test_csv_without_time_or_units(tmp_path: Path) -> None:
    p = tmp_path / "plain.csv"
    p.write_text("A;B\n1;2\n3;4.5\n")
    th = read_csv(p, rate=100.0, delimiter=";")
    assert th.units == ("", "")
    np.testing.assert_array_equal(th.data, [[1, 2], [3, 4.5]])
    with pytest.raises(CsvError, match=r"plain\.csv: no time column .* and no sample rate"):
        read_csv(p, delimiter=";")


def test_csv_channel_selection_and_time_name(tmp_path: Path) -> None:
    p = tmp_path / "t.csv"
    p.write_text("Zeit,A,B\ns,g,mm\n0,1,2\n0.01,3,4\n0.02,5,6\n")
    th = read_csv(p, channels=["B"])
    assert th.names == ("B",)
    assert th.sample_rate == 100.0
    with pytest.raises(CsvError, match=r"t\.csv: no channel\(s\) \['C'\]"):
        read_csv(p, channels=["C"])


def test_csv_not_equidistant_names_line(tmp_path: Path) -> None:
    p = tmp_path / "jit.csv"
    p.write_text("time,A\ns,g\n0,1\n0.01,1\n0.025,1\n0.03,1\n")
    with pytest.raises(CsvError, match=r"jit\.csv: time column 'time' is not equidistant: "
                                       r"line 5"):
        read_csv(p)


def test_csv_rate_conflict(tmp_path: Path) -> None:
    p = tmp_path / "r.csv"
    p.write_text("time,A\n0,1\n0.01,1\n0.02,1\n")
    with pytest.raises(CsvError, match=r"time column gives 100 Hz but rate=200 Hz"):
        read_csv(p, rate=200.0)


def test_csv_bad_cell_names_line_and_channel(tmp_path: Path) -> None:
    p = tmp_path / "bad.csv"
    p.write_text("time,A,B\ns,g,mm\n0,1,2\n0.01,x,4\n")
    with pytest.raises(CsvError, match=r"bad\.csv: line 4, channel 'A': not a number: 'x'"):
        read_csv(p)
    p.write_text("time,A,B\ns,g,mm\n0,1,2\n0.01,nan,4\n")
    with pytest.raises(CsvError, match=r"line 4, channel 'A': non-finite"):
        read_csv(p)
    p.write_text("time,A,B\ns,g,mm\n0,1,2\n0.01,4\n")
    with pytest.raises(CsvError, match=r"line 4: 2 fields, header has 3"):
        read_csv(p)


def test_csv_write_failure_leaves_nothing(tmp_path: Path) -> None:
    th = TimeHistory(("time",), ("s",), 10.0, np.zeros((3, 1)))
    with pytest.raises(CsvError, match="cannot be written"):
        write_csv(th, tmp_path / "x.csv")
    assert list(tmp_path.iterdir()) == []


def test_mat_round_trip_exact(tmp_path: Path, history: TimeHistory) -> None:
    th = TimeHistory(history.names, history.units, 512.0, history.data, 3_000_000_000)
    back = read_mat(write_mat(th, tmp_path / "x.mat"))
    assert (back.names, back.units, back.sample_rate, back.start_time_ns) == (
        th.names, th.units, th.sample_rate, th.start_time_ns)
    assert np.array_equal(back.data, th.data)


def test_mat_single_channel_round_trip(tmp_path: Path) -> None:
    th = TimeHistory(("A",), ("g",), 100.0, np.arange(5.0).reshape(5, 1))
    back = read_mat(write_mat(th, tmp_path / "one.mat"))
    assert back.names == ("A",)
    assert np.array_equal(back.data, th.data)


def test_mat_per_channel_layout(tmp_path: Path) -> None:
    t = np.arange(200) / 256.0
    p = tmp_path / "pc.mat"
    scipy.io.savemat(p, {"ACFNHX": np.sin(t), "DFAHZ": np.cos(t), "time": t + 1.0,
                         "units": {"ACFNHX": "g", "DFAHZ": "mm"}, "comment": "lab run 7"})
    th = read_mat(p)
    assert set(th.names) == {"ACFNHX", "DFAHZ"}
    assert th.sample_rate == 256.0
    assert th.start_time_ns == 1_000_000_000
    np.testing.assert_array_equal(th.channel("DFAHZ"), np.cos(t))
    assert th.units[th.index("ACFNHX")] == "g"
    scipy.io.savemat(p, {"A": np.sin(t), "fs": 50.0})
    assert read_mat(p).sample_rate == 50.0


def test_mat_errors(tmp_path: Path) -> None:
    p = tmp_path / "e.mat"
    scipy.io.savemat(p, {"A": np.zeros(10), "B": np.zeros(10)})
    with pytest.raises(MatError, match=r"e\.mat: no 'fs', no time vector"):
        read_mat(p)
    scipy.io.savemat(p, {"data": np.zeros((10, 2)), "names": np.array(["A"], dtype=object),
                         "fs": 10.0})
    with pytest.raises(MatError, match=r"e\.mat: variable 'data' has shape"):
        read_mat(p)
    scipy.io.savemat(p, {"A": np.r_[0.0, np.nan, 1.0], "fs": 10.0})
    with pytest.raises(MatError, match=r"channel\(s\) \['A'\] contain NaN"):
        read_mat(p)
    p.write_bytes(b"garbage" * 20)
    with pytest.raises(MatError, match=r"e\.mat: cannot read"):
        read_mat(p)


def test_csv_european_windows_file(tmp_path: Path) -> None:
    p = tmp_path / "lab.csv"
    p.write_bytes('Zeit;"SG 03";F\ns;µm/m;kN\n0,0;"1,5";2\n0,5;-3,25;4\n'.encode("cp1252"))
    th = read_csv(p, delimiter=";", decimal=",")
    assert th.names == ("SG 03", "F")
    assert th.units == ("µm/m", "kN")
    assert th.sample_rate == 2.0
    np.testing.assert_array_equal(th.data, [[1.5, 2.0], [-3.25, 4.0]])
