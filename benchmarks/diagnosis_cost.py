"""Benchmark: how the diagnosis's cost grows with the record length and with the number of
hypotheses (README, "How the diagnosis's cost grows").

A realistic-world bag (``fidelity: realistic`` -- scatter, the finer truth body, another road
realisation, sensor installation; the demo's hidden banded damping by default) is synthesized
per record length and diagnosed as ``coach-rig diagnose`` does it with the bundled config (the
model-form budget on), in this process (serial fits; the modal stage on one thread per core).
Every diagnosis starts from an empty simulation cache, after a warm-up that pays the
compilation and the body reduction, so each pays for all of its own runs.

Printed per record length (``--lengths``, the families of the picture): wall time,
proving-ground simulations, their share of the wall time, hypotheses tried, the named cause --
and the ratio of the wall time to the shortest record's (the baseline, same run) beside the
ratio of the lengths. Then at the shortest length, per ``--families`` set: the same for a
diagnosis restricted to those families, the ratio against the first set (the baseline).

Run: ``python benchmarks/diagnosis_cost.py`` (small coach, 8 / 30 / 120 s);
``--element-length 0 --cb-modes 170`` for the default coach (its reduction is cached once);
``--effect none`` for a bag without a hidden effect.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

def measure(bag: Path, spec: Any, families: list[str] | None) -> dict[str, Any]:
    """Diagnose ``bag`` from an empty simulation cache; its cost and answer."""
    from coach_rig_ros.diagnosis.pipeline import diagnose
    from coach_rig_ros.diagnosis.runs import SimulationCache

    t0 = time.perf_counter()
    d = diagnose(bag, spec, families=families, cache=SimulationCache()).to_dict()
    wall = time.perf_counter() - t0
    return {"wall": wall, "runs": d["cost"]["simulations"],
            "sim_share": d["cost"]["simulation_seconds"] / wall,
            "hypotheses": len(d["candidates"]) - 1, "cause": d["cause"],
            "outcome": d["outcome"]["kind"]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--lengths", default="8,30,120",
                    help="record lengths [s], shortest first ('' : none, only the family sets)")
    ap.add_argument("--family-length", type=float, default=None,
                    help="record length [s] of the family sets (default: the shortest)")
    ap.add_argument("--families", default="damping;damping,mounts,damper;",
                    help="';'-separated family sets at the shortest length (empty: the "
                         "picture's plausible families), the first is the baseline")
    ap.add_argument("--effect", default=None,
                    help="hidden effect, or 'none' (default: the demo's, the damping family's "
                         "banded law at its default parameters)")
    ap.add_argument("--element-length", type=float, default=1.0,
                    help="mesh size [m] (0: the config's)")
    ap.add_argument("--cb-modes", type=int, default=60)
    ap.add_argument("--seed", type=int, default=7, help="sensor-noise seed of the bags")
    a = ap.parse_args()

    from coach_rig_ros.demo import DEFAULT_EFFECT
    from coach_rig_ros.simulation import ModelSpec, build_flexbody
    from coach_rig_ros.synth.synthesize import synthesize

    spec = (ModelSpec(element_length=a.element_length, cb_modes=a.cb_modes)
            if a.element_length > 0 else ModelSpec(cb_modes=a.cb_modes))
    lengths = [float(x) for x in a.lengths.split(",") if x]
    fam_length = a.family_length or (lengths[0] if lengths else 8.0)
    sets = [s.split(",") if s else None for s in a.families.split(";")]
    effect = a.effect or DEFAULT_EFFECT
    effects = [] if effect == "none" else [effect]
    print(f"model: {spec}; hidden effect: {effect}; realistic world, bundled diagnosis config")
    build_flexbody(spec)   # the reduction, cached on disk
    with tempfile.TemporaryDirectory() as tmp:
        bags = {}
        for length in dict.fromkeys([*lengths, fam_length]):
            bags[length] = synthesize(Path(tmp) / f"bag{length:g}", duration_s=length,
                                      seed=a.seed, model_spec=spec, effects=effects,
                                      fidelity="realistic")
        measure(bags[fam_length], spec, ["mounts"])   # warm-up: compilation, contact grids
        if lengths:
            print("\nrecord length (the picture's families):")
            print(f"  {'length':>7} {'wall':>8} {'runs':>5} {'sim share':>9} {'hyp':>4} "
                  f"{'ratio':>6} {'length ratio':>12}  cause")
        base = None
        for length in lengths:
            r = measure(bags[length], spec, None)
            base = base or r["wall"]
            print(f"  {length:>6g}s {r['wall']:>7.1f}s {r['runs']:>5} {r['sim_share']:>9.0%} "
                  f"{r['hypotheses']:>4} {r['wall'] / base:>6.2f} "
                  f"{length / lengths[0]:>12.2f}  {r['cause']} ({r['outcome']})", flush=True)
        print(f"\nfamilies at {fam_length:g} s:")
        print(f"  {'families':<28} {'wall':>8} {'runs':>5} {'hyp':>4} {'ratio':>6}  cause")
        base = None
        for fams in sets:
            r = measure(bags[fam_length], spec, fams)
            base = base or r["wall"]
            name = ",".join(fams) if fams else "(plausible)"
            print(f"  {name:<28} {r['wall']:>7.1f}s {r['runs']:>5} {r['hypotheses']:>4} "
                  f"{r['wall'] / base:>6.2f}  {r['cause']} ({r['outcome']})", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
