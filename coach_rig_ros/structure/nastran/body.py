"""The YAML route: an imported body described in a body YAML (``coach-rig model import …
--out body.yaml``): :class:`NastranBodyConfig`, read and validated by
:func:`load_nastran_body`, written by :func:`write_nastran_body`."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.structure.nastran.interface import (
    StrainGauge,
    gauge_operators,
    interface_nodes,
)
from coach_rig_ros.structure.nastran.model import NastranModel, import_bdf


@dataclass(frozen=True)
class GaugeConfig(ConfigModel):
    """A shell strain gauge in a body YAML: element id, surface, direction (one of
    ``angle_deg`` from the element x axis or a basic-frame ``direction`` vector)."""

    element: int
    surface: Literal["Z1", "Z2"]
    angle_deg: float | None = None
    direction: tuple[float, float, float] | None = None

    def validate(self) -> None:
        if (self.angle_deg is None) == (self.direction is None):
            raise ValueError("give exactly one of angle_deg or direction")


@dataclass(frozen=True)
class NastranBodyConfig:
    """An imported body described in YAML (``coach-rig model import … --out body.yaml``).

    Attributes:
        deck: the bulk-data file, relative to the YAML file (or absolute).
        units: unit system of the deck. mass: deck / lumped / consistent (see
            :func:`import_bdf`).
        interface: Craig-Bampton interface points, name → GRID id.
        gauges: shell strain gauges, name → :class:`GaugeConfig`.
    """

    deck: str
    units: Literal["m-kg-s", "mm-t-s"] = "m-kg-s"
    mass: Literal["deck", "lumped", "consistent"] = "deck"
    interface: dict[str, int] = field(default_factory=dict)
    gauges: dict[str, GaugeConfig] = field(default_factory=dict)

    def strain_gauges(self) -> tuple[StrainGauge, ...]:
        return tuple(StrainGauge(name, g.element, g.surface, g.angle_deg, g.direction)
                     for name, g in self.gauges.items())


def load_nastran_body(path: str | Path) -> tuple[NastranModel, NastranBodyConfig]:
    """Read a body YAML (:class:`NastranBodyConfig`), import its deck and validate its
    interface GRIDs and gauges against the model (errors name the YAML or the deck)."""
    from coach_rig_ros import config as cfgmod

    p = Path(path)
    cfg = cfgmod.build(NastranBodyConfig, cfgmod.load_yaml(p), source=str(p))
    deck = Path(cfg.deck) if Path(cfg.deck).is_absolute() else p.parent / cfg.deck
    model = import_bdf(deck, units=cfg.units, mass=cfg.mass)
    interface_nodes(model, cfg.interface.values())
    gauge_operators(model, cfg.strain_gauges())
    return model, cfg


def write_nastran_body(path: str | Path, deck: str | Path, units: str = "m-kg-s",
                       mass: str = "deck", interface: Mapping[str, int] | None = None) -> Path:
    """Write a body YAML for ``deck`` (path stored relative to the YAML when possible)."""
    import os

    import yaml

    out = Path(path)
    d = Path(deck).resolve()
    try:
        rel = os.path.relpath(d, out.resolve().parent)
    except ValueError:  # another drive
        rel = str(d)
    doc: dict[str, Any] = {"deck": rel, "units": units, "mass": mass,
                           "interface": {k: int(v) for k, v in (interface or {}).items()},
                           "gauges": {}}
    out.write_text("# Nastran body for coach_rig_ros (coach-rig model import BODY.yaml)\n"
                   + yaml.safe_dump(doc, sort_keys=False))
    return out
