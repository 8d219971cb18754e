"""Actuator layouts of the spindle-coupled virtual test rig (thesis 3.2, Figure 19).

Channel names are ``<spindle>_<axis>``:

* spindle ``FL`` / ``FR`` = front axle left / right, ``RL`` / ``RR`` = rear (drive) axle left /
  right (thesis labels: F = front axle, D = drive axle, V = left, H = right);
* axis ``Z`` vertical (up), ``X`` longitudinal (rearwards), ``Y`` lateral (rightwards) — vehicle
  coordinates; an actuator's displacement and force are positive along its axis.

Layouts (``config/rig.yaml``):

* ``10ch`` — the thesis rig: Z and X at all four spindles, Y at the right front and right rear
  spindle only (a single lateral actuator per axle avoids the kinematic fight of two opposing
  lateral actuators on a rigid axle): ``FL_Z FL_X FR_Z FR_X FR_Y RL_Z RL_X RR_Z RR_X RR_Y``.
  Its ``pairwise`` mode pairs the longitudinal actuators only (RL_X, RR_X hold the force
  against FL_X, FR_X): its two lateral actuators are on different axles, not opposing.
* ``11ch`` — adds ``FL_Y`` (lateral at both front spindles; possible because the front
  suspension is independent); ``pairwise`` adds the opposing lateral pair FR_Y (motion) /
  FL_Y (force) on the front axle.

Each actuator carries its limits (:class:`~coach_rig_ros.rig.limits.ActuatorLimits`), servo
model (:class:`~coach_rig_ros.rig.servo.ServoConfig`) and rod stiffness [N/m] (the stiff rod
between actuator and spindle through which the reaction forces appear). Per-axis defaults in
the YAML are overridden per actuator. Control modes
(:mod:`~coach_rig_ros.rig.control`) are declared per layout: ``displacement`` (no pairs) and
``pairwise`` (force/displacement pairs of opposing actuators).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from coach_rig_ros.channels import config_dir
from coach_rig_ros.config import ConfigError, build, load_yaml
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.rig.control import (
    CONTROL_MODES,
    ForcePairConfig,
    PairForceController,
    servo_delay,
)
from coach_rig_ros.rig.limits import ActuatorLimits, LimitEnforcer
from coach_rig_ros.rig.servo import Discretisation, ServoBank, ServoConfig

Spindle = Literal["FL", "FR", "RL", "RR"]
Axis = Literal["X", "Y", "Z"]
SPINDLES: tuple[str, ...] = ("FL", "FR", "RL", "RR")
AXES: tuple[str, ...] = ("X", "Y", "Z")


class LayoutError(CoachRigError, ValueError):
    """Invalid rig layout (unknown actuator, bad pair, unknown mode); names the item."""


@dataclass(frozen=True)
class ActuatorConfig:
    """One actuator, fully resolved.

    Attributes:
        name: ``<spindle>_<axis>``.
        spindle: FL | FR | RL | RR.
        axis: X | Y | Z (vehicle axes).
        limits: stroke / velocity / acceleration limits.
        servo: servo dynamics.
        rod_stiffness: axial stiffness of the rod to the spindle [N/m].
    """

    name: str
    spindle: Spindle
    axis: Axis
    limits: ActuatorLimits
    servo: ServoConfig
    rod_stiffness: float


@dataclass(frozen=True)
class AxisDefaults:
    """YAML: actuator parameters shared by every actuator along one axis."""

    limits: ActuatorLimits
    servo: ServoConfig
    rod_stiffness: float


@dataclass(frozen=True)
class ActuatorOverride:
    """YAML: per-actuator replacements of the axis defaults (omitted keys keep the default)."""

    limits: ActuatorLimits | None = None
    servo: ServoConfig | None = None
    rod_stiffness: float | None = None


@dataclass(frozen=True)
class LayoutSpec:
    """YAML: one layout before resolution."""

    actuators: tuple[str, ...]
    description: str = ""
    overrides: dict[str, ActuatorOverride] = field(default_factory=dict)
    control_modes: dict[str, tuple[ForcePairConfig, ...]] = field(default_factory=dict)


@dataclass(frozen=True)
class RigFile:
    """YAML: the whole ``rig.yaml``."""

    axis_defaults: dict[str, AxisDefaults]
    layouts: dict[str, LayoutSpec]


@dataclass(frozen=True)
class RigLayout:
    """A resolved actuator layout.

    Attributes:
        name: layout key (``10ch``, ``11ch``).
        description: free text.
        actuators: in drive-channel order.
        control_modes: mode name -> force pairs (``displacement`` has none).
    """

    name: str
    description: str
    actuators: tuple[ActuatorConfig, ...]
    control_modes: dict[str, tuple[ForcePairConfig, ...]]

    @property
    def names(self) -> tuple[str, ...]:
        """Drive channel names in order."""
        return tuple(a.name for a in self.actuators)

    @property
    def n_channels(self) -> int:
        """Number of actuators / drive channels."""
        return len(self.actuators)

    def index(self, name: str) -> int:
        """Column of actuator ``name``."""
        try:
            return self.names.index(name)
        except ValueError:
            raise LayoutError(f"layout {self.name}: unknown actuator {name!r}; actuators: "
                              f"{', '.join(self.names)}") from None

    def force_pairs(self, mode: str) -> tuple[ForcePairConfig, ...]:
        """Force pairs of control ``mode``."""
        if mode not in self.control_modes:
            raise LayoutError(f"layout {self.name}: control mode {mode!r} not declared; "
                              f"declared: {', '.join(sorted(self.control_modes))}")
        return self.control_modes[mode]

    def drive_units(self, mode: str = "displacement") -> tuple[str, ...]:
        """Unit of each drive channel in ``mode``: ``m`` (displacement) or ``N`` (force)."""
        force = {p.force for p in self.force_pairs(mode)}
        return tuple("N" if n in force else "m" for n in self.names)

    def limits(self) -> tuple[ActuatorLimits, ...]:
        """Limits of every actuator in drive-channel order."""
        return tuple(a.limits for a in self.actuators)

    def servo_bank(self, sample_rate: float, method: Discretisation = "zoh") -> ServoBank:
        """Servo dynamics of all actuators (columns in drive-channel order)."""
        return ServoBank([a.servo for a in self.actuators], sample_rate, method)

    def limit_enforcer(self, sample_rate: float, strict: bool = False) -> LimitEnforcer:
        """Limit checker/clipper of all actuators (columns in drive-channel order)."""
        return LimitEnforcer(self.names, self.limits(), sample_rate, strict)

    def force_controller(self, mode: str, sample_rate: float) -> PairForceController:
        """PI force controllers of ``mode``'s pairs (rod stiffness of each force actuator)."""
        pairs = self.force_pairs(mode)
        acts = [self.actuators[self.index(p.force)] for p in pairs]
        delays = [servo_delay(a.servo.bandwidth_hz, a.servo.damping, a.servo.order)
                  for a in acts]
        return PairForceController(pairs, [a.rod_stiffness for a in acts], sample_rate, delays)


def _parse_name(layout: str, name: str) -> tuple[str, str]:
    parts = name.split("_")
    if len(parts) != 2 or parts[0] not in SPINDLES or parts[1] not in AXES:
        raise LayoutError(f"layout {layout}: actuator name {name!r} is not <spindle>_<axis> "
                          f"with spindle in {SPINDLES} and axis in {AXES}")
    return parts[0], parts[1]


def resolve_layout(name: str, spec: LayoutSpec,
                   axis_defaults: dict[str, AxisDefaults]) -> RigLayout:
    """Resolve one :class:`LayoutSpec` against the axis defaults and validate it."""
    if len(set(spec.actuators)) != len(spec.actuators):
        dup = sorted({a for a in spec.actuators if spec.actuators.count(a) > 1})
        raise LayoutError(f"layout {name}: duplicate actuators {dup}")
    unknown = sorted(set(spec.overrides) - set(spec.actuators))
    if unknown:
        raise LayoutError(f"layout {name}: overrides for actuators not in the layout: {unknown}")
    acts = []
    for a in spec.actuators:
        spindle, axis = _parse_name(name, a)
        if axis not in axis_defaults:
            raise LayoutError(f"layout {name}: no axis_defaults for axis {axis} ({a})")
        base = axis_defaults[axis]
        ov = spec.overrides.get(a, ActuatorOverride())
        k = ov.rod_stiffness if ov.rod_stiffness is not None else base.rod_stiffness
        if not (k > 0):
            raise LayoutError(f"layout {name}: {a} rod_stiffness must be > 0, got {k}")
        acts.append(ActuatorConfig(a, spindle, axis,  # type: ignore[arg-type]
                                   ov.limits or base.limits, ov.servo or base.servo, k))
    modes = dict(spec.control_modes)
    modes.setdefault("displacement", ())
    for mode, pairs in modes.items():
        if mode not in CONTROL_MODES:
            raise LayoutError(f"layout {name}: unknown control mode {mode!r}; allowed: "
                              f"{', '.join(CONTROL_MODES)}")
        if mode == "displacement" and pairs:
            raise LayoutError(f"layout {name}: control mode 'displacement' takes no pairs")
        used: set[str] = set()
        by_name = {a.name: a for a in acts}
        for p in pairs:
            for role, act in (("motion", p.motion), ("force", p.force)):
                if act not in by_name:
                    raise LayoutError(f"layout {name}: {mode} pair {role} actuator {act!r} is "
                                      "not in the layout")
                if act in used:
                    raise LayoutError(f"layout {name}: actuator {act} is in more than one "
                                      f"{mode} pair")
                used.add(act)
            if by_name[p.motion].axis != by_name[p.force].axis:
                raise LayoutError(f"layout {name}: {mode} pair {p.motion}/{p.force} acts along "
                                  "different axes; opposing actuators share an axis")
    return RigLayout(name, spec.description, tuple(acts), modes)


def load_rig_file(path: str | Path | None = None) -> RigFile:
    """Parse and validate ``rig.yaml`` (default: the bundled one)."""
    p = Path(path) if path is not None else config_dir() / "rig.yaml"
    raw = load_yaml(p)
    return build(RigFile, raw, source=str(p))


def load_layout(name: str = "10ch", path: str | Path | None = None) -> RigLayout:
    """The resolved layout ``name`` from ``rig.yaml`` (errors name the file and key)."""
    p = Path(path) if path is not None else config_dir() / "rig.yaml"
    rig = load_rig_file(p)
    if name not in rig.layouts:
        raise ConfigError(f"{p}: unknown rig layout {name!r}; layouts: "
                          f"{', '.join(sorted(rig.layouts))}")
    try:
        return resolve_layout(name, rig.layouts[name], rig.axis_defaults)
    except LayoutError as exc:
        raise LayoutError(f"{p}: {exc}") from None

