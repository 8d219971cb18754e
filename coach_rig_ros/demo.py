"""``make demo`` / ``coach-rig demo``: the whole story end to end on the bundled default.

1. **Measured data**: the synthesizer drives the *truth* coach over the default proving-ground
   track and writes a measured bag (54 recorded channels, sensor noise). The truth has a
   hidden effect (default: structural damping after the thesis's banded law, expression #2)
   and, in the default ``realistic`` world, differs from the model in form too: manufacturing
   scatter, a finer body mesh, another realisation of the road, the driver's speed, sensor
   installation and DAQ (``config/synth.yaml`` ``world:``). ``fidelity="exact"`` keeps the
   closed world (the model plus the hidden effect).
2. **Simulation**: the *nominal* coach runs the same track in the virtual proving ground (the
   track as the bag's metadata describes it: the model's road, not the truth's).
3. **Graph, correlation**: two ``replay`` nodes play the measured and the simulated bag
   (lock-step) into the ``analyzer`` node over real DDS, which correlates them and writes the
   report; the discrepancy picture names the groups and bands the model gets wrong.
4. **Rig iteration**: the iteration job through the graph -- replay of the measured
   accelerations into the ``iteration`` node, which identifies and iterates the 10-channel rig
   drive through the ``rig`` and ``simulator`` nodes (nominal coach): the rig reproduces the
   targets while the non-target channels keep the model's error.
5. **Diagnosis**: the diagnosis job on a pool of ``worker`` nodes over DDS (``workers``)
   screens and fits every plausible extension and reaches an outcome -- a named cause with
   its parameters, ``none``, ``unexplained`` (where the discrepancy sits) or ``ambiguous`` --
   weighing the realistic world's discrepancy with the model-form budget (the closed world:
   noise-only weights).
6. **Extension, re-run**: a named cause's extended coach runs the track again; its bag is
   replayed into the analyzer beside the measured one (the "after" report), and the
   diagnosis section (``diagnosis.html``) is written next to the first report and linked
   from it.
7. **The extended coach on the rig**: the drive iterated again to the same targets with the
   named cause in the simulator node, both final drives played through their coaches and every
   channel correlated by the analyzer -- the gain where time histories can be compared (on
   the proving ground the road is another realisation; TDDI of two independent realisations
   stays near sqrt(2)): targets, strains, damper strokes (:func:`rig_table`).
8. **Before -> after** table of targets and non-targets (the numbers of ``diagnosis.json``),
   and the outcome scored against the truth sidecar (which the diagnosis never reads): what
   it named rightly, what it missed, what it left unexplained.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from coach_rig_ros.bags import MEASURED_TOPIC, write_bag
from coach_rig_ros.diagnosis.result import before_after_table
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.families import effect_from_dict
from coach_rig_ros.families.base import Effect
from coach_rig_ros.jobs import DiagnosisRequest, IterationRequest, run_diagnosis, run_iteration
from coach_rig_ros.jsonio import json_value
from coach_rig_ros.synth.synthesize import read_truth

DEFAULT_EFFECT = "damping"
SIMULATED_TOPIC = "/coach/sensors"
N_STEPS = 8


def _step(k: int, text: str) -> None:
    print(f"[{k}/{N_STEPS}] {text}", flush=True)


def _correlate_in_graph(measured: Path, simulated: Path, report_dir: Path, run_id: str,
                        domain_id: int) -> object:
    """Replay ``measured`` and ``simulated`` into the analyzer node; its correlation."""
    from coach_rig_ros.graph import Graph, NodeSpec
    from coach_rig_ros.signals.correlation import CorrelationResult

    specs = [NodeSpec("analyzer", ("--out-dir", str(report_dir), "--lockstep-ack", "true",
                                   "--measured-topic", MEASURED_TOPIC,
                                   "--simulated-topic", SIMULATED_TOPIC)),
             NodeSpec("replay", ("--bag", str(measured), "--rate", "0", "--lockstep", "true",
                                 "--publish-clock", "false"), name="replay_measured"),
             NodeSpec("replay", ("--bag", str(simulated), "--rate", "0", "--lockstep", "true",
                                 "--publish-clock", "false", "--run-id", run_id),
                      name="replay_simulated")]
    with Graph(specs, domain_id=domain_id, echo=False, startup_timeout=120) as g:
        codes = g.wait(timeout=900)
    if any(codes.values()):
        raise CoachRigError(f"demo: nodes failed: {codes}")
    return CorrelationResult.from_json((report_dir / "report.json").read_text())


def run_demo(out: Path, duration: float = 30.0, domain_id: int | None = None,
             effect: str = DEFAULT_EFFECT, element_length: float | None = None,
             cb_modes: int | None = None, workers: int = 2, rig_iterations: int = 3,
             fidelity: str = "realistic") -> int:
    from coach_rig_ros.analysis import load_correlation_config
    from coach_rig_ros.diagnosis.discrepancy import RECORD, discrepancy_picture
    from coach_rig_ros.diagnosis.runs import ExtendedRuns
    from coach_rig_ros.diagnosis.setup import resolve_setup
    from coach_rig_ros.simulation import ModelSpec
    from coach_rig_ros.synth.synthesize import synthesize

    t_start = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    if domain_id is None:
        domain_id = 1 + os.getpid() % 100
    os.environ["ROS_DOMAIN_ID"] = str(domain_id)   # every graph and pool below
    cb_modes = ModelSpec().cb_modes if cb_modes is None else cb_modes
    spec = ModelSpec(element_length=element_length, cb_modes=cb_modes)

    t0 = time.perf_counter()
    # realistic: the truth coach differs from the model in form too (scatter, a finer body,
    # another road, sensor installation; config/synth.yaml world:), and the diagnosis weighs
    # that with its model-form budget; exact: the closed world (model + the hidden effect)
    measured = synthesize(out / "measured", duration_s=duration, effects=[effect],
                          model_spec=spec, overwrite=True, fidelity=fidelity)
    _step(1, f"measured bag {measured} from the truth coach (hidden effect: {effect}; "
             f"{fidelity} world; {time.perf_counter() - t0:.0f} s)")

    t0 = time.perf_counter()
    # the setup diagnose resolves (the bag metadata's road): shared simulation cache
    runs = ExtendedRuns(None, spec, resolve_setup(measured, None),  # type: ignore[arg-type]
                        load_correlation_config())
    before = runs.simulate(())
    simulated = write_bag(out / "simulated", {SIMULATED_TOPIC: before}, overwrite=True)
    _step(2, f"nominal coach on the virtual proving ground: {simulated} "
             f"({time.perf_counter() - t0:.0f} s)")

    t0 = time.perf_counter()
    report_dir = out / "report"
    result = _correlate_in_graph(measured, simulated, report_dir, "nominal", domain_id)
    picture = discrepancy_picture(result, config=RECORD)  # type: ignore[arg-type]
    _step(3, f"replayed both into the ROS graph (2 x replay -> analyzer, lock-step, real DDS)"
             f" and correlated in {time.perf_counter() - t0:.0f} s; what the nominal "
             "simulation gets wrong:")
    print(_group_table(result))
    print(picture.summary_text())
    (out / "discrepancy.json").write_text(json.dumps(picture.to_dict(), indent=1,
                                                     default=json_value))

    t0 = time.perf_counter()
    _step(4, f"rig iteration over the ROS graph (replay -> iteration <-> rig <-> simulator, "
             f"{rig_iterations} iterations, 10-channel displacement control):")
    rig = run_iteration(IterationRequest(measured=str(measured), out=str(out / "rig"),
                                         graph=True, max_iterations=rig_iterations,
                                         element_length=element_length, cb_modes=cb_modes))
    print(rig.text())
    _step(4, f"rig iteration done in {time.perf_counter() - t0:.0f} s")

    t0 = time.perf_counter()
    _step(5, f"diagnosis on {workers} worker node(s) over DDS:")
    config = None
    if fidelity == "exact":
        # the closed world: noise-only weights (no model-form budget), as the bag above is
        # the model's own output plus the hidden effect (README: On data the model did not
        # make); the realistic world takes the bundled config with its budget
        closed = out / "closed_world_diagnosis.yaml"
        closed.write_text("diagnosis:\n  budget: {members: 0}\n", encoding="utf-8")
        config = str(closed)
    found = run_diagnosis(DiagnosisRequest(measured=str(measured), out=str(report_dir),
                                           workers=workers, config=config,
                                           element_length=element_length, cb_modes=cb_modes))
    print(found.text())
    doc = json.loads((report_dir / "diagnosis.json").read_text("utf-8"))
    _step(5, f"diagnosis done in {time.perf_counter() - t0:.0f} s: cause {doc['cause']}")

    if doc["effects"]:   # a named cause (none, unexplained, ambiguous adopt nothing)
        t0 = time.perf_counter()
        extended = runs.simulate(tuple(effect_from_dict(e) for e in doc["effects"]))
        sim_after = write_bag(out / "simulated_extended", {SIMULATED_TOPIC: extended},
                              overwrite=True)
        after = _correlate_in_graph(measured, sim_after, out / "report_extended", "extended",
                                    domain_id)
        s0, s1 = result.summary, after.summary  # type: ignore[attr-defined]
        _step(6, f"extended coach re-run and correlated in the graph in "
                 f"{time.perf_counter() - t0:.0f} s: all channels mean TDDI "
                 f"{s0.mean_tddi:.3f} -> {s1.mean_tddi:.3f}, mean |ln Drel| "
                 f"{s0.mean_abs_log_drel:.3f} -> {s1.mean_abs_log_drel:.3f}")
    else:
        _step(6, f"outcome {doc['outcome']['kind']}: nothing adopted, nothing to re-run")

    if doc["effects"]:
        t0 = time.perf_counter()
        _step(7, "the extended coach on the rig: the drive iterated again, through the graph, "
                 "to the same targets with the named cause in the simulator:")
        effects = tuple(effect_from_dict(e) for e in doc["effects"])
        table = rig_comparison(measured, out, spec, effects, rig_iterations, domain_id)
        _step(7, f"both final drives played through their coaches, every channel replayed "
                 f"into the analyzer beside the measured bag ({time.perf_counter() - t0:.0f} s):")
        print(table)
    else:
        _step(7, "no cause named: no extended coach to drive on the rig")

    _step(8, f"before -> after (diagnosis.json, {time.perf_counter() - t_start:.0f} s in "
             "all):")
    print(before_after_table(doc))
    print(score_text(doc, read_truth(measured).effects))
    print(f"report: {report_dir / 'report.html'} (diagnosis: {report_dir / 'diagnosis.html'}"
          + (f"; extended model: {out / 'report_extended' / 'report.html'})"
             if doc["effects"] else ")"))
    return 0


def rig_comparison(measured: Path, out: Path, spec: Any, effects: Sequence[Effect],
                   rig_iterations: int, domain_id: int) -> str:
    """The thesis's protocol for the gain of an extension: the rig drive iterated to the
    measured targets with the extended coach in the simulator (``out/rig_extended``, through
    the graph), then both final drives -- the nominal coach's of ``out/rig`` and this one --
    played through their coaches and every channel correlated against the measured bag by the
    analyzer node; :func:`rig_table` of the two."""
    rig_ext = run_iteration(IterationRequest(
        measured=str(measured), out=str(out / "rig_extended"), graph=True,
        max_iterations=rig_iterations, element_length=spec.element_length,
        cb_modes=spec.cb_modes, effects=tuple(effects)))
    print(rig_ext.text())
    on_rig = [_correlate_in_graph(
        measured, rig_record(spec, effs, job / "drive", out / f"{job.name}_all"),
        out / f"report_{job.name}", job.name, domain_id)
        for effs, job in (((), out / "rig"), (tuple(effects), out / "rig_extended"))]
    return rig_table(*on_rig)


def rig_record(spec: Any, effects: Sequence[Effect], drive_bag: Path, out: Path) -> Path:
    """Every channel of the coach (``spec`` extended by ``effects``) on the rig playing the
    drive in ``drive_bag``, written as a bag on :data:`SIMULATED_TOPIC`."""
    from coach_rig_ros.bags import read_bag
    from coach_rig_ros.rig.layout import load_layout
    from coach_rig_ros.simulation import play_on_rig
    from coach_rig_ros.synth.truth import extended_simulator

    layout = load_layout("10ch")
    drive = read_bag(drive_bag)
    record, _ = play_on_rig(extended_simulator(spec, effects), layout, "displacement",
                            drive.select(list(layout.names)).data, drive.sample_rate)
    return write_bag(out, {SIMULATED_TOPIC: record}, overwrite=True)


RIG_NON_TARGETS = (("strains", "strain"), ("damper strokes", "stroke"))
"""Non-target sets compared on the rig (label, quantity): the body's strains and the damper
strokes. The spindle forces are the rig's boundary (the reaction to the imposed spindle
motion, not the tyre's force on the road: the longitudinal and lateral ones differ by orders
of magnitude) and are left out of that comparison."""


def rig_table(nominal: Any, extended: Any) -> str:
    """Targets and the non-target sets of :data:`RIG_NON_TARGETS` on the rig -- the nominal and
    the extended coach each driven to the measured targets -- from the analyzer's correlations
    of every channel: what the extension gains where the time histories can be compared (the
    thesis's protocol)."""
    from coach_rig_ros.channels import load_catalog
    from coach_rig_ros.diagnosis.discrepancy import RECORD, discrepancy_picture
    from coach_rig_ros.diagnosis.metrics import metrics, relative_gain

    cat = load_catalog()
    rows = [f"  {'on the rig':15s} {'metric':18s} {'nominal':>9s} {'extended':>9s} "
            f"{'gain':>7s}"]
    for i, (label, quantity) in enumerate((("targets", ""), *RIG_NON_TARGETS)):
        kept = [n for n in nominal.names if n in cat and cat[n].quantity == quantity]
        before = metrics(nominal, discrepancy_picture(nominal, config=RECORD), kept)
        after = metrics(extended, discrepancy_picture(extended, config=RECORD), kept)
        key = "targets" if i == 0 else "non_targets"
        b, a, gain = getattr(before, key), getattr(after, key), relative_gain(before, after)[key]
        for name, metric in (("mean TDDI", "mean_tddi"), ("max TDDI", "max_tddi"),
                             ("median |ln Drel|", "median_abs_log_drel")):
            g = gain.get(metric)
            rows.append(f"  {label:15s} {name:18s} {getattr(b, metric):9.3f} "
                        f"{getattr(a, metric):9.3f} "
                        + (f"{100 * g:6.0f}%" if g is not None and math.isfinite(g) else ""))
    return "\n".join(rows)


def expected_hypothesis(effect: Effect) -> str:
    """The hypothesis name that names ``effect`` rightly: its family, with the region of a
    joint or the triad of a rotated sensor (``joint:rear_overhang``, ``sensor:ACDOV``)."""
    where = dict(effect.params)
    for key in ("region", "location"):
        if key in where:
            return f"{effect.family}:{where[key]}"
    return effect.family


def parameter_coverage(doc: dict[str, Any], hidden: Sequence[Effect]) -> list[str]:
    """Per fitted parameter of a named cause that a hidden effect of the same family also has
    (``r1`` of ``damping:banded`` and of the hidden ``damping``): the value, its 95 % interval
    (+- 1.96 std) and whether that covers the hidden value. A truth on another mesh or with
    scatter is not exactly the model's parameter, so a miss is a finding, not a rounding."""
    outcome = doc["outcome"]
    if outcome["kind"] != "cause" or "+" in outcome["candidates"][0]["name"]:
        return []   # a pair's parameters are not told apart by family here
    family = outcome["candidates"][0]["name"].split(":")[0]
    truth = {k: v for e in hidden if e.family == family for k, v in e.params
             if isinstance(v, float | int)}
    out = []
    for name, p in doc.get("parameters", {}).items():
        if name not in truth or p["std"] is None:
            continue
        lo, hi = p["value"] - 1.96 * p["std"], p["value"] + 1.96 * p["std"]
        covers = lo <= truth[name] <= hi
        out.append(f"{name} = {p['value']:.4g}, 95 % {lo:.4g} .. {hi:.4g} ({p['interval']}): "
                   f"hidden {truth[name]:.4g} {'covered' if covers else 'NOT covered'}")
    return out


def score_text(doc: dict[str, Any], hidden: Sequence[Effect]) -> str:
    """The diagnosis ``doc`` scored against the hidden effects (the truth sidecar, which the
    diagnosis never reads): which it named rightly, which it missed, what it named that was
    not hidden. A hypothesis names an effect when its family (and region / triad) agrees,
    refinements included (``damping:banded`` names ``damping``); ``ambiguous`` counts where
    the hidden one is among its names."""
    outcome = doc["outcome"]
    named = ([c["name"] for c in outcome["candidates"]]
             if outcome["kind"] in ("cause", "ambiguous") else [])
    parts = [p for n in named for p in n.split("+")]
    expected = [expected_hypothesis(e) for e in hidden]

    def names(exp: str, part: str) -> bool:
        return part == exp or (":" not in exp and part.split(":")[0] == exp)

    right = [x for x in expected if any(names(x, p) for p in parts)]
    missed = [x for x in expected if x not in right]
    wrong = [p for p in parts if not any(names(x, p) for x in expected)]
    lines = [f"hidden (truth sidecar, for scoring only): "
             f"{', '.join(e.text() for e in hidden) or 'nothing'}; outcome {outcome['kind']}"]
    if right:
        lines.append(f"  named rightly: {', '.join(right)}")
        lines += [f"  {line}" for line in parameter_coverage(doc, hidden)]
    if missed:
        lines.append(f"  not named: {', '.join(missed)}")
    if wrong and outcome["kind"] == "cause":
        lines.append(f"  named but not hidden: {', '.join(wrong)}")
    if outcome["kind"] == "unexplained":
        lines.append("  left unexplained: beyond the model-form budget, and no extension "
                     "explains it within it (where it sits: above)")
    return "\n".join(lines)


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
