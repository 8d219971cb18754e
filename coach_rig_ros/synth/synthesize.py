"""Measured proving-ground bags from the truth coach: VPG run + sensor noise + recorded channels.

:func:`synthesize` drives the truth model (nominal spec + hidden effects,
:mod:`~coach_rig_ros.synth.truth`) over a track with the proving ground
(:class:`~coach_rig_ros.vehicle.vpg.ProvingGround`), adds white Gaussian sensor noise with the
per-quantity (or per-channel) rms floors of ``config/synth.yaml``, removes the channels the
measurement did not record (catalog ``recorded: false``: ACBNHZ, ACBOHX, ACBOHY, ACBOHZ) and
writes the bag (topic ``/measured/sensors``). The bag's metadata records the test conditions,
as a lab's recording would (:mod:`coach_rig_ros.conditions`: track, speed, duration -- or,
for a measurement on the rig, the drive bag played into the rig-mode truth coach), and nothing
about the effects; the sidecar :func:`truth_path` (``<bag>.truth.json`` next to the bag
directory) holds the answer -- effects, seed, model spec, the run's driver activity, and the
conditions again -- and is for scoring only: the diagnosis never reads it.

Deterministic: same arguments and seed give bit-identical bags (fixed start stamp, seeded
noise, a deterministic integrator and block-size-invariant outputs); the MCAP file inside a
bag is named after the bag directory, so compare bags of the same name.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from coach_rig_ros import config as cfgmod
from coach_rig_ros.bags import MEASURED_TOPIC, write_bag
from coach_rig_ros.channels import config_dir, load_catalog
from coach_rig_ros.conditions import TestConditions
from coach_rig_ros.config import ConfigModel
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.families import Effect, as_effect, effect_from_dict
from coach_rig_ros.simulation import ModelSpec
from coach_rig_ros.synth.truth import TruthModel
from coach_rig_ros.synth.world import EXACT, WorldConfig, WorldDraw, draw_world
from coach_rig_ros.timehistory import TimeHistory

DEFAULT_SYNTH_FILE = config_dir() / "synth.yaml"


class SynthError(CoachRigError):
    """Invalid synthesizer input or config (message names the key/file)."""


@dataclass(frozen=True)
class SynthDefaults:
    """Defaults of a synthesis run (``defaults:`` of ``synth.yaml``)."""

    track: str | None = None
    speed_kmh: float | None = None
    duration_s: float = 60.0
    seed: int = 0
    block_size: int = 128
    start_time_ns: int = 1_700_000_000_000_000_000


@dataclass(frozen=True)
class NoiseConfig(ConfigModel):
    """White sensor noise rms per quantity (channel units) and per-channel overrides."""

    floors: dict[str, float] = field(default_factory=lambda: {
        "acceleration": 0.001, "stroke": 0.05, "force": 20.0, "strain": 0.5})
    channels: dict[str, float] = field(default_factory=dict)

    def validate(self) -> None:
        for k, v in {**self.floors, **self.channels}.items():
            if not v >= 0:
                raise ValueError(f"noise {k} must be >= 0, got {v}")
        bad = [k for k in self.floors if k not in ("acceleration", "stroke", "force", "strain")]
        if bad:
            raise ValueError(f"noise.floors: unknown quantity {bad[0]}")


@dataclass(frozen=True)
class SynthConfig:
    """``config/synth.yaml``."""

    defaults: SynthDefaults = field(default_factory=SynthDefaults)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    world: WorldConfig = field(default_factory=WorldConfig)
    schema_version: int = 1


def load_synth_config(path: str | Path | None = None) -> SynthConfig:
    """Read and validate ``synth.yaml`` (default: the bundled one)."""
    p = Path(path) if path is not None else DEFAULT_SYNTH_FILE
    return cfgmod.build(SynthConfig, cfgmod.load_yaml(p), str(p))


def _world_record(world: WorldDraw, truth: TruthModel) -> dict[str, Any]:
    """The sidecar's record of every nuisance draw: the world's parameters and each scatter
    family's drawn factors."""
    from coach_rig_ros.families import body_scatter, scatter
    from coach_rig_ros.structure.bodyinwhite import load_body_config
    from coach_rig_ros.synth.truth import truth_vehicle
    from coach_rig_ros.vehicle.tyre import load_tyres

    out = world.to_dict()
    factors: dict[str, dict[str, float]] = {}
    for e in world.effects:
        if e.family == "scatter":
            nominal = truth_vehicle(truth.spec, ())
            factors["scatter"] = scatter.draws(e, nominal, tuple(sorted(load_tyres().tyres)))
        elif e.family == "body_scatter":
            over = ({} if truth.spec.element_length is None
                    else {"element_length": truth.spec.element_length})
            factors["body_scatter"] = body_scatter.draws(
                e, load_body_config(truth.spec.body_config, **over))
    out["factors"] = factors
    out["truth_model"] = dataclasses.asdict(truth.spec)
    return out


def truth_path(bag: str | Path) -> Path:
    """The sidecar of ``bag``: ``<bag>.truth.json`` next to the bag directory (not inside)."""
    b = Path(bag)
    return b.with_name(b.name + ".truth.json")


@dataclass(frozen=True)
class Truth:
    """Contents of a truth sidecar: ``mode`` ``vpg`` (proving ground: ``track``, ``speed_kmh``)
    or ``rig`` (``drive``: the drive bag played into the rig; track and speed None)."""

    effects: tuple[Effect, ...]
    seed: int
    track: str | None
    speed_kmh: float | None
    duration_s: float
    model: dict[str, Any]
    run: dict[str, Any]
    mode: str = "vpg"
    drive: str | None = None


def read_truth(bag: str | Path) -> Truth:
    """Read the truth sidecar of ``bag`` (:class:`SynthError` if missing or invalid)."""
    p = truth_path(bag)
    try:
        d = json.loads(p.read_text())
        mode = str(d.get("mode", "vpg"))
        if mode not in ("vpg", "rig"):
            raise ValueError(f"mode {mode!r} is neither 'vpg' nor 'rig'")
        rig = mode == "rig"
        return Truth(tuple(effect_from_dict(e) for e in d["effects"]), int(d["seed"]),
                     None if rig else str(d["track"]), None if rig else float(d["speed_kmh"]),
                     float(d["duration_s"]), dict(d["model"]), dict(d.get("run", {})), mode,
                     str(d["drive"]) if rig else None)
    except OSError as exc:
        raise SynthError(f"{p}: cannot read truth sidecar ({exc})") from None
    except (ValueError, KeyError, TypeError) as exc:
        raise SynthError(f"{p}: invalid truth sidecar ({exc})") from None


def add_noise(th: TimeHistory, noise: NoiseConfig, seed: int) -> TimeHistory:
    """``th`` plus seeded white Gaussian noise of the configured rms per channel."""
    cat = load_catalog()
    rms = np.array([noise.channels.get(n, noise.floors.get(cat[n].quantity, 0.0)
                                       if n in cat else 0.0) for n in th.names])
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x5EED]))
    data = th.data + rng.standard_normal(th.data.shape) * rms[None, :]
    return dataclasses.replace(th, data=data)


def recorded_only(th: TimeHistory) -> TimeHistory:
    """The channels the measurement recorded (catalog ``recorded``), in catalog order."""
    cat = load_catalog()
    keep = [n for n in cat.recorded_names() if n in th.names]
    return th.select(keep)


def _rig_measurement(truth: TruthModel, drive: str | Path, block_size: int
                     ) -> tuple[dict[str, Any], TimeHistory]:
    """The truth coach on the rig, driven by the drive bag (sidecar fields, history)."""
    from coach_rig_ros.bags import read_bag
    from coach_rig_ros.simulation import drive_rig

    dp = Path(drive).resolve()
    dh = read_bag(dp)
    history = drive_rig(truth.simulator("rig"), dh, block_size)
    return ({"mode": "rig", "drive": str(dp), "duration_s": dh.n_samples / dh.sample_rate,
             "run": {"drive_channels": list(dh.names)}}, history)


def synthesize(out: str | Path, track: str | None = None, speed_kmh: float | None = None,
               duration_s: float | None = None, seed: int | None = None,
               effects: Iterable[Effect | str] = (), model_spec: ModelSpec | None = None,
               overwrite: bool = False, config: SynthConfig | None = None,
               drive: str | Path | None = None, fidelity: str | None = None,
               world_seed: int | None = None) -> Path:
    """Write a measured bag of the truth coach to ``out`` and its sidecar; returns ``out``.

    With ``drive`` (a bag of rig drive channels, e.g. ``coach-rig iterate``'s ``drive``) the
    truth coach is measured **on the rig** instead: the drive is played through the actuator
    chain into the rig-mode truth coach (:func:`~coach_rig_ros.simulation.drive_rig`), the
    record is the drive's length, and track/speed/duration are not used (``tyre_long`` has no
    tyres to act on there and is refused).

    Args:
        out: bag directory to create.
        track: track name in ``config/tracks.yaml`` (default: synth config, then the tracks
            file's default).
        speed_kmh: driving speed (default: the track's).
        duration_s: recorded duration [s] (after the proving ground's settling time).
        seed: sensor-noise seed.
        effects: hidden effects (:class:`Effect` or ``FAMILY:PARAM=VALUE,...`` text).
        model_spec: the nominal model (default :class:`ModelSpec()`).
        overwrite: replace an existing bag.
        config: synthesizer config (default ``config/synth.yaml``).
        fidelity: ``realistic`` (the world differs from the model in form,
            :mod:`~coach_rig_ros.synth.world`) or ``exact`` (the closed world: the truth is
            the model plus the effects); default the config's ``world.fidelity``.
        world_seed: seed of the world's nuisance draws (default: ``seed``).
    """
    from coach_rig_ros.vehicle.road import load_tracks
    from coach_rig_ros.vehicle.vpg import ProvingGround, track_from_config

    cfg = config or load_synth_config()
    d = cfg.defaults
    spec = model_spec or ModelSpec()
    effs = tuple(as_effect(e) for e in effects)
    track_name = track if track is not None else d.track
    duration = float(duration_s if duration_s is not None else d.duration_s)
    seed_v = int(seed if seed is not None else d.seed)
    if not duration > 0:
        raise SynthError(f"duration_s must be > 0, got {duration}")
    out_p = Path(out)
    if out_p.exists() and not overwrite:
        raise SynthError(f"{out_p}: already exists (pass overwrite to replace it)")
    world_cfg = cfg.world
    if fidelity is not None:
        if fidelity not in ("realistic", "exact"):
            raise SynthError(f"fidelity must be 'realistic' or 'exact', got {fidelity!r}")
        world_cfg = EXACT if fidelity == "exact" else dataclasses.replace(world_cfg,
                                                                          fidelity="realistic")
    track_cfg = None if drive is not None else load_tracks().get(track_name)
    world = draw_world(world_cfg, seed_v if world_seed is None else int(world_seed), track_cfg)
    truth = TruthModel(world.truth_spec(spec), (*effs, *world.effects))
    if drive is not None:
        sidecar, history = _rig_measurement(truth, drive, d.block_size)
    else:
        tr = track_from_config(world.track_config(track_cfg))
        speed = float(speed_kmh if speed_kmh is not None else
                      d.speed_kmh if d.speed_kmh is not None else tr.config.speed_kmh)
        vpg = ProvingGround(truth.simulator("road"), tr, speed_kmh=speed * world.speed_factor,
                            tyres=truth.tyres())
        res = vpg.run(duration, block_size=d.block_size, start_time_ns=d.start_time_ns)
        a = res.activity
        history = res.history
        sidecar = {
            "mode": "vpg", "track": tr.name, "speed_kmh": speed,
            "driven_speed_kmh": res.speed_kmh,
            "duration_s": duration,
            "run": {"rms_lateral_offset_m": a.rms_lateral_offset,
                    "max_lateral_offset_m": a.max_lateral_offset, "rms_steer_rad": a.rms_steer,
                    "rms_steer_rate_rad_s": a.rms_steer_rate,
                    "max_lift_off_fraction": float(np.max(res.lift_off_fraction)),
                    "newton_failures": res.newton_failures}}
    history = world.daq(truth.record(history))
    th = recorded_only(add_noise(history, cfg.noise, seed_v))
    th = dataclasses.replace(th, source=str(out_p))
    conditions = (TestConditions(mode="rig", drive=sidecar["drive"], source=str(out_p))
                  if sidecar["mode"] == "rig" else
                  TestConditions(mode="vpg", track=sidecar["track"],
                                 speed_kmh=float(sidecar["speed_kmh"]),
                                 duration_s=duration, source=str(out_p)))
    write_bag(out_p, {MEASURED_TOPIC: th}, block_size=d.block_size, overwrite=overwrite,
              custom_data=conditions.to_custom_data())
    sidecar.update({"effects": [e.as_dict() for e in effs], "seed": seed_v,
                    "model": dataclasses.asdict(spec), "world": _world_record(world, truth)})
    tp = truth_path(out_p)
    tmp = tp.with_name(tp.name + ".tmp")
    tmp.write_text(json.dumps(sidecar, indent=2, sort_keys=True) + "\n")
    os.replace(tmp, tp)
    return out_p
