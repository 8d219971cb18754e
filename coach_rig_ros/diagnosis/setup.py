"""What the measured bag was driven on, and so what every simulation of a diagnosis runs.

* :class:`RunSetup` (``mode`` ``vpg``): the proving ground -- track name, speed [km/h], duration
  [s]. Every simulation drives that track at that speed for that duration, so measured and
  simulated excitation are the same road.
* :class:`RigSetup` (``mode`` ``rig``): the measured bag was recorded on the rig playing a known
  drive; every simulation plays the same drive through the actuator chain into the extended
  rig-mode coach -- the excitation is known, so no iteration is needed to compare.

:func:`resolve_setup` finds the setup of a measured bag (module docstring of
:mod:`.pipeline`, stage *setup*).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from coach_rig_ros.bags import bag_version, read_bag_cached
from coach_rig_ros.conditions import TestConditions
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.timehistory import TimeHistory


class PipelineError(CoachRigError):
    """Unknown family, unusable measured bag or setup (message names it)."""


@dataclass(frozen=True)
class RunSetup:
    """Proving-ground setup (``mode`` ``vpg``): what the measured bag was driven on -- track
    name (None = tracks file default), speed [km/h] (None = the track's), duration [s];
    ``source``: where the conditions came from (the bag metadata, a test log, ``arguments``
    or ``task``)."""

    track: str | None
    speed_kmh: float | None
    duration_s: float
    source: str

    @property
    def mode(self) -> str:
        return "vpg"

    def key(self) -> tuple[Any, ...]:
        """What a simulation depends on besides model and effects."""
        return ("vpg", self.track, self.speed_kmh, self.duration_s)

    def run(self, truth: Any, world: Any = None) -> TimeHistory:
        """``truth`` (a :class:`~coach_rig_ros.synth.truth.TruthModel`) on the proving
        ground; with a drawn ``world`` (:class:`~coach_rig_ros.synth.world.WorldDraw`) on its
        realisation of the road at its speed."""
        from coach_rig_ros.vehicle.road import load_tracks
        from coach_rig_ros.vehicle.vpg import (
            ProvingGround,
            load_default_track,
            track_from_config,
        )

        if world is None:
            track, speed = load_default_track(self.track), self.speed_kmh
        else:
            track = track_from_config(world.track_config(load_tracks().get(self.track)))
            speed = (self.speed_kmh or track.config.speed_kmh) * world.speed_factor
        vpg = ProvingGround(truth.simulator("road"), track, speed_kmh=speed,
                            tyres=truth.tyres())
        return vpg.run(self.duration_s).history

    def to_dict(self) -> dict[str, Any]:
        return {"mode": "vpg", "track": self.track, "speed_kmh": self.speed_kmh,
                "duration_s": self.duration_s, "source": self.source}


@dataclass(frozen=True)
class RigSetup:
    """Rig setup (``mode`` ``rig``): the measured bag was recorded on the rig playing the drive
    bag ``drive`` (layout actuator channels, :func:`~coach_rig_ros.simulation.drive_rig`);
    every simulation plays the same drive into the extended rig-mode coach (the measured
    excitation is known, so no iteration is needed to compare). ``duration_s``: the drive's
    length [s]."""

    drive: str
    duration_s: float
    source: str

    @property
    def mode(self) -> str:
        return "rig"

    def key(self) -> tuple[Any, ...]:
        return ("rig", self.drive, *bag_version(self.drive))

    def run(self, truth: Any, world: Any = None) -> TimeHistory:
        """``truth`` on the rig, driven by the drive (read once per file version); a drawn
        ``world`` changes nothing here (its model and sensor nuisances are in ``truth``)."""
        from coach_rig_ros.simulation import drive_rig

        return drive_rig(truth.simulator("rig"), read_bag_cached(self.drive))

    def to_dict(self) -> dict[str, Any]:
        return {"mode": "rig", "drive": self.drive, "duration_s": self.duration_s,
                "source": self.source}


@dataclass(frozen=True)
class NuisanceSetup:
    """The test of ``base`` in one drawn nuisance world (:mod:`.budget`'s ensemble member):
    draw ``seed`` of the tolerances ``world`` (:class:`~coach_rig_ros.synth.world.WorldConfig`;
    the model's own mesh, so no finer truth body) -- its scatter and sensor effects join the
    model's, the proving ground runs on its road realisation and speed, and the DAQ's skews
    apply to the record."""

    base: RunSetup | RigSetup
    world: Any
    seed: int

    @property
    def mode(self) -> str:
        return self.base.mode

    @property
    def duration_s(self) -> float:
        return self.base.duration_s

    @property
    def source(self) -> str:
        return self.base.source

    def key(self) -> tuple[Any, ...]:
        return ("nuisance", self.base.key(), self.world, self.seed)

    def draw(self) -> Any:
        from coach_rig_ros.synth.world import draw_world
        from coach_rig_ros.vehicle.road import load_tracks

        track_cfg = (load_tracks().get(self.base.track) if isinstance(self.base, RunSetup)
                     else None)
        return draw_world(self.world, self.seed, track_cfg, truth_body=False)

    def run(self, truth: Any, world: Any = None) -> TimeHistory:
        from coach_rig_ros.synth.truth import TruthModel

        draw = self.draw()
        inner = TruthModel(truth.spec, (*truth.effects, *draw.effects))
        return draw.daq(self.base.run(inner, draw))

    def to_dict(self) -> dict[str, Any]:
        return {"mode": "nuisance", "base": self.base.to_dict(),
                "world": dataclasses.asdict(self.world), "seed": self.seed}


Setup = RunSetup | RigSetup | NuisanceSetup
MODES = ("vpg", "rig")


def setup_conditions(setup: Setup) -> TestConditions:
    """The test conditions of ``setup`` (a nuisance draw: of its base), as a measurement's
    metadata would state them (:mod:`coach_rig_ros.conditions`)."""
    base = setup.base if isinstance(setup, NuisanceSetup) else setup
    if isinstance(base, RunSetup):
        return TestConditions(track=base.track, speed_kmh=base.speed_kmh,
                              duration_s=base.duration_s, source=base.source)
    return TestConditions(mode="rig", drive=str(base.drive), duration_s=base.duration_s,
                          source=base.source)


def setup_from_dict(d: Mapping[str, Any], source: str | None = None) -> Setup:
    """The setup of :meth:`RunSetup.to_dict` / :meth:`RigSetup.to_dict` (``source`` replaces
    the recorded one)."""
    try:
        mode = d.get("mode", "vpg")
        if mode == "nuisance":
            from coach_rig_ros import config as cfgmod
            from coach_rig_ros.synth.world import WorldConfig

            base = setup_from_dict(d["base"], source)
            if isinstance(base, NuisanceSetup):
                raise PipelineError("run setup: a nuisance setup cannot nest another")
            return NuisanceSetup(base, cfgmod.build(WorldConfig, dict(d["world"]),
                                                    "run setup", "world"), int(d["seed"]))
        src = str(source if source is not None else d["source"])
        if mode == "rig":
            return RigSetup(str(d["drive"]), float(d["duration_s"]), src)
        if mode == "vpg":
            return RunSetup(d.get("track"), d.get("speed_kmh"), float(d["duration_s"]), src)
    except (KeyError, TypeError, ValueError) as exc:
        raise PipelineError(f"run setup {dict(d)}: {exc}") from None
    raise PipelineError(f"run setup: mode must be one of {MODES}, got {mode!r}")


def resolve_setup(measured_bag: str | Path, measured: TimeHistory, track: str | None = None,
                  speed_kmh: float | None = None, duration_s: float | None = None,
                  mode: str = "vpg", drive: str | Path | None = None,
                  test_log: str | Path | None = None) -> Setup:
    """What every simulation of the diagnosis runs, from the test conditions that travel with
    the measurement (:mod:`coach_rig_ros.conditions`): the ``test_log`` file when given, else
    the bag's own metadata; arguments override their fields. Their mode must be ``mode``. In
    ``vpg`` mode track/speed/duration (duration default: the bag's length ``n / fs``), in
    ``rig`` mode the drive bag (required; its length is the duration). A synthesizer's truth
    file is never read here: it holds the answer, not the test."""
    from coach_rig_ros.conditions import ConditionsError, read_bag_conditions, read_test_log

    if mode not in MODES:
        raise PipelineError(f"diagnosis mode must be one of {MODES}, got {mode!r}")
    try:
        cond = read_test_log(test_log) if test_log is not None else \
            read_bag_conditions(measured_bag)
    except ConditionsError as exc:
        raise PipelineError(str(exc)) from None
    source = "arguments" if cond is None else cond.source
    if cond is not None and cond.mode != mode:
        raise PipelineError(f"{cond.source}: says it was measured in {cond.mode} mode, not "
                            f"{mode} (--mode {cond.mode})")
    if mode == "rig":
        if cond is not None and cond.drive is not None:
            if drive is not None and Path(drive).resolve() != Path(cond.drive):
                raise PipelineError(f"{measured_bag}: measured with drive {cond.drive}, not "
                                    f"{drive}")
            drive = cond.drive
        if drive is None:
            raise PipelineError(f"{measured_bag}: rig mode needs the drive bag the rig played "
                                "(--drive, or test.drive in the bag metadata or test log)")
        path = str(Path(drive).resolve())
        h = read_bag_cached(path)
        return RigSetup(path, h.n_samples / h.sample_rate, source)
    if cond is not None:
        track = track if track is not None else cond.track
        speed_kmh = speed_kmh if speed_kmh is not None else cond.speed_kmh
        duration_s = duration_s if duration_s is not None else cond.duration_s
    dur = duration_s if duration_s is not None else measured.n_samples / measured.sample_rate
    if not dur > 0:
        raise PipelineError(f"{measured_bag}: duration must be > 0, got {dur}")
    return RunSetup(track, speed_kmh, float(dur), source)


__all__ = ["MODES", "PipelineError", "RigSetup", "RunSetup", "Setup", "resolve_setup",
           "setup_conditions", "setup_from_dict"]
