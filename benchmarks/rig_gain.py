"""Benchmark: the gain of a named cause on the rig, over the realistic suite's stored answers.

On the proving ground the measured road is another realisation than the model's, so the
time-domain gain of any extension is bounded (two independent realisations of the same
spectra stay near TDDI sqrt(2)); the thesis measured the gain on the rig instead. For every
stored diagnosis that names a cause (``<root>/<id>.diagnosis.json`` of
``benchmarks/open_world.py --root R``, with the case's bag ``<root>/<id>/``): the rig drive is
iterated offline to the bag's accelerations with the nominal coach and with the extended one
(the cause at its fitted parameters), both final drives are played through their coaches and
every channel is correlated against the bag (``coach_rig_ros.demo.rig_table``: targets,
strains, damper strokes; the spindle forces are the rig's boundary and left out). Printed per
case and as the suite's medians.

Run: ``python benchmarks/rig_gain.py --root R [--iterations 3] [--cases ID,...]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.diagnosis.open_world import CASES, CB_MODES, ELEMENT_LENGTH


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--root", required=True, help="benchmarks/open_world.py --root directory")
    ap.add_argument("--iterations", type=int, default=3, help="drive iterations per coach")
    ap.add_argument("--cases", default="", help="case ids (default: every stored named cause)")
    a = ap.parse_args()

    from coach_rig_ros.analysis import load_correlation_config
    from coach_rig_ros.bags import read_bag
    from coach_rig_ros.demo import rig_record, rig_table
    from coach_rig_ros.families import effect_from_dict, family
    from coach_rig_ros.jobs import IterationRequest, run_iteration
    from coach_rig_ros.signals.correlation import correlate
    from coach_rig_ros.simulation import ModelSpec

    root = Path(a.root)
    wanted = [c for c in a.cases.split(",") if c]
    spec = ModelSpec(element_length=ELEMENT_LENGTH, cb_modes=CB_MODES)
    gains: dict[str, list[float]] = {}
    for case in CASES:
        path = root / f"{case.id}.diagnosis.json"
        if (wanted and case.id not in wanted) or not path.exists():
            continue
        doc = json.loads(path.read_text())
        if doc["outcome"]["kind"] != "cause" or not doc["effects"]:
            continue
        t0 = time.perf_counter()
        bag = root / case.id
        measured = read_bag(bag)
        effects = tuple(effect_from_dict(e) for e in doc["effects"])
        road_only = [e.family for e in effects if family(e.family).road_only]
        if road_only:   # the rig holds the spindles: no tyres in its loop
            print(f"{case.id}: {doc['cause']} -- no rig counterpart ({', '.join(road_only)} "
                  "acts on the tyres, which the rig replaces)", flush=True)
            continue
        work = root / "rig_gain" / case.id
        results = []
        for label, effs in (("nominal", ()), ("extended", effects)):
            run_iteration(IterationRequest(
                measured=str(bag), out=str(work / label), max_iterations=a.iterations,
                element_length=ELEMENT_LENGTH, cb_modes=CB_MODES,
                effects=effs, progress=False))
            record = read_bag(rig_record(spec, effs, work / label / "drive",
                                         work / f"{label}_all"))
            common = [n for n in measured.names if n in record.names]
            results.append(correlate(measured.select(common), record.select(common),
                                     load_correlation_config()))
        table = rig_table(*results)
        print(f"{case.id}: {doc['cause']} ({time.perf_counter() - t0:.0f} s)\n{table}",
              flush=True)
        for line in table.splitlines()[1:]:
            label, metric, cells = line[2:17].strip(), line[18:36].strip(), line[36:].split()
            if len(cells) == 3:
                gains.setdefault(f"{label}: {metric}", []).append(float(cells[2][:-1]))
    if gains:
        print("suite medians of the gain (%):")
        for k, v in gains.items():
            print(f"  {k:35s} {statistics.median(v):6.0f}  (n = {len(v)}, "
                  f"{min(v):.0f} .. {max(v):.0f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
