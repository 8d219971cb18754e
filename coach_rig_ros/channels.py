"""Channel catalog: the one list of the coach's channels (docs/architecture.md §2, thesis
Appendix A).

Loaded from ``config/channels.yaml``. Every other module asks the catalog for names, units,
locations, directions and groups; no channel list is written twice.

Conventions: vehicle axes x rearwards, y rightwards, z upwards; accelerations [g] are the dynamic
(gravity-free) part; damper strokes [mm] are positive in rebound (extension); spindle forces [N]
are wheel-fixed; strains [um/m] are axial at the outer fibre of the member.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Literal

from coach_rig_ros.config import ConfigError, ConfigModel, build, load_yaml
from coach_rig_ros.errors import CoachRigError

Quantity = Literal["acceleration", "stroke", "force", "strain"]
QUANTITY_UNITS: dict[str, str] = {"acceleration": "g", "stroke": "mm", "force": "N",
                                  "strain": "um/m"}


class ChannelError(CoachRigError):
    """Unknown channel names or channel sets that do not fit the catalog."""


def config_dir() -> Path:
    """Directory of the bundled YAML configuration.

    ``config/`` of the source tree when running from a checkout, else the installed copy in
    ``<prefix>/share/coach_rig_ros/config``.
    """
    src = Path(__file__).resolve().parent.parent / "config"
    if (src / "channels.yaml").is_file():
        return src
    return Path(sys.prefix) / "share" / "coach_rig_ros" / "config"


@dataclass(frozen=True)
class Channel(ConfigModel):
    """One catalog entry.

    Attributes:
        name: thesis label, e.g. ``ACFNHZ``.
        quantity: acceleration | stroke | force | strain.
        unit: channel unit (g, mm, N, um/m); must match the quantity.
        direction: measuring axis in vehicle (or wheel) axes, x | y | z.
        sign: +1 or -1 relative to +direction (strokes: +1 = rebound positive).
        location: nominal position [m] in vehicle axes.
        recorded: False for channels the proving-ground measurement lacks.
        description: human text.
        element: for strokes, the body attachment point of the damper.
        frame: ``body`` or ``wheel`` (wheel-fixed spindle forces).
        wheel: for spindle forces, FL | FR | RL | RR.
    """

    name: str
    quantity: Quantity
    unit: str
    direction: Literal["x", "y", "z"]
    sign: int
    location: tuple[float, float, float]
    recorded: bool
    description: str
    element: str = ""
    frame: Literal["body", "wheel"] = "body"
    wheel: Literal["", "FL", "FR", "RL", "RR"] = ""

    def validate(self) -> None:
        if self.unit != QUANTITY_UNITS[self.quantity]:
            raise ValueError(f"channel {self.name}: unit {self.unit!r} does not fit quantity "
                             f"{self.quantity} (expected {QUANTITY_UNITS[self.quantity]!r})")
        if self.sign not in (1, -1):
            raise ValueError(f"channel {self.name}: sign must be 1 or -1, got {self.sign}")

    @property
    def group(self) -> str:
        """Report group: accelerations by direction and level, strokes, forces, strains."""
        if self.quantity == "acceleration":
            level = "lower" if self.name[3] == "N" else "upper"
            return f"acceleration {self.direction.upper()} {level}"
        return {"stroke": "damper strokes", "force": "spindle forces",
                "strain": "strains"}[self.quantity]


@dataclass(frozen=True)
class _CatalogFile:
    schema_version: int
    channels: tuple[Channel, ...]


@dataclass(frozen=True)
class ChannelCatalog:
    """All channels, in catalog order."""

    channels: tuple[Channel, ...]
    source: str = ""

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.channels)

    def __getitem__(self, name: str) -> Channel:
        for c in self.channels:
            if c.name == name:
                return c
        raise ChannelError(f"{self.source or 'catalog'}: unknown channel {name!r}")

    def __contains__(self, name: object) -> bool:
        return any(c.name == name for c in self.channels)

    def __len__(self) -> int:
        return len(self.channels)

    def select(self, quantity: str | None = None, recorded: bool | None = None,
               direction: str | None = None) -> tuple[Channel, ...]:
        return tuple(c for c in self.channels
                     if (quantity is None or c.quantity == quantity)
                     and (recorded is None or c.recorded == recorded)
                     and (direction is None or c.direction == direction))

    def recorded_names(self) -> tuple[str, ...]:
        """The channels a measured proving-ground bag carries (54)."""
        return tuple(c.name for c in self.channels if c.recorded)

    def units_of(self, names: tuple[str, ...] | list[str]) -> tuple[str, ...]:
        return tuple(self[n].unit for n in names)

    def groups(self, names: tuple[str, ...] | list[str] | None = None) -> dict[str, list[str]]:
        """Report groups -> channel names (catalog order), restricted to ``names``."""
        keep = set(self.names if names is None else names)
        out: dict[str, list[str]] = {}
        for c in self.channels:
            if c.name in keep:
                out.setdefault(c.group, []).append(c.name)
        return out

    def resolve(self, spec: str | list[str] | tuple[str, ...]) -> tuple[str, ...]:
        """Channel selection: a comma list of quantity/group keywords and channel names, in
        order, each channel once (e.g. ``accelerations,FFAHX,FFAHY``: the 32 iteration targets
        and two spindle forces).

        Keywords: ``all``, ``recorded``, ``accelerations`` (recorded accelerations, the thesis's 32
        iteration targets), ``strokes``, ``forces``, ``strains``. Unknown names -> ChannelError
        listing every unknown name.
        """
        keywords = {
            "all": self.names,
            "recorded": self.recorded_names(),
            "accelerations": tuple(c.name for c in self.select("acceleration", True)),
            "strokes": tuple(c.name for c in self.select("stroke")),
            "forces": tuple(c.name for c in self.select("force")),
            "strains": tuple(c.name for c in self.select("strain")),
        }
        items = ([s.strip() for s in spec.split(",") if s.strip()] if isinstance(spec, str)
                 else list(spec))
        unknown = [n for n in items if n not in keywords and n not in self]
        if unknown:
            raise ChannelError(f"unknown channels {unknown} (not in {self.source or 'catalog'})")
        names = [n for item in items for n in keywords.get(item, (item,))]
        return tuple(dict.fromkeys(names))


@cache
def _load_cached(path: str) -> ChannelCatalog:
    raw = load_yaml(path)
    parsed = build(_CatalogFile, raw, source=path)
    names = [c.name for c in parsed.channels]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ConfigError(f"{path}: duplicate channel names {dup}")
    return ChannelCatalog(parsed.channels, source=path)


def load_catalog(path: str | Path | None = None) -> ChannelCatalog:
    """Load (and cache) the channel catalog, by default the bundled ``channels.yaml``."""
    p = Path(path) if path is not None else config_dir() / "channels.yaml"
    return _load_cached(str(p.resolve()))
