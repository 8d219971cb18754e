"""The application layer: the jobs the CLI, the demo and scripts run, as requests -> outcomes.

``cli.py`` keeps the parser and maps the arguments to a request; the job functions here do
the work (and own the lifecycles: the ROS graph of an iteration, the worker pool of a
diagnosis), so the demo and other callers run the same jobs without building argv strings.

* :func:`run_iteration` -- drive-signal iteration against a measured bag, offline (the cores
  in this process) or through the ROS graph's nodes; the drive as a bag and an RPC III
  ``drive.drv``, the analyzer's report of the final response.
* :func:`run_diagnosis` -- :func:`~coach_rig_ros.diagnosis.pipeline.diagnose` on a worker pool
  (:func:`diagnosis_pool`), ``diagnosis.json`` and ``diagnosis.html`` written.

Heavy and ROS imports stay inside the functions: importing this module needs neither.
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from coach_rig_ros.errors import CoachRigError

if TYPE_CHECKING:
    from coach_rig_ros.rig.control import ControlMode

MapFn = Callable[..., Any]
RemoteFn = Callable[[dict[str, Any]], dict[str, Any]]


def model_spec(element_length: float | None, cb_modes: int | None, **fields: Any) -> Any:
    """The coach's :class:`~coach_rig_ros.simulation.ModelSpec` of a request: ``cb_modes``
    None is the spec's own default count; ``fields`` the other spec fields."""
    from coach_rig_ros.simulation import ModelSpec

    return ModelSpec(element_length=element_length,
                     cb_modes=ModelSpec().cb_modes if cb_modes is None else cb_modes, **fields)


# ------------------------------------------------------------------------------ iteration
@dataclass(frozen=True)
class IterationRequest:
    """One drive iteration (the ``coach-rig iterate`` options).

    Attributes:
        measured: bag with the target responses; topic: its topic ("" = the only one).
        out: job directory (resumes from its checkpoint).
        plant: ``vehicle`` (rig + coach simulator) or ``rig`` (the actuator chain alone).
        targets: target channels ("" = accelerations for vehicle, actuators for rig).
        element_length, cb_modes, damping, cache_dir: the coach model (ModelSpec fields;
            ``damping`` a law name or ratio as text).
        rig, control: layout (``10ch`` / ``11ch``) and control mode.
        max_iterations, target_tddi: stop rules (None: the config's).
        config: iteration YAML (None: bundled); overrides: merged into it.
        graph: through the ROS graph's nodes (else offline, in this process).
        limit: also compute the reachable limit (offline only).
        effects: model extensions of the coach (:class:`~coach_rig_ros.families.Effect` or
            their text forms, e.g. the cause a diagnosis named: the extended coach is driven
            to the targets); empty: the nominal model.
        progress: show a progress bar.
    """

    measured: str
    out: str
    plant: str = "vehicle"
    targets: str = ""
    element_length: float | None = None
    cb_modes: int | None = None
    damping: str = "adams_default"
    cache_dir: str | None = None
    rig: str = "10ch"
    control: ControlMode = "displacement"
    max_iterations: int | None = None
    target_tddi: float | None = None
    config: str | None = None
    overrides: Mapping[str, Any] = field(default_factory=dict)
    topic: str = ""
    graph: bool = False
    limit: bool = False
    effects: tuple[Any, ...] = ()
    progress: bool = True


@dataclass(frozen=True)
class IterationOutcome:
    """What :func:`run_iteration` produced: the final ``status``, the analyzer's ``summary``
    (report.json), the paths written, the reachable limit (None unless asked) and the best
    mean TDDI of the history."""

    status: str
    summary: dict[str, Any]
    out: Path
    report_html: Path | None
    limit: Any = None
    best_mean_tddi: float | None = None

    def text(self) -> str:
        """The lines ``coach-rig iterate`` prints."""
        s = self.summary
        lines = [f"{self.status}: mean TDDI {s['mean_tddi']:.4f} (max {s['max_tddi']:.4f} "
                 f"{s['max_tddi_channel']}), mean Drel {s['mean_drel']:.3f}",
                 f"drive: {self.out / 'drive'} and {self.out / 'drive.drv'}; history: "
                 f"{self.out / 'iteration.json'}; report: {self.report_html}"]
        lim = self.limit
        if lim is not None:
            lines += ["reachable limit (TDDI floors per channel; linear: least-squares drive "
                      "through the FRF, plant: that drive played, nonlin: iterated on the "
                      f"plant to convergence, {lim.nonlinear_runs} runs, "
                      f"{'converged' if lim.converged else 'NOT converged'}):", lim.table()]
            nl, best = lim.mean_nonlinear, self.best_mean_tddi
            if best is not None and nl:
                lines.append(f"iteration best mean TDDI {best:.4f} = {best / nl:.3f} x the "
                             f"nonlinear limit {nl:.4f} (iteration's share {best - nl:.4f}, "
                             f"rig's {nl:.4f})")
        return "\n".join(lines)


class IterationBar:
    """tqdm bar of a graph iteration, fed by the iteration node's status topic."""

    def __init__(self, max_iterations: int, disable: bool = False) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=max_iterations + 1, desc="waiting", unit="it", disable=disable)
        self.shown = -1

    def on_status(self, st: Any) -> None:
        if st.channels:  # the record of a completed iteration
            if st.iteration > self.shown:
                self.bar.update(st.iteration - self.shown)
                self.shown = st.iteration
                self.bar.set_postfix(mean_tddi=f"{st.mean_tddi:.4f}", gain=f"{st.gain:.2f}")
            return
        self.bar.set_description(st.phase)  # a phase change: idle, identification, ..., done
        if st.phase in ("idle", "done", "stopped", "failed") and st.message:
            self.bar.set_postfix_str(st.message[:60])

    def close(self) -> None:
        self.bar.close()


def run_iteration(req: IterationRequest) -> IterationOutcome:
    """Iterate the rig drive for ``req`` (offline or through the graph), export the drive
    (``drive.drv``) and correlate the final response (the analyzer's report)."""
    from coach_rig_ros.bags import read_bag, write_bag
    from coach_rig_ros.families import as_effect
    from coach_rig_ros.formats.importer import export
    from coach_rig_ros.iteration.job import load_iteration_config
    from coach_rig_ros.iteration.plants import select_targets
    from coach_rig_ros.rig.layout import load_layout
    from coach_rig_ros.synth.truth import check_simulator_effects, effects_text

    layout = load_layout(req.rig)
    effects = tuple(as_effect(e) for e in req.effects)
    if effects and req.plant != "vehicle":
        raise CoachRigError("iterate --effect extends the coach: plant 'vehicle' only")
    check_simulator_effects(effects)   # before any graph starts: the nodes would fail later
    measured = read_bag(req.measured, topic=req.topic or None)
    target = select_targets(measured, req.targets, req.plant, layout, str(req.measured))
    overrides: dict[str, Any] = dict(req.overrides)
    overrides.setdefault("n_drives", layout.n_channels)
    if req.max_iterations is not None:
        overrides["max_iterations"] = req.max_iterations
    if req.target_tddi is not None:
        overrides["target_tddi"] = req.target_tddi
    cfg = load_iteration_config(req.config, overrides)
    out = Path(req.out)
    if req.graph and req.limit:
        raise CoachRigError("iterate --limit runs offline only (its nonlinear solve plays "
                            "the model in-process); drop --graph")
    limit = None
    if req.graph:
        from coach_rig_ros.graph import Graph, iteration_specs
        from coach_rig_ros.nodes.inspect import StatusFollower

        out.mkdir(parents=True, exist_ok=True)
        tbag = write_bag(out / "target", {"/measured/sensors": target}, overwrite=True)
        sim_args = (*(("--cb-modes", str(req.cb_modes)) if req.cb_modes is not None else ()),
                    "--damping", str(req.damping),
                    *(("--element-length", str(req.element_length))
                      if req.element_length else ()),
                    *(("--cache-dir", req.cache_dir) if req.cache_dir else ()),
                    *(("--effects", effects_text(effects)) if effects else ()))
        specs = iteration_specs(tbag, out, json.dumps(overrides), layout=req.rig,
                                control=req.control, plant=req.plant, simulator_args=sim_args,
                                config=req.config, targets=target.names)
        with Graph(specs, echo=False, startup_timeout=600) as g:
            bar = IterationBar(cfg.max_iterations, disable=not req.progress)
            with StatusFollower("/iteration/status", bar.on_status):
                try:
                    codes = g.wait(nodes=["iteration", "replay", "analyzer"])
                finally:
                    bar.close()
        if any(codes.values()):
            raise CoachRigError(f"iterate: nodes failed: {codes}")
        status = json.loads((out / "iteration.json").read_text())["status"]
        summary = json.loads((out / "report" / "report.json").read_text())["summary"]
        report_html: Path | None = out / "report" / "report.html"
    else:
        status, summary, report_html, limit = _iterate_offline(req, layout, target, cfg, out,
                                                               effects)
    export(read_bag(out / "drive"), out / "drive.drv")
    best = json.loads((out / "iteration.json").read_text()).get("best_mean_tddi")
    return IterationOutcome(status, summary, out, report_html, limit, best)


def _iterate_offline(req: IterationRequest, layout: Any, target: Any, cfg: Any, out: Path,
                     effects: tuple[Any, ...]) -> tuple[str, dict[str, Any], Path | None, Any]:
    """The offline path of :func:`run_iteration`: the plant in this process."""
    from tqdm import tqdm

    from coach_rig_ros.analysis import analyze
    from coach_rig_ros.bags import read_bag
    from coach_rig_ros.iteration.job import run_job
    from coach_rig_ros.iteration.plants import rig_plant, vehicle_plant
    from coach_rig_ros.simulation import parse_damping, rig_inputs_for
    from coach_rig_ros.synth.truth import extended_simulator

    fs = target.sample_rate
    if req.plant == "rig":
        plant = rig_plant(layout, req.control, fs, target.names)
    else:
        spec = model_spec(req.element_length, req.cb_modes, damping=parse_damping(req.damping),
                          cache_dir=req.cache_dir, rig_inputs=rig_inputs_for(req.rig))
        plant = vehicle_plant(layout, req.control, fs, extended_simulator(spec, effects),
                              target.names)
    bar = tqdm(total=cfg.max_iterations + 1, desc="identification", unit="it",
               disable=not req.progress)

    def progress(phase: str, i: int, m: Mapping[str, float]) -> None:
        bar.set_description(phase)
        if "mean_tddi" in m:
            bar.set_postfix(mean_tddi=f"{m['mean_tddi']:.4f}")

    def limit_progress(run: int, mean_tddi: float) -> None:
        bar.set_description(f"limit (run {run} on the plant)")
        bar.set_postfix(mean_tddi=f"{mean_tddi:.4f}")

    try:
        job = run_job(plant, target, cfg, out, layout.names, layout.drive_units(req.control),
                      callback=progress, after_step=lambda it: bar.update(1),
                      limit=req.limit, limit_callback=limit_progress)
    finally:
        bar.close()
    res = analyze(target, read_bag(out / "response").select(list(target.names)), None, None,
                  out / "report")
    return job.result.status, res.result.to_dict()["summary"], res.report_html, job.limit


# ------------------------------------------------------------------------------ diagnosis
@dataclass(frozen=True)
class DiagnosisRequest:
    """One diagnosis (the ``coach-rig diagnose`` options).

    Attributes:
        measured: measured bag; out: directory for diagnosis.json / diagnosis.html.
        mode: ``vpg`` (proving ground) or ``rig``; drive: the rig's drive bag (rig mode).
        test_log: YAML test log with the test conditions when the bag's metadata has none.
        families: families to try (empty: the plausible ones).
        workers: N > 1: a pool of N worker nodes over DDS; worker_namespaces: running
            workers to use instead.
        config: diagnosis YAML (None: bundled).
        element_length, cb_modes, cache_dir: the coach model (ModelSpec fields).
        progress: show a progress bar.
    """

    measured: str
    out: str
    mode: str = "vpg"
    drive: str | None = None
    test_log: str | None = None
    families: tuple[str, ...] = ()
    workers: int = 1
    worker_namespaces: tuple[str, ...] = ()
    config: str | None = None
    element_length: float | None = None
    cb_modes: int | None = None
    cache_dir: str | None = None
    progress: bool = True


@dataclass(frozen=True)
class DiagnosisOutcome:
    """What :func:`run_diagnosis` produced: the diagnosis, ``diagnosis.json``, the page and the
    pool's log lines."""

    diagnosis: Any
    json_path: Path
    page: Path
    pool_log: tuple[str, ...] = ()

    def text(self) -> str:
        """The lines ``coach-rig diagnose`` prints."""
        d = self.diagnosis
        where = "rig" if d.setup.mode == "rig" else "proving-ground"
        return "\n".join([*(f"pool: {line}" for line in self.pool_log), d.table_text(),
                          f"diagnosis: {self.json_path} ({d.n_runs} {where} runs, "
                          f"{d.seconds:.0f} s); report: {self.page}"])


@contextlib.contextmanager
def diagnosis_pool(workers: int, namespaces: Sequence[str] = (),
                   log: list[str] | None = None) -> Iterator[tuple[MapFn, RemoteFn | None]]:
    """``(map_fn, remote)`` of ``diagnose``: serial in this process for ``workers == 1``
    without ``namespaces``; else a DDS pool of worker nodes (started here, one per worker, or
    the running ones named) with a thread pool as wide as the pool. The pool's log lines are
    appended to ``log`` when it closes."""
    from concurrent.futures import ThreadPoolExecutor

    if workers < 1:
        raise CoachRigError(f"diagnose: --workers must be >= 1, got {workers}")
    names = [n for n in namespaces if n]
    if workers == 1 and not names:
        yield map, None
        return
    from coach_rig_ros.graph import Graph, NodeSpec
    from coach_rig_ros.nodes.pool import DDSPool

    started = [] if names else [f"/diagnose/w{i + 1}" for i in range(workers)]
    specs = [NodeSpec("worker", ("--lease-s", "2.0"), namespace=ns) for ns in started]
    with contextlib.ExitStack() as stack:
        if specs:
            stack.enter_context(Graph(specs, echo=False))
        pool = stack.enter_context(DDSPool(names or started, lease_s=2.0))
        threads = stack.enter_context(ThreadPoolExecutor(len(pool.workers)))

        def remote(args: dict[str, Any]) -> dict[str, Any]:
            return pool.call("extended_model_correlation", args)

        yield threads.map, remote
        if log is not None:
            log.extend(pool.log)


def run_diagnosis(req: DiagnosisRequest) -> DiagnosisOutcome:
    """Diagnose ``req.measured`` on the pool ``req`` asks for; write ``diagnosis.json`` (the
    schema's form) and ``diagnosis.html`` (the nominal and extended runs re-simulated here,
    cached when the diagnosis ran in this process)."""
    from tqdm import tqdm

    from coach_rig_ros.diagnosis.config import load_diagnosis_config
    from coach_rig_ros.diagnosis.pipeline import diagnose
    from coach_rig_ros.formats.atomic import atomic_write

    if req.drive and req.mode != "rig":
        raise CoachRigError("diagnose: --drive is the rig drive of a rig measurement "
                            "(--mode rig)")
    if req.workers < 1:   # before any output is made
        raise CoachRigError(f"diagnose: --workers must be >= 1, got {req.workers}")
    spec = model_spec(req.element_length, req.cb_modes, cache_dir=req.cache_dir)
    cfg = load_diagnosis_config(req.config) if req.config else None
    out = Path(req.out)
    out.mkdir(parents=True, exist_ok=True)
    bar = tqdm(desc="diagnosis runs", unit="run", disable=not req.progress)

    def progress(n: int, effects: tuple[Any, ...]) -> None:
        bar.set_postfix_str(effects[0].text() if effects else "nominal", refresh=False)
        bar.update(1)

    log: list[str] = []
    try:
        with diagnosis_pool(req.workers, req.worker_namespaces, log) as (map_fn, remote):
            d = diagnose(req.measured, spec, cfg, families=list(req.families) or None,
                         map_fn=map_fn, mode=req.mode, drive=req.drive,
                         test_log=req.test_log, remote=remote, progress=progress)
    finally:
        bar.close()
    path = out / "diagnosis.json"
    with atomic_write(path, "w", encoding="utf-8") as f:
        f.write(json.dumps(d.to_dict(), indent=1, allow_nan=False))
    return DiagnosisOutcome(d, path, _diagnosis_page(d, spec, cfg, out), tuple(log))


def _diagnosis_page(d: Any, spec: Any, cfg: Any, out: Path) -> Path:
    """``diagnosis.html`` of ``d``: the nominal and extended runs re-simulated here (cached
    when the diagnosis ran in this process)."""
    from coach_rig_ros.analysis import load_correlation_config
    from coach_rig_ros.bags import read_bag
    from coach_rig_ros.diagnosis.config import load_diagnosis_config
    from coach_rig_ros.diagnosis.runs import ExtendedRuns
    from coach_rig_ros.report.diagnosis import write_diagnosis_report

    ccfg = load_correlation_config()
    runs = ExtendedRuns(read_bag(d.measured), spec, d.setup, ccfg)
    before = runs.simulate(())
    after = runs.simulate(d.effects) if d.effects else None
    margin = (cfg or load_diagnosis_config()).selection.delta_min
    return write_diagnosis_report(d, runs.measured, before, after, ccfg, out, margin=margin)


__all__ = ["DiagnosisOutcome", "DiagnosisRequest", "IterationBar", "IterationOutcome",
           "IterationRequest", "diagnosis_pool", "model_spec", "run_diagnosis", "run_iteration"]
