"""Track composition: :func:`build_track` (random field x roughness envelope + obstacles).

A :class:`Track` is the composed grid plus its config. A track with ``loop: true`` is a closed
loop (:attr:`~.grid.RoadGrid.period` = its length): lookups wrap, the random profile is
generated periodic and the roughness cross-fade wraps, so any duration can be driven without a
step at the lap joint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coach_rig_ros.vehicle.road.config import DEFAULT_TRACKS_FILE, TrackConfig, load_tracks
from coach_rig_ros.vehicle.road.grid import RoadError, RoadGrid
from coach_rig_ros.vehicle.road.obstacles import add_obstacle
from coach_rig_ros.vehicle.road.profile import random_field


@dataclass(frozen=True)
class Track:
    """A composed track: its config, the road grid and where each section starts.

    Attributes:
        config: the :class:`TrackConfig` it was built from.
        grid: the road heights.
        section_start: (n_sections,) s at the start of each section [m]; section_end likewise.
    """

    config: TrackConfig
    grid: RoadGrid
    section_start: np.ndarray
    section_end: np.ndarray

    @property
    def name(self) -> str:
        return self.config.name

    def section_at(self, s: float) -> str:
        """Name of the section at distance ``s`` [m] (wrapped on a loop, else first/last
        beyond the ends)."""
        if self.grid.period > 0:
            s = s % self.grid.period
        k = int(np.searchsorted(self.section_end, s, side="right"))
        sec = self.config.sections[min(k, len(self.config.sections) - 1)]
        return sec.name


def _section_edges(cfg: TrackConfig) -> tuple[np.ndarray, np.ndarray]:
    lengths = np.array([sec.length for sec in cfg.sections])
    end = np.cumsum(lengths)
    return end - lengths, end


def _roughness_envelope(cfg: TrackConfig, s: np.ndarray) -> np.ndarray:
    """sqrt(Gd(n0)) along s, linearly cross-faded over ``blend`` at section boundaries."""
    start, end = _section_edges(cfg)
    amp = np.zeros(s.shape)
    for sec, a, b in zip(cfg.sections, start, end, strict=True):
        amp[(s >= a) & (s < b)] = math.sqrt(sec.roughness)
    amp[s >= end[-1]] = math.sqrt(cfg.sections[-1].roughness)
    nb = round(cfg.blend / cfg.ds)
    if nb > 1:
        ker = np.ones(nb) / nb
        if cfg.loop:  # wrap: the last section blends into the first across the lap joint
            padded = np.concatenate([amp[-nb - 1:-1], amp, amp[1:nb + 1]])
        else:
            padded = np.concatenate([np.full(nb, amp[0]), amp, np.full(nb, amp[-1])])
        amp = np.convolve(padded, ker, mode="same")[nb:-nb]
    return amp


def build_track(cfg: TrackConfig) -> Track:
    """Compose the road grid of ``cfg``: random field x roughness envelope + obstacles."""
    n_s = round(cfg.length / cfg.ds) + 1
    n_y = round(cfg.width / cfg.dy) + 1
    s = cfg.ds * np.arange(n_s)
    y = -0.5 * (n_y - 1) * cfg.dy + cfg.dy * np.arange(n_y)
    seq = np.random.SeedSequence(cfg.seed)
    field_seed, obstacle_seed = seq.spawn(2)
    z = np.zeros((n_s, n_y))
    env = _roughness_envelope(cfg, s)
    if np.any(env > 0):
        try:
            unit = random_field(n_s, cfg.ds, y, cfg.band, cfg.coherence,
                                np.random.default_rng(field_seed), cfg.waviness, 1.0, cfg.loop)
        except RoadError as exc:
            raise RoadError(f"track {cfg.name!r}: {exc}") from None
        z += env[:, None] * unit
    start, end = _section_edges(cfg)
    ob_rngs = obstacle_seed.spawn(len(cfg.sections))
    for sec, a, b, sq in zip(cfg.sections, start, end, ob_rngs, strict=True):
        rng = np.random.default_rng(sq)
        for ob in sec.obstacles:
            add_obstacle(z, s, y, ob, float(a), float(b), rng)
    if cfg.loop:
        z[-1] = z[0]
    grid = RoadGrid(z=z, s0=0.0, ds=cfg.ds, y0=float(y[0]), dy=cfg.dy,
                    curvature=np.zeros(n_s), name=cfg.name,
                    period=cfg.ds * (n_s - 1) if cfg.loop else 0.0)
    return Track(config=cfg, grid=grid, section_start=start, section_end=end)


def load_track(name: str | None = None, path: str | Path = DEFAULT_TRACKS_FILE) -> Track:
    """Build the track ``name`` (default track if ``None``) from a tracks YAML file."""
    return build_track(load_tracks(path).get(name))
