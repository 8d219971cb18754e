"""The drive iteration end to end over real DDS, five processes (docs/architecture.md §4):

``replay`` (target bag) -> ``iteration`` <-> ``rig`` -> ``simulator`` (coarse coach), and the
``analyzer`` correlating the final drive's response against the replayed targets.

Targets: the 32 accelerations of the same coach driven on the rig by a known road-like drive
(10 s), so the iteration has a drive to find back. Asserted:

* the mean TDDI of the 32 accelerations falls at every iteration until the stop (the
  iteration limit, the target, or the divergence guard -- a reverted step may only end it);
* the iteration node, SIGKILLed after its second completed iteration and restarted with the
  graph, resumes from its checkpoint: every iteration 0..N is recorded once, none redone
  (``resumed after`` >= 2 in its log), and drive and history equal an uninterrupted offline
  run of the same cores (``coach-rig iterate --offline``) to 1e-9 -- graph and offline mode
  give the same drive signal with the coach in the loop;
* the analyzer's report of the run equals the offline report (same core, same numbers).
"""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.bags import read_bag, write_bag
from coach_rig_ros.channels import load_catalog
from coach_rig_ros.cli import main
from coach_rig_ros.graph import Graph, iteration_specs
from coach_rig_ros.iteration.synthetic import RoadLikeDrive, known_drive_targets, road_like_drive
from coach_rig_ros.rig.layout import load_layout
from coach_rig_ros.simulation import ModelSpec, build_simulator

pytestmark = [pytest.mark.ros, pytest.mark.slow]  # five ROS processes, several iterations
FS = 512.0
MAX_ITERATIONS = 5
OVERRIDES = {"welch": {"nperseg": 1024}, "noise": {"duration": 40.0},
             "max_iterations": MAX_ITERATIONS, "n_drives": 10}


def _records(out: Path) -> list[dict]:
    try:
        return json.loads((out / "iteration.json").read_text())["history"]["records"]
    except (OSError, ValueError, KeyError):
        return []


def test_five_process_iteration_converges_resumes_and_equals_offline(tmp_path: Path) -> None:
    cache = str(tmp_path / "cb")
    model = ("--element-length", "1.0", "--cb-modes", "60", "--cache-dir", cache)
    sim = build_simulator(ModelSpec(element_length=1.0, cb_modes=60, cache_dir=cache))
    layout = load_layout("10ch")
    drive = road_like_drive(layout, FS, RoadLikeDrive(duration=10.0, seed=3))
    acc = list(load_catalog().resolve("accelerations"))
    target = known_drive_targets(sim, layout, drive, FS).select(acc)
    assert len(target.names) == 32
    bag = write_bag(tmp_path / "target", {"/measured/sensors": target})

    # offline reference: the same cores in this process
    off = tmp_path / "offline"
    assert main(["iterate", "--measured", str(bag), "--out", str(off), "--offline", *model,
                 "--config-overrides", json.dumps(OVERRIDES)]) == 0

    out = tmp_path / "graph"
    specs = iteration_specs(bag, out, json.dumps(OVERRIDES), simulator_args=model)
    assert sorted(s.kind for s in specs) == ["analyzer", "iteration", "replay", "rig",
                                            "simulator"]
    with Graph(specs, echo=False, startup_timeout=240) as g:
        t_end = time.monotonic() + 300
        while len(_records(out)) < 2 and time.monotonic() < t_end:
            g.check()
            time.sleep(0.05)
        assert len(_records(out)) >= 2, "no two iterations completed in time"
        os.kill(g.pids()["iteration"], signal.SIGKILL)
        time.sleep(0.5)
    killed_after = len(_records(out))
    assert killed_after < MAX_ITERATIONS + 1
    assert not (out / "report" / "report.json").exists()

    with Graph(iteration_specs(bag, out, json.dumps(OVERRIDES), simulator_args=model),
               echo=False, startup_timeout=240) as g2:
        codes = g2.wait(nodes=["iteration", "replay", "analyzer"], timeout=400)
        log = "\n".join(g2.output("iteration"))
    assert codes == {"iteration": 0, "replay": 0, "analyzer": 0}, log
    resumed = int(log.split("resumed after ")[1].split(")")[0])
    assert resumed >= killed_after - 1 >= 1  # the checkpoint of the last completed iteration

    recs = _records(out)
    status = json.loads((out / "iteration.json").read_text())["status"]
    assert [r["iteration"] for r in recs] == list(range(len(recs)))
    means = [r["mean_tddi"] for r in recs]
    accepted = [r["accepted"] for r in recs]
    print("graph mean TDDI per iteration:", [round(m, 4) for m in means], status)
    assert all(accepted[:-1])  # a revert by the divergence guard may only be the last step
    kept = [m for m, ok in zip(means, accepted, strict=True) if ok]
    assert np.all(np.diff(kept) < 0), means
    assert status == "converged" or len(recs) == MAX_ITERATIONS + 1 or not accepted[-1]
    assert kept[-1] < 0.5 * kept[0]

    # graph == offline: history and drive with the coach in the loop
    assert means == pytest.approx([r["mean_tddi"] for r in _records(off)], rel=1e-9)
    d_off = read_bag(off / "drive").data
    np.testing.assert_allclose(read_bag(out / "drive").data, d_off, rtol=1e-9,
                               atol=1e-9 * np.abs(d_off).max())
    # the analyzer node's report == the offline analysis of the same run
    rep_g = json.loads((out / "report" / "report.json").read_text())
    rep_o = json.loads((off / "report" / "report.json").read_text())
    assert [c["name"] for c in rep_g["channels"]] == acc
    for key in ("mean_tddi", "max_tddi", "mean_drel"):
        assert rep_g["summary"][key] == pytest.approx(rep_o["summary"][key], rel=1e-9)
    assert (out / "report" / "report.html").is_file()
