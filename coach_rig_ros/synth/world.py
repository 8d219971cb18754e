r"""The realistic measured world: how a real coach, road and instrumentation differ from the model.

A measurement the model did not make differs from the model in form, not only by the effect a
diagnosis looks for. :func:`draw_world` draws one such world from a seed and the tolerances of
``config/synth.yaml`` (``world:``); the synthesizer measures the truth coach in it and records
every draw in the truth sidecar (never in the bag). With ``fidelity: exact`` the world is the
model's own (today's closed world: the truth is the nominal model plus the hidden effects,
over the VPG road itself) -- for unit tests of the fitting machinery only.

The nuisances (each switched off by a zero tolerance):

* **Manufacturing scatter** of every stiffness, damping and mass of the multibody model and the
  tyres, and of the body regions' stiffness and the trim masses: the truth-only families
  :mod:`coach_rig_ros.families.scatter` and :mod:`coach_rig_ros.families.body_scatter`.
* **A finer truth body**: element length x ``element_length_factor`` and kept modes x
  ``modes_factor`` (discretisation and truncation error of the model's own mesh).
* **Another road**: a new realisation of the same ISO 8608 spectra and coherence
  (:func:`realise_track`: the track's random seed replaced), every obstacle moved along the
  track by :math:`N(0, \sigma_s^2)` [m] (kept inside its section) and its height, depth or
  amplitude scaled by :math:`1 + N(0, \sigma_h^2)` (truncated at 2 sigma); the driver's speed
  by :math:`1 + N(0, \sigma_v^2)`.
* **Sensor installation**: every accelerometer triad rotated by :math:`N(0, \sigma_\theta^2)`
  about each axis and displaced by :math:`N(0, \sigma_d^2)` per axis (sensor-family effects,
  :mod:`coach_rig_ros.families.sensor`).
* **The DAQ**: each channel group (accelerations, strokes, forces, strains) delayed by a
  uniform skew in :math:`\pm\tau` (fractional delay, exact in the frequency domain on a
  zero-padded record), and every channel through the anti-alias low-pass (Butterworth of order
  ``antialias_order`` at ``antialias_hz``, causal as an analogue filter is; emulated at the
  record's rate by the bilinear transform with the cut-off prewarped, which is the analogue
  response within 1e-3 in the evaluation band up to 45 Hz).

Tolerance figures are 2-sigma of truncated normal laws (the quoted "+-" of a production
tolerance covers about 95 %), except the skew (uniform: a channel group is anywhere in it).
"""

from __future__ import annotations

import dataclasses
import zlib
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from coach_rig_ros.config import ConfigModel
from coach_rig_ros.families import Effect, make_effect
from coach_rig_ros.families.scatter import truncated_normal
from coach_rig_ros.timehistory import TimeHistory


@dataclass(frozen=True)
class ScatterTolerances(ConfigModel):
    """Manufacturing tolerances (relative, 2-sigma): multibody stiffness, damping, mass, tyres;
    body region stiffness and trim masses."""

    stiffness: float = 0.10
    damping: float = 0.15
    mass: float = 0.03
    tyre: float = 0.08
    body_stiffness: float = 0.08
    body_mass: float = 0.05

    def validate(self) -> None:
        for k, v in vars(self).items():
            if not 0 <= v < 1:
                raise ValueError(f"world.scatter.{k} must lie in [0, 1), got {v}")


@dataclass(frozen=True)
class TruthBodyConfig(ConfigModel):
    """The truth body against the model's: element length and kept-mode factors."""

    element_length_factor: float = 0.7
    modes_factor: float = 1.5

    def validate(self) -> None:
        if not 0 < self.element_length_factor <= 1:
            raise ValueError("world.body.element_length_factor must lie in (0, 1]")
        if not self.modes_factor >= 1:
            raise ValueError("world.body.modes_factor must be >= 1")


@dataclass(frozen=True)
class RoadTolerances(ConfigModel):
    """Another road: new random realisation, obstacle position [m] and height (relative)
    1-sigma, driver speed (relative) 1-sigma."""

    reseed: bool = True
    obstacle_position_m: float = 0.5
    obstacle_height: float = 0.10
    speed: float = 0.03

    def validate(self) -> None:
        for k in ("obstacle_position_m", "obstacle_height", "speed"):
            if not getattr(self, k) >= 0:
                raise ValueError(f"world.road.{k} must be >= 0")


@dataclass(frozen=True)
class SensorTolerances(ConfigModel):
    """Installation of the accelerometers: placement [m] and orientation [deg], 2-sigma."""

    placement_m: float = 0.02
    orientation_deg: float = 2.0

    def validate(self) -> None:
        if not (self.placement_m >= 0 and self.orientation_deg >= 0):
            raise ValueError("world.sensors tolerances must be >= 0")


@dataclass(frozen=True)
class DAQConfig(ConfigModel):
    """Channel-group timing skew [s] (uniform +-) and the anti-alias low-pass (0: none)."""

    group_skew_s: float = 0.0005
    antialias_hz: float = 200.0
    antialias_order: int = 6

    def validate(self) -> None:
        if not (self.group_skew_s >= 0 and self.antialias_hz >= 0 and self.antialias_order >= 1):
            raise ValueError("world.daq: skew and cut-off must be >= 0, order >= 1")


@dataclass(frozen=True)
class WorldConfig:
    """``world:`` of ``synth.yaml`` (module docstring)."""

    fidelity: Literal["realistic", "exact"] = "realistic"
    scatter: ScatterTolerances = field(default_factory=ScatterTolerances)
    body: TruthBodyConfig = field(default_factory=TruthBodyConfig)
    road: RoadTolerances = field(default_factory=RoadTolerances)
    sensors: SensorTolerances = field(default_factory=SensorTolerances)
    daq: DAQConfig = field(default_factory=DAQConfig)


EXACT = WorldConfig(fidelity="exact")
"""The closed world: no nuisance at all."""

GROUP_QUANTITIES = ("acceleration", "stroke", "force", "strain")


def _rng(seed: int, name: str) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed), zlib.crc32(name.encode())]))


def _tnormal(rng: np.random.Generator, sigma: float) -> float:
    """A normal draw of std ``sigma`` truncated at 2 sigma."""
    return truncated_normal(rng, sigma)


@dataclass(frozen=True)
class WorldDraw:
    """One drawn world (module docstring): the truth spec's mesh factors, the nuisance effects
    on the truth model, the road seed and obstacle changes, the speed factor and the DAQ skews
    per channel group [s]. :meth:`to_dict` is the sidecar record."""

    seed: int
    fidelity: str
    element_length_factor: float
    modes_factor: float
    effects: tuple[Effect, ...]
    road_seed: int | None
    obstacle_shift_m: tuple[float, ...]
    obstacle_scale: tuple[float, ...]
    speed_factor: float
    skew_s: dict[str, float]
    antialias_hz: float
    antialias_order: int

    @property
    def exact(self) -> bool:
        return self.fidelity == "exact"

    def truth_spec(self, spec: Any) -> Any:
        """The truth body's spec: finer mesh, more kept modes than ``spec``."""
        return finer_spec(spec, self.element_length_factor, self.modes_factor)

    def track_config(self, cfg: Any) -> Any:
        """The realised road of the track config ``cfg`` (:func:`realise_track`)."""
        return realise_track(cfg, self)

    def daq(self, history: TimeHistory) -> TimeHistory:
        """``history`` as the DAQ records it: group skews, then the anti-alias filter."""
        return apply_daq(history, self.skew_s, self.antialias_hz, self.antialias_order)

    def to_dict(self) -> dict[str, Any]:
        return {"seed": self.seed, "fidelity": self.fidelity,
                "element_length_factor": self.element_length_factor,
                "modes_factor": self.modes_factor,
                "effects": [e.as_dict() for e in self.effects],
                "road_seed": self.road_seed,
                "obstacle_shift_m": list(self.obstacle_shift_m),
                "obstacle_scale": list(self.obstacle_scale),
                "speed_factor": self.speed_factor, "skew_s": dict(self.skew_s),
                "antialias_hz": self.antialias_hz, "antialias_order": self.antialias_order}


def finer_spec(spec: Any, element_factor: float, modes_factor: float) -> Any:
    """``spec`` with its body's element length x ``element_factor`` and kept modes x
    ``modes_factor`` (``spec`` itself for factors 1, 1)."""
    if element_factor == 1.0 and modes_factor == 1.0:
        return spec
    from coach_rig_ros.structure.bodyinwhite import load_body_config

    el = spec.element_length
    if el is None:
        el = load_body_config(spec.body_config).element_length
    return dataclasses.replace(spec, element_length=float(el) * element_factor,
                               cb_modes=round(spec.cb_modes * modes_factor))


def _n_obstacles(track_cfg: Any) -> int:
    return sum(len(sec.obstacles) for sec in track_cfg.sections)


def draw_world(cfg: WorldConfig, seed: int, track_cfg: Any | None = None,
               triads: tuple[str, ...] | None = None, *, truth_body: bool = True
               ) -> WorldDraw:
    """Draw a world from ``seed`` (module docstring). ``track_cfg``: the road to realise (its
    obstacle count sizes the obstacle draws; None: no road changes); ``triads``: the
    accelerometer triads to misplace (default the catalog's); ``truth_body``: the finer truth
    body (the diagnosis's nuisance ensemble leaves it out: it simulates the model)."""
    if cfg.fidelity == "exact":
        return WorldDraw(int(seed), "exact", 1.0, 1.0, (), None, (), (), 1.0, {}, 0.0, 1)
    from coach_rig_ros.families.sensor import accelerometer_triads

    sc, rd, se, dq = cfg.scatter, cfg.road, cfg.sensors, cfg.daq
    effects: list[Effect] = []
    if any(v > 0 for v in (sc.stiffness, sc.damping, sc.mass, sc.tyre)):
        effects.append(make_effect("scatter", seed=float(seed), stiffness=sc.stiffness,
                                   damping=sc.damping, mass=sc.mass, tyre=sc.tyre))
    if sc.body_stiffness > 0 or sc.body_mass > 0:
        effects.append(make_effect("body_scatter", seed=float(seed),
                                   stiffness=sc.body_stiffness, mass=sc.body_mass))
    if se.placement_m > 0 or se.orientation_deg > 0:
        for loc in (triads if triads is not None else accelerometer_triads()):
            r = _rng(seed, f"sensor.{loc}")
            angles = [_tnormal(r, 0.5 * se.orientation_deg) for _ in range(3)]
            offsets = [_tnormal(r, 0.5 * se.placement_m) for _ in range(3)]
            effects.append(make_effect("sensor", location=loc, rx=angles[0], ry=angles[1],
                                       rz=angles[2], dx=offsets[0], dy=offsets[1],
                                       dz=offsets[2]))
    n_ob = _n_obstacles(track_cfg) if track_cfg is not None else 0
    r = _rng(seed, "road")
    road_seed = int(r.integers(0, 2**31 - 1)) if (track_cfg is not None and rd.reseed) else None
    shifts = tuple(_tnormal(r, rd.obstacle_position_m) for _ in range(n_ob))
    scales = tuple(1.0 + _tnormal(r, rd.obstacle_height) for _ in range(n_ob))
    speed = 1.0 + _tnormal(_rng(seed, "speed"), rd.speed)
    rs = _rng(seed, "daq")
    skew = {q: float(rs.uniform(-dq.group_skew_s, dq.group_skew_s)) if dq.group_skew_s > 0
            else 0.0 for q in GROUP_QUANTITIES}
    return WorldDraw(int(seed), "realistic",
                     cfg.body.element_length_factor if truth_body else 1.0,
                     cfg.body.modes_factor if truth_body else 1.0, tuple(effects), road_seed,
                     shifts, scales, speed, skew, dq.antialias_hz, dq.antialias_order)


_HEIGHT_FIELDS = ("height", "depth", "amplitude", "height_std", "joint_depth")


def realise_track(cfg: Any, draw: WorldDraw) -> Any:
    """The track config ``cfg`` as the drawn road: the random seed replaced, obstacles moved
    (clipped so that each stays inside its section) and their heights scaled."""
    if draw.road_seed is None and not draw.obstacle_shift_m:
        return cfg
    k = 0
    sections = []
    for sec in cfg.sections:
        obs = []
        for ob in sec.obstacles:
            shift = draw.obstacle_shift_m[k] if k < len(draw.obstacle_shift_m) else 0.0
            scale = draw.obstacle_scale[k] if k < len(draw.obstacle_scale) else 1.0
            k += 1
            length = getattr(ob, "length", None) or 0.0
            at = float(np.clip(ob.at + shift, 0.0, max(0.0, sec.length - length)))
            changes: dict[str, Any] = {"at": at}
            for f in _HEIGHT_FIELDS:
                if hasattr(ob, f):
                    changes[f] = getattr(ob, f) * scale
            obs.append(dataclasses.replace(ob, **changes))
        sections.append(dataclasses.replace(sec, obstacles=tuple(obs)))
    return dataclasses.replace(cfg, sections=tuple(sections),  # checked when made
                               seed=cfg.seed if draw.road_seed is None else draw.road_seed)


def fractional_delay(x: np.ndarray, delay_samples: float) -> np.ndarray:
    """``x`` (samples x channels) delayed by ``delay_samples`` (any real number): a linear
    phase :math:`e^{-i\\omega\\tau}` on the record zero-padded to twice its length, so nothing
    wraps around; exact for band-limited signals."""
    if delay_samples == 0.0:
        return np.array(x, dtype=np.float64, copy=True)
    n = x.shape[0]
    m = 2 * n
    spec = np.fft.rfft(x, n=m, axis=0)
    w = 2 * np.pi * np.fft.rfftfreq(m)
    spec *= np.exp(-1j * w * delay_samples)[:, None]
    return np.fft.irfft(spec, n=m, axis=0)[:n]


def apply_daq(history: TimeHistory, skew_s: dict[str, float], antialias_hz: float,
              order: int) -> TimeHistory:
    """``history`` with each quantity group delayed by its skew [s] and every channel through
    the causal Butterworth anti-alias low-pass (module docstring); units unchanged."""
    from scipy.signal import butter, sosfilt, sosfilt_zi

    from coach_rig_ros.channels import load_catalog

    cat = load_catalog()
    data = np.array(history.data, dtype=np.float64, copy=True)
    fs = history.sample_rate
    for q, tau in skew_s.items():
        cols = [i for i, n in enumerate(history.names) if n in cat and cat[n].quantity == q]
        if cols and tau != 0.0:
            data[:, cols] = fractional_delay(data[:, cols], tau * fs)
    if antialias_hz > 0 and antialias_hz < 0.5 * fs:
        sos = butter(order, antialias_hz, fs=fs, output="sos")
        zi = sosfilt_zi(sos)[:, :, None] * data[0][None, None, :]   # running before the record
        data, _ = sosfilt(sos, data, axis=0, zi=zi)
    return dataclasses.replace(history, data=data)


__all__ = [
    "EXACT",
    "DAQConfig",
    "RoadTolerances",
    "ScatterTolerances",
    "SensorTolerances",
    "TruthBodyConfig",
    "WorldConfig",
    "WorldDraw",
    "apply_daq",
    "draw_world",
    "finer_spec",
    "fractional_delay",
    "realise_track",
]
