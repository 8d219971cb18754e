"""Benchmark: RPC drive iteration of the coach on the rig (README performance table).

Measured bag: ``--measured known-drive`` (default) -- the coach itself driven on the rig by a
known road-like drive (:mod:`coach_rig_ros.iteration.synthetic`: white velocity 0.5-30 Hz
integrated, 4 mm rms vertical, 1 mm rms longitudinal/lateral), its 54 recorded channels written
to a rosbag2 bag and read back; ``--measured vpg`` -- the nominal coach driven over the virtual
proving ground (``synth.synthesize``: tyres, track, sensor noise), where the rig cannot
reproduce the free vehicle exactly. Targets: the 32 recorded accelerations. Variants
(``--modes``): ``displacement`` (every actuator in displacement); ``pairwise`` (the layout's
force pairs, ``config/rig.yaml``: 10ch -- RL_X, RR_X hold a force [N] against FL_X, FR_X, the
lateral actuators stay in displacement; 11ch -- also FL_Y against FR_Y, the opposing lateral
pair on the front axle); ``<mode>+forces`` -- the lateral/longitudinal spindle
forces of the driven directions join the targets (``response_scaling: target_rms``). For each
variant the iteration runs from the identification to the stop (mean TDDI <= 0.05 or 10
iterations) and the benchmark reports

* iterations needed, final mean / max TDDI and mean Drel of the 32 target accelerations,
* TDDI of the lateral/longitudinal spindle forces of the final drive (targets only in the
  ``+forces`` variants),

beside the thesis (rig iteration: mean TDDI 0.101 after 36 iterations, mean Drel 0.94) and the
goals (mean TDDI <= 0.05, every channel <= 0.3, <= 10 iterations; Drel 0.9-1.1; spindle-force
TDDI <= 0.3 with pairwise control). With ``--limit`` every variant is followed by its
reachable limit (:mod:`coach_rig_ros.iteration.limit`, with the variant's own config and
its final FRF): the linear floor (least-squares drive line by line through the FRF), that
drive played through the plant, the nonlinear limit (the RPC loop on the plant to
convergence, no cap) and the ratio of the iteration's mean TDDI to the nonlinear limit
(goal <= 1.1). With ``--sysid`` it also prints the system-identification timing of
``benchmarks/sysid.py`` (ours vs naive per-pair ``csd``, same run). The faster profile of the
README's drive-iteration table is ``--config-overrides '{"response_scaling": "target_rms",
"inverse": {"epsilon": 1e-4}}'``.

Run: ``python benchmarks/iteration.py`` (default coach: config body mesh, 170 CB modes, 10ch);
``--rig 11ch --modes pairwise,pairwise+forces,displacement``; ``--measured vpg``;
``--element-length 1.0 --cb-modes 60`` for the coarse test model.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from coach_rig_ros.bags import read_bag, write_bag
from coach_rig_ros.channels import load_catalog
from coach_rig_ros.iteration.inverse import band_limit
from coach_rig_ros.iteration.job import deep_update, load_iteration_config
from coach_rig_ros.iteration.limit import reachable_limit
from coach_rig_ros.iteration.plants import vehicle_plant
from coach_rig_ros.iteration.rpc import RPCIteration, relative_damage
from coach_rig_ros.iteration.synthetic import RoadLikeDrive, known_drive_targets, road_like_drive
from coach_rig_ros.rig.layout import load_layout
from coach_rig_ros.signals.tddi import tddi
from coach_rig_ros.simulation import ModelSpec, build_simulator, play_on_rig, rig_inputs_for
from coach_rig_ros.timehistory import TimeHistory

FS = 512.0
THESIS = {"mean_tddi": 0.101, "iterations": 36, "mean_drel": 0.94}
WHEEL_PREFIX = {"FL": "FFAV", "FR": "FFAH", "RL": "FDAV", "RR": "FDAH"}


def horizontal_spindle_forces(layout_name: str) -> tuple[str, ...]:
    """Lateral/longitudinal spindle forces in the driven spindle directions of the layout
    (10ch: FFAVX FFAHX FFAHY FDAVX FDAHX FDAHY; an undriven direction's force is ~0 on the
    rig and has no meaningful TDDI)."""
    return tuple(WHEEL_PREFIX[n[:2]] + n[-1] for n in load_layout(layout_name).names
                 if n[-1] in "XY")


def run_mode(sim: object, measured: TimeHistory, variant: str, noise_rms: float,
             force_noise_rms: float, max_iterations: int,
             overrides: dict[str, object] | None = None, rig: str = "10ch",
             limit: bool = False) -> dict[str, object]:
    """One iteration run. ``variant`` is a control mode, optionally ``+forces``: the six
    lateral/longitudinal spindle forces join the 32 accelerations as targets (responses
    scaled by their target RMS, as mixed units need)."""
    mode, _, extra = variant.partition("+")
    if extra not in ("", "forces"):
        raise SystemExit(f"--modes: unknown variant {variant!r} (<control>[+forces])")
    layout = load_layout(rig)
    forces = horizontal_spindle_forces(rig)
    acc = list(load_catalog().resolve("accelerations"))
    target = measured.select(acc + (list(forces) if extra else []))
    units = layout.drive_units(mode)
    rms = [force_noise_rms if u == "N" else noise_rms for u in units]
    cfg = load_iteration_config(None, deep_update(
        dict(overrides or {}), {"n_drives": layout.n_channels, "noise": {"rms": rms},
                                "max_iterations": max_iterations,
                                **({"response_scaling": "target_rms"} if extra else {})}))
    plant = vehicle_plant(layout, mode, FS, sim, target.names)
    t0 = time.perf_counter()
    it = RPCIteration(plant, target.data, cfg, channels=target.names, drel=relative_damage)
    res = it.run()
    wall = time.perf_counter() - t0
    lim = None
    if limit:  # floors with the final FRF of the iteration (module docstring of limit.py)
        t1 = time.perf_counter()
        lim = reachable_limit(target.data, cfg, res.frf, plant=plant, channels=target.names)
        lim_s = time.perf_counter() - t1
    best = min((r for r in res.history.records if r.accepted), key=lambda r: r.mean_tddi)
    n_acc = len(acc)  # statistics of the 32 accelerations (the first targets)
    acc_tddi = np.asarray(best.tddi[:n_acc])
    # all channels of the best drive (the spindle forces are targets only in +forces)
    out, report = play_on_rig(sim, layout, mode, res.drive, FS)
    cols_m = [measured.names.index(c) for c in forces]
    cols_s = [out.names.index(c) for c in forces]
    band = cfg.inverse.band
    g_force = tddi(band_limit(measured.data[:, cols_m], FS, band),
                   band_limit(out.data[:, cols_s], FS, band))
    return {"mode": variant, "status": res.status, "iterations": best.iteration,
            "runs": len(res.history.records), "mean_tddi": float(np.mean(acc_tddi)),
            "max_tddi": float(np.max(acc_tddi)),
            "max_channel": acc[int(np.nanargmax(acc_tddi))],
            "mean_drel": float(np.mean(best.drel[:n_acc])) if best.drel else math.nan,
            "coherence": res.history.mean_coherence, "force_tddi": dict(
                zip(forces, (float(v) for v in g_force), strict=True)),
            "limit_violations": len(report.violations), "seconds": wall, "_out": out,
            "drive_rms": dict(zip(layout.names, (float(v) for v in res.drive.std(axis=0)),
                                  strict=True)),
            "history": [(r.iteration, r.mean_tddi, r.accepted) for r in res.history.records],
            "limit": None if lim is None else {
                "linear": float(np.mean(lim.linear[:n_acc])),
                "linear_max": float(np.max(lim.linear[:n_acc])),
                "plant": float(np.mean(lim.plant[:n_acc])) if lim.plant else math.nan,
                "nonlinear": float(np.mean(lim.nonlinear[:n_acc])) if lim.nonlinear
                else math.nan,
                "nonlinear_max": float(np.max(lim.nonlinear[:n_acc])) if lim.nonlinear
                else math.nan,
                "runs": lim.nonlinear_runs, "converged": lim.converged, "seconds": lim_s,
                "history": lim.nonlinear_history}}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--element-length", type=float, default=None, help="mesh size [m]")
    p.add_argument("--cb-modes", type=int, default=170)
    p.add_argument("--duration", type=float, default=60.0, help="measured record [s]")
    p.add_argument("--noise-rms", type=float, default=0.00125,
                   help="identification noise of the displacement actuators [m]")
    p.add_argument("--force-noise-rms", type=float, default=4000.0,
                   help="identification noise of the force actuators (pairwise) [N]")
    p.add_argument("--measured", choices=("known-drive", "vpg"), default="known-drive",
                   help="measured bag: the coach on the rig with a known road-like drive, or "
                        "the nominal coach on the virtual proving ground (synth.synthesize)")
    p.add_argument("--max-iterations", type=int, default=10)
    p.add_argument("--rig", choices=("10ch", "11ch"), default="10ch", help="rig layout")
    p.add_argument("--config-overrides", default="{}",
                   help="JSON merged into the iteration config (e.g. inverse.epsilon)")
    p.add_argument("--modes", default="displacement,pairwise")
    p.add_argument("--limit", action="store_true",
                   help="also compute the reachable limit (linear least-squares drive and "
                        "the RPC loop on the plant to convergence, iteration/limit.py) of "
                        "every variant")
    p.add_argument("--sysid", action="store_true", help="also run benchmarks/sysid.py timing")
    a = p.parse_args(argv)

    t0 = time.perf_counter()
    sim = build_simulator(ModelSpec(element_length=a.element_length, cb_modes=a.cb_modes,
                                    rig_inputs=rig_inputs_for(a.rig)))
    print(f"model: element length {a.element_length or 'config'}, {a.cb_modes} CB modes, "
          f"{sim.assembly.n_dof} dof, built in {time.perf_counter() - t0:.1f} s")  # type: ignore[attr-defined]
    layout = load_layout(a.rig)
    with tempfile.TemporaryDirectory() as tmp:
        if a.measured == "vpg":
            from coach_rig_ros.synth.synthesize import synthesize

            bag = synthesize(Path(tmp) / "measured", duration_s=a.duration, model_spec=ModelSpec(
                element_length=a.element_length, cb_modes=a.cb_modes), fidelity="exact")
            what = "nominal coach on the virtual proving ground (default track, tyres, noise)"
        else:
            drive = road_like_drive(layout, FS, RoadLikeDrive(duration=a.duration, seed=1))
            bag = write_bag(Path(tmp) / "measured", {"/measured/sensors": known_drive_targets(
                sim, layout, drive, FS)})
            what = "known road-like drive on the rig (4 mm rms vertical, 1 mm horizontal)"
        measured = read_bag(bag)
    print(f"measured bag: {len(measured.names)} channels, {a.duration:g} s, {what}")
    results = [run_mode(sim, measured, m.strip(), a.noise_rms, a.force_noise_rms,
                        a.max_iterations, json.loads(a.config_overrides), a.rig, a.limit)
               for m in a.modes.split(",") if m.strip()]

    print("\n32 target accelerations (best accepted iteration):")
    print(f"{'':28s} {'iters':>5s} {'mean TDDI':>10s} {'max TDDI':>9s} {'mean Drel':>9s} "
          f"{'coh':>5s} {'time':>7s}")
    print(f"{'thesis (Bladh 2012)':28s} {THESIS['iterations']:5d} "
          f"{THESIS['mean_tddi']:10.3f} {'-':>9s} {THESIS['mean_drel']:9.2f}")
    print(f"{'goal':28s} {'<=10':>5s} {'<=0.05':>10s} {'<=0.3':>9s} {'0.9-1.1':>9s}")
    for r in results:
        print(f"{r['mode'] + ' (' + str(r['status']) + ')':28s} {r['iterations']:5d} "
              f"{r['mean_tddi']:10.4f} {r['max_tddi']:9.3f} {r['mean_drel']:9.3f} "
              f"{r['coherence']:5.3f} {r['seconds']:6.0f}s   max at {r['max_channel']}")
    for r in results:
        lim = r["limit"]
        if lim is None:
            continue
        print(f"{'  limit, linear (LS drive)':28s} {'':>5s} {lim['linear']:10.4f} "  # type: ignore[index]
              f"{lim['linear_max']:9.3f}")  # type: ignore[index]
        print(f"{'  LS drive through the plant':28s} {'':>5s} {lim['plant']:10.4f}")  # type: ignore[index]
        print(f"{'  limit, nonlinear (plant)':28s} {lim['runs']:5d} {lim['nonlinear']:10.4f} "  # type: ignore[index]
              f"{lim['nonlinear_max']:9.3f} {'':9s} {'':5s} {lim['seconds']:6.0f}s   "  # type: ignore[index]
              f"{'converged' if lim['converged'] else 'NOT converged'}")  # type: ignore[index]
        ratio = r["mean_tddi"] / lim["nonlinear"]  # type: ignore[index,operator]
        print(f"  {r['mode']}: iteration / nonlinear limit = {ratio:.3f} (goal <= 1.1); limit runs "
              "history: " + ", ".join(f"{g:.4f}" for g in lim["history"]))  # type: ignore[index]
    print("\nlateral/longitudinal spindle forces (not targets), TDDI of the final drive "
          "(goal <= 0.3 with pairwise control):")
    forces = horizontal_spindle_forces(a.rig)
    print(f"{'':14s}" + "".join(f"{c:>8s}" for c in forces))
    for r in results:
        ft = r["force_tddi"]
        print(f"{r['mode']:14s}" + "".join(f"{ft[c]:8.3f}" for c in forces)  # type: ignore[index]
              + f"   (mean {np.mean(list(ft.values())):.3f})")  # type: ignore[attr-defined]
    for r in results:
        print(f"{r['mode']} drive rms: " + ", ".join(
            f"{k} {v * 1e3:.2f} mm" if v < 1.0 else f"{k} {v:.0f} N"
            for k, v in r["drive_rms"].items()))  # type: ignore[attr-defined]
    for r in results:
        print(f"{r['mode']} history (iteration, mean TDDI, accepted): " + ", ".join(
            f"{i}:{g:.3f}{'' if ok else ' rev'}" for i, g, ok in r["history"]))  # type: ignore[attr-defined]
    if a.sysid:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import sysid  # type: ignore[import-not-found]

        print("\nsystem identification (benchmarks/sysid.py):", flush=True)
        argv_saved, sys.argv = sys.argv, [str(Path(sysid.__file__))]
        try:
            sysid.main()
        finally:
            sys.argv = argv_saved
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
