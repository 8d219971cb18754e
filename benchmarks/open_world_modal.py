"""Benchmark: what the modal evidence changes in the realistic suite's verdicts.

The modal stage of the diagnosis (``coach_rig_ros/diagnosis/modal_evidence.py``) runs after the
band-energy stages and changes nothing in them: it judges their verdict. So its effect on a
case can be measured on a stored band-energy diagnosis (``<root>/<id>.diagnosis.json``, e.g.
from ``benchmarks/open_world.py --root R --seconds 30`` before the modal stage existed): the
case's bag is synthesized again from its seed (the same bag: the synthesizer is deterministic),
its modes are identified and predicted exactly as the pipeline does
(:func:`~coach_rig_ros.diagnosis.modal_evidence.identify_modes` -- the budget's 16 nuisance draws'
records, the finer mesh's bias), every candidate the stored outcome names is evaluated at its
stored fit, and :func:`~coach_rig_ros.diagnosis.modal_evidence.modal_verdict` gives the new
outcome. Printed per case: the stored and the new outcome, the modal statistic and each
candidate's judgement, and the suite's rates with and without the modes. Cases whose stored
outcome names a two-family pair keep it (a pair is not re-built here).

Run: ``python benchmarks/open_world_modal.py --from R [--seconds 30] [--cases ID,...]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.diagnosis.open_world import (
    CASES,
    CB_MODES,
    ELEMENT_LENGTH,
    Case,
    false_cause,
    honest_out,
    right_cause,
)


def _outcome(doc: dict[str, Any]) -> Any:
    from coach_rig_ros.diagnosis.result import Outcome

    o = doc["outcome"]
    return Outcome(o["kind"], o["reason"], o["share"], tuple(c["name"] for c in o["candidates"]),
                   tuple(float("nan") if c["share"] is None else c["share"]
                         for c in o["candidates"]), tuple(o["where"]))


def rejudge(case: Case, doc: dict[str, Any], work: Path, seconds: float) -> dict[str, Any]:
    """The stored diagnosis ``doc`` of ``case`` with the modal stage applied."""
    from coach_rig_ros.analysis import load_correlation_config
    from coach_rig_ros.bags import read_bag
    from coach_rig_ros.diagnosis.config import load_diagnosis_config
    from coach_rig_ros.diagnosis.hypotheses import extensions
    from coach_rig_ros.diagnosis.modal_evidence import (
        evaluate_hypotheses,
        identify_modes,
        modal_verdict,
    )
    from coach_rig_ros.diagnosis.run import ENSEMBLE_SEED0
    from coach_rig_ros.diagnosis.runs import ExtendedRuns
    from coach_rig_ros.diagnosis.setup import NuisanceSetup, resolve_setup, setup_conditions
    from coach_rig_ros.simulation import ModelSpec
    from coach_rig_ros.synth.synthesize import synthesize
    from coach_rig_ros.synth.world import finer_spec

    spec = ModelSpec(element_length=ELEMENT_LENGTH, cb_modes=CB_MODES,
                     cache_dir=str(work / "cb"))
    bag = synthesize(work / case.id, duration_s=seconds, seed=case.seed, model_spec=spec,
                     effects=case.effect.split(";") if case.effect else [],
                     fidelity="realistic", overwrite=True)
    cfg = load_diagnosis_config()
    measured = read_bag(bag)
    runs = ExtendedRuns(measured, spec, resolve_setup(bag, measured),
                        load_correlation_config())
    members = tuple(runs.in_setup(NuisanceSetup(runs.setup, cfg.budget.world,
                                                ENSEMBLE_SEED0 + k))
                    for k in range(cfg.budget.members))
    fine = runs.with_spec(finer_spec(spec, *cfg.budget.refinement))
    modal, note = identify_modes(measured, spec, runs.setup, cfg, (*members, fine))
    outcome = _outcome(doc)
    if modal is None:
        return {"modal": None, "note": note, "outcome": doc["outcome"]}
    params = {c["name"]: {n: p["value"] for n, p in c["parameters"].items()}
              for c in doc["candidates"] if c["parameters"]}
    names = [n for n in outcome.candidates if n in params and "+" not in n]
    regions = [n.split(":")[1] for n in names if n.startswith("joint:")]
    triads = [n.split(":")[1] for n in names if n.startswith("sensor:")]
    fams = sorted({n.split(":")[0] for n in names})
    exts = {x.name: x for x in extensions(fams, regions, cb_modes=spec.cb_modes,
                                         sensor_locations=triads)} if fams else {}
    fitted = {n: exts[n].effects(params[n]) for n in names if n in exts}
    evaluate_hypotheses(modal, setup_conditions(runs.setup), spec, fitted)
    new = modal_verdict(modal, outcome)
    return {"modal": modal.to_dict(), "outcome": new.to_dict()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--from", dest="root", required=True,
                    help="folder with the stored <case>.diagnosis.json")
    ap.add_argument("--cases", default="", help="comma-separated case ids (default: every "
                    "case stored there)")
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--work", default=None, help="where the bags are synthesized again")
    a = ap.parse_args(argv)
    want = {c for c in a.cases.split(",") if c}
    root = Path(a.root)
    work = Path(a.work or tempfile.mkdtemp(prefix="open_world_modal_"))
    t0 = time.perf_counter()
    rows, before, after = [], {}, {}
    for case in CASES:
        f = root / f"{case.id}.diagnosis.json"
        if (want and case.id not in want) or not f.exists():
            continue
        doc = json.loads(f.read_text())
        res = rejudge(case, doc, work, a.seconds)
        new = dict(doc, outcome=res["outcome"])
        before[case.id], after[case.id] = doc, new
        m = res["modal"]
        judged = ("-" if not m else ", ".join(f"{n} {h['judgement']} ({h['chi2']:.1f})"
                                               for n, h in m["hypotheses"].items()) or "-")
        stat = (res.get("note", "-") if not m else
                f"{m['chi2']:.1f} / {m['dof']} (p {m['p_value']:.2g})")
        rows.append(f"| {case.id} | {doc['outcome']['kind']} | {res['outcome']['kind']} "
                    f"{', '.join(c['name'] for c in res['outcome']['candidates'])} | {stat} | "
                    f"{judged} |")
        print(rows[-1], flush=True)
    print("\n| case | band energies | with the modes | modal chi2 / terms | candidates |")
    print("|---|---|---|---|---|")
    print("\n".join(rows))
    for label, docs in (("band energies", before), ("with the modes", after)):
        cases = [c for c in CASES if c.id in docs]
        ins = [c for c in cases if c.kind == "in"]
        nos = [c for c in cases if c.kind == "none"]
        outs = [c for c in cases if c.kind == "out"]
        print(f"{label}: right cause {sum(right_cause(c, docs[c.id]) for c in ins)}/{len(ins)}"
              f"; false causes {sum(false_cause(docs[c.id]) for c in nos)}/{len(nos)}; "
              f"`none` on no-effect bags "
              f"{sum(docs[c.id]['outcome']['kind'] == 'none' for c in nos)}/{len(nos)}; "
              f"out of family honest {sum(honest_out(docs[c.id]) for c in outs)}/{len(outs)}")
    print(f"{len(rows)} cases in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

