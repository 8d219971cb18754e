"""``coach-rig synthesize``: the measured-data synthesizer verb (registered by the main CLI).

::

    coach-rig synthesize --out BAG [--track NAME] [--speed KMH] [--duration S] [--seed N]
                         [--effect FAMILY[:PARAM=VALUE,...]]... [--list-effects]
                         [--element-length M] [--cb-modes N] [--drive DRIVE_BAG]

``--drive``: measure the truth coach on the rig playing that drive instead of the proving
ground (track, speed and duration then come from the drive).
"""

from __future__ import annotations

import argparse
from typing import Any

from coach_rig_ros.cliargs import effect_args, model_args
from coach_rig_ros.simulation import ModelSpec


def _cmd_synthesize(a: argparse.Namespace) -> int:
    from coach_rig_ros.families import list_effects_text, parse_effect
    from coach_rig_ros.synth.synthesize import SynthError, synthesize, truth_path

    if a.list_effects:
        print(list_effects_text(), end="")
        return 0
    if not a.out:
        raise SynthError("synthesize: --out BAG is required (or --list-effects)")
    from coach_rig_ros.simulation import parse_damping

    effects = [parse_effect(t) for t in a.effect]
    spec = ModelSpec(body_config=a.body, element_length=a.element_length, cb_modes=a.cb_modes,
                     damping=parse_damping(a.damping), vehicle_config=a.vehicle)
    out = synthesize(a.out, track=a.track, speed_kmh=a.speed, duration_s=a.duration,
                     seed=a.seed, effects=effects, model_spec=spec, overwrite=a.overwrite,
                     drive=a.drive, fidelity=a.fidelity, world_seed=a.world_seed)
    print(f"wrote {out} (topic /measured/sensors) and {truth_path(out)}; "
          f"{len(effects)} hidden effect(s)")
    return 0


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``synthesize`` verb to the main CLI's subparsers; returns its parser."""
    s = subparsers.add_parser(
        "synthesize", help="measured bag (proving ground, or rig with --drive) from a truth "
                           "coach with hidden effects",
        description="Drive the truth coach (nominal model + hidden effects) over a virtual "
                    "proving-ground track (or play a rig drive into it: --drive), add sensor "
                    "noise, drop the unrecorded channels and write a measured bag "
                    "(/measured/sensors); the effects go to a sidecar <BAG>.truth.json, not "
                    "into the bag.")
    s.add_argument("--out", default=None, help="bag directory to write")
    s.add_argument("--track", default=None, help="track of config/tracks.yaml (default: "
                                                 "config/synth.yaml's)")
    s.add_argument("--speed", type=float, default=None, help="speed [km/h] (default: track's)")
    s.add_argument("--duration", type=float, default=None, help="recorded duration [s]")
    s.add_argument("--seed", type=int, default=None,
                   help="sensor-noise seed (and the world's nuisance draws, unless --world-seed)")
    s.add_argument("--fidelity", choices=("realistic", "exact"), default=None,
                   help="realistic: the truth differs from the model in form (scatter, finer "
                        "body, another road, sensor installation, DAQ; config/synth.yaml "
                        "world:); exact: the closed world (model + hidden effects only)")
    s.add_argument("--world-seed", type=int, default=None,
                   help="seed of the world's nuisance draws (default: --seed)")
    effect_args(s, "hidden effect of the truth coach")
    s.add_argument("--list-effects", action="store_true",
                   help="print the effect families, their parameters and exit")
    model_args(s, damping=True)   # the nominal model the truth is built on
    s.add_argument("--body", default=None, help="body YAML (default: bundled)")
    s.add_argument("--vehicle", default=None, help="vehicle YAML (default: bundled)")
    s.add_argument("--overwrite", action="store_true", help="replace an existing bag")
    s.add_argument("--drive", default=None,
                   help="measure on the rig instead: play this drive bag (layout actuator "
                        "channels, e.g. coach-rig iterate's drive) into the truth coach")
    s.set_defaults(func=_cmd_synthesize)
    return s
