"""Track configuration: :class:`Section`, :class:`TrackConfig` and the tracks file
(:class:`TracksFile`, :func:`tracks_from_dict`, :func:`load_tracks` reads ``config/tracks.yaml``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from coach_rig_ros import config as cfgmod
from coach_rig_ros.channels import config_dir
from coach_rig_ros.config import ConfigModel
from coach_rig_ros.vehicle.road.grid import RoadError
from coach_rig_ros.vehicle.road.obstacles import (
    Obstacle,
    Pave,
    Washboard,
    _nonneg,
    _positive,
)
from coach_rig_ros.vehicle.road.profile import ISO8608_GD_N0, Coherence, IsoClass

DEFAULT_TRACKS_FILE = config_dir() / "tracks.yaml"


@dataclass(frozen=True)
class Section(ConfigModel):
    """One section of a track.

    Attributes:
        name: label (reports).
        length: section length [m] (> 0).
        iso_class: ISO 8608 class letter of the random profile, or ``None`` for none (flat).
        gd_n0: explicit Gd(n0) [m³] overriding the class value (``None``: class value).
        obstacles: obstacles, positions relative to the section start.
    """

    length: float
    name: str = ""
    iso_class: IsoClass | None = None
    gd_n0: float | None = None
    obstacles: tuple[Obstacle, ...] = ()

    def validate(self) -> None:
        _positive(self, "length")
        if self.gd_n0 is not None and self.gd_n0 < 0:
            raise ValueError("gd_n0 must be >= 0")
        for k, ob in enumerate(self.obstacles):
            if ob.at > self.length:
                raise ValueError(f"obstacles[{k}].at = {ob.at} beyond section length "
                                 f"{self.length}")

    @property
    def roughness(self) -> float:
        """Gd(n0) [m³] of the random profile (0 for a smooth section)."""
        if self.gd_n0 is not None:
            return self.gd_n0
        return 0.0 if self.iso_class is None else ISO8608_GD_N0[self.iso_class]


    @property
    def periodic_surfaces(self) -> tuple[tuple[float, float], ...]:
        """(wavelength, length) [m] of the section's periodic surfaces: each washboard (its
        wavelength as laid) and each pave (its block length)."""
        out: list[tuple[float, float]] = []
        for ob in self.obstacles:
            if isinstance(ob, Washboard):
                out.append((ob.laid_wavelength, ob.length))
            elif isinstance(ob, Pave):
                out.append((ob.block_length,
                            ob.length if ob.length is not None else self.length - ob.at))
        return tuple(out)

@dataclass(frozen=True)
class TrackConfig(ConfigModel):
    """A track: sections in sequence on a sampled grid (see the package docstring).

    Attributes:
        name: track name.
        sections: the sections, in driving order (s = 0 at the start of the first).
        ds: grid spacing along s [m]; dy: across [m]; width: grid width [m], centred on y = 0.
        seed: random seed (profile and pavé heights).
        band: generation band [n_min, n_max] of the random profile [cycles/m].
        waviness: ISO 8608 waviness w (2 for the classes).
        blend: length of the linear roughness cross-fade at section boundaries [m].
        coherence: left/right coherence model.
        speed_kmh: recommended driving speed [km/h] (the synthesizer's default).
        loop: the track is a closed loop: the road repeats with period = track length, the
            random profile is generated periodic so that the lap joint is seamless (obstacles
            must not cross s = 0 / s = length).
    """

    config_key: ClassVar[str] = "track"

    name: str
    sections: tuple[Section, ...]
    ds: float = 0.01
    dy: float = 0.1
    width: float = 3.2
    seed: int = 0
    band: tuple[float, float] = (0.011, 10.0)
    waviness: float = 2.0
    blend: float = 2.0
    coherence: Coherence = field(default_factory=Coherence)
    speed_kmh: float = 40.0
    loop: bool = False

    def validate(self) -> None:
        _positive(self, "ds", "dy", "width", "waviness", "speed_kmh")
        _nonneg(self, "blend")
        if not self.sections:
            raise ValueError("sections must not be empty")
        lo, hi = self.band
        if not 0 < lo < hi:
            raise ValueError(f"band must satisfy 0 < n_min < n_max, got {self.band}")
        if hi > 0.5 / self.ds:
            raise ValueError(f"band n_max = {hi} above the grid Nyquist 1/(2 ds) = "
                             f"{0.5 / self.ds}")
        if self.width < self.dy:
            raise ValueError("width must be >= dy")

    @property
    def length(self) -> float:
        """Total track length [m]."""
        return float(sum(sec.length for sec in self.sections))

    @property
    def periodic_surfaces(self) -> tuple[tuple[float, float], ...]:
        """(wavelength, length) [m] of every section's periodic surfaces (ascending)."""
        return tuple(sorted({w for sec in self.sections for w in sec.periodic_surfaces}))


@dataclass(frozen=True)
class TracksFile:
    """Contents of ``tracks.yaml``: the tracks by name and the default track's name."""

    tracks: dict[str, TrackConfig]
    default: str
    source: str = ""

    def get(self, name: str | None = None) -> TrackConfig:
        """The track config ``name`` (default track if ``None``); ``RoadError`` names the file."""
        key = self.default if name is None else name
        try:
            return self.tracks[key]
        except KeyError:
            raise RoadError(f"{self.source}: no track {key!r}; available: "
                            f"{', '.join(sorted(self.tracks))}") from None


def tracks_from_dict(data: Any, source: str = "<config>") -> TracksFile:
    """Parse a tracks mapping ``{default: NAME, tracks: {NAME: {...}}}`` (other keys allowed by
    other consumers of the file are listed in ``_OTHER_TOP_KEYS``)."""
    if not isinstance(data, dict):
        raise cfgmod.ConfigError(f"{source}: expected a mapping at the top level")
    unknown = [k for k in data if k not in ("default", "tracks", *_OTHER_TOP_KEYS)]
    if unknown:
        raise cfgmod.ConfigError(f"{source}: unknown key {unknown[0]}; allowed keys: "
                                 f"{', '.join(('default', 'tracks', *_OTHER_TOP_KEYS))}")
    raw = data.get("tracks")
    if not isinstance(raw, dict) or not raw:
        raise cfgmod.ConfigError(f"{source}: tracks must be a non-empty mapping")
    tracks = {}
    for name, tdata in raw.items():
        tdata = {"name": name, **(tdata or {})}
        tracks[name] = TrackConfig.from_dict(tdata, source, f"tracks.{name}")
    default = data.get("default", next(iter(tracks)))
    if default not in tracks:
        raise cfgmod.ConfigError(f"{source}: default track {default!r} is not in tracks")
    return TracksFile(tracks=tracks, default=default, source=source)


_OTHER_TOP_KEYS: tuple[str, ...] = ("driver", "schema_version", "vpg")


def load_tracks(path: str | Path = DEFAULT_TRACKS_FILE) -> TracksFile:
    """Read and validate a tracks YAML file (default: ``config/tracks.yaml``)."""
    return tracks_from_dict(cfgmod.load_yaml(path), source=str(path))

