"""diagnose on a DDS pool of worker nodes: the same fitted parameters and candidate scores as
serial, through the CLI (``--workers 2``) and with a worker killed mid-run."""

from __future__ import annotations

import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pytest

from coach_rig_ros.diagnosis.config import load_diagnosis_config
from coach_rig_ros.diagnosis.pipeline import diagnose
from coach_rig_ros.diagnosis.runs import SimulationCache
from coach_rig_ros.graph import Graph, NodeSpec
from coach_rig_ros.simulation import ModelSpec
from coach_rig_ros.synth.synthesize import synthesize
from tests.ros.pool_kill import kill_when_busy

pytestmark = [pytest.mark.ros, pytest.mark.slow]

FAMILIES = ("damping", "mounts", "payload")


def _spec(tmp: Path) -> ModelSpec:
    return ModelSpec(element_length=1.0, cb_modes=60, cache_dir=str(tmp / "cb"))


def _config_file(tmp: Path) -> Path:
    """Screening keeps one hypothesis: the design runs of all three go out as one batch; the
    closed world's noise-only weights (no model-form budget), so the fits run."""
    p = tmp / "diagnosis.yaml"
    p.write_text("diagnosis:\n  screen: {keep: 1, levels: 5}\n"
                 "  lsq: {ftol: 1.0e-3, max_iter: 10}\n  budget: {members: 0}\n",
                 encoding="utf-8")
    return p


def _numbers(doc: dict[str, Any]) -> dict[str, Any]:
    """Everything of diagnosis.json but its cost and paths."""
    return {k: v for k, v in doc.items() if k not in ("cost", "measured")}


@pytest.fixture(scope="module")
def case(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, dict[str, Any]]:
    tmp = tmp_path_factory.mktemp("diagpool")
    bag = synthesize(tmp / "measured", duration_s=4.0, seed=21, model_spec=_spec(tmp),
                     effects=["mounts:scale=0.5"], fidelity="exact")
    cfg = load_diagnosis_config(_config_file(tmp))
    serial = diagnose(bag, _spec(tmp), cfg, families=FAMILIES, cache=SimulationCache())
    assert serial.cause == "mounts", serial.explanation.selection.reason
    return tmp, bag, json.loads(json.dumps(serial.to_dict()))


def test_cli_workers_2_equals_serial(case: tuple[Path, Path, dict[str, Any]]) -> None:
    tmp, bag, serial = case
    out = tmp / "cli"
    res = subprocess.run(
        [str(Path(sys.executable).with_name("coach-rig")), "diagnose", "--measured", str(bag),
         "--out", str(out), "--workers", "2", "--families", ",".join(FAMILIES),
         "--config", str(_config_file(tmp)), "--element-length", "1.0", "--cb-modes", "60",
         "--cache-dir", str(tmp / "cb"), "--quiet"],
        capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    doc = json.loads((out / "diagnosis.json").read_text("utf-8"))
    assert _numbers(doc) == _numbers(serial)
    assert doc["cost"]["simulations"] == serial["cost"]["simulations"]
    assert "cause: mounts" in res.stdout


def test_killed_worker_mid_run_gives_the_same_result(
        case: tuple[Path, Path, dict[str, Any]]) -> None:
    from coach_rig_ros.nodes.pool import DDSPool

    tmp, bag, serial = case
    cfg = load_diagnosis_config(_config_file(tmp))
    workers = [NodeSpec("worker", ("--lease-s", "1.0"), namespace=ns) for ns in ("/k1", "/k2")]
    with Graph(workers, echo=False) as g, DDSPool(["/k1", "/k2"], lease_s=1.0) as pool, \
            ThreadPoolExecutor(2) as threads:
        # mid-run, on the first run /k2 is handed (how many runs it gets depends on what the
        # caches already hold and on how fast the runs are)
        killer = kill_when_busy(pool, g, "/k2", after_runs=0, settle_s=0.05)
        d = diagnose(bag, _spec(tmp), cfg, families=FAMILIES, map_fn=threads.map,
                     remote=lambda a: pool.call("extended_model_correlation", a),
                     cache=SimulationCache())
        killer.join()
        assert any("reassigned" in line for line in pool.log), pool.log
    assert _numbers(json.loads(json.dumps(d.to_dict()))) == _numbers(serial)


def test_pool_task_equals_local_correlation(case: tuple[Path, Path, dict[str, Any]]) -> None:
    """The task's JSON round trip is exact (the premise of pooled == serial)."""
    from coach_rig_ros.analysis import load_correlation_config
    from coach_rig_ros.bags import read_bag
    from coach_rig_ros.diagnosis.runs import ExtendedRuns
    from coach_rig_ros.diagnosis.setup import resolve_setup
    from coach_rig_ros.families import make_effect
    from coach_rig_ros.signals.correlation import CorrelationResult
    from coach_rig_ros.tasks import run_task

    tmp, bag, _ = case
    m = read_bag(bag)
    runs = ExtendedRuns(m, _spec(tmp), resolve_setup(bag, m), load_correlation_config(),
                             measured_bag=bag)
    eff = (make_effect("mounts", scale=0.7),)
    local = runs.correlation(eff)
    remote = CorrelationResult.from_dict(run_task("extended_model_correlation",
                                                  json.loads(json.dumps(runs.task_args(eff)))))
    assert remote.to_dict() == local.to_dict()
