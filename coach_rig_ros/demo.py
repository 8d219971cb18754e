"""``make demo`` / ``coach-rig demo``: the main job end to end on the bundled default.

What it does today (the rig iteration and the automatic diagnosis/extension join as they land):

1. **Measured data**: the synthesizer drives the *truth* coach -- the nominal model with a
   hidden effect (default: structural damping after the thesis's banded law) -- over the
   default proving-ground track and writes a measured bag (54 recorded channels, sensor noise).
2. **Simulation**: the *nominal* coach runs the same track in the virtual proving ground.
3. **Graph**: two ``replay`` nodes play the measured and the simulated bag (lock-step) into the
   ``analyzer`` node over real DDS, which correlates them (PSD, TDDI, relative pseudo-damage,
   band energies) and writes the report.
4. **What is wrong**: the discrepancy picture names the channel groups and bands the nominal
   model gets wrong, and the demo prints it with a per-group table.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

from coach_rig_ros.bags import MEASURED_TOPIC, write_bag
from coach_rig_ros.errors import CoachRigError

DEFAULT_EFFECT = "damping"
SIMULATED_TOPIC = "/coach/sensors"


def _step(k: int, n: int, text: str) -> None:
    print(f"[{k}/{n}] {text}", flush=True)


def run_demo(out: Path, duration: float = 60.0, domain_id: int | None = None,
             effect: str = DEFAULT_EFFECT, element_length: float | None = None,
             cb_modes: int = 170) -> int:
    from coach_rig_ros.diagnosis.discrepancy import discrepancy_picture
    from coach_rig_ros.graph import Graph, NodeSpec
    from coach_rig_ros.signals.correlation import CorrelationResult
    from coach_rig_ros.simulation import ModelSpec
    from coach_rig_ros.synth.synthesize import synthesize
    from coach_rig_ros.synth.truth import TruthModel
    from coach_rig_ros.vehicle.vpg import ProvingGround, load_default_track

    n = 4
    out.mkdir(parents=True, exist_ok=True)
    spec = ModelSpec(element_length=element_length, cb_modes=cb_modes)
    t0 = time.perf_counter()
    measured = synthesize(out / "measured", duration_s=duration, effects=[effect],
                          model_spec=spec, overwrite=True)
    _step(1, n, f"measured bag {measured} from the truth coach (hidden effect: {effect}; "
                f"{time.perf_counter() - t0:.0f} s)")

    t0 = time.perf_counter()
    nominal = TruthModel(spec, ())
    run = ProvingGround(nominal.simulator("road"), load_default_track(None),
                        tyres=nominal.tyres()).run(duration)
    simulated = write_bag(out / "simulated", {SIMULATED_TOPIC: run.history}, overwrite=True)
    _step(2, n, f"nominal coach on the virtual proving ground: {simulated} "
                f"({run.real_time_factor:.1f}x real time, max lateral offset "
                f"{run.activity.max_lateral_offset * 1e3:.0f} mm)")

    if domain_id is None:
        domain_id = 1 + os.getpid() % 100
    report_dir = out / "report"
    t0 = time.perf_counter()
    specs = [NodeSpec("analyzer", ("--out-dir", str(report_dir), "--lockstep-ack", "true",
                                   "--measured-topic", MEASURED_TOPIC,
                                   "--simulated-topic", SIMULATED_TOPIC)),
             NodeSpec("replay", ("--bag", str(measured), "--rate", "0", "--lockstep", "true",
                                 "--publish-clock", "false"), name="replay_measured"),
             NodeSpec("replay", ("--bag", str(simulated), "--rate", "0", "--lockstep", "true",
                                 "--publish-clock", "false", "--run-id", "nominal"),
                      name="replay_simulated")]
    with Graph(specs, domain_id=domain_id, echo=False, startup_timeout=120) as g:
        codes = g.wait(timeout=900)
    if any(codes.values()):
        raise CoachRigError(f"demo: nodes failed: {codes}")
    result = CorrelationResult.from_json((report_dir / "report.json").read_text())
    _step(3, n, f"replayed both into the ROS graph (2 x replay -> analyzer, lock-step, real DDS)"
                f" and correlated in {time.perf_counter() - t0:.0f} s")

    picture = discrepancy_picture(result)
    _step(4, n, "what the nominal simulation gets wrong:")
    print(_group_table(result))
    print(picture.summary_text())
    (out / "discrepancy.json").write_text(json.dumps(picture.to_dict(), indent=1,
                                                     default=_jsonable))
    print(f"report: {report_dir / 'report.html'}")
    return 0


def _jsonable(x: object) -> object:
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(type(x).__name__)


def _group_table(result: object) -> str:
    """Per catalog group: channels, mean TDDI, mean Drel, Drel in 0.53-1.8, band ratios."""
    from coach_rig_ros.channels import load_catalog

    r = result  # CorrelationResult
    names = r.names  # type: ignore[attr-defined]
    bands = [f"{lo:g}-{hi:g}" for lo, hi in r.bands]  # type: ignore[attr-defined]
    lines = [f"  {'group':22s} {'n':>3s} {'TDDI':>6s} {'Drel':>7s} {'in band':>8s}   "
             "sim/meas band energy " + " ".join(f"{b:>7s}" for b in bands)]
    for group, members in load_catalog().groups(names).items():
        chans = [r.channel(m) for m in members]  # type: ignore[attr-defined]
        g = np.array([c.tddi for c in chans])
        d = np.array([c.drel for c in chans])
        ok = sum(c.drel_in_band for c in chans)
        ratio = np.exp(np.nanmean(np.log(np.array([c.band_ratio for c in chans])), axis=0))
        lines.append(f"  {group:22s} {len(chans):3d} {np.nanmean(g):6.2f} {np.nanmean(d):7.3f} "
                     f"{ok:4d}/{len(chans):<3d}   {'':21s}" +
                     " ".join(f"{x:7.2f}" for x in ratio))
    return "\n".join(lines)
