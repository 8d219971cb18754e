"""``coach-rig``: the command-line interface (offline core and graph control).

Verbs import their modules lazily, so ``coach-rig --help`` and the offline verbs need no ROS
runtime. Errors of this project (:class:`~coach_rig_ros.errors.CoachRigError`) are printed as
one line naming the file/key/channel, with exit code 2.
"""

from __future__ import annotations

import argparse
import json
import shlex
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

from coach_rig_ros.cliargs import effect_args, model_args, positive_int
from coach_rig_ros.errors import CoachRigError

Handler = Callable[[argparse.Namespace], int]


# ------------------------------------------------------------------------------ verbs
def _cmd_channels(a: argparse.Namespace) -> int:
    from coach_rig_ros.channels import load_catalog

    cat = load_catalog(a.catalog)
    names = cat.resolve(a.select)
    print(f"{'name':10s} {'quantity':12s} {'unit':5s} dir  rec  location [m]          description")
    for n in names:
        c = cat[n]
        loc = ", ".join(f"{v:5.2f}" for v in c.location)
        print(f"{c.name:10s} {c.quantity:12s} {c.unit:5s} {c.direction:3s}  "
              f"{'yes' if c.recorded else 'no ':3s}  [{loc}]  {c.description}")
    print(f"{len(names)} channels ({cat.source})")
    return 0


def _cmd_bag_info(a: argparse.Namespace) -> int:
    from coach_rig_ros.bags import bag_info, read_topics

    info = bag_info(a.bag)
    print(f"bag:       {info.path}")
    print(f"duration:  {info.duration_s:.3f} s   messages: {info.message_count}")
    for k, v in info.custom_data.items():
        print(f"custom:    {k} = {v}")
    data = read_topics(a.bag, allow_nonfinite=True)
    for t in info.topics:
        print(f"topic:     {t.name}  [{t.msgtype}]  {t.message_count} msgs  {t.rihs01}")
        th = data.get(t.name)
        if th is not None:
            print(f"           {len(th.names)} channels, {th.n_samples} samples at "
                  f"{th.sample_rate:g} Hz ({th.duration:.2f} s)")
    return 0


def _cmd_bag_noise(a: argparse.Namespace) -> int:
    from coach_rig_ros.bags import MEASURED_TOPIC, write_bag
    from coach_rig_ros.channels import load_catalog
    from coach_rig_ros.sample_data import random_channels

    if a.rig:   # a rig drive: the layout's actuator channels, identification-style noise
        import dataclasses

        from coach_rig_ros.iteration.noise import NoiseConfig, noise_drive
        from coach_rig_ros.rig.layout import load_layout
        from coach_rig_ros.timehistory import TimeHistory

        if a.channels != "all":
            raise CoachRigError("bag noise: --rig writes the layout's actuator channels; "
                                "--channels is for sensor bags")
        layout = load_layout(a.rig)
        units = layout.drive_units(a.control)
        cfg = NoiseConfig(duration=a.duration, rms=(a.drive_rms,), seed=a.seed,
                          spectrum="pink")
        rms = [cfg.force_rms if u == "N" else a.drive_rms for u in units]
        x = noise_drive(dataclasses.replace(cfg, rms=tuple(rms)), layout.n_channels, a.rate)
        names: tuple[str, ...] = tuple(layout.names)
        th = TimeHistory(names, tuple(units), a.rate, x, source=f"noise_drive(seed={a.seed})")
        topic = a.topic or "/rig/drive"
    else:
        names = load_catalog().resolve(a.channels)
        th = random_channels(a.duration, a.rate, names, seed=a.seed)
        topic = a.topic or MEASURED_TOPIC
    write_bag(a.out, {topic: th}, block_size=a.block_size, overwrite=a.overwrite)
    print(f"wrote {a.out}: {len(names)} channels x {th.n_samples} samples at {a.rate:g} Hz")
    return 0


def _cmd_import(a: argparse.Namespace) -> int:
    from coach_rig_ros.bags import MEASURED_TOPIC, write_bag
    from coach_rig_ros.channels import load_catalog
    from coach_rig_ros.formats.importer import import_mapped, name_list
    from coach_rig_ros.formats.mapping import load_mapping
    from coach_rig_ros.rig.layout import load_layout

    cat = load_catalog()
    required = cat.resolve(a.require) if a.require else ()
    # known channels: the catalog's sensors and the rig's actuators (drive / displacement files)
    known = {c.name: c.unit for c in cat.channels}
    for layout in ("10ch", "11ch"):
        known.update(dict.fromkeys(load_layout(layout).names, "m"))
    directions = {c.name: "stroke" if c.quantity == "stroke" else c.direction
                  for c in cat.channels}
    result = import_mapped(a.files, load_mapping(a.map) if a.map else None, known,
                           rate=a.rate, required=required, catalog_directions=directions)
    if result.unmapped:
        print(f"unmapped source channels (not imported): {name_list(result.unmapped)}")
    out = result.history
    write_bag(a.out, {a.topic: out}, overwrite=a.overwrite,
              custom_data={"imported_from": ", ".join(str(f) for f in a.files)})
    print(f"wrote {a.out}: {len(out.names)} channels x {out.n_samples} samples at "
          f"{out.sample_rate:g} Hz (topic {a.topic or MEASURED_TOPIC})")
    return 0


def _cmd_export(a: argparse.Namespace) -> int:
    from coach_rig_ros.bags import read_bag
    from coach_rig_ros.formats.importer import export

    th = read_bag(a.bag, topic=a.topic or None,
                  channels=[c for c in a.channels.split(",") if c] or None)
    path = export(th, a.out, a.format, data_type=a.rpc_data_type,
                  byte_order=">" if a.rpc_format == "BINARY_IEEE_BIG_END" else "<")
    print(f"wrote {path}: {len(th.names)} channels x {th.n_samples} samples")
    return 0


def _cmd_analyze(a: argparse.Namespace) -> int:
    from coach_rig_ros.analysis import analyze, load_correlation_config
    from coach_rig_ros.bags import read_bag

    measured = read_bag(a.measured, topic=a.measured_topic or None)
    simulated = read_bag(a.simulated, topic=a.simulated_topic or None)
    res = analyze(measured, simulated, load_correlation_config(a.config), a.channels or None,
                  a.out)
    s = res.result.summary
    print(f"{s.n_channels} channels: mean TDDI {s.mean_tddi:.3f} (max {s.max_tddi:.3f} "
          f"{s.max_tddi_channel}), {s.n_tddi_ok} <= {res.result.config.tddi_target:g}; mean "
          f"Drel {s.mean_drel:.3f}, {s.n_drel_in_band} in "
          f"{res.result.config.drel_band[0]:g}-{res.result.config.drel_band[1]:g}")
    print(f"report: {res.report_html}")
    return 0


def _cmd_simulate(a: argparse.Namespace) -> int:
    from coach_rig_ros.bags import read_bag, write_bag
    from coach_rig_ros.simulation import ModelSpec, parse_damping, simulate
    from coach_rig_ros.synth.truth import extended_simulator

    spindle = read_bag(a.spindle, topic=a.topic or None)
    spec = ModelSpec(body_config=a.body, element_length=a.element_length,
                     cb_modes=a.cb_modes, damping=parse_damping(a.damping),
                     vehicle_config=a.vehicle, cache_dir=a.cache_dir)
    out = simulate(extended_simulator(spec, a.effect), spindle, a.block_size)
    write_bag(a.out, {"/coach/sensors": out}, overwrite=a.overwrite)
    print(f"wrote {a.out}: {len(out.names)} channels x {out.n_samples} samples "
          f"({out.duration:.1f} s at {out.sample_rate:g} Hz)")
    return 0


def _cmd_study_modes(a: argparse.Namespace) -> int:
    from coach_rig_ros.simulation import ModelSpec, parse_damping
    from coach_rig_ros.studies.modes import run_modes_study, write_modes_study

    counts = [int(x) for x in a.modes.split(",") if x.strip()]
    spec = ModelSpec(element_length=a.element_length, damping=parse_damping(a.damping))
    study = run_modes_study(counts, spec, duration_s=a.duration, seed=a.seed)
    png = write_modes_study(study, a.out, n_plot=a.plot)
    for v in study.variants:
        print(f"{v.n_fixed_modes:4d} fixed-interface modes (to {v.cutoff_hz:5.1f} Hz): "
              f"{v.n_body_modes} body modes")
    print(f"most affected channels: {', '.join(study.ranked[:a.plot])}")
    print(f"figure: {png}")
    return 0


def _cmd_model_info(a: argparse.Namespace) -> int:
    from coach_rig_ros.errors import CoachRigError
    from coach_rig_ros.simulation import ModelSpec
    from coach_rig_ros.structure.info import model_info_text
    from coach_rig_ros.studies.vehicle_info import vehicle_info_text

    print(model_info_text(a.body, a.element_length, a.cb_modes or None, a.cache_dir,
                          n_modes=a.modes), flush=True)
    if a.no_vehicle:
        return 0
    spec = ModelSpec(body_config=a.body, element_length=a.element_length,
                     cb_modes=a.cb_modes or ModelSpec().cb_modes, cache_dir=a.cache_dir)
    try:
        print(vehicle_info_text(spec, a.speed_kmh))
    except CoachRigError as exc:  # the body's part above stands; say why the coach's does not
        print(f"vehicle: not assembled with this body: {exc} (--no-vehicle skips this part)")
    return 0


def _cmd_model_import(a: argparse.Namespace) -> int:
    from coach_rig_ros.structure import nastran

    if a.bdf.lower().endswith((".yaml", ".yml")):  # a body YAML written by --out
        model, cfg = nastran.load_nastran_body(a.bdf)
        print(nastran.import_report(model, n_modes=a.modes))
        for name, gid in cfg.interface.items():
            print(f"interface {name}: GRID {gid}")
        for name, g in cfg.gauges.items():
            print(f"gauge {name}: element {g.element} {g.surface}")
        return 0
    interface = {}
    for item in filter(None, (a.interface or "").split(",")):
        name, _, grid = item.partition("=")
        if not grid.strip().isdigit():
            raise CoachRigError(f"--interface: {item!r} is not NAME=GRID")
        interface[name.strip()] = int(grid)
    model = nastran.import_bdf(a.bdf, units=a.units, mass=a.mass)
    nastran.interface_nodes(model, interface.values())
    print(nastran.import_report(model, n_modes=a.modes))
    if a.out:
        out = nastran.write_nastran_body(a.out, a.bdf, a.units, a.mass, interface)
        print(f"body YAML: {out}")
    return 0


def _cmd_model_export(a: argparse.Namespace) -> int:
    from coach_rig_ros.structure.bodyinwhite import build_body, load_body_config
    from coach_rig_ros.structure.nastran import export_body_bdf

    overrides = {} if a.element_length is None else {"element_length": a.element_length}
    body = build_body(load_body_config(a.body, **overrides))
    out = export_body_bdf(body, a.out)
    print(f"{out}: {body.n_nodes} GRID, {body.n_elements} CBEAM, {body.mass:.1f} kg, "
          f"{len(body.point_names)} attachment points (listed as comments)")
    return 0


def _cmd_iterate(a: argparse.Namespace) -> int:
    from coach_rig_ros.jobs import IterationRequest, run_iteration

    outcome = run_iteration(IterationRequest(
        measured=a.measured, out=a.out, plant=a.plant, targets=a.targets,
        element_length=a.element_length, cb_modes=a.cb_modes, damping=a.damping,
        cache_dir=a.cache_dir, rig=a.rig, control=a.control, max_iterations=a.max_iterations,
        target_tddi=a.target_tddi, config=a.config,
        overrides=json.loads(a.config_overrides) if a.config_overrides else {},
        topic=a.topic, graph=a.graph, limit=a.limit, effects=tuple(a.effect)))
    print(outcome.text())
    return 0


def _cmd_diagnose(a: argparse.Namespace) -> int:
    from coach_rig_ros.jobs import DiagnosisRequest, run_diagnosis

    outcome = run_diagnosis(DiagnosisRequest(
        measured=a.measured, out=a.out, mode=a.mode, drive=a.drive, test_log=a.test_log,
        families=tuple(f for f in a.families.split(",") if f), workers=a.workers,
        worker_namespaces=tuple(n for n in a.worker_namespaces.split(",") if n),
        config=a.config, element_length=a.element_length, cb_modes=a.cb_modes,
        cache_dir=a.cache_dir, progress=not a.quiet))
    print(outcome.text())
    return 0


def _node_specs(items: Sequence[str], namespace: str) -> list:
    from coach_rig_ros.graph import NodeSpec

    specs = []
    for item in items:
        words = shlex.split(item)
        if not words:
            raise CoachRigError("empty --node")
        specs.append(NodeSpec(words[0], tuple(words[1:]), namespace=namespace))
    return specs


def _cmd_modal(a: argparse.Namespace) -> int:
    from coach_rig_ros.bags import read_bag
    from coach_rig_ros.conditions import TestConditions, read_bag_conditions, read_test_log
    from coach_rig_ros.modal.measured import (
        bag_modes,
        load_modal_config,
        model_modes_for,
        modes_table,
        pairing_table,
    )
    from coach_rig_ros.modal.pairing import pair_modes
    from coach_rig_ros.report.modal import write_modal_report
    from coach_rig_ros.simulation import ModelSpec

    th = read_bag(a.measured, topic=a.topic or None)
    if a.track:
        cond: TestConditions | None = TestConditions(track=a.track, speed_kmh=a.speed)
    elif a.test_log:
        cond = read_test_log(a.test_log)
    else:
        cond = read_bag_conditions(a.measured)
    config = load_modal_config(a.config)
    channels = [c for c in a.channels.split(",") if c] or None
    bm = bag_modes(th, config, cond, channels)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    print(modes_table(bm))
    model = pairing = None
    if a.model:
        spec = ModelSpec(element_length=a.element_length, cb_modes=a.cb_modes)
        model = model_modes_for(bm, cond, spec, a.speed)
        pairing = pair_modes(bm.oma.modes, model)
        print(pairing_table(pairing, bm, model))
    path = bm.write(out, model, pairing)
    page = write_modal_report(bm, out, model, pairing)
    print(f"modes: {path}; report: {page}")
    return 0


def _cmd_up(a: argparse.Namespace) -> int:
    from coach_rig_ros.graph import Graph

    specs = _node_specs(a.node, a.namespace)
    with Graph(specs, mode="threads" if a.threads else "processes", domain_id=a.domain) as g:
        print(f"graph up: {', '.join(s.label for s in specs)} "
              f"(Ctrl-C to stop)", flush=True)
        try:
            codes = g.wait()
        except KeyboardInterrupt:
            print("stopping", flush=True)
            return 0
    bad = {k: v for k, v in codes.items() if v}
    return 1 if bad else 0


def _cmd_topics(a: argparse.Namespace) -> int:
    from coach_rig_ros.nodes import inspect

    inspect.topics(sys.stdout, a.duration, a.discovery or inspect.DISCOVERY_S)
    return 0


def _cmd_echo(a: argparse.Namespace) -> int:
    from coach_rig_ros.nodes import inspect

    chans = [c for c in (a.channels or "").split(",") if c] or None
    return inspect.echo(a.topic, sys.stdout, chans, a.count, a.timeout)


def _cmd_hz(a: argparse.Namespace) -> int:
    from coach_rig_ros.nodes import inspect

    res = inspect.hz(a.topic, sys.stdout, a.duration)
    return 0 if res["msg_per_s"] > 0 else 1


def _cmd_demo(a: argparse.Namespace) -> int:
    from coach_rig_ros.demo import run_demo

    return run_demo(Path(a.out), duration=a.duration, domain_id=a.domain, effect=a.effect,
                    element_length=a.element_length, cb_modes=a.cb_modes,
                    workers=a.workers, rig_iterations=a.rig_iterations,
                    fidelity=a.fidelity)


# ------------------------------------------------------------------------------ parser
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="coach-rig", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="verb", required=True, metavar="VERB")

    s = sub.add_parser("channels", help="list the channel catalog")
    s.add_argument("--select", default="all",
                   help="all | recorded | accelerations | strokes | forces | strains | A,B,...")
    s.add_argument("--catalog", default=None, help="catalog YAML (default: bundled)")
    s.set_defaults(func=_cmd_channels)

    bag = sub.add_parser("bag", help="bag utilities").add_subparsers(dest="bag_verb",
                                                                     required=True)
    s = bag.add_parser("info", help="topics, channels, duration, type hashes of a bag")
    s.add_argument("bag")
    s.set_defaults(func=_cmd_bag_info)
    s = bag.add_parser("noise", help="write a bag of seeded band-limited noise (test input)")
    s.add_argument("--out", required=True, help="bag directory to write")
    s.add_argument("--duration", type=float, default=60.0, help="[s]")
    s.add_argument("--rate", type=float, default=512.0, help="[Hz]")
    s.add_argument("--channels", default="all", help="catalog selection (keywords or names)")
    s.add_argument("--seed", type=int, default=0, help="noise seed")
    s.add_argument("--rig", default="", help="write a rig drive instead: the actuator channels "
                   "of this layout (10ch | 11ch), pink noise in the band of the iteration's "
                   "identification noise, on /rig/drive")
    s.add_argument("--control", choices=("displacement", "pairwise"), default="displacement",
                   help="with --rig: drive units (pairwise: force actuators in N)")
    s.add_argument("--drive-rms", type=float, default=0.002,
                   help="with --rig: rms of displacement drives [m] (force drives: the "
                        "iteration's force_rms)")
    s.add_argument("--topic", default="", help="topic to write (default: /measured/sensors, "
                   "with --rig /rig/drive)")
    s.add_argument("--block-size", type=int, default=128, help="samples per bag message")
    s.add_argument("--overwrite", action="store_true", help="replace an existing bag")
    s.set_defaults(func=_cmd_bag_noise)

    s = sub.add_parser("import", help="lab files (RPC III, MDF4, CSV, MAT) -> measured bag")
    s.add_argument("files", nargs="+")
    s.add_argument("--out", required=True, help="bag directory to write")
    s.add_argument("--map", default=None, help="mapping YAML: source channel -> catalog channel")
    s.add_argument("--rate", type=float, default=None,
                   help="common sample rate [Hz] (required when the files' rates differ)")
    s.add_argument("--require", default="",
                   help="channels that must be present: accelerations | recorded | A,B,...")
    s.add_argument("--topic", default="/measured/sensors", help="topic to write")
    s.add_argument("--overwrite", action="store_true", help="replace an existing bag")
    s.set_defaults(func=_cmd_import)
    s = sub.add_parser("export", help="bag topic -> RPC III / CSV / MAT file")
    s.add_argument("bag")
    s.add_argument("--out", required=True, help="file (.rsp/.drv/.tim, .csv, .mat)")
    s.add_argument("--format", choices=("rpc3", "csv", "mat"), default=None,
                   help="default: from the extension")
    s.add_argument("--topic", default="", help="topic to export (default: the only one)")
    s.add_argument("--channels", default="", help="catalog selection (default: all)")
    s.add_argument("--rpc-data-type", choices=("SHORT_INTEGER", "FLOATING_POINT"),
                   default="SHORT_INTEGER",
                   help="RPC III DATA_TYPE: int16 with per-channel scale, or IEEE real32")
    s.add_argument("--rpc-format", choices=("BINARY_IEEE_LITTLE_END", "BINARY_IEEE_BIG_END"),
                   default="BINARY_IEEE_LITTLE_END", help="RPC III FORMAT (byte order)")
    s.set_defaults(func=_cmd_export)

    s = sub.add_parser("analyze", help="correlate a simulated bag against a measured bag")
    s.add_argument("--measured", required=True, help="bag of the measured channels")
    s.add_argument("--simulated", required=True, help="bag of the simulated channels")
    s.add_argument("--out", required=True, help="report directory")
    s.add_argument("--channels", default="", help="catalog selection (default: common channels)")
    s.add_argument("--config", default=None, help="correlation YAML (default: bundled)")
    s.add_argument("--measured-topic", default="", help="topic in the measured bag "
                   "(default: the only one)")
    s.add_argument("--simulated-topic", default="", help="topic in the simulated bag "
                   "(default: the only one)")
    s.set_defaults(func=_cmd_analyze)

    s = sub.add_parser("iterate", help="RPC-style drive-signal iteration against a measured bag")
    s.add_argument("--measured", required=True, help="bag with the target responses")
    s.add_argument("--out", required=True, help="job directory (resumes from its checkpoint)")
    s.add_argument("--plant", choices=("vehicle", "rig"), default="vehicle",
                   help="vehicle: rig + coach simulator (targets: sensor channels); rig: the "
                        "actuator chain alone (targets: actuator displacements)")
    s.add_argument("--targets", default="",
                   help="target channels (default: accelerations for vehicle, the actuators "
                        "for rig)")
    model_args(s, damping=True, cache=True)
    s.add_argument("--rig", default="10ch", help="10ch | 11ch")
    s.add_argument("--control", choices=("displacement", "pairwise"), default="displacement",
                   help="rig control: displacement, or pairwise force/displacement")
    s.add_argument("--max-iterations", type=int, default=None,
                   help="stop after this many iterations (default: iteration.yaml)")
    s.add_argument("--target-tddi", type=float, default=None,
                   help="stop at this mean TDDI of the targets (default: iteration.yaml)")
    s.add_argument("--config", default=None, help="iteration YAML (default: bundled)")
    s.add_argument("--config-overrides", default="", help="JSON merged into the config")
    s.add_argument("--topic", default="", help="target topic in the bag")
    g = s.add_mutually_exclusive_group()
    g.add_argument("--graph", action="store_true", help="run through the ROS graph's nodes")
    g.add_argument("--offline", action="store_true", help="run the cores in-process (default)")
    effect_args(s, "extend the coach, e.g. by the cause and parameters a diagnosis named "
                   "(its diagnosis.json effects)")
    s.add_argument("--limit", action="store_true",
                   help="also compute the reachable limit (least-squares drive over the FRF, "
                        "the RPC loop on the plant to convergence): TDDI floors per channel, "
                        "printed, in iteration.json and as lines in convergence.png (offline "
                        "only)")
    s.set_defaults(func=_cmd_iterate)

    s = sub.add_parser("simulate", help="drive the coach simulator with a spindle-motion bag")
    s.add_argument("--spindle", required=True, help="bag of rig actuator displacements [m]")
    s.add_argument("--out", required=True, help="bag to write (topic /coach/sensors)")
    s.add_argument("--body", default=None, help="body YAML (default: bundled)")
    model_args(s, damping=True, cache=True)
    s.add_argument("--vehicle", default=None, help="vehicle YAML (default: bundled)")
    effect_args(s, "extend the coach, e.g. by the cause a diagnosis named")
    s.add_argument("--block-size", type=int, default=128, help="samples per bag message")
    s.add_argument("--topic", default="", help="topic to write (default: /coach/sensors)")
    s.add_argument("--overwrite", action="store_true", help="replace an existing bag")
    s.set_defaults(func=_cmd_simulate)

    study = sub.add_parser("study", help="model studies").add_subparsers(dest="study_verb",
                                                                        required=True)
    s = study.add_parser("modes", help="mode truncation: PSDs of the responses that differ "
                                       "most between body mode counts (thesis 3.3)")
    s.add_argument("--modes", default="100,170,290", help="fixed-interface mode counts")
    s.add_argument("--out", required=True, help="directory for the study's figures and JSON")
    s.add_argument("--duration", type=float, default=60.0, help="[s] of coloured noise")
    model_args(s, cb_modes=False, damping=True)
    s.add_argument("--seed", type=int, default=0, help="noise seed")
    s.add_argument("--plot", type=int, default=4, help="channels to plot")
    s.set_defaults(func=_cmd_study_modes)

    model = sub.add_parser("model", help="the coach model").add_subparsers(dest="model_verb",
                                                                          required=True)
    s = model.add_parser("info", help="the body's mass, CoG, dof count and mode table; the "
                                      "coach's mass, axle loads and modes on the rig and on "
                                      "its tyres")
    s.add_argument("--body", default=None, help="body YAML (default: bundled config/body.yaml)")
    model_args(s, cb_modes=False, cache=True)
    s.add_argument("--cb-modes", type=int, default=0,
                   help="also reduce with this many fixed-interface modes (Craig-Bampton)")
    s.add_argument("--modes", type=positive_int, default=26, help="rows of the mode table")
    s.add_argument("--speed-kmh", type=float, default=None,
                   help="driving speed of the coach-on-its-tyres modes (default: the default "
                        "track's)")
    s.add_argument("--no-vehicle", action="store_true",
                   help="the body only: no coach on the rig and on its tyres")
    s.set_defaults(func=_cmd_model_info)
    s = model.add_parser("import", help="read your own body from Nastran bulk data (BDF): "
                                        "sizes, mass, CoG, constraints, skipped cards, modes")
    s.add_argument("bdf", help="bulk-data deck (INCLUDE files are followed), or a body YAML")
    s.add_argument("--units", default="m-kg-s", choices=["m-kg-s", "mm-t-s"],
                   help="unit system of the deck")
    s.add_argument("--mass", default="deck", choices=["deck", "lumped", "consistent"],
                   help="mass matrix (deck: lumped unless PARAM,COUPMASS > 0, as Nastran)")
    s.add_argument("--modes", type=int, default=12, help="natural frequencies to list")
    s.add_argument("--interface", default=None,
                   help="interface points NAME=GRID,NAME=GRID,… (checked, written to --out)")
    s.add_argument("--out", default=None, help="write a body YAML (deck, units, mass, "
                                               "interface); `model import BODY.yaml` reads it")
    s.set_defaults(func=_cmd_model_import)
    s = model.add_parser("export", help="write the generated beam body as Nastran bulk data")
    s.add_argument("--format", default="bdf", choices=["bdf"], help="output format")
    s.add_argument("--out", required=True, help="output deck")
    s.add_argument("--body", default=None, help="body YAML (default: bundled config/body.yaml)")
    model_args(s, cb_modes=False)
    s.set_defaults(func=_cmd_model_export)

    from coach_rig_ros.synth.cli import register as register_synth

    register_synth(sub)

    s = sub.add_parser("modal", help="operational modal analysis of a bag's accelerations "
                                      "(SSI-cov with stabilisation diagram, EFDD check)")
    s.add_argument("--measured", required=True, help="bag with the acceleration channels")
    s.add_argument("--out", required=True, help="directory for modal.json and the figures")
    s.add_argument("--config", default=None,
                   help="YAML with an 'oma:' mapping (default: bundled config/modal.yaml)")
    s.add_argument("--channels", default="", help="comma-separated channels (default: every "
                   "acceleration channel)")
    s.add_argument("--topic", default="", help="topic in the bag (default: the only one)")
    s.add_argument("--track", default=None, help="proving-ground track whose periodic "
                   "surfaces are excitation harmonics (default: the bag's test conditions)")
    s.add_argument("--speed", type=float, default=None, help="with --track: speed [km/h] "
                   "(default: the track's)")
    s.add_argument("--test-log", default=None, help="YAML test log with the conditions "
                   "when the bag's metadata has none")
    s.add_argument("--model", action="store_true", help="pair the modes with the model's "
                   "(linearised on its tyres at the driven speed, or on the rig) by MAC")
    model_args(s)   # with --model
    s.set_defaults(func=_cmd_modal)

    s = sub.add_parser("diagnose", help="what the simulation gets wrong, why, and the gain of "
                                         "the fitted model extension")
    s.add_argument("--measured", required=True, help="measured bag (e.g. from synthesize)")
    s.add_argument("--out", required=True, help="directory for diagnosis.json")
    s.add_argument("--mode", choices=("vpg", "rig"), default="vpg",
                   help="vpg: measured on the proving ground (track, speed and duration from "
                        "the bag's metadata test.* keys or --test-log); rig: measured on the "
                        "rig playing a known drive")
    s.add_argument("--drive", default=None,
                   help="rig mode: the drive bag the rig played (layout actuator channels, "
                        "e.g. coach-rig iterate's drive; default: test.drive in the bag's "
                        "metadata or the test log)")
    s.add_argument("--test-log", default=None,
                   help="YAML test log with the test conditions (mode, track, speed_kmh, "
                        "duration_s, drive) when the bag's metadata has none")
    s.add_argument("--families", default="",
                   help="effect families to try (default: the plausible ones)")
    s.add_argument("--workers", type=int, default=1,
                   help="N > 1: start N worker nodes and run the independent simulations on "
                        "them over DDS (same numbers as 1)")
    s.add_argument("--worker-namespaces", default="",
                   help="use running worker nodes instead (comma-separated namespaces, e.g. "
                        "on other hosts of the ROS domain; the bag path must be valid there)")
    s.add_argument("--config", default=None, help="diagnosis YAML (default: bundled)")
    model_args(s, cache=True)
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=_cmd_diagnose)

    s = sub.add_parser("up", help="start a set of nodes without ros2 launch")
    s.add_argument("--node", action="append", required=True,
                   help='node and its options, e.g. --node "replay --bag B --lockstep true"')
    s.add_argument("--threads", action="store_true",
                   help="one process, a thread + executor per node (default: processes)")
    s.add_argument("--namespace", default="", help="namespace for every node")
    s.add_argument("--domain", type=int, default=None, help="ROS_DOMAIN_ID")
    s.set_defaults(func=_cmd_up)

    s = sub.add_parser("topics", help="topics, types, publishers, rates")
    s.add_argument("--duration", type=float, default=2.0, help="rate measuring window [s]")
    s.add_argument("--discovery", type=float, default=None,
                   help="listen this long for the graph before listing [s] (default 3.5)")
    s.set_defaults(func=_cmd_topics)
    s = sub.add_parser("echo", help="decoded channel values of a ChannelBlock topic")
    s.add_argument("topic")
    s.add_argument("--channels", default="", help="comma list (default: all)")
    s.add_argument("--count", type=int, default=1, help="messages to print")
    s.add_argument("--timeout", type=float, default=10.0, help="give up after [s]")
    s.set_defaults(func=_cmd_echo)
    s = sub.add_parser("hz", help="message and sample rate of a ChannelBlock topic")
    s.add_argument("topic")
    s.add_argument("--duration", type=float, default=5.0, help="measuring window [s]")
    s.set_defaults(func=_cmd_hz)

    s = sub.add_parser("demo", help="run the main job end to end on the bundled default")
    s.add_argument("--out", default="out/demo", help="directory of the demo's bags and reports")
    s.add_argument("--duration", type=float, default=30.0, help="[s]")
    s.add_argument("--domain", type=int, default=None, help="ROS_DOMAIN_ID (default: "
                   "a free one)")
    s.add_argument("--workers", type=int, default=2, help="diagnosis worker nodes")
    s.add_argument("--rig-iterations", type=int, default=3,
                   help="drive iterations of the rig step")
    s.add_argument("--effect", default="damping",
                   help="hidden effect of the truth coach (see synthesize --list-effects)")
    s.add_argument("--fidelity", choices=("realistic", "exact"), default="realistic",
                   help="measured world: realistic (differs from the model in form too; the "
                   "diagnosis weighs it with its model-form budget) or exact (the closed "
                   "world: the model plus the hidden effect, noise-only weights)")
    model_args(s)
    s.set_defaults(func=_cmd_demo)
    return p


def _sigterm(_signum: int, _frame: object) -> None:
    raise KeyboardInterrupt  # unwinds through Graph contexts, which stop their nodes


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _sigterm)
    try:
        return int(args.func(args))
    except CoachRigError as exc:
        print(f"coach-rig: error: {exc}", file=sys.stderr)
        return 2
    except json.JSONDecodeError as exc:
        print(f"coach-rig: error: invalid JSON argument: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("coach-rig: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
