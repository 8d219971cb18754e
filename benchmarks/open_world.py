"""Benchmark: the diagnosis on data the model did not make (the realistic hidden-effect suite).

Every case of ``tests/diagnosis/open_world.py`` -- each in-family effect at two magnitudes, 8
bags with no effect, 4 effects outside every family -- is synthesized in the realistic world
(scatter, finer truth body, another road, sensor installation, DAQ) on the small coach and
diagnosed with the bundled config (model-form budget on), the truth file moved aside. Prints
one row per case and the rates the README records:

* right cause (in family; ``ambiguous`` counts when the truth is among the names);
* false causes on the no-effect bags;
* out-of-family effects answered ``unexplained`` / ``ambiguous`` or found as an instrument
  fault (data quality), and confident wrong causes;
* instrument faults reported on bags that have none (false alarms of the data-quality check);
* coverage of the 95 % parameter intervals, and their median relative width.

Baseline in the same run, ``--baseline``: the same bags diagnosed with noise-only weights
(``budget.members: 0``), as the diagnosis was before the budget.

Run: ``python benchmarks/open_world.py [--cases ID,...] [--seconds 8] [--workers 2]
[--json out.json]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.diagnosis.open_world import (
    CASES,
    DURATION_S,
    Case,
    confident_wrong,
    coverage,
    data_faults,
    false_cause,
    honest_out,
    right_cause,
    run_case,
)


def _run(case: Case, root: str, baseline: bool, seconds: float) -> dict[str, Any]:
    d = run_case(case, root, duration_s=seconds)
    if baseline:
        from coach_rig_ros.diagnosis.budget import BudgetConfig
        from coach_rig_ros.diagnosis.config import load_diagnosis_config
        from coach_rig_ros.diagnosis.pipeline import diagnose
        from coach_rig_ros.simulation import ModelSpec
        from tests.diagnosis.open_world import CB_MODES, ELEMENT_LENGTH

        spec = ModelSpec(element_length=ELEMENT_LENGTH, cb_modes=CB_MODES,
                         cache_dir=str(Path(root) / "cb"))
        cfg = dataclasses.replace(load_diagnosis_config(), budget=BudgetConfig(members=0))
        b = diagnose(Path(root) / case.id, spec, cfg).to_dict()
        d["baseline"] = {"cause": b["cause"], "outcome": b["outcome"], "gain": b["gain"]}
    return d


def _row(case: Case, d: dict[str, Any]) -> str:
    o = d["outcome"]
    names = ", ".join(c["name"] for c in o["candidates"]) or "-"
    params = ", ".join(f"{k} {v['value']:.4g} +- {1.96 * (v['std'] or float('nan')):.2g}"
                       for k, v in d["parameters"].items())
    ok = {"in": right_cause(case, d), "none": not false_cause(d),
          "out": honest_out(d)}[case.kind]
    base = d.get("baseline", {}).get("cause", "")
    faults = ", ".join(data_faults(d)) or "-"
    return (f"| {case.id} | {case.effect or '-'} | {o['kind']} | {names} | {params or '-'} | "
            f"{faults} | {'yes' if ok else 'NO'} | {base} | {d['cost']['simulations']} |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="", help="comma-separated case ids (default: all)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--baseline", action="store_true",
                    help="also diagnose every bag with noise-only weights")
    ap.add_argument("--json", default=None, help="write every diagnosis.json here")
    ap.add_argument("--root", default=None, help="work directory (default: a temp dir); a "
                    "case already diagnosed there is read back (one root per --seconds)")
    ap.add_argument("--seconds", type=float, default=DURATION_S,
                    help=f"record length of every bag [s] (default {DURATION_S:g})")
    a = ap.parse_args(argv)
    want = {c for c in a.cases.split(",") if c}
    cases = [c for c in CASES if not want or c.id in want]
    root = a.root or tempfile.mkdtemp(prefix="open_world_")
    t0 = time.perf_counter()
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(a.workers, mp_context=ctx) as ex:
        futures = {c.id: ex.submit(_run, c, root, a.baseline, a.seconds) for c in cases}
        out = {k: f.result() for k, f in futures.items()}
    print("| case | hidden | outcome | named | fitted (95 %) | data faults | right | "
          "noise-only | sims |")
    print("|---|---|---|---|---|---|---|---|---:|")
    for c in cases:
        print(_row(c, out[c.id]))
    ins = [c for c in cases if c.kind == "in"]
    nos = [c for c in cases if c.kind == "none"]
    outs = [c for c in cases if c.kind == "out"]
    cov = [x for c in ins for x in coverage(c, out[c.id])]
    print()
    if ins:
        print(f"right cause: {sum(right_cause(c, out[c.id]) for c in ins)}/{len(ins)}")
    if nos:
        print(f"false causes on no-effect bags: {sum(false_cause(out[c.id]) for c in nos)}"
              f"/{len(nos)}")
    if outs:
        honest = sum(honest_out(out[c.id]) for c in outs)
        print(f"out of family unexplained/ambiguous/instrument fault: {honest}/{len(outs)}; "
              f"confident wrong causes: {sum(confident_wrong(out[c.id]) for c in outs)}")
    clean = [c for c in cases if c.kind != "out" or "clipping" not in (c.effect or "")]
    alarms = [c.id for c in clean if data_faults(out[c.id])]
    print(f"instrument faults reported on bags without one: {len(alarms)}/{len(clean)}"
          + (f" ({', '.join(alarms)})" if alarms else ""))
    if cov:
        widths = sorted(w for _, _, w in cov)
        print(f"95 % intervals covering the truth: {sum(ok for _, ok, _ in cov)}/{len(cov)}; "
              f"median relative width {widths[len(widths) // 2]:.3g}")
    if a.baseline:
        print(f"noise-only weights (baseline): right cause "
              f"{sum(out[c.id]['baseline']['cause'] == c.cause for c in ins)}/{len(ins)}, "
              f"false causes {sum(out[c.id]['baseline']['cause'] != 'none' for c in nos)}"
              f"/{len(nos)}")
    print(f"{len(cases)} cases of {a.seconds:g} s in {time.perf_counter() - t0:.0f} s "
          f"({a.workers} processes)")
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
