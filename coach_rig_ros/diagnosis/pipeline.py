r"""Diagnose a measured bag: what is wrong, which extension explains it, the gain.

:func:`diagnose` is the whole automatic loop of design.md §8 (pure core: no rclpy, no CLI), for
a measurement on the proving ground (``mode="vpg"``) or on the rig (``mode="rig"``):

1. **Setup**: proving ground (:class:`RunSetup`): the measured bag's track, speed and duration
   come from its synthesizer sidecar (:func:`~coach_rig_ros.synth.synthesize.read_truth`, only
   those fields -- the sidecar's effects are *never* read) when present, else from the
   arguments (duration default: the bag's length). Every simulation below drives that track at
   that speed for that duration, so the measured and simulated excitation are the same road.
   Rig (:class:`RigSetup`): the measured bag was recorded on the rig playing a known drive
   (sidecar, or ``drive``); every simulation plays the same drive through the actuator chain
   into the extended rig-mode coach -- the excitation is known, so no iteration is needed to
   compare, and the gain is the re-run on that drive. ``tyre_long`` is not tried there (the
   spindles are driven).
2. **Nominal run** (:class:`ExtendedRuns`, cached): the nominal coach in the setup (proving
   ground or rig), correlated against the measured bag (:func:`~coach_rig_ros.signals.correlation.
   correlate`, ``config/correlation.yaml``), and its :func:`~.discrepancy.discrepancy_picture`.
3. **Hypotheses** (:func:`extensions`): every synthesizer effect family as a parameterised
   *model extension* (:class:`Extension`, table below). Its residuals
   :math:`r(\theta)` = :func:`~.discrepancy.band_residuals` (weighted log band-energy ratios on
   the nominal run's cells) of the extended model ``TruthModel(spec, [effect(theta)])`` run in
   the same setup and correlated against the same measured bag. Every extension but
   ``damping`` contains the nominal model at its ``nominal`` parameters (nested; see the
   damping note).
4. **Which families** (:func:`plausible_families`, when ``families`` is not given): a family is
   tried when the discrepancy picture has a finding (an over/under group x band cell) where the
   family shows (effect registry ``shows_on``):

   ========== ===================================================================
   damping    always (the thesis's primary suspect; global, one parameter)
   modes      an acceleration or strain finding in a structural band overlapping
              12-45 Hz (the local response above the nominal mode cut-off)
   mounts     an acceleration finding in a band overlapping 3-12 Hz
   joint      a strain finding, or an acceleration finding overlapping 3-8 Hz
   damper     a stroke or spindle-force finding overlapping 0-3 or 8-20 Hz, or an
              acceleration finding in the rigid-body band
   payload    a strain finding overlapping 0-3 or 12-20 Hz, a lateral/longitudinal
              spindle-force finding (``forces Y`` / ``forces X``), or a lateral
              acceleration finding at section B or D (``acc Y ... B|D``)
   tyre_long  a longitudinal spindle-force finding (``forces X``)
   sensor     a suspect triad (:func:`suspect_triads`): one of its channels is among
              the picture's worst channels and an outlier among the accelerations of
              that band -- one ``sensor:<location>`` hypothesis per suspect triad
   ========== ===================================================================

   When the picture has **no finding at all**, every family is tried: an effect too weak or
   too diffuse to push a whole group x band cell past the ratio threshold (a 800 kg payload
   on 10 s of track) still leaves a misfit the fits can explain, and a bag of noise alone
   goes through the same significance guard over all candidates (the answer ``none`` is a
   tested verdict, not a skipped one). Screening keeps the cost bounded. ``sensor`` keeps
   its own rule then too (a triad is only suspected by its channels).
5. **Fit and select** (:func:`~.explain.explain`): every hypothesis is fitted (LM by default,
   per-family route overrides via ``methods``: ``{"damping": "ccf"}`` for the thesis route,
   ``{"modes": "ladder"}`` for the integer mode count) and the cause is named by AICc with
   the significance guard (``"none"`` below it).
5b. **Lack of fit** (``lack_of_fit`` in the config, default 1): when the cause is ``damping``
   and its weighted RSS per residual stays above the threshold (noise alone leaves about
   0.02-0.3 on these residuals; the thesis's banded law fitted by one level leaves 21 on the
   default coach), the four-ratio banded law :func:`banded_damping` (``damping:banded``) is
   fitted too (CCF route, thesis 3.4) and joins the selection: AICc decides between one
   level and four.
6. **Gain**: the adopted extension (the cause's fit) is re-run -- the same run the fit's last
   evaluation made, memoised -- correlated again, and :class:`Metrics` before -> after are
   reported for targets (the recorded accelerations) and non-targets (strains, damper strokes,
   spindle forces): mean/max TDDI, mean :math:`D_{rel}`, channels with :math:`D_{rel}` inside
   0.53-1.8, band-energy error (mean :math:`|\rho|` over the unmasked cells) and the median
   :math:`|\ln D_{rel}|`; the gain is the relative improvement
   :math:`(m_{before} - m_{after}) / m_{before}` (> 0 = better).
7. **Two families** (``pair_partners`` in the config, default 1): when the discrepancy left
   by the named single cause still shows a finding or a suspect triad (the picture of the
   adopted run: :func:`pair_partners`), the families plausible for that residual picture are
   screened *with the cause fixed at its fit* (:mod:`.screening`), and the best partner whose
   screening already beats the single by the selection margin is fitted jointly with the
   cause (:class:`PairedExtension` ``"a+b"``, LM from the single's fit and the partner's
   screening point). :func:`~.selection.select_combination` names the pair only if it passes
   the guard against the nominal model and beats the single by the same guard (margin +
   nested F-test); otherwise the single stands. Single-family causes that explain the data
   to noise leave a clean residual picture, so they cost nothing here.

**Extensions** (physical parameters, coded ranges; ``log`` = coded in :math:`\log_{10}`):

=================== ===================== ============================= =======================
hypothesis          parameter             range (coding)                nominal / effect
=================== ===================== ============================= =======================
damping             ``scale`` [-]         0.25-40 (log)                 (1); banded law with
                                                                        r1..r4 = 0.01 scale,
                                                                        ``above`` = 0.1
joint:<region>      ``scale`` [-]         0.1-3 (log)                   1; E, G of the region
mounts              ``scale`` [-]         0.2-5 (log)                   1; all mounts
damper              ``rebound``,          0.3-3 (log) each              1, 1; both axles
                    ``compression`` [-]
payload             ``mass_kg`` [kg]      0-4000 (linear)               0; at x = 8 m, z = 1.4
tyre_long           ``stiffness_scale``   0.2-5 (log)                   1; relaxation 1
modes               ``n_modes`` [-]       cb_modes-3 cb_modes (log,     cb_modes; fixed-interface
                                          integer, ladder route)        modes of the body
sensor:<location>   ``rx``, ``ry``,       -30-30 (linear) each          0, 0, 0; rotation of the
                    ``rz`` [deg]                                        triad, no displacement
=================== ===================== ============================= =======================

* ``damping``: one overall level of the banded CRATIO law (thesis expression #2): every band
  ratio 0.01 x ``scale`` (so ``scale`` = 1 is 1 %, the nominal ``adams_default`` below 100 Hz).
  It is **not** exactly nested: the nominal law's 10 % for modes in 100-200 Hz and 100 % above
  1 kHz cannot be written with the effect's fixed band edges (10/20/40/200 Hz), and on a
  noise-only bag the difference is visible at the noise level (RSS 10.0 at ``scale`` 1 vs 9.4
  nominal, small model, 20 s). So its ``nominal`` is None: the selection applies the AICc margin
  alone (no nested F-test) and LM starts at the range centre (``scale`` 3.2).
* ``joint``: one hypothesis per region; default regions :data:`DEFAULT_JOINT_REGIONS` (the
  derived overhang/between-axle zones and the door portals, where the thesis's load paths ran)
  -- each costs a Craig-Bampton rebuild, so the 17 regions are not all tried by default.
* ``payload``: the mass only; its position is fixed at the effect's default (rear luggage,
  x = 8 m) -- at mass 0 a position is not identifiable (zero Jacobian column).
* ``tyre_long``: the slip stiffness only (relaxation length nominal): both shape the same
  3-20 Hz fore-aft response and are nearly collinear in band energies.
* ``modes``: the truth keeps more fixed-interface Craig-Bampton modes than the nominal body
  (the nominal count is the lower bound, nested). A count is an integer and the response is
  piecewise constant in it, so it has no derivative: the ``ladder`` route
  (:func:`~.sensitivity.fit`) searches the integers (the 5 log-spaced screening counts, then
  brackets of 4) and the uncertainty comes from the RSS profile's curvature (floored at the
  rounding variance 1/12). Every count is a Craig-Bampton rebuild (cached on disk by count).
* ``sensor:<location>``: the triaxial accelerometer at ``location`` is rotated
  (:math:`R = R_z R_y R_x`, readings :math:`R^T a`). Only the three rotations are fitted: a
  displacement of a few centimetres changes the readings by :math:`\alpha \times d`, below the
  noise of band energies, and would need the modal accelerations the history does not keep.
  A rotation acts on the outputs alone, so these hypotheses cost no simulation
  (:meth:`ExtendedRuns.simulate` rotates the nominal run's readings). Only suspect
  triads are tried (rule above): a rotated sensor changes its own three channels, nothing
  else, and the non-target channels after adoption are the nominal run's.

Runs are independent simulations: ``map_fn`` (builtin ``map`` by default; a thread or DDS pool
plugs in) evaluates the Jacobian columns / design points of each fit, results in order, so
parallel and serial give the same numbers.
"""

from __future__ import annotations

import dataclasses
import json
import math
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from coach_rig_ros.bags import bag_version, read_bag_cached
from coach_rig_ros.channels import ChannelCatalog, load_catalog
from coach_rig_ros.diagnosis.config import DiagnosisConfig, load_diagnosis_config
from coach_rig_ros.diagnosis.discrepancy import (
    BandResidualEvaluator,
    Cell,
    DiscrepancyPicture,
    discrepancy_picture,
)
from coach_rig_ros.diagnosis.doe import Factor, to_physical
from coach_rig_ros.diagnosis.explain import Explanation, explain
from coach_rig_ros.diagnosis.screening import kept, screen
from coach_rig_ros.diagnosis.selection import NONE, score, select, select_combination
from coach_rig_ros.diagnosis.sensitivity import EvaluatedHypothesis, MapFn, Method
from coach_rig_ros.diagnosis.sensitivity import fit as fit_hypothesis
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.signals.correlation import CorrelationConfig, CorrelationResult, correlate
from coach_rig_ros.simulation import ModelSpec
from coach_rig_ros.structure.threads import blas_threads
from coach_rig_ros.synth.effects import Effect, make_effect
from coach_rig_ros.timehistory import TimeHistory

SCHEMA_ID = "coach_rig_ros/diagnosis/1"
SCHEMA_PATH = Path(__file__).with_name("diagnosis_schema.json")
EXTENSION_FAMILIES = ("damping", "modes", "mounts", "joint", "damper", "payload", "tyre_long",
                      "sensor")
"""Families :func:`extensions` can build (every synthesizer family)."""
MODES_RANGE = 3
"""The ``modes`` extension keeps ``cb_modes`` to ``MODES_RANGE x cb_modes`` modes."""
SENSOR_ANGLE_DEG = 30.0
"""The ``sensor`` extension's rotations range over +-30 deg."""
DEFAULT_JOINT_REGIONS = ("front_overhang", "rear_overhang", "between_axles",
                         "right_door_portals")
NOMINAL_DAMPING_RATIO = 0.01


class PipelineError(CoachRigError):
    """Unknown family, unusable measured bag or setup (message names it)."""


# ------------------------------------------------------------------------------ extensions


@dataclass(frozen=True)
class Extension:
    """A hypothesis family as a model extension.

    Attributes:
        name: hypothesis name (``damping``, ``joint:rear_overhang``).
        family: effect family of :mod:`coach_rig_ros.synth.effects`.
        factors: fitted parameters (physical ranges, coding).
        nominal: parameter values at which the extension is the nominal model (None: not
            nested).
        fixed: effect parameters held fixed (``(name, value)``).
        derived: effect parameters computed from the fitted ones: ``(effect param, fitted
            param, factor)`` -> ``effect param = factor x fitted param``.
    """

    name: str
    family: str
    factors: tuple[Factor, ...]
    nominal: tuple[float, ...] | None
    fixed: tuple[tuple[str, float | str], ...] = ()
    derived: tuple[tuple[str, str, float], ...] = ()

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.factors)

    def at_nominal(self, params: Mapping[str, float]) -> bool:
        """``params`` are the nested nominal ones (up to the coding round trip)."""
        return self.nominal is not None and all(
            abs(float(params[n]) - v) <= 1e-12 * max(1.0, abs(v))
            for n, v in zip(self.parameter_names, self.nominal, strict=True))

    def effects(self, params: Mapping[str, float]) -> tuple[Effect, ...]:
        """The effects to run at ``params``: none at the nominal parameters (the nominal
        model), else :meth:`effect`."""
        return () if self.at_nominal(params) else (self.effect(params),)

    def effect(self, params: Mapping[str, float]) -> Effect:
        """The synthesizer effect of this extension at physical ``params``."""
        missing = [n for n in self.parameter_names if n not in params]
        if missing:
            raise PipelineError(f"extension {self.name}: parameters {missing} not given")
        values: dict[str, Any] = dict(self.fixed)
        derived = {d[1] for d in self.derived}
        for n in self.parameter_names:
            if n not in derived:
                values[n] = float(params[n])
        for target, src, factor in self.derived:
            values[target] = factor * float(params[src])
        return make_effect(self.family, **values)


def _log(name: str, lo: float, hi: float) -> Factor:
    return Factor(name, lo, hi, "log")


@dataclass(frozen=True)
class PairedExtension:
    """Two single-family extensions at once, hypothesis ``"<first>+<second>"`` (step 7).

    Parameters: the first's, then the second's, named ``"<hypothesis>.<parameter>"``
    (``damper.rebound``, ``sensor:ACDOV.rx``); nominal: both members' (nested when both
    are). A member at its nominal parameters contributes no effect, so a pair with one member
    at rest is that single extension's run (shared with it, not simulated again).
    """

    first: Extension
    second: Extension

    @property
    def members(self) -> tuple[Extension, Extension]:
        return (self.first, self.second)

    @property
    def name(self) -> str:
        return f"{self.first.name}+{self.second.name}"

    @property
    def factors(self) -> tuple[Factor, ...]:
        return tuple(dataclasses.replace(f, name=f"{e.name}.{f.name}")
                     for e in self.members for f in e.factors)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.factors)

    @property
    def nominal(self) -> tuple[float, ...] | None:
        if self.first.nominal is None or self.second.nominal is None:
            return None
        return (*self.first.nominal, *self.second.nominal)

    def member_params(self, params: Mapping[str, float]) -> tuple[dict[str, float], ...]:
        """Each member's own parameters out of the pair's."""
        return tuple({n: float(params[f"{e.name}.{n}"]) for n in e.parameter_names}
                     for e in self.members)

    def at_nominal(self, params: Mapping[str, float]) -> bool:
        return all(e.at_nominal(q) for e, q in zip(self.members, self.member_params(params),
                                                   strict=True))

    def effects(self, params: Mapping[str, float]) -> tuple[Effect, ...]:
        return tuple(x for e, q in zip(self.members, self.member_params(params), strict=True)
                     for x in e.effects(q))


AnyExtension = Extension | PairedExtension


def accelerometer_triads(catalog: ChannelCatalog | None = None) -> tuple[str, ...]:
    """Locations (channel name without the axis letter) of the catalog's triaxial
    accelerometers: acceleration channels ``<loc>X``, ``<loc>Y``, ``<loc>Z`` all present."""
    cat = catalog or load_catalog()
    acc = {c.name for c in cat.channels if c.quantity == "acceleration"}
    locs = dict.fromkeys(n[:-1] for n in sorted(acc) if n[-1] in "XYZ")
    return tuple(loc for loc in locs if all(loc + ax in acc for ax in "XYZ"))


SUSPECT_Z = 3.0
"""Robust z-score beyond which a channel is an outlier among the accelerations of its band."""


def suspect_triads(picture: DiscrepancyPicture, catalog: ChannelCatalog | None = None
                   ) -> tuple[str, ...]:
    """Triads with a channel among the picture's worst channels that is an **outlier** among
    the accelerations of that band, in worst-channel order.

    A rotated accelerometer changes its own three channels and nothing else, so its signature
    is one channel far off while the accelerations around it are not -- unlike a model error
    that moves every acceleration of a band together (the worst channels are then merely the
    extremes of a broad finding). A worst channel :math:`c` in band :math:`b` is an outlier
    when its :math:`\\rho_{cb}` is beyond the picture's threshold and differs from the median
    :math:`m_b` of the other triads' accelerations in that band by more than
    :math:`\\max(\\ln t, z\\,s_b)`, :math:`s_b = 1.4826\\,\\mathrm{MAD}` (robust std),
    :math:`z` = :data:`SUSPECT_Z`.
    """
    triads = set(accelerometer_triads(catalog))
    lim = math.log(picture.threshold)
    rho = np.asarray(picture.log_ratio, dtype=np.float64)
    rows = [(i, n[:-1]) for i, n in enumerate(picture.channels) if n[:-1] in triads]
    out: list[str] = []
    for w in picture.worst:
        loc = w.name[:-1]
        if loc not in triads or not abs(w.log_ratio) > lim:
            continue
        b = picture.bands.index(w.band)
        others = np.array([rho[i, b] for i, t in rows if t != loc])
        others = others[np.isfinite(others)]
        if others.size == 0:
            continue
        med = float(np.median(others))
        scale = 1.4826 * float(np.median(np.abs(others - med)))
        if abs(w.log_ratio - med) > max(lim, SUSPECT_Z * scale):
            out.append(loc)
    return tuple(dict.fromkeys(out))


def extensions(families: Sequence[str] | None = None,
               joint_regions: Sequence[str] = DEFAULT_JOINT_REGIONS, *,
               cb_modes: int | None = None, sensor_locations: Sequence[str] | None = None
               ) -> tuple[Extension, ...]:
    """The extensions of ``families`` (default :data:`EXTENSION_FAMILIES`; module docstring
    table); ``joint`` expands to one extension per region of ``joint_regions``, ``sensor`` to
    one per location of ``sensor_locations`` (default every :func:`accelerometer_triads`);
    ``modes`` counts from the nominal ``cb_modes`` (default :class:`ModelSpec`'s)."""
    fams = tuple(families) if families is not None else EXTENSION_FAMILIES
    unknown = [f for f in fams if f not in EXTENSION_FAMILIES]
    if unknown:
        raise PipelineError(f"diagnosis: no model extension for families {unknown}; "
                            f"available: {', '.join(EXTENSION_FAMILIES)}")
    out: list[Extension] = []
    for f in fams:
        if f == "damping":
            out.append(Extension(
                "damping", "damping", (_log("scale", 0.25, 40.0),), None,
                fixed=(("above", 0.1),),
                derived=tuple((r, "scale", NOMINAL_DAMPING_RATIO)
                              for r in ("r1", "r2", "r3", "r4"))))
        elif f == "mounts":
            out.append(Extension("mounts", "mounts", (_log("scale", 0.2, 5.0),), (1.0,),
                                 fixed=(("mount", "all"),)))
        elif f == "joint":
            from coach_rig_ros.structure.bodyinwhite import REGIONS

            bad = [r for r in joint_regions if r not in REGIONS]
            if bad:
                raise PipelineError(f"diagnosis: unknown joint regions {bad}; regions: "
                                    f"{', '.join(REGIONS)}")
            out.extend(Extension(f"joint:{r}", "joint", (_log("scale", 0.1, 3.0),), (1.0,),
                                 fixed=(("region", r),)) for r in joint_regions)
        elif f == "damper":
            out.append(Extension("damper", "damper", (_log("rebound", 0.3, 3.0),
                                                      _log("compression", 0.3, 3.0)),
                                 (1.0, 1.0), fixed=(("axle", "both"),)))
        elif f == "payload":
            out.append(Extension("payload", "payload", (Factor("mass_kg", 0.0, 4000.0),),
                                 (0.0,), fixed=(("x", 8.0), ("y", 0.0), ("z", 1.4),
                                                ("passenger_scale", 1.0))))
        elif f == "tyre_long":
            out.append(Extension("tyre_long", "tyre_long", (_log("stiffness_scale", 0.2, 5.0),),
                                 (1.0,), fixed=(("relaxation_scale", 1.0),)))
        elif f == "modes":
            n0 = int(cb_modes if cb_modes is not None else ModelSpec().cb_modes)
            out.append(Extension("modes", "modes",
                                 (Factor("n_modes", n0, MODES_RANGE * n0, "log", integer=True),),
                                 (float(n0),)))
        elif f == "sensor":
            triads = accelerometer_triads()
            locs = tuple(sensor_locations) if sensor_locations is not None else triads
            bad = [loc for loc in locs if loc not in triads]
            if bad:
                raise PipelineError(f"diagnosis: no triaxial accelerometer {bad}; triads: "
                                    f"{', '.join(triads)}")
            a = SENSOR_ANGLE_DEG
            out.extend(Extension(f"sensor:{loc}", "sensor",
                                 tuple(Factor(r, -a, a) for r in ("rx", "ry", "rz")),
                                 (0.0, 0.0, 0.0),
                                 fixed=(("location", loc), ("dx", 0.0), ("dy", 0.0),
                                        ("dz", 0.0))) for loc in locs)
    return tuple(out)


BANDED_DAMPING = "damping:banded"


def banded_damping() -> Extension:
    """The thesis's banded damping law (expression #2) as a four-parameter extension:
    ratios ``r1..r4`` of the 0-10 / 10-20 / 20-40 / 40-200 Hz modes, each 0.25-40 % (log),
    10 % above 200 Hz (module docstring, step 5b)."""
    return Extension(BANDED_DAMPING, "damping",
                     tuple(_log(r, 0.0025, 0.4) for r in ("r1", "r2", "r3", "r4")), None,
                     fixed=(("above", 0.1),))


def _band_edges(label: str) -> tuple[float, float]:
    lo, hi = label.removesuffix(" Hz").split("-")
    return float(lo), float(hi)


def _overlaps(label: str, lo: float, hi: float) -> bool:
    a, b = _band_edges(label)
    return a < hi and b > lo


def plausible_families(picture: DiscrepancyPicture, mode: str = "vpg") -> tuple[str, ...]:
    """Families whose signature the picture's findings show (module docstring rule), in
    :data:`EXTENSION_FAMILIES` order; ``damping`` always; every family when there is no
    finding at all (``sensor`` only with a suspect triad, :func:`suspect_triads`);
    ``tyre_long`` never in ``rig`` mode (the spindles are driven: no tyres)."""
    fams = [f for f in _plausible(picture) if f != "tyre_long" or mode == "vpg"]
    return tuple(fams)


def _plausible(picture: DiscrepancyPicture) -> tuple[str, ...]:
    fs: tuple[Cell, ...] = picture.findings
    if not fs:
        return tuple(f for f in EXTENSION_FAMILIES
                     if f != "sensor" or suspect_triads(picture))
    acc = [c for c in fs if c.facet.startswith("acc") or c.facet == "accelerations"]
    strains = [c for c in fs if c.facet == "strains"]
    strokes_forces = [c for c in fs if c.facet in ("strokes", "forces", "forces_direction")]
    rule = {
        "damping": True,
        "mounts": any(_overlaps(c.band, 3.0, 12.0) for c in acc),
        "joint": bool(strains) or any(_overlaps(c.band, 3.0, 8.0) for c in acc),
        "damper": any(_overlaps(c.band, 0.0, 3.0) or _overlaps(c.band, 8.0, 20.0)
                      for c in strokes_forces) or any(c.band_kind == "rigid" for c in acc),
        "payload": any(_overlaps(c.band, 0.0, 3.0) or _overlaps(c.band, 12.0, 20.0)
                       for c in strains) or any(c.group in ("forces X", "forces Y")
                                                for c in fs)
        or any(c.group.startswith("acc Y") and c.group.split()[-1] in ("B", "D")
               for c in acc),
        "tyre_long": any(c.group == "forces X" for c in fs),
        "modes": any(c.band_kind == "structural" and _overlaps(c.band, 12.0, 45.0)
                     for c in (*acc, *strains)),
        "sensor": bool(suspect_triads(picture)),
    }
    return tuple(f for f in EXTENSION_FAMILIES if rule[f])


# ------------------------------------------------------------------------------ runs


@dataclass(frozen=True)
class RunSetup:
    """Proving-ground setup (``mode`` ``vpg``): what the measured bag was driven on -- track
    name (None = tracks file default), speed [km/h] (None = the track's), duration [s];
    ``source``: ``sidecar``, ``arguments`` or ``task``."""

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

    def run(self, truth: Any) -> TimeHistory:
        """``truth`` (a :class:`~coach_rig_ros.synth.truth.TruthModel`) on the proving
        ground."""
        from coach_rig_ros.vehicle.vpg import ProvingGround, load_default_track

        vpg = ProvingGround(truth.simulator("road"), load_default_track(self.track),
                            speed_kmh=self.speed_kmh, tyres=truth.tyres())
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

    def run(self, truth: Any) -> TimeHistory:
        """``truth`` on the rig, driven by the drive (read once per file version)."""
        from coach_rig_ros.simulation import drive_rig

        return drive_rig(truth.simulator("rig"), read_bag_cached(self.drive))

    def to_dict(self) -> dict[str, Any]:
        return {"mode": "rig", "drive": self.drive, "duration_s": self.duration_s,
                "source": self.source}


Setup = RunSetup | RigSetup
MODES = ("vpg", "rig")


def setup_from_dict(d: Mapping[str, Any], source: str | None = None) -> Setup:
    """The setup of :meth:`RunSetup.to_dict` / :meth:`RigSetup.to_dict` (``source`` replaces
    the recorded one)."""
    try:
        mode = d.get("mode", "vpg")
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
                  mode: str = "vpg", drive: str | Path | None = None) -> Setup:
    """What every simulation of the diagnosis runs: the sidecar's setup when the bag has one
    (its effects are not read; its mode must be ``mode``), else the arguments -- in ``vpg``
    mode track/speed/duration (duration default: the bag's length ``n / fs``), in ``rig`` mode
    the ``drive`` bag (required)."""
    from coach_rig_ros.synth.synthesize import read_truth, truth_path

    if mode not in MODES:
        raise PipelineError(f"diagnosis mode must be one of {MODES}, got {mode!r}")
    if truth_path(measured_bag).exists():
        t = read_truth(measured_bag)
        if t.mode != mode:
            raise PipelineError(f"{measured_bag}: its sidecar says it was measured in {t.mode} "
                                f"mode, not {mode} (--mode {t.mode})")
        if t.mode == "rig":
            if drive is not None and Path(drive).resolve() != Path(str(t.drive)):
                raise PipelineError(f"{measured_bag}: measured with drive {t.drive}, not "
                                    f"{drive}")
            return RigSetup(str(t.drive), t.duration_s, "sidecar")
        return RunSetup(t.track, t.speed_kmh, t.duration_s, "sidecar")
    if mode == "rig":
        if drive is None:
            raise PipelineError(f"{measured_bag}: rig mode needs the drive bag the rig played "
                                "(--drive)")
        path = str(Path(drive).resolve())
        h = read_bag_cached(path)
        return RigSetup(path, h.n_samples / h.sample_rate, "arguments")
    dur = duration_s if duration_s is not None else measured.n_samples / measured.sample_rate
    if not dur > 0:
        raise PipelineError(f"{measured_bag}: duration must be > 0, got {dur}")
    return RunSetup(track, speed_kmh, float(dur), "arguments")


class SimulationCache:
    """Process-wide LRU of simulated histories keyed by (model, setup, effects).

    A simulation does not depend on the measured bag, only on the model, the excitation (track,
    speed, duration -- or the rig drive) and the extension -- so the screening design runs of
    one track are shared by every diagnosis in the process (and by a worker's successive
    tasks). Bounded by ``max_bytes`` of sample data; thread-safe.
    """

    def __init__(self, max_bytes: int = 512 * 2**20) -> None:
        self.max_bytes = max_bytes
        self._items: OrderedDict[tuple[Any, ...], TimeHistory] = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()
        self.hits = 0

    def get(self, key: tuple[Any, ...]) -> TimeHistory | None:
        with self._lock:
            h = self._items.get(key)
            if h is not None:
                self._items.move_to_end(key)
                self.hits += 1
            return h

    def put(self, key: tuple[Any, ...], history: TimeHistory) -> None:
        size = int(history.data.nbytes)
        with self._lock:
            if key in self._items or size > self.max_bytes:
                return
            self._items[key] = history
            self._bytes += size
            while self._bytes > self.max_bytes:
                _, old = self._items.popitem(last=False)
                self._bytes -= int(old.data.nbytes)

    def clear(self) -> None:
        with self._lock:
            self._items.clear()
            self._bytes = 0


SIMULATION_CACHE = SimulationCache()
"""The cache :class:`ExtendedRuns` uses by default."""

RemoteFn = Callable[[dict[str, Any]], dict[str, Any]]
"""Runs the ``extended_model_correlation`` task (:mod:`coach_rig_ros.tasks`) somewhere else,
e.g. ``lambda args: pool.call("extended_model_correlation", args)`` on a DDS worker pool."""


class ExtendedRuns:
    """Extended-model runs (proving ground or rig) correlated against one measured history.

    ``correlation(effects)`` runs ``TruthModel(spec, effects)`` in the setup (over the
    :class:`RunSetup`'s track, or on the rig playing the :class:`RigSetup`'s drive) and
    correlates the response against ``measured`` on the measured channels. Results are
    memoised by the effects (the nominal run ``()`` included), so the adopted extension's
    re-run is not simulated twice; :attr:`n_runs` counts the correlations computed (each a
    simulation unless the :class:`SimulationCache` had it). With ``remote`` (and
    ``measured_bag``, which every worker must be able to read) the simulation and correlation
    run in the ``extended_model_correlation`` task instead -- the same code on the same
    arguments, and the result crosses as exact JSON, so the numbers are identical (every run
    uses one BLAS thread: the summation order of a multi-threaded BLAS depends on the thread
    count, which would differ between this process and a worker). Thread-safe.
    """

    def __init__(self, measured: TimeHistory, spec: ModelSpec, setup: Setup,
                 correlation_config: CorrelationConfig, *,
                 cache: SimulationCache | None = SIMULATION_CACHE,
                 remote: RemoteFn | None = None, measured_bag: str | Path | None = None,
                 progress: Callable[[int, tuple[Effect, ...]], None] | None = None) -> None:
        if remote is not None and measured_bag is None:
            raise PipelineError("remote runs need the measured bag's path")
        self.measured = measured
        self.spec = spec
        self.setup = setup
        self.config = correlation_config
        self.cache = cache
        self.remote = remote
        self.measured_bag = None if measured_bag is None else str(measured_bag)
        self.progress = progress
        self._memo: dict[tuple[Effect, ...], CorrelationResult] = {}
        self._lock = threading.Lock()
        self.n_runs = 0
        self.run_seconds = 0.0

    def simulate(self, effects: Sequence[Effect] = ()) -> TimeHistory:
        """The extended model's history in the setup (all catalog channels). Output-only
        effects (a rotated sensor, :func:`~coach_rig_ros.synth.truth.output_only`) are applied
        to the history of the run without them (cached), not simulated again."""
        from coach_rig_ros.synth.truth import TruthModel, output_only, rotate_triads

        outputs = tuple(e for e in effects if output_only(e))
        if outputs:   # rotated sensors: the run without them, the readings rotated after it
            return rotate_triads(self.simulate([e for e in effects if not output_only(e)]),
                                 outputs)
        key = (self.spec, self.setup.key(), tuple(effects))
        hit = self.cache.get(key) if self.cache is not None else None
        if hit is not None:
            return hit
        history = self.setup.run(TruthModel(self.spec, tuple(effects)))
        if self.cache is not None:
            self.cache.put(key, history)
        return history

    def task_args(self, effects: Sequence[Effect] = ()) -> dict[str, Any]:
        """Arguments of the ``extended_model_correlation`` task for ``effects``."""
        import dataclasses

        return {"model": dataclasses.asdict(self.spec), "setup": self.setup.to_dict(),
                "effects": [e.as_dict() for e in effects], "measured_bag": self.measured_bag,
                "correlation": self.config.to_dict()}

    def _compute(self, key: tuple[Effect, ...]) -> CorrelationResult:
        if self.remote is not None:
            return CorrelationResult.from_dict(self.remote(self.task_args(key)))
        with blas_threads():   # one BLAS thread wherever it runs: bit-identical in any process
            return self._compute_here(key)

    def _compute_here(self, key: tuple[Effect, ...]) -> CorrelationResult:
        sim = self.simulate(key)
        missing = [n for n in self.measured.names if n not in sim.names]
        if missing:
            raise PipelineError(f"diagnosis: the simulation lacks measured channels {missing}")
        if sim.n_samples != self.measured.n_samples:
            raise PipelineError(f"diagnosis: simulated {sim.n_samples} samples, measured "
                                f"{self.measured.n_samples} ({self.measured.source}); "
                                "pass the measured duration")
        return correlate(self.measured, sim, self.config, self.measured.names)

    def correlation(self, effects: Sequence[Effect] = ()) -> CorrelationResult:
        key = tuple(effects)
        with self._lock:
            hit = self._memo.get(key)
        if hit is not None:
            return hit
        t0 = time.perf_counter()
        res = self._compute(key)
        with self._lock:
            self._memo[key] = res
            self.n_runs += 1
            self.run_seconds += time.perf_counter() - t0
            n = self.n_runs
        if self.progress is not None:
            self.progress(n, key)
        return res


# ------------------------------------------------------------------------------ metrics


def _clean(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


@dataclass(frozen=True)
class SetMetrics:
    """Correlation quality of a channel set (module docstring, step 6)."""

    n_channels: int
    mean_tddi: float
    max_tddi: float
    mean_drel: float
    n_drel_in_band: int
    band_energy_error: float
    median_abs_log_drel: float

    def to_dict(self) -> dict[str, Any]:
        return {k: (_clean(v) if isinstance(v, float) else v) for k, v in vars(self).items()}


@dataclass(frozen=True)
class Metrics:
    """Targets and non-targets of one correlation."""

    targets: SetMetrics
    non_targets: SetMetrics

    def to_dict(self) -> dict[str, Any]:
        return {"targets": self.targets.to_dict(), "non_targets": self.non_targets.to_dict()}


def _set_metrics(result: CorrelationResult, rho: np.ndarray, names: Sequence[str]
                 ) -> SetMetrics:
    if not names:
        return SetMetrics(0, math.nan, math.nan, math.nan, 0, math.nan, math.nan)
    idx = [result.names.index(n) for n in names]
    ch = [result.channels[i] for i in idx]
    g = np.array([c.tddi for c in ch])
    d = np.array([c.drel for c in ch])
    r = np.abs(rho[idx]).ravel()
    r = r[np.isfinite(r)]
    dpos = d[np.isfinite(d) & (d > 0)]
    return SetMetrics(len(ch), float(np.nanmean(g)), float(np.nanmax(g)), float(np.nanmean(d)),
                      int(sum(c.drel_in_band for c in ch)),
                      float(r.mean()) if r.size else math.nan,
                      float(np.median(np.abs(np.log(dpos)))) if dpos.size else math.nan)


def metrics(result: CorrelationResult, picture: DiscrepancyPicture) -> Metrics:
    """:class:`Metrics` of ``result``; targets/non-targets and :math:`\\rho` from its
    ``picture``."""
    t = picture.targets.channels
    nt = picture.non_targets.channels
    return Metrics(_set_metrics(result, picture.log_ratio, t),
                   _set_metrics(result, picture.log_ratio, nt))


GAIN_KEYS = ("mean_tddi", "max_tddi", "band_energy_error", "median_abs_log_drel")


def relative_gain(before: Metrics, after: Metrics) -> dict[str, dict[str, float]]:
    """``{set: {metric: (before - after) / before}}`` for :data:`GAIN_KEYS` (> 0 = better)."""
    out: dict[str, dict[str, float]] = {}
    for s in ("targets", "non_targets"):
        b, a = getattr(before, s), getattr(after, s)
        out[s] = {}
        for k in GAIN_KEYS:
            vb, va = getattr(b, k), getattr(a, k)
            out[s][k] = (vb - va) / vb if math.isfinite(vb) and vb > 0 else math.nan
    return out


# ------------------------------------------------------------------------------ diagnose


@dataclass(frozen=True)
class FittedParameter:
    """A fitted parameter of the cause: physical value, first-order std, on a bound."""

    name: str
    value: float
    std: float
    at_bound: bool

    def to_dict(self) -> dict[str, Any]:
        return {"value": self.value, "std": _clean(self.std), "at_bound": self.at_bound}


@dataclass(frozen=True, eq=False)  # holds arrays (pictures, explanation)
class Diagnosis:
    """Outcome of :func:`diagnose` (module docstring).

    Attributes:
        measured: the measured bag; setup: what it was driven on.
        families: families tried; hypotheses: their hypothesis names.
        picture, picture_after: discrepancy pictures of the nominal / adopted model.
        explanation: fits and selection; cause: family (hypothesis name) or ``"none"``.
        parameters: fitted parameters of the cause (empty for ``none``).
        effects: the adopted extension as synthesizer effects (one; two for a two-family
            cause; none for ``none``).
        before, after: :class:`Metrics`; gain: :func:`relative_gain`.
        n_runs: proving-ground simulations; seconds: wall time of :func:`diagnose`.
    """

    measured: str
    setup: Setup
    families: tuple[str, ...]
    hypotheses: tuple[str, ...]
    picture: DiscrepancyPicture
    picture_after: DiscrepancyPicture
    explanation: Explanation
    cause: str
    parameters: tuple[FittedParameter, ...]
    effects: tuple[Effect, ...]
    before: Metrics
    after: Metrics
    gain: dict[str, dict[str, float]]
    n_runs: int
    seconds: float
    run_seconds: float = field(default=0.0)

    @property
    def effect(self) -> Effect | None:
        """The adopted single-family effect (None for ``none`` and for two families)."""
        return self.effects[0] if len(self.effects) == 1 else None

    def parameter(self, name: str) -> FittedParameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise PipelineError(f"diagnosis: cause {self.cause!r} has no parameter {name!r}")

    def table_text(self) -> str:
        """Before -> after table of targets and non-targets, with the cause and parameters."""
        if self.cause == NONE:
            head = f"cause: none ({self.explanation.selection.reason})"
        else:
            ps = ", ".join(f"{p.name} = {p.value:.4g} +- {p.std:.2g}" for p in self.parameters)
            head = f"cause: {self.cause} ({ps})"
        rows = [head, f"  {'set':12s} {'metric':22s} {'before':>9s} {'after':>9s} {'gain':>7s}"]
        labels = (("mean_tddi", "mean TDDI"), ("max_tddi", "max TDDI"),
                  ("mean_drel", "mean Drel"), ("n_drel_in_band", "Drel in 0.53-1.8"),
                  ("band_energy_error", "mean |ln E ratio|"),
                  ("median_abs_log_drel", "median |ln Drel|"))
        for s in ("targets", "non_targets"):
            b, a = getattr(self.before, s), getattr(self.after, s)
            for key, lab in labels:
                vb, va = getattr(b, key), getattr(a, key)
                g = self.gain[s].get(key)
                gs = f"{100 * g:6.0f}%" if g is not None and math.isfinite(g) else ""
                if key == "n_drel_in_band":
                    vals = f"{vb:>6d}/{b.n_channels:<2d} {va:>6d}/{a.n_channels:<2d}"
                else:
                    vals = f"{vb:9.3f} {va:9.3f}"
                rows.append(f"  {s:12s} {lab:22s} {vals} {gs}")
        return "\n".join(rows)

    def to_dict(self) -> dict[str, Any]:
        """JSON form following ``diagnosis_schema.json`` (:data:`SCHEMA_PATH`)."""
        sel = self.explanation.selection
        fits = {f.name: f for f in self.explanation.fits}
        cands = []
        for s in sel.scores:
            f = fits.get(s.name)
            cands.append({
                "name": s.name, "k": s.k, "n": s.n, "rss": _clean(s.rss),
                "criterion": _clean(s.criterion), "delta_vs_nominal": _clean(s.delta_vs_null),
                "weight": _clean(s.weight), "p_value": _clean(s.p_value),
                "significant": bool(s.significant),
                "parameters": ({} if f is None else
                               {n: {"value": float(v), "std": _clean(float(u))}
                                for n, v, u in zip(f.parameter_names, f.theta, f.uncertainty,
                                                   strict=True)}),
                "evaluations": 0 if f is None else int(f.evaluations),
                "method": None if f is None else f.method})
        return {
            "schema": SCHEMA_ID,
            "measured": self.measured,
            "setup": self.setup.to_dict(),
            "cause": self.cause,
            "reason": sel.reason,
            "criterion": sel.criterion,
            "effect": None if self.effect is None else self.effect.as_dict(),
            "effects": [e.as_dict() for e in self.effects],
            "parameters": {p.name: p.to_dict() for p in self.parameters},
            "evidence": {"findings": [c.to_dict() for c in self.picture.findings],
                         "worst_channels": [w.to_dict() for w in self.picture.worst],
                         "families_tried": list(self.families),
                         "summary": self.picture.summary_text()},
            "candidates": cands,
            "before": self.before.to_dict(),
            "after": self.after.to_dict(),
            "gain": {s: {k: _clean(v) for k, v in d.items()} for s, d in self.gain.items()},
            "cost": {"simulations": self.n_runs, "seconds": self.seconds,
                     "simulation_seconds": self.run_seconds},
        }


def diagnose(measured_bag: str | Path, spec: ModelSpec | None = None,
             config: DiagnosisConfig | None = None, families: Sequence[str] | None = None,
             map_fn: MapFn = map, *, mode: str = "vpg", drive: str | Path | None = None,
             track: str | None = None, speed_kmh: float | None = None,
             duration_s: float | None = None,
             correlation_config: CorrelationConfig | None = None,
             methods: Mapping[str, Method] | None = None,
             joint_regions: Sequence[str] = DEFAULT_JOINT_REGIONS,
             sensor_locations: Sequence[str] | None = None,
             catalog: ChannelCatalog | None = None, remote: RemoteFn | None = None,
             cache: SimulationCache | None = SIMULATION_CACHE,
             progress: Callable[[int, tuple[Effect, ...]], None] | None = None) -> Diagnosis:
    """Diagnose ``measured_bag`` against the nominal ``spec`` (module docstring).

    Args:
        measured_bag: a bag with the measured ChannelBlock topic (e.g. from ``synthesize``).
        spec: the nominal model (default :class:`ModelSpec()`).
        config: diagnosis settings (default ``config/diagnosis.yaml``).
        families: families to try (default :func:`plausible_families` of the picture).
        map_fn: ``map``-like evaluator of independent runs inside each fit.
        mode: ``vpg`` (measured on the proving ground) or ``rig`` (measured on the rig playing
            a known drive: :class:`RigSetup`).
        drive: the rig drive bag (rig mode, when the bag has no sidecar).
        track, speed_kmh, duration_s: the proving-ground setup when the bag has no sidecar.
        correlation_config: default ``config/correlation.yaml``.
        methods: per-hypothesis fitting route, e.g. ``{"damping": "ccf"}``.
        joint_regions: regions of the ``joint`` family.
        sensor_locations: triads of the ``sensor`` family (default :func:`suspect_triads` of
            the picture).
        remote: run the simulations + correlations as tasks elsewhere (a DDS worker pool;
            :class:`ExtendedRuns`); use with a concurrent ``map_fn`` (a thread pool as
            wide as the pool) so that independent runs overlap.
        cache: the simulation cache (None: none).
        progress: called after every new run with (runs so far, its effects).
    """
    from coach_rig_ros.analysis import load_correlation_config
    from coach_rig_ros.bags import read_bag

    t_start = time.perf_counter()
    cfg = config or load_diagnosis_config()
    cat = catalog or load_catalog()
    nominal_spec = spec or ModelSpec()
    measured = read_bag(measured_bag)
    setup = resolve_setup(measured_bag, measured, track, speed_kmh, duration_s, mode, drive)
    runs = ExtendedRuns(measured, nominal_spec, setup,
                        correlation_config or load_correlation_config(), cache=cache,
                        remote=remote, measured_bag=measured_bag, progress=progress)
    nominal = runs.correlation(())
    dcfg = cfg.discrepancy
    picture = discrepancy_picture(nominal, cat, dcfg)
    fams = tuple(families) if families is not None else plausible_families(picture, mode)
    if mode == "rig" and "tyre_long" in fams:
        raise PipelineError("diagnosis: tyre_long acts on the tyres; a rig drives the spindles "
                            "(proving-ground mode only)")
    exts = extensions(fams, joint_regions, cb_modes=nominal_spec.cb_modes,
                      sensor_locations=(suspect_triads(picture, cat) if sensor_locations is None
                                        else sensor_locations))
    ext_by_name = {e.name: e for e in exts}
    targets = picture.targets.channels

    def extended(ext: AnyExtension, p: Mapping[str, float],
                 fixed: tuple[Effect, ...] = ()) -> CorrelationResult:
        effs = (*fixed, *ext.effects(p))
        # nested at its nominal parameters: the nominal model (bit-identical, tested)
        return runs.correlation(effs) if effs else nominal

    def hypothesis(ext: AnyExtension, fixed: tuple[Effect, ...] = (),
                   name: str | None = None) -> EvaluatedHypothesis:
        ev = BandResidualEvaluator(
            simulate=lambda p, e=ext: extended(e, p, fixed), reference=nominal, catalog=cat,
            config=dcfg)
        return EvaluatedHypothesis(name or ext.name, ext.factors, ev, nominal=ext.nominal)

    hyps = [hypothesis(e) for e in exts]
    r0 = BandResidualEvaluator(simulate=runs.correlation, reference=nominal, catalog=cat,
                               config=dcfg).nominal().values
    explanation = explain(r0, hyps, config=cfg, methods=methods, map_fn=map_fn)
    if _lacks_fit(explanation, cfg.lack_of_fit):
        ext = REFINEMENTS[explanation.cause]()
        ext_by_name[ext.name] = ext
        exts = (*exts, ext)
        route = {ext.name: "ccf", **cfg.methods, **(methods or {})}[ext.name]
        banded = fit_hypothesis(hypothesis(ext), route, map_fn, cfg.lsq, cfg.ccf,
                                ladder=cfg.ladder)
        fits = (*explanation.fits, banded)
        explanation = Explanation(explanation.nominal, fits, select(
            explanation.nominal, [f.candidate() for f in fits], cfg.selection))

    def adopted(name: str) -> tuple[dict[str, float], tuple[Effect, ...], CorrelationResult,
                                    DiscrepancyPicture]:
        fit = explanation.fit_of(name)
        theta = dict(zip(fit.parameter_names, map(float, fit.theta), strict=True))
        effs = ext_by_name[name].effects(theta)
        result = runs.correlation(effs) if effs else nominal
        return theta, effs, result, discrepancy_picture(result, cat, _same_targets(dcfg, targets))

    if explanation.cause != NONE and cfg.pair_partners > 0:
        first = ext_by_name[explanation.cause]
        theta, effs, _, residual_picture = adopted(explanation.cause)
        partners = pair_partners(residual_picture, first, mode, joint_regions,
                                 nominal_spec.cb_modes, cat)
        if partners:
            conditional = [hypothesis(q, effs, f"{first.name}+{q.name}") for q in partners]
            screened = screen(conditional, cfg.screen, map_fn)
            single = score(explanation.fit_of(first.name).candidate(),
                           cfg.selection.criterion)
            for name in kept(screened, conditional, cfg.pair_partners,
                             cfg.selection.criterion):
                i = [h.name for h in conditional].index(name)
                k = len(first.factors) + len(partners[i].factors)
                if not screened[i].score(k, cfg.selection.criterion) < \
                        single - cfg.selection.delta_min:
                    continue   # the partner's screening does not beat the single by the margin
                pair = PairedExtension(first, partners[i])
                ext_by_name[pair.name] = pair
                exts = (*exts, partners[i])
                start = [*(theta[n] for n in first.parameter_names),
                         *to_physical(partners[i].factors, screened[i].points[screened[i].best])]
                pf = fit_hypothesis(hypothesis(pair), "lsq", map_fn, cfg.lsq, cfg.ccf,
                                    start=start, ladder=cfg.ladder)
                explanation = _with_pair(explanation, pf, cfg)
    cause = explanation.cause
    before = metrics(nominal, picture)
    if cause == NONE:
        params: tuple[FittedParameter, ...] = ()
        effects: tuple[Effect, ...] = ()
        after_result, picture_after = nominal, picture
    else:
        fit = explanation.fit_of(cause)
        _, effects, after_result, picture_after = adopted(cause)
        params = tuple(FittedParameter(n, float(v), float(u), bool(b)) for n, v, u, b in
                       zip(fit.parameter_names, fit.theta, fit.uncertainty, fit.at_bound,
                           strict=True))
    after = metrics(after_result, picture_after)
    return Diagnosis(str(measured_bag), setup, fams, tuple(e.name for e in exts), picture,
                     picture_after, explanation, cause, params, effects, before, after,
                     relative_gain(before, after), runs.n_runs,
                     time.perf_counter() - t_start, runs.run_seconds)


def pair_partners(residual: DiscrepancyPicture, first: AnyExtension, mode: str,
                  joint_regions: Sequence[str], cb_modes: int,
                  catalog: ChannelCatalog | None = None) -> tuple[Extension, ...]:
    """Second-family candidates from what the adopted single extension leaves (step 7):
    the plausible families of the residual picture when it still has findings (else only
    ``sensor``, when a triad is still suspect), without the first's family; ``sensor`` for
    the residual picture's suspect triads. Extensions with an integer parameter (``modes``)
    are left out: no derivative, so no joint LM fit."""
    if not isinstance(first, Extension):
        return ()
    triads = suspect_triads(residual, catalog)
    if residual.findings:
        fams = plausible_families(residual, mode)
    else:
        fams = ("sensor",) if triads else ()
    fams = tuple(f for f in fams if f != first.family and (f != "sensor" or triads))
    return tuple(e for e in extensions(fams, joint_regions, cb_modes=cb_modes,
                                       sensor_locations=triads)
                 if not any(f.integer for f in e.factors))


def _with_pair(explanation: Explanation, pair_fit: Any, cfg: DiagnosisConfig) -> Explanation:
    """The explanation with a two-family fit added and the selection redone
    (:func:`~.selection.select_combination`)."""
    singles = [f for f in explanation.fits if "+" not in f.name]
    doubles = [f for f in explanation.fits if "+" in f.name] + [pair_fit]
    sel = select_combination(explanation.nominal, [f.candidate() for f in singles],
                             [f.candidate() for f in doubles], cfg.selection)
    return Explanation(explanation.nominal, (*singles, *doubles), sel)


REFINEMENTS: dict[str, Callable[[], Extension]] = {"damping": banded_damping}
"""Named cause -> the richer extension fitted when it lacks fit (step 5b)."""


def _lacks_fit(explanation: Explanation, threshold: float) -> bool:
    """The named cause has a refinement (:data:`REFINEMENTS`) and its weighted RSS per
    residual stays above ``threshold`` (step 5b)."""
    f = explanation.cause_fit
    return (f is not None and f.name in REFINEMENTS and threshold > 0
            and f.rss / f.n > threshold)


def load_diagnosis_schema() -> dict[str, Any]:
    """The JSON schema of :meth:`Diagnosis.to_dict` (``diagnosis_schema.json``)."""
    return dict(json.loads(SCHEMA_PATH.read_text("utf-8")))


def validate_diagnosis_dict(d: Any) -> None:
    """Check a ``diagnosis.json`` dict against the schema (the JSON-Schema subset interpreter
    of :mod:`coach_rig_ros.signals.correlation`); :class:`PipelineError` lists every fault."""
    from coach_rig_ros.signals.correlation import _check

    schema = load_diagnosis_schema()
    errors: list[str] = []
    _check(d, schema, schema, "diagnosis", errors)
    if errors:
        raise PipelineError("diagnosis.json does not follow the schema: " + "; ".join(errors))


def _same_targets(dcfg: Any, targets: Sequence[str]) -> Any:
    """The discrepancy config with the nominal picture's targets (same sets before/after)."""
    import dataclasses

    return dataclasses.replace(dcfg, targets=tuple(targets))


__all__ = ["DEFAULT_JOINT_REGIONS", "EXTENSION_FAMILIES", "MODES", "SIMULATION_CACHE",
           "Diagnosis", "ExtendedRuns", "Extension", "FittedParameter", "Metrics",
           "PipelineError", "RigSetup", "RunSetup", "SetMetrics", "Setup", "SimulationCache",
           "accelerometer_triads", "diagnose", "extensions", "load_diagnosis_schema",
           "metrics", "plausible_families", "relative_gain", "resolve_setup",
           "setup_from_dict", "suspect_triads", "validate_diagnosis_dict"]
