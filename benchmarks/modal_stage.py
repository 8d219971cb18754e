"""Benchmark: the diagnosis's modal stage -- the ensemble members' modes on one thread against
one thread per core.

The modal stage (``coach_rig_ros/diagnosis/modal_evidence.py``, :func:`identify_modes`)
identifies the measured bag's modes and predicts them from the budget's nuisance draws: each
member's record is simulated (or taken from the simulation cache) and put through the same
OMA. Baseline (same run): ``MODAL_THREADS = 1``; then one thread per core (the default). A
warm-up on two members first pays the compilation, the body reduction and the contact grids;
then both start from empty record and mode caches, so each simulates and identifies the same
members. Printed: the wall time of each, their ratio, and whether the two evidences are
the same to the last bit (they must be: a member's modes depend on its record alone).

Run: ``python benchmarks/modal_stage.py [--seconds 30] [--members 16] [--seed 300]``
(small coach, a realistic-world no-effect bag synthesized into a temporary directory).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=30.0, help="record length [s] (>= 20)")
    ap.add_argument("--members", type=int, default=16, help="nuisance draws of the budget")
    ap.add_argument("--seed", type=int, default=300, help="world seed of the bag")
    a = ap.parse_args()

    import numpy as np

    from coach_rig_ros.analysis import load_correlation_config
    from coach_rig_ros.bags import read_bag
    from coach_rig_ros.diagnosis import modal_evidence as me
    from coach_rig_ros.diagnosis.config import load_diagnosis_config
    from coach_rig_ros.diagnosis.run import ENSEMBLE_SEED0
    from coach_rig_ros.diagnosis.runs import SIMULATION_CACHE, ExtendedRuns
    from coach_rig_ros.diagnosis.setup import NuisanceSetup, resolve_setup
    from coach_rig_ros.simulation import ModelSpec
    from coach_rig_ros.synth.synthesize import synthesize

    spec = ModelSpec(element_length=1.0, cb_modes=60)
    cfg = load_diagnosis_config()
    cfg = dataclasses.replace(cfg, budget=dataclasses.replace(cfg.budget, members=a.members))
    with tempfile.TemporaryDirectory() as tmp:
        bag = synthesize(Path(tmp) / "bag", duration_s=a.seconds, seed=a.seed,
                         model_spec=spec, fidelity="realistic")
        measured = read_bag(bag)
        runs = ExtendedRuns(measured, spec, resolve_setup(bag, measured),
                            load_correlation_config())
        members = tuple(runs.in_setup(NuisanceSetup(runs.setup, cfg.budget.world,
                                                    ENSEMBLE_SEED0 + k))
                        for k in range(a.members))
        # warm-up: numba compilation, the body reduction and the roads' contact grids are
        # paid here, not by whichever timed run comes first
        me.identify_modes(measured, spec, runs.setup, cfg, members[:2])
        out = {}
        cores = len(os.sched_getaffinity(0))
        for label, threads in (("one thread", 1), (f"{cores} threads", cores)):
            SIMULATION_CACHE.clear()
            me._MEMBER_MODES.clear()
            me.MODAL_THREADS = threads
            t0 = time.perf_counter()
            ev, note = me.identify_modes(measured, spec, runs.setup, cfg, members)
            out[label] = (time.perf_counter() - t0, ev)
            print(f"{label:12s} {out[label][0]:7.1f} s  ({note or 'evidence'})", flush=True)
    (t1, e1), (tn, en) = out.values()
    same = (e1 is None and en is None) or (
        e1 is not None and en is not None
        and all(np.array_equal(getattr(e1, k), getattr(en, k), equal_nan=True)
                for k in ("pred_f", "pred_zeta", "var_f", "var_zeta")) and e1.chi2 == en.chi2)
    print(f"ratio {t1 / tn:.2f} x; identical evidence: {same}")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
