r"""Virtual proving-ground roads: ISO 8608 random profiles, left/right coherence, obstacles.

A road is a **sampled height grid** ``z[i, j]`` [m] over the track coordinates ``s`` (distance
along the track centre line, [m]) and ``y`` (lateral position, [m], rightwards positive like the
vehicle y axis), bilinear between the nodes (:mod:`.grid`). The random profile of a section is
Gaussian with the ISO 8608:2016 displacement PSD :math:`G_d(n) = G_d(n_0)(n/n_0)^{-w}` of its
class and the configured left/right coherence (:mod:`.profile`); obstacles are added on top
(:mod:`.obstacles`). A :class:`Track` is the composed grid plus its config (:mod:`.track`);
:func:`load_tracks` reads ``config/tracks.yaml`` (:mod:`.config`). A track with ``loop: true``
is a closed loop (:attr:`RoadGrid.period` = its length): lookups wrap, the random profile is
generated periodic and the roughness cross-fade wraps, so any duration can be driven without a
step at the lap joint.

**Modules** (each public name below is re-exported here):

* :mod:`.grid` — :class:`RoadGrid`, the numba lookup kernels :func:`bilinear`,
  :func:`bilinear_many`; :class:`RoadError`.
* :mod:`.profile` — ISO 8608 (:data:`N0`, :data:`ISO_BAND`, :data:`ISO8608_GD_N0`,
  :func:`iso8608_psd`), :class:`Coherence`, :func:`random_field` (FFT shaping).
* :mod:`.obstacles` — :class:`Pave`, :class:`Pothole`, :class:`Bump`, :class:`Washboard`,
  :func:`add_obstacle`.
* :mod:`.config` — :class:`Section`, :class:`TrackConfig`, :class:`TracksFile`,
  :func:`tracks_from_dict`, :func:`load_tracks`, :data:`DEFAULT_TRACKS_FILE`.
* :mod:`.track` — :class:`Track`, :func:`build_track`, :func:`load_track`.
"""

from __future__ import annotations

from coach_rig_ros.vehicle.road.config import (
    DEFAULT_TRACKS_FILE,
    Section,
    TrackConfig,
    TracksFile,
    load_tracks,
    tracks_from_dict,
)
from coach_rig_ros.vehicle.road.grid import RoadError, RoadGrid, bilinear, bilinear_many
from coach_rig_ros.vehicle.road.obstacles import (
    Bump,
    Obstacle,
    Pave,
    Pothole,
    Washboard,
    add_obstacle,
)
from coach_rig_ros.vehicle.road.profile import (
    ISO8608_GD_N0,
    ISO_BAND,
    N0,
    Coherence,
    IsoClass,
    iso8608_psd,
    random_field,
)
from coach_rig_ros.vehicle.road.track import Track, build_track, load_track

__all__ = [
    "DEFAULT_TRACKS_FILE",
    "ISO8608_GD_N0",
    "ISO_BAND",
    "N0",
    "Bump",
    "Coherence",
    "IsoClass",
    "Obstacle",
    "Pave",
    "Pothole",
    "RoadError",
    "RoadGrid",
    "Section",
    "Track",
    "TrackConfig",
    "TracksFile",
    "Washboard",
    "add_obstacle",
    "bilinear",
    "bilinear_many",
    "build_track",
    "iso8608_psd",
    "load_track",
    "load_tracks",
    "random_field",
    "tracks_from_dict",
]
