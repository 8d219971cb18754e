"""``make demo`` / ``coach-rig demo``: the main job end to end on the bundled default.

Current pipeline (extended as the simulator, rig iteration and diagnosis land):

1. write a 58-channel, 512 Hz "measured" bag (seeded band-limited noise in catalog units),
2. start ``replay`` (lock-step, as fast as possible) and ``recorder`` as separate processes over
   real DDS,
3. read the recorded bag back, check every sample arrived unchanged, and
4. print a per-channel summary (rms with units) and where the outputs are.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

from coach_rig_ros.bags import MEASURED_TOPIC, read_bag, write_bag
from coach_rig_ros.channels import load_catalog
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.sample_data import random_channels


def run_demo(out: Path, duration: float = 60.0, domain_id: int | None = None) -> int:
    from coach_rig_ros.graph import Graph, NodeSpec

    out.mkdir(parents=True, exist_ok=True)
    measured = out / "measured"
    recorded = out / "recorded"
    cat = load_catalog()
    th = random_channels(duration, 512.0, cat.names, seed=1)
    write_bag(measured, {MEASURED_TOPIC: th}, overwrite=True)
    print(f"[1/3] wrote measured bag {measured} ({len(th.names)} channels, "
          f"{th.duration:.0f} s at {th.sample_rate:g} Hz)", flush=True)
    if domain_id is None:
        domain_id = 1 + os.getpid() % 100
    t0 = time.perf_counter()
    specs = [NodeSpec("recorder", ("--topics", MEASURED_TOPIC, "--out", str(recorded),
                                   "--overwrite", "true", "--lockstep-ack", "true")),
             NodeSpec("replay", ("--bag", str(measured), "--rate", "0", "--lockstep", "true"))]
    with Graph(specs, domain_id=domain_id, echo=False) as g:
        codes = g.wait(timeout=300)
    if any(codes.values()):
        raise CoachRigError(f"demo: nodes failed: {codes}")
    wall = time.perf_counter() - t0
    back = read_bag(recorded)
    exact = back.names == th.names and np.array_equal(back.data, th.data)
    print(f"[2/3] replayed through the ROS graph (replay -> recorder, lock-step, real DDS) in "
          f"{wall:.1f} s: {back.n_samples} samples, identical: {exact}", flush=True)
    if not exact:
        raise CoachRigError("demo: recorded data differ from the measured bag")
    print("[3/3] channel summary (rms):")
    rms = np.sqrt(np.mean(back.data ** 2, axis=0))
    for group, names in cat.groups(back.names).items():
        cells = [f"{n} {rms[back.names.index(n)]:.3g} {back.units[back.names.index(n)]}"
                 for n in names]
        print(f"  {group:22s} " + ", ".join(cells))
    summary = {"measured_bag": str(measured), "recorded_bag": str(recorded),
               "channels": len(back.names), "samples": back.n_samples, "identical": exact,
               "graph_wall_s": wall,
               "rms": {n: float(r) for n, r in zip(back.names, rms, strict=True)}}
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(f"report: {out / 'summary.json'}")
    return 0
