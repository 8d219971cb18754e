"""``coach-rig iterate`` offline and over the graph, from a bag and from an RPC III file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from coach_rig_ros.bags import read_bag, write_bag
from coach_rig_ros.cli import main
from coach_rig_ros.formats.rpc3 import read_rpc3, write_rpc3
from coach_rig_ros.rig.layout import load_layout
from coach_rig_ros.timehistory import TimeHistory

FAST = json.dumps({"welch": {"nperseg": 1024}, "noise": {"duration": 40.0, "rms": [0.003]},
                   "frf_update": False})


def _targets(seconds: float = 16.0) -> TimeHistory:
    layout = load_layout("10ch")
    rng = np.random.default_rng(2)
    sos = signal.butter(4, [0.5, 20.0], btype="bandpass", fs=512.0, output="sos")
    x = signal.sosfiltfilt(sos, rng.standard_normal((int(seconds * 512), 10)), axis=0)
    return TimeHistory(layout.names, ("m",) * 10, 512.0, x * 0.004 / x.std(axis=0))


def _iterate(bag: Path, out: Path, *extra: str) -> int:
    return main(["iterate", "--plant", "rig", "--measured", str(bag), "--out", str(out),
                 "--max-iterations", "2",
                 "--target-tddi", "1e-4", "--config-overrides", FAST, *extra])


def test_offline_iterate_writes_every_output(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "m", {"/measured/sensors": _targets()})
    assert _iterate(bag, tmp_path / "job") == 0
    job = tmp_path / "job"
    for f in ("drive", "response", "iteration.json", "convergence.png", "drive.drv",
              "report/report.html", "report/report.json", "checkpoint/checkpoint.json"):
        assert (job / f).exists(), f
    hist = json.loads((job / "iteration.json").read_text())
    means = [r["mean_tddi"] for r in hist["history"]["records"]]
    assert len(means) == 3 and means[-1] < means[0]
    drv = read_rpc3(job / "drive.drv")
    drive = read_bag(job / "drive")
    assert drv.names == drive.names
    step = np.abs(drive.data).max(axis=0) / 32752  # int16 quantisation of the .drv
    assert (np.abs(drv.data - drive.data) <= step + 1e-15).all()
    # a second call resumes from the checkpoint: nothing to redo, same drive
    assert _iterate(bag, tmp_path / "job") == 0
    np.testing.assert_array_equal(read_bag(job / "drive").data, drive.data)


@pytest.mark.ros
def test_graph_iterate_equals_offline_and_rpc3_import_runs_the_same(tmp_path: Path) -> None:
    th = _targets()
    bag = write_bag(tmp_path / "m", {"/measured/sensors": th})
    assert _iterate(bag, tmp_path / "offline", "--offline") == 0
    assert _iterate(bag, tmp_path / "graph", "--graph") == 0
    off = read_bag(tmp_path / "offline" / "drive").data
    np.testing.assert_allclose(read_bag(tmp_path / "graph" / "drive").data, off, rtol=1e-9,
                               atol=1e-9 * np.abs(off).max())
    # the same targets as a lab's RPC III response file, imported, iterate identically
    rsp = write_rpc3(th, tmp_path / "targets.rsp", data_type="FLOATING_POINT")
    imported = tmp_path / "imported"
    assert main(["import", str(rsp), "--out", str(imported)]) == 0
    assert _iterate(imported, tmp_path / "from_rpc") == 0
    np.testing.assert_allclose(read_bag(tmp_path / "from_rpc" / "drive").data, off, rtol=1e-4,
                               atol=1e-5 * np.abs(off).max())  # float32 file


def test_offline_iterate_limit_prints_and_records_the_reachable_limit(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``--limit`` on the rig plant: actuator displacements as targets are reachable (10
    drives, 10 responses, servo): the linear floor is 0 (P = I per line); the iteration's best
    is not below the nonlinear limit by more than the solve's tolerance, and the table names
    each channel."""
    bag = write_bag(tmp_path / "m", {"/measured/sensors": _targets()})
    assert _iterate(bag, tmp_path / "job", "--limit") == 0
    printed = capsys.readouterr().out
    assert "reachable limit" in printed
    hist = json.loads((tmp_path / "job" / "iteration.json").read_text())
    lim = hist["limit"]
    names = list(load_layout("10ch").names)
    assert lim["channels"] == names
    for n in names:
        assert n in printed
    for key in ("linear", "plant", "nonlinear"):
        assert len(lim[key]) == 10 and all(v is not None for v in lim[key])
    assert lim["mean_linear"] < 1e-6  # square, full rank: P = I on every line in the band
    assert lim["nonlinear_runs"] >= 1 and lim["converged"] is not None
    assert lim["mean_nonlinear"] <= lim["mean_plant"] + 1e-12
    assert lim["mean_nonlinear"] <= hist["best_mean_tddi"] * 1.05
    assert (tmp_path / "job" / "convergence.png").exists()


def test_iterate_limit_refuses_the_graph(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    bag = write_bag(tmp_path / "m", {"/measured/sensors": _targets()})
    assert _iterate(bag, tmp_path / "job", "--limit", "--graph") == 2
    assert "offline only" in capsys.readouterr().err
